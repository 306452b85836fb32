# The main job, `python scripts/evaluate.py`: the best system we have, on the paper's Table I tracks.
#   parkour policy: the clip-4.8 teacher (assets/policies/parkour_teacher_clip48_cpu/) -- PRIVILEGED inputs
#     (terrain height samples and physics parameters);
#   selector ("ours"): the LSTM n = 50 predictor on the 2-D ray fan, 200-step target, theta 0.013 chosen in
#     closed loop on the mixed_val validation tracks -- PRIVILEGED input (the simulator's ray fan);
#   avoid policy: PPO-Lagrangian on Depth2Ray's rays from the depth camera -- deployable;
#   hand-over from avoid back to parkour only below 1.2 m/s.
# The paper's fully deployable system (depth student, depth-latent selector) is
# configs/eval/paper_deployable.yaml. Every other eval config starts from that one.
# Unlisted keys keep their defaults (src/parkoursafe/eval/config.py). The env below is shared by
# every suite (the suite supplies the terrains); nothing in it is random per episode, so every
# method meets identical episodes (checked at start-up).
label: "clip-4.8 teacher (privileged) + LSTM ray selector (privileged) + avoid policy on Depth2Ray rays (deployable)"
device: auto
seed: 0
cpu_episodes: 8                   # per method and suite without a GPU (a short check, minutes on 2 cores)
gpu_episodes: 1024                # ... with one
max_num_envs: 1024
max_steps_factor: 1.5
suites: [configs/eval/suites/paper_tracks.yaml, configs/eval/suites/mixed.yaml]
methods: [selector, parkour_only, avoid_only, oracle, reach_avoid]
cpu_methods: [selector, parkour_only, avoid_only]   # without a GPU: Table I's three rows only
table2: true                      # every MLP/LSTM x n x input cell, on table2_suite
table2_on_cpu: false              # ... on a GPU only
table2_suite: paper_tracks
goal_radius: 0.5                  # m; reaching it ends the episode as a success
skip_passed_waypoints: true       # the teacher's next waypoint stays ahead after a detour:
waypoint_skip_angle_deg: 45.0     # one more than 45 degrees off the track direction counts as passed too
handover_max_speed: 1.2           # m/s: avoid -> parkour only at or below this base speed (null: any speed, the paper)
avoid_rays: depth2ray             # the avoid policy on Depth2Ray's rays from depth (privileged: the simulator's fan)
selector_theta: 0.013             # assets/policies/selector_teacher_clip48/theta_sweep_mixed_val192_depth2ray.json
checkpoints:
  parkour: assets/policies/parkour_teacher_clip48_cpu/policy.pt
  avoid: assets/policies/avoid/policy.pt
  depth2ray: assets/policies/depth2ray/depth2ray.pt
  selector: assets/policies/selector_teacher_clip48/lstm_n50_ray_h200_closed_loop
  selector_grid: "assets/policies/selector_teacher_clip48_h200/{model}_n{n}_{input}"
videos:
  enabled: true
  format: gif                     # Pillow (pip install -e ".[viz]"); without it, animated PNG
  worlds: 8                       # first episode of worlds 0-7 recorded per method
  methods: [selector]
  suites: [mixed]                 # its tracks hold both: low boxes climbed, tall ones gone around
  frame_every: 5                  # 10 fps
  width: 640
  height: 360
  renderer: auto                  # MuJoCo offscreen (EGL/OSMesa/GLFW), else a top-down raster
env:
  num_envs: 16                    # replaced: min(episodes, max_num_envs)
  seed: 0
  sim:
    pd: {kp: 40.0, kd: 1.0, action_scale: 0.25}
    reset: {base_height: 0.42}
  task:
    episode_length_s: 20.0
    timer_randomization_s: 0.0
    heading_target_range: 0.0
    max_roll: 1.5
    max_pitch: 1.5
    min_base_height: 0.12
    terminate_on_trunk_contact: false   # collisions are counted, not terminated (paper's success)
    stall_terminate_s: 5.0              # "prolonged stall": < stall_speed for this long, away from the goal
    stall_speed: 0.1
  parkour:
    # no clip in the env: it hosts both policies, and each runtime clips as its training env did (the
    # parkour policy at 1.2, rl/models/student.py; the avoid policy not at all). Clipped at 1.2, a quarter of
    # the avoid policy's action components were cut: 0 of 64 paper-track episodes succeeded, 36 unclipped.
    clip_actions: 100.0
    speed_range: [1.0, 1.0]       # one commanded speed for every episode
    speed_resample_s: 0.0
    joint_reset_noise: [0.0, 0.0] # every episode from the default pose
    random_initial_episode_length: false
    success_bootstraps: true
  curriculum: {enabled: false}
  domain_rand:                    # nominal robot: no randomisation, no pushes
    added_mass: [0.0, 0.0]
    com_offset: [0.0, 0.0]
    friction: [1.0, 1.0]
    kp_factor: [1.0, 1.0]
    kd_factor: [1.0, 1.0]
    push_interval_s: 0.0
  depth:
    pitch_offset_deg: [0.0, 0.0]
    noise_std: 0.0
    dropout_prob: 0.0
    far_view: 6.0                 # the shipped Depth2Ray's 6 m frames (obs "depth_far"); the student keeps its 2 m image
  rays: {num_rays: 11, fov_deg: 90.0, min_range: 0.1, max_range: 6.0}
  avoid_obs: {time_horizon_s: 9.0}   # the avoid policy's episode length (configs/train_avoid.yaml): its time input
