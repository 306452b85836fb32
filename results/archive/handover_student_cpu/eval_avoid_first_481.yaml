# The avoid-first deployable system with the hand-over student of iteration 481 and its own avoid-first
# selector (theta 0.516 from 64 mixed_val episodes). Neither file is kept (README.md here says how to make them).
base: ../../../configs/eval/paper_deployable_avoid_first.yaml
label: "hand-over depth student (iteration 481) + avoid-first selector on its depth latent + avoid policy on Depth2Ray rays (all deployable)"
checkpoints:
  parkour: assets/policies/parkour_student_handover/student.pt
  selector: runs/selector/avoid_first_handover481_cpu/cells/lstm_n10_depth_latent
