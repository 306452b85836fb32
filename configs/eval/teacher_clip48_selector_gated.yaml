# configs/eval/teacher_clip48_as_parkour.yaml with "ours": the LSTM n=50 ray selector trained on that
# teacher's rollouts, theta chosen in closed loop on mixed_val (configs/train_selector_teacher_clip48_ray.yaml;
# assets/policies/selector_teacher_clip48/lstm_n50_ray_closed_loop/):
#   python scripts/evaluate.py --config configs/eval/teacher_clip48_selector_gated.yaml --methods selector --episodes 128
base: teacher_clip48_as_parkour.yaml
checkpoints:
  selector: assets/policies/selector_teacher_clip48/lstm_n50_ray_closed_loop
  selector_grid: "assets/policies/selector_teacher_clip48/{model}_n{n}_{input}"
