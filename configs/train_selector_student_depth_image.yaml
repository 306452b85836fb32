# Table II's depth-image column on a CPU: the depth student (assets/policies/parkour_student/) drives, the
# selector reads Depth2Ray's rays from the depth camera's 6 m view in training as when deployed (input
# depth_image), on the 400-step target of the student's own ray cell (configs/train_selector_student_ray_h400.yaml),
# and each cell's theta is chosen in closed loop in the deployable system (configs/eval/paper_deployable.yaml)
# on mixed_val. The six cells MLP/LSTM x n = 50/20/10:
#   python scripts/train_selector.py --config configs/train_selector_student_depth_image.yaml --collect --grid --device cpu
# (on a GPU, every input at once: configs/train_selector_student_grid_gpu.yaml)
base: train_selector_student.yaml
cell: "model=lstm,n=50,input=depth_image"
collect:
  inputs: [depth_image]
  env:
    depth: {far_view: 6.0}        # Depth2Ray's 6 m frames (obs "depth_far"), as the evaluation renders them
samples:
  horizon: 400
grid:
  inputs: [depth_image]
