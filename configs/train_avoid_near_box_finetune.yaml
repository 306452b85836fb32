# Fine-tune of the shipped avoid policy (train_avoid_progress_std03.yaml) for late hand-overs: the box
# stands anywhere 0.6-5.2 m ahead of the start instead of 3.0-5.2 m, so about a fifth of the box tracks
# start with the robot close in front of it, as a selector that switches late leaves it. Starts from the
# export with fresh critics and the final cost limit at once:
#   python scripts/train_avoid.py --config configs/train_avoid_near_box_finetune.yaml \
#       --init-from assets/policies/avoid --max-minutes 30 --num-envs 128
# Not yet a working recipe: on the CPU every try collapsed after ~25-100 PPO iterations, stopping short of
# the goal, and so did a control on the policy's own tracks with lambda at 0 (assets/policies/avoid/README.md,
# "Taking over next to a box"): PPO continued from the export with fresh critics is what fails.
base: train_avoid_progress_std03.yaml
iterations: 3000
warm_start_critic_iterations: 100
env:
  terrain:
    terrain:
      obstacle_track:
        x_range: [0.6, 5.2]
train:
  algorithm:
    # a tenth of the base's: at 1e-3 the first PPO updates after the critics' warm-up undid the export
    # (goal reached in 86 % of the training episodes before, 33 % after, 0 % from iteration 175 on; CPU, 128 worlds)
    learning_rate: 1.0e-4
    schedule: fixed               # the adaptive schedule raises the rate 1.5x per calm update
    safety_cfg:
      lagrangian: {cost_limit_start: null}
