# The deployable system (configs/eval/paper_deployable.yaml) under the avoid-first oracle, the parkour policy
# keeping the robot to the goal once it has taken it for a low box.
base: ../../../configs/eval/paper_deployable.yaml
oracle_avoid_hand_back_m: null
