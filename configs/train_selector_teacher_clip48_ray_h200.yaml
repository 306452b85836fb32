# configs/train_selector_teacher_clip48_ray.yaml with the reward horizon doubled: m = 200 policy steps (4 s).
# The paper's m = 100 (2 s) is for its parkour policy; this teacher walks ~1 m/s, so 100 steps see a fall
# at a tall box only in the last ~2 m before it, and the switch comes when the avoid policy can no longer
# get around the box. With m = 200 the closed loop on mixed_val scored 95.3 % against 78.1 % for m = 100
# on the same dataset (assets/policies/selector_teacher_clip48/README.md, "Reward horizon"):
#   python scripts/train_selector.py --config configs/train_selector_teacher_clip48_ray_h200.yaml --collect --device cpu
base: train_selector_teacher_clip48_ray.yaml
samples:
  horizon: 200
