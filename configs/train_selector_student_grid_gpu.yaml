# Table II on deployable inputs at a GPU's size: configs/train_selector_student.yaml with every input
# collected (the depth latent, the privileged 2-D ray fan beside it as the upper bound, and Depth2Ray's rays
# from the 6 m depth view), 2048 worlds of rollouts, the whole 2 x 3 x 3 grid at the shipped GPU cells'
# budget (20 epochs of 200 k samples), the 400-step target, and each cell's theta chosen in closed loop on 128 mixed_val tracks.
#   python scripts/train_selector.py --config configs/train_selector_student_grid_gpu.yaml --collect --grid \
#       --parkour-policy assets/policies/parkour_student/student.pt --device cuda
base: train_selector_student.yaml
samples:
  horizon: 400                    # the student's own ray cell hands over in time on a 400-step target, not on 200
                                  # (assets/policies/selector/README.md)
collect:
  inputs: [depth_latent, ray, depth_image]
  env:
    num_envs: 2048
    depth: {far_view: 6.0}        # Depth2Ray's 6 m frames (obs "depth_far"), as the evaluation renders them
closed_loop:
  episodes: 128
train:
  epochs: 20
  max_samples_per_epoch: 200000
