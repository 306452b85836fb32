# Table II of the shipped deployable system (configs/eval/paper_deployable_avoid_first.yaml, whose selector_grid
# is the shipped grid of assets/policies/selector_avoid_first/: each cell of the depth-latent grid of
# configs/train_selector_avoid_first.yaml, made on a CPU with the shipped student, README.md here).
base: ../../configs/eval/paper_deployable_avoid_first.yaml
