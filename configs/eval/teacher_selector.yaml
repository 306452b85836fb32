# Table I with the parkour teacher in the parkour policy's place (as teacher_as_parkour.yaml) and with
# the selector trained on that teacher's rollouts, on the 2-D ray fan
# (configs/train_selector_teacher_ray.yaml; the six ray cells in assets/policies/selector_teacher/):
#   python scripts/evaluate.py --config configs/eval/teacher_selector.yaml --methods table1,baselines
base: teacher_as_parkour.yaml
checkpoints:
  selector: assets/policies/selector_teacher/lstm_n50_ray
  selector_grid: "assets/policies/selector_teacher/{model}_n{n}_{input}"
