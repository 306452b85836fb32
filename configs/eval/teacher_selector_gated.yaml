# configs/eval/teacher_selector.yaml with the 1.2 m/s hand-over gate of results/cpu_teacher_gate/: a world on
# the avoid policy goes back to the teacher only at or below 1.2 m/s planar base speed. The teacher ray
# selectors' theta is chosen in closed loop with this config (configs/train_selector_teacher_ray.yaml).
base: teacher_selector.yaml
handover_max_speed: 1.2
