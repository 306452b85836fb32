# configs/eval/paper_deployable.yaml with the fast student (save_deployable_student(model_263.pt, dtype="float16"),
# written to /tmp/sf/student.pt, not kept) commanded at 2.0 m/s; it lay at /tmp/faststudent_eval.yaml when it ran:
base: /work/main/configs/eval/paper_deployable.yaml
env:
  parkour:
    speed_range: [2.0, 2.0]
checkpoints:
  parkour: /tmp/sf/student.pt
