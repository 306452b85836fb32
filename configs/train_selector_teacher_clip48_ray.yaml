# configs/train_selector_teacher_ray.yaml on the rollouts of the teacher trained with Extreme Parkour's
# action clip (assets/policies/parkour_teacher_clip48_cpu/, the first one that climbs boxes), theta chosen
# in closed loop with that teacher and the 1.2 m/s gate:
#   python scripts/train_selector.py --config configs/train_selector_teacher_clip48_ray.yaml --collect --device cpu
base: train_selector_teacher_ray.yaml
collect:
  parkour_policy: assets/policies/parkour_teacher_clip48_cpu/policy.pt
closed_loop:
  eval_config: configs/eval/teacher_clip48_as_parkour.yaml
