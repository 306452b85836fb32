# The avoid-first system of eval_avoid_first_481.yaml with the selector trained on the oracle's rule
# (train_selector_low_box.yaml: theta 0.7 from 64 mixed_val episodes). The cell is not kept.
base: eval_avoid_first_481.yaml
label: "hand-over depth student (iteration 481) + avoid-first selector on its depth latent, trained on the low-box rule + avoid policy on Depth2Ray rays (all deployable)"
checkpoints:
  selector: runs/selector/avoid_first_handover481_lowbox/cells/lstm_n10_depth_latent
