# Table II of the shipped deployable system (configs/eval/paper_deployable_avoid_first.yaml): each cell of the
# depth-latent grid of configs/train_selector_avoid_first.yaml, made on a CPU with the shipped student
# (README.md here) into runs/selector/af_uniform_grid, as the avoid-first selector.
base: ../../configs/eval/paper_deployable_avoid_first.yaml
checkpoints:
  selector_grid: "runs/selector/af_uniform_grid/cells/{model}_n{n}_{input}"
