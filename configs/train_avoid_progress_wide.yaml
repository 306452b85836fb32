# As configs/train_avoid_progress.yaml with the box anywhere in y in [-1, 1] m instead of [-0.3, 0.3].
# With +-0.3 m one fixed detour (1.5-2.5 m to one side) clears every box: the first GPU policy took it on
# every track without using its rays. Here a policy has to look.
base: train_avoid_progress.yaml
env:
  terrain:
    terrain:
      track_half_width: 1.4       # the box edge reaches |y| = 1.0 + 0.4
      obstacle_track:
        y_offset: [-1.0, 1.0]     # wider than the paper's tracks: no fixed detour clears every box
