# configs/eval/teacher_clip48_selector_h200_gated.yaml with "ours" acting on theta = 0.011 instead of the 0.00905
# its training's closed loop picked (128 mixed_val episodes, before the 45-degree waypoint rule). Re-chosen
# on all 192 mixed_val tracks with that rule (assets/policies/selector_teacher_clip48/theta_sweep_mixed_val192.json),
# validation tracks only; the tables' suites were not looked at:
#   python scripts/evaluate.py --config configs/eval/teacher_clip48_selector_h200_theta011.yaml --methods table1,baselines --episodes 1024
base: teacher_clip48_selector_h200_gated.yaml
selector_theta: 0.011
