# Table II of the avoid-first deployable system with the hand-over student of iteration 146, restored from git
# to runs/student_handover146/student.pt (../README.md): each cell of the depth-latent grid of
# configs/train_selector_avoid_first.yaml, made with that student on a CPU (README.md here) into
# runs/selector/af_grid_cpu, as the avoid-first selector.
base: ../../../../configs/eval/paper_deployable_avoid_first.yaml
checkpoints:
  parkour: runs/student_handover146/student.pt
  selector_grid: "runs/selector/af_grid_cpu/cells/{model}_n{n}_{input}"
