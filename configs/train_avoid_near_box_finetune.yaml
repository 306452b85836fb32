# Fine-tune of the shipped avoid policy (train_avoid_progress_std03.yaml) for late hand-overs: the box
# stands anywhere 0.6-5.2 m ahead of the start instead of 3.0-5.2 m, so about a fifth of the box tracks
# start with the robot close in front of it, as a selector that switches late leaves it. Starts from the
# export with fresh critics and the final cost limit at once:
#   python scripts/train_avoid.py --config configs/train_avoid_near_box_finetune.yaml \
#       --init-from assets/policies/avoid --max-minutes 30 --num-envs 128
base: train_avoid_progress_std03.yaml
iterations: 3000
warm_start_critic_iterations: 50
env:
  terrain:
    terrain:
      obstacle_track:
        x_range: [0.6, 5.2]
train:
  algorithm:
    safety_cfg:
      lagrangian: {cost_limit_start: null}
