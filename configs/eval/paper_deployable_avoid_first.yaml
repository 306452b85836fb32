# The fully deployable system with the avoid-first selector (configs/train_selector_avoid_first.yaml): the
# avoid policy on Depth2Ray's rays runs until the selector, reading the depth student's latent, predicts
# that its future is short (a box under its ray fan); then the depth student takes the robot, at whatever
# speed it runs, and keeps it to the goal. No hand-over gate: the student is handed a running robot
# (results/archive/avoid_first_oracle/README.md measures that it copes, and that the gate strands it).
#   python scripts/evaluate.py --config configs/eval/paper_deployable_avoid_first.yaml
base: paper_deployable.yaml
label: "depth student + avoid-first selector on the student's depth latent + avoid policy on Depth2Ray rays (all deployable)"
handover_max_speed: null
selector_theta: null
checkpoints:
  # the LSTM n = 10 cell, its theta chosen in closed loop on 64 mixed_val episodes in this system
  # (assets/policies/selector_avoid_first/README.md)
  selector: assets/policies/selector_avoid_first/lstm_n10_depth_latent
  # Table II: every cell of that grid (MLP/LSTM x n = 50/20/10 on the depth latent), each theta chosen in closed
  # loop in this system; the shipped cell is its LSTM n = 10 (results/table2_deployable_avoid_first/)
  selector_grid: "assets/policies/selector_avoid_first/{model}_n{n}_{input}"

