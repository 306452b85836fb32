# The avoid-first selector (configs/train_selector_avoid_first.yaml) on the hand-over student's depth
# latent. The student file is not kept: distil it (README.md here), save it with save_deployable_student
# (float16) at assets/policies/parkour_student_handover/student.pt, then
#   python scripts/train_selector.py --config results/archive/handover_student_cpu/train_selector.yaml --collect --device cpu
base: ../../../configs/train_selector_avoid_first.yaml
collect:
  parkour_policy: assets/policies/parkour_student_handover/student.pt
closed_loop:
  eval_config: results/archive/handover_student_cpu/eval_avoid_first.yaml
