# Depth2Ray on a far-range camera: the same camera as the student's (87 x 58, 10 Hz, 1 refresh late)
# but rendered to 6 m, the ray fan's max range. At the student's 2 m far plane a box 2-6 m ahead is
# invisible while its rays already read it, so no net can learn those rays from the frame (the 2 m
# net's ray error was no better than always predicting the mean rays). The avoid policy from depth
# then runs on this 6 m camera; the checkpoint records the range and refuses a camera of another.
base: train_depth2ray.yaml
env:
  depth:
    far: 6.0
model:
  depth_far: 6.0
