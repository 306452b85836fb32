# The fully deployable system: every policy reads only what the robot has (depth camera,
# proprioception, the goal):
#   parkour policy: the depth student (DAgger from the clip-4.8 teacher; assets/policies/parkour_student/);
#   selector ("ours"): the LSTM n = 50 predictor on the student's depth latent, theta chosen in closed loop
#     on the mixed_val validation tracks (assets/policies/selector/);
#   avoid policy: on Depth2Ray's rays from the depth camera;
#   the hand-over gate of the default system: back to the parkour policy only below 1.2 m/s of base speed
#   (what the robot's own state estimate gives), since the student, like its teacher, falls when handed a
#   robot at the avoid policy's ~3 m/s.
#   python scripts/evaluate.py --config configs/eval/paper_deployable.yaml
base: default.yaml
label: "depth student + LSTM depth-latent selector + avoid policy on Depth2Ray rays (all deployable)"
handover_max_speed: 1.2
selector_theta: null
avoid_rays: depth2ray
checkpoints:
  parkour: assets/policies/parkour_student/student.pt
  selector: assets/policies/selector/lstm_n50_depth_latent
  selector_grid: "assets/policies/selector/{model}_n{n}_{input}"
