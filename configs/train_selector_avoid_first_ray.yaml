# The avoid-first selector's ray column of Table II: configs/train_selector_avoid_first.yaml with the simulator's
# ray fan recorded beside the depth latent, and the grid on the ray fan alone (switching on Depth2Ray's rays from
# depth at deployment: selector_rays of configs/eval/paper_deployable_avoid_first.yaml). The same collection (seed,
# worlds, policies) as the depth-latent grid's.
#   python scripts/train_selector.py --config configs/train_selector_avoid_first_ray.yaml --collect --grid --device cpu
base: train_selector_avoid_first.yaml
cell: "model=lstm,n=10,input=ray"
collect:
  inputs: [depth_latent, ray]
grid:
  inputs: [ray]
