# configs/train_avoid_progress_std03.yaml with its bases merged in
# base chain: configs/train_avoid_progress_std03.yaml -> configs/train_avoid_progress.yaml -> configs/train_avoid_penalty_curriculum_std05.yaml -> configs/train_avoid_penalty_curriculum.yaml -> configs/train_avoid_paper_curriculum.yaml -> configs/train_avoid.yaml
iterations: 1500
env:
  num_envs: 4096
  seed: 0
  terrain:
    kinds: [obstacle_track, flat]
    num_levels: 1
    num_variants: 128
    seed: 0
    terrain:
      max_boxes: 4
      obstacle_track:
        num_obstacles: 1
        width: [0.4, 0.8]
        height: [0.6, 1.0]
        x_range: [3.0, 5.2]
        y_offset: [-0.3, 0.3]
        goal_x: 8.0
  reward: {only_positive_rewards: false, termination_penalty: 20.0, w_goal_progress: 5.0}
  task: {episode_length_s: 9.0, timer_randomization_s: 2.0, terminate_on_trunk_contact: true}
  rays: {num_rays: 11, fov_deg: 90.0, min_range: 0.1, max_range: 6.0}
train:
  seed: 0
  num_steps_per_env: 24
  save_interval: 50
  obs_groups:
    actor: [policy]
    critic: [critic]
  actor:
    class_name: MLPModel
    hidden_dims: [512, 256, 128]
    activation: elu
    obs_normalization: false
    distribution_cfg:
      class_name: GaussianDistribution
      init_std: 0.5
      std_range: [0.05, 0.3]
  critic:
    class_name: MLPModel
    hidden_dims: [512, 256, 128]
    activation: elu
  cost_critic:
    class_name: MLPModel
    hidden_dims: [256, 128]
    activation: elu
  algorithm:
    learning_rate: 0.001
    schedule: adaptive
    desired_kl: 0.01
    gamma: 0.99
    lam: 0.95
    num_learning_epochs: 5
    num_mini_batches: 4
    clip_param: 0.2
    entropy_coef: 0.003
    value_loss_coef: 1.0
    max_grad_norm: 1.0
    safety_cfg:
      cost_gamma: 0.99
      cost_lam: 0.95
      cost_advantage_normalization: center
      lagrangian: {init: 0.001, lr: 0.035, cost_limit: 0.5, cost_limit_start: 5.0,
        cost_limit_anneal_updates: 400}
