# Table II for the clip-4.8 teacher: every cell of its selector grid trained on a reward horizon of 200 steps
# (configs/train_selector_teacher_clip48_ray_h200.yaml), theta of each chosen in closed loop on mixed_val, the
# 1.2 m/s gate. The teacher has no depth latent and its dataset no depth frames, so only the 2-D ray column runs:
#   python scripts/evaluate.py --config configs/eval/teacher_clip48_grid_h200.yaml --methods table2 --suite paper_tracks --episodes 128
base: teacher_clip48_selector_h200_gated.yaml
checkpoints:
  selector_grid: "assets/policies/selector_teacher_clip48_h200/{model}_n{n}_{input}"
