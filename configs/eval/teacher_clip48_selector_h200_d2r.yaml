# configs/eval/teacher_clip48_selector_h200_gated.yaml in the paper's deployment: the avoid policy acts on
# Depth2Ray's rays from the depth camera (assets/policies/depth2ray), which see the 0.3 m boxes below the
# privileged 2-D fan. "Ours" acts on theta = 0.013, the best of six in closed loop on all 192 mixed_val
# tracks with these rays (assets/policies/selector_teacher_clip48/theta_sweep_mixed_val192_depth2ray.json;
# validation tracks only, the tables' suites were not looked at). The selector itself still reads the fan:
#   python scripts/evaluate.py --config configs/eval/teacher_clip48_selector_h200_d2r.yaml --methods table1,baselines --episodes 1024
base: teacher_clip48_selector_h200_gated.yaml
avoid_rays: depth2ray
selector_theta: 0.013
