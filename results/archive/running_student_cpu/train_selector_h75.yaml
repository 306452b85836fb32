# train_selector.yaml here with the survival target over the next 75 steps instead of 100: a shorter view
# of the avoid policy's future hands the robot over later, nearer the 1.5 m where the oracle does best.
base: train_selector.yaml
samples:
  horizon: 75
