# The hand-over student distilled on every kind and level alike: configs/train_parkour_student_handover.yaml
# with the terrain curriculum off, so each world draws its (kind, level, variant) uniformly from the bank at
# every reset, the evaluation's distribution. DAgger's labels come from the teacher, so the student needs no
# curriculum to be taught; under the teacher's curriculum the easy levels, passed at the first try, hold few
# of the student's episodes.
#   python scripts/train_parkour.py --phase student --config configs/train_parkour_student_handover_uniform.yaml \
#     --teacher assets/policies/parkour_teacher_clip48_cpu --init-from assets/policies/parkour_student/student.pt
base: train_parkour_student_handover.yaml
env:
  curriculum:
    enabled: false
