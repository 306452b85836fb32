# The depth student of the fast teacher (configs/train_parkour_teacher_fast.yaml) on one GPU:
# configs/train_parkour_student_gpu.yaml with the fast teacher's commands (0.8-2.0 m/s) and moving starts
# (a third of the episodes at 0-3.5 m/s), so DAgger visits the states the selector hands over. The depth
# encoder may start as the shipped student's (--init-from), which already reads the same camera:
#   parkoursafe-train student --config configs/train_parkour_student_fast.yaml --teacher RUN_OF_THE_FAST_TEACHER \
#     --init-from assets/policies/parkour_student/student.pt
base: train_parkour_student_gpu.yaml
env:
  parkour:
    speed_range: [0.8, 2.0]
    start_speed_range: [0.0, 3.5]
    start_speed_fraction: 0.33
