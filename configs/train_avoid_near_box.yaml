# The shipped avoid policy's config (train_avoid_progress_std03.yaml) on tracks whose box stands
# 0.6-1.2 m ahead of the start (near edge 0.4-1.0 m from the base): the state a selector hands the
# avoid policy when it switches late, with the robot already at the box.
#   python scripts/train_avoid.py --config configs/train_avoid_near_box.yaml --eval-only --resume <run> --eval-episodes 512
base: train_avoid_progress_std03.yaml
env:
  terrain:
    kinds: [obstacle_track]
    terrain:
      obstacle_track:
        x_range: [0.6, 1.2]
