# The avoid-first selector of the hand-over student (iteration 481) trained on the oracle's rule instead of
# the avoid policy's survival: the target is 1 where no low (<= 0.25 m) box lies within 1.5 m ahead, a label
# the collection computes from the terrain (samples.target low_box); the switch still reads only the
# student's depth latent. theta in closed loop among 0.3 / 0.5 / 0.7 on 64 mixed_val episodes.
#   python scripts/train_selector.py --config results/archive/handover_student_cpu/train_selector_low_box.yaml --collect --device cpu
base: train_selector.yaml
collect:
  low_box_height: 0.25
samples:
  target: low_box
  horizon: 1
  low_box_distance: 1.5
closed_loop:
  eval_config: results/archive/handover_student_cpu/eval_avoid_first_481.yaml
  thetas: [0.3, 0.5, 0.7]
