# As configs/train_avoid_penalty_curriculum_std05.yaml plus the goal-progress shaping (not in the paper,
# rewards.goal_progress): 5 per metre gained towards the goal, paid back when moving away. The
# first GPU runs learned to run 4-6 m/s past the goal; the Eq. 12 goal terms are paid only in the last
# 2 s, too late to be seen through gamma = 0.99 at 50 Hz when the robot runs past at t ~ 2 s.
base: train_avoid_penalty_curriculum_std05.yaml
env:
  reward:
    w_goal_progress: 5.0          # telescopes to 5 x (start distance - end distance): 40 for the whole 8 m
