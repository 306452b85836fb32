# The shipped teacher (assets/policies/parkour_teacher_clip48_cpu), fine-tuned for the selector's time:
# commanded speeds of 0.8-2.0 m/s (its 0.4-1.2 m/s leaves the parkour policy at ~1 m/s, where the avoid
# policy runs ~3 m/s, so a switching system is twice as slow as avoid-only), and a third of the episodes
# started with the base already running forward at 0-3.5 m/s, as when the avoid policy hands the robot
# over. Everything else is the shipped teacher's: its worlds, recipe and networks, with the pre-issue-28
# defaults it trained on pinned as configs/train_parkour_student.yaml pins them, so the student of
# configs/train_parkour_student_fast.yaml meets the worlds this teacher learnt. Warm-start it from the
# export (a GPU's worlds; on a CPU add --num-envs 64):
#   python scripts/train_parkour.py --phase teacher --config configs/train_parkour_teacher_fast.yaml \
#     --init-from assets/policies/parkour_teacher_clip48_cpu --max-minutes 15
base: ../assets/policies/parkour_teacher_clip48_cpu/config.yaml
env:
  num_envs: 4096
  parkour:
    speed_range: [0.8, 2.0]
    start_speed_range: [0.0, 3.5]
    start_speed_fraction: 0.33
    joint_reset_noise: [0.0, 0.0]       # the pre-issue-28 recipe the shipped teacher trained on
    random_initial_episode_length: false
  curriculum:
    rule: track
  reward:
    feet_edge_source: scan
    lin_vel_z_off_flat: 1.0
    orientation_off_flat: 1.0
train:
  save_interval: 20                     # short fine-tunes: keep a checkpoint every few minutes
