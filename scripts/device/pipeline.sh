#!/usr/bin/env bash
# The whole GPU pipeline as ONE detached job (start it with `setsid nohup ... &`): it outlives the
# device call that starts it and runs on while later calls watch it (scripts/device/watch.sh), so no
# stage pays a restart. Stages: sensor benchmark (beside the trainings), the parkour teacher and
# three avoid-reward variants side by side, the best avoid run (eval success, then ending nearest the goal) feeds
# Depth2Ray, the depth student, the selector grid and the full evaluation.
# usage: TRAIN_MIN=.. STUDENT_MIN=.. D2R_MIN=.. SEL_MIN=.. bash scripts/device/pipeline.sh
set -u
export OUT=/tmp/pipe/out
source scripts/device/env.sh
stage start
# BENCH_S=0 skips the sensor benchmark (it shares the card with the trainings)
[ "${BENCH_S:-420}" -gt 0 ] && timeout "${BENCH_S:-420}" python benchmarks/sensors_throughput.py --device cuda --worlds 4096 \
  --out "$OUT/sensors_throughput_gpu.json" > "$OUT/sensors.log" 2>&1 &
# AVOID_INIT=<checkpoint>: also continue that avoid checkpoint (e.g. one carried in .devckpt) under
# AVOID_INIT_CONFIG's reward, as run avoid_resumed. AVOID_JOBS replaces the fresh avoid variants.
resumed=()
if [ -n "${AVOID_INIT:-}" ]; then
  mkdir -p "$RUNS/avoid/avoid_resumed" && cp "$AVOID_INIT" "$RUNS/avoid/avoid_resumed/model_${AVOID_INIT##*model_}"
  resumed=(avoid:${AVOID_INIT_CONFIG:-configs/train_avoid_progress.yaml}:avoid_resumed:resume)
fi
read -r -a avoid_jobs <<< "${AVOID_JOBS:-avoid:configs/train_avoid_progress.yaml:avoid_prog avoid:configs/train_avoid_progress_wide.yaml:avoid_prog_wide}"
AVOID_EVAL=${AVOID_EVAL:-512} TEACHER_EVAL=${TEACHER_EVAL:-600} NO_TAR=1 bash scripts/device/train.sh "${TRAIN_MIN:-9}" \
  teacher:configs/train_parkour_teacher.yaml:teacher_v1 "${avoid_jobs[@]}" "${resumed[@]}" > "$OUT/train_stage.log" 2>&1
stage "trainings done"
# the teacher's checkpoint in parts, so a later session can --resume it (env.sh)
split_latest_checkpoint "$RUNS/parkour_teacher/teacher_v1" teacher_v1
best=$(python scripts/device/best_avoid.py "$RUNS/avoid")
echo "$best" > "$OUT/best_avoid.txt"; stage "best avoid run: $best"
wait  # the sensor benchmark
stage "sensors benchmark done"
STUDENT_EVAL=${STUDENT_EVAL:-512} D2R_EVAL=${D2R_EVAL:-512} bash scripts/device/student_d2r.sh "${STUDENT_MIN:-3}" \
  "${D2R_MIN:-2.5}" teacher_v1 "$best" > "$OUT/student_stage.log" 2>&1
stage "student + depth2ray done"
SEL_EXTRA=${SEL_EXTRA:---num-envs 1024 --steps 400} EVAL1_S=${EVAL1_S:-150} EVAL2_S=${EVAL2_S:-180} \
  GRID_EPISODES=${GRID_EPISODES:-256} bash scripts/device/selector_eval.sh "${SEL_MIN:-1.5}" "$best" > "$OUT/selector_stage.log" 2>&1
stage "selector + evaluation done"
touch "$OUT/DONE"
