# The deployable system under the avoid-first oracle, the avoid policy taking the robot back 0.6 m past the
# low box's far edge.
base: ../../../configs/eval/paper_deployable.yaml
oracle_avoid_hand_back_m: 0.6
