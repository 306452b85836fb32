base: ../../../../configs/train_parkour_teacher_handover.yaml
env:
  terrain:
    kinds: [flat]
