# The avoid-first oracle (../avoid_first_oracle/keep.yaml) with the running-start student as the parkour policy.
base: ../avoid_first_oracle/keep.yaml
checkpoints:
  parkour: assets/policies/parkour_student_running/student.pt
