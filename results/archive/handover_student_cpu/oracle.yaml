# The avoid-first oracle (../avoid_first_oracle/keep.yaml) with the hand-over student as the parkour policy.
base: ../avoid_first_oracle/keep.yaml
checkpoints:
  parkour: assets/policies/parkour_student_handover/student.pt
