# The teacher of train_parkour_teacher.yaml, fine-tuned for the selector's time: commanded speeds of
# 0.8-2.0 m/s (EP's 0.3-0.8 m/s leaves the parkour policy at ~1 m/s, where the avoid policy runs ~3 m/s,
# so a switching system is twice as slow as avoid-only), and a third of the episodes started with the base
# already running forward at 0-3.5 m/s, as when the avoid policy hands the robot over. Warm-start it from
# the shipped export (a GPU's worlds; on a CPU add --num-envs 64):
#   python scripts/train_parkour.py --phase teacher --config configs/train_parkour_teacher_fast.yaml \
#     --init-from assets/policies/parkour_teacher_clip48_cpu --max-minutes 15
base: train_parkour_teacher.yaml
env:
  parkour:
    speed_range: [0.8, 2.0]
    start_speed_range: [0.0, 3.5]
    start_speed_fraction: 0.33
