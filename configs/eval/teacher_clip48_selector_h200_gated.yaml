# configs/eval/teacher_clip48_selector_gated.yaml with "ours" the selector trained on a reward horizon of
# 200 steps (configs/train_selector_teacher_clip48_ray_h200.yaml), theta chosen in closed loop on mixed_val:
#   python scripts/evaluate.py --config configs/eval/teacher_clip48_selector_h200_gated.yaml --methods selector --episodes 128
base: teacher_clip48_selector_gated.yaml
checkpoints:
  selector: assets/policies/selector_teacher_clip48/lstm_n50_ray_h200_closed_loop
