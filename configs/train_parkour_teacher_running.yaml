# The shipped teacher (assets/policies/parkour_teacher_clip48_cpu) fine-tuned to take over a robot that is
# already running, at its own commands (0.4-1.2 m/s): half of the episodes start with the base running
# forward at 0-3.5 m/s, as when the avoid-first switch (configs/eval/paper_deployable_avoid_first.yaml) hands
# the robot over at ~3 m/s. Everything else is configs/train_parkour_teacher_fast.yaml (the shipped teacher's
# worlds and recipe). 36 CPU minutes of it (results/archive/running_student_cpu/) took the teacher started at
# 3 m/s from 42.5 % to 46.2 % of its waypoints. Warm-start it from the export (a GPU's worlds; on a CPU add
# --num-envs 64):
#   python scripts/train_parkour.py --phase teacher --config configs/train_parkour_teacher_running.yaml \
#     --init-from assets/policies/parkour_teacher_clip48_cpu --max-minutes 15
base: train_parkour_teacher_fast.yaml
env:
  parkour:
    speed_range: [0.4, 1.2]             # the shipped teacher's and student's commands
    start_speed_fraction: 0.5
