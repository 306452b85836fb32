# The depth student distilled with running starts: configs/train_parkour_student_gpu.yaml (2048 worlds, the
# quick DAgger hand-over of a warm-started encoder) with half of the episodes started with the base running
# forward at 0-3.5 m/s, at the shipped commands, so DAgger visits robots taken over in motion, as the
# avoid-first switch hands them over. The depth encoder starts as the shipped student's (--init-from). From the
# shipped teacher, 30 CPU minutes at 64 worlds (results/archive/running_student_cpu/): 0.93 of the teacher's
# waypoints alone, and the avoid-first system 94.7 % on mixed against 94.2 % with the shipped student.
#   python scripts/train_parkour.py --phase student --config configs/train_parkour_student_running.yaml \
#     --teacher assets/policies/parkour_teacher_clip48_cpu --init-from assets/policies/parkour_student/student.pt \
#     [--num-envs 64 --device cpu]
base: train_parkour_student_gpu.yaml
env:
  parkour:
    start_speed_range: [0.0, 3.5]
    start_speed_fraction: 0.5
