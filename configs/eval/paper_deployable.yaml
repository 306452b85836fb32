# The fully deployable system with the paper's switching rule: every policy reads only what the robot has
# (depth camera, proprioception, the goal). The shipped deployable system is the avoid-first one
# (paper_deployable_avoid_first.yaml). Theta 0.013 and the Table II grid's thetas were chosen with the teacher
# driving (results/table1_deployable/ with the shipped student; the grid's thetas chosen again with an earlier
# student: results/archive/deployable_student_it552/):
#   parkour policy: the depth student (DAgger from the clip-4.8 teacher; assets/policies/parkour_student/);
#   selector ("ours"): the LSTM n = 50 predictor of the clip-4.8 teacher's rollouts, trained on the ray fan and
#     switching on Depth2Ray's rays from the depth camera (selector_rays), theta 0.013 as the default system's
#     (assets/policies/selector_teacher_clip48/). Predictors trained on the student's own rollouts hand over
#     too late: the student stops in front of a box it cannot climb where the teacher fell, so its rollouts
#     carry the failure too late for the reward target (assets/policies/selector/README.md);
#   avoid policy: on Depth2Ray's rays from the depth camera;
#   the hand-over gate of the default system: back to the parkour policy only below 1.2 m/s of base speed
#   (what the robot's own state estimate gives), since the student, like its teacher, falls when handed a
#   robot at the avoid policy's ~3 m/s.
#   python scripts/evaluate.py --config configs/eval/paper_deployable.yaml
base: default.yaml
label: "depth student + LSTM selector on Depth2Ray rays + avoid policy on Depth2Ray rays (all deployable)"
handover_max_speed: 1.2
selector_theta: 0.013              # assets/policies/selector_teacher_clip48/theta_sweep_mixed_val192_depth2ray.json
avoid_rays: depth2ray
selector_rays: depth2ray          # a selector trained on the ray fan switches on Depth2Ray's rays, as the avoid policy acts
checkpoints:
  parkour: assets/policies/parkour_student/student.pt
  selector: assets/policies/selector_teacher_clip48/lstm_n50_ray_h200_closed_loop
  # Table II (default.yaml's selector_grid): the teacher's ray cells on Depth2Ray's rays, each on the theta chosen
  # with the teacher driving. Thetas chosen again in this system: scripts/choose_selector_theta.py (docs/usage.md)
