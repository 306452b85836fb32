# Table II's ray column of the shipped deployable system (configs/eval/paper_deployable_avoid_first.yaml): each cell
# of configs/train_selector_avoid_first_ray.yaml (the simulator's ray fan in training, Depth2Ray's rays from depth
# here), made on a CPU with the shipped student and avoid policy into runs/selector/af_ray_grid (README.md here).
base: ../../configs/eval/paper_deployable_avoid_first.yaml
checkpoints:
  selector_grid: "runs/selector/af_ray_grid/cells/{model}_n{n}_{input}"
