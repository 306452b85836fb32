# Avoid policy for a GPU run: unclipped Eq. 10, a failure penalty of 20 and a loose cost limit first
# (5 -> 0.5 over 400 lambda updates) so lambda does not freeze the policy before it can walk.
# As configs/train_avoid_paper_curriculum.yaml plus the failure penalty.
base: train_avoid_paper_curriculum.yaml
env:
  reward:
    termination_penalty: 20.0     # a fall never pays, whatever lambda is (not in the paper)
