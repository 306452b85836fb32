# The fast teacher's depth student on a CPU (64 worlds: --num-envs 64): configs/train_parkour_student.yaml
# with the fast teacher's commands (0.8-2.0 m/s) and moving starts (a third at 0-3.5 m/s), its depth
# encoder started as the shipped student's (--init-from), which already reads this camera: so DAgger hands
# over sooner than from a fresh encoder (5 iterations of the teacher stepping, then 40 down to the student).
#   OMP_NUM_THREADS=1 python scripts/train_parkour.py --phase student --config configs/train_parkour_student_fast_cpu.yaml \
#     --teacher RUN_OF_THE_FAST_TEACHER --init-from assets/policies/parkour_student/student.pt --num-envs 64 --device cpu
base: train_parkour_student.yaml
env:
  parkour:
    speed_range: [0.8, 2.0]
    start_speed_range: [0.0, 3.5]
    start_speed_fraction: 0.33
distill:
  teacher_steps_iterations: 5
  beta_decay_iterations: 40
