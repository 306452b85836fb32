# The paper's-rule deployable system (configs/eval/paper_deployable.yaml) with the previous depth student, iteration
# 552, restored from git to runs/student_it552/student.pt (README.md here): the system of table1/ and table2/.
base: ../../../configs/eval/paper_deployable.yaml
label: "depth student (iteration 552) + selector on Depth2Ray rays + avoid policy on Depth2Ray rays (all deployable)"
checkpoints:
  parkour: runs/student_it552/student.pt
