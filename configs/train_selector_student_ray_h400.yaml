# The depth student's own ray selector (assets/policies/selector/lstm_n50_ray_h400): the LSTM n = 50 predictor on
# the ray fan (it switches on Depth2Ray's rays when deployed, selector_rays: depth2ray) of the student's rollouts,
# on the mean of the next 400 rewards. With the 200 of train_selector_student.yaml it handed over to the avoid
# policy 0.4-0.7 m before a tall box, where that policy stands still: the student walks up to the box and stops,
# and the failure came too late for a 200-step target (assets/policies/selector/README.md).
#   python scripts/train_selector.py --config configs/train_selector_student_ray_h400.yaml --collect --device cpu
base: train_selector_student.yaml
cell: "model=lstm,n=50,input=ray"
samples:
  horizon: 400
