# The depth student distilled on the avoid-first hand-over itself: configs/train_parkour_student_gpu.yaml
# (2048 worlds, the quick DAgger hand-over of a warm-started encoder) where three quarters of the box-track
# episodes start under the avoid policy, which runs the robot at ~3 m/s in its own gait until the box is
# 1-3 m ahead (a distance drawn per episode), and the student takes over from there (rl/runners/lead_in.py).
# The avoid-first system hands the student exactly such robots; hurdles and steps, and the other box
# tracks, keep the student's own starts. The depth encoder starts as the shipped student's (--init-from).
#   python scripts/train_parkour.py --phase student --config configs/train_parkour_student_handover.yaml \
#     --teacher assets/policies/parkour_teacher_clip48_cpu --init-from assets/policies/parkour_student/student.pt \
#     [--num-envs 64 --device cpu]
base: train_parkour_student_gpu.yaml
env:
  obs:
    use_rays: true                # the avoid policy's observation (obs["avoid"])
  task:
    heading_target_range: 0.0     # the avoid policy heads for the goal as in the evaluation
distill:
  lead_in:
    avoid_policy: assets/policies/avoid/policy.pt
    kinds: [obstacle_track]
    fraction: 0.75
    handover_distance: [1.0, 3.0]
