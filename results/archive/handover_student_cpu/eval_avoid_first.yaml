# The avoid-first deployable system (configs/eval/paper_deployable_avoid_first.yaml) with the hand-over student
# of iteration 244 and its own avoid-first selector (theta 0.509 from 64 mixed_val episodes). Neither file is
# kept (README.md here says how to make them).
base: ../../../configs/eval/paper_deployable_avoid_first.yaml
label: "hand-over depth student + avoid-first selector on its depth latent + avoid policy on Depth2Ray rays (all deployable)"
checkpoints:
  parkour: assets/policies/parkour_student_handover/student.pt
  selector: runs/selector/avoid_first_handover_cpu/cells/lstm_n10_depth_latent
