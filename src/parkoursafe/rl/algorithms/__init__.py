"""The learning algorithms on rsl-rl 5.5.1: PPO-Lagrangian (:mod:`.ppo_lagrangian`), its Lagrange multipliers
(:mod:`.lagrangian`) and Regularized Online Adaptation for the parkour teacher (:mod:`.roa`)."""
