# The avoid-first deployable system (configs/eval/paper_deployable_avoid_first.yaml) with the running-start
# student and its own avoid-first selector (theta 0.50 from 256 mixed_val episodes). Neither file is kept
# (README.md here says how to make them).
base: ../../../configs/eval/paper_deployable_avoid_first.yaml
label: "running-start depth student + avoid-first selector on its depth latent + avoid policy on Depth2Ray rays (all deployable)"
checkpoints:
  parkour: assets/policies/parkour_student_running/student.pt
  selector: runs/selector/avoid_first_running_cpu/theta256/lstm_n10_depth_latent
