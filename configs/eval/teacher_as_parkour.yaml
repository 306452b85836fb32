# Table I with the parkour teacher (privileged scan dots and physics, the shipped export) in the
# parkour policy's place: how far the switching methods get with a parkour policy that walks, while the
# depth student does not. The learned selector needs the student's depth latent, so only parkour_only,
# avoid_only, oracle and reach_avoid run with it:
#   python scripts/evaluate.py --config configs/eval/teacher_as_parkour.yaml --methods parkour_only,avoid_only,oracle,reach_avoid
base: default.yaml
checkpoints:
  parkour: assets/policies/parkour_teacher/policy.pt
