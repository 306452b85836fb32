# eval_avoid_first.yaml with the 50-step survival cell (train_selector_h50.yaml) on theta 0.70, the best of
# 0.70 / 0.75 / 0.80 on 256 mixed_val episodes.
base: eval_avoid_first.yaml
selector_theta: 0.7
checkpoints:
  selector: runs/selector/avoid_first_running_h50/cells/lstm_n10_depth_latent
