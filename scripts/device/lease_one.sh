#!/usr/bin/env bash
# The whole GPU pipeline in ONE device call (for when only minutes of device time are left):
# sensor benchmark, avoid + teacher trainings, student + Depth2Ray, selector grid, evaluation.
# After every stage the results so far are packed into the real $OUT (<= 8 files), so a call cut
# off at its limit still returns everything finished before.
# usage: bash scripts/device/lease_one.sh TRAIN_MIN STUDENT_MIN D2R_MIN SELECTOR_MIN
set -u
REAL_OUT=$OUT
export OUT=/tmp/stage_out
source scripts/device/env.sh
pack() {
  cp "$OUT/card.txt" "$REAL_OUT/" 2>/dev/null
  cp "$OUT"/*.json "$REAL_OUT/" 2>/dev/null
  (cd "$OUT" && tar czf "$REAL_OUT/logs.tgz" --exclude="*.tgz" .)
  cp "$OUT"/*.tgz "$REAL_OUT/" 2>/dev/null
  echo "packed after $1 at ${SECONDS}s"
}
timeout "${BENCH_S:-240}" python benchmarks/sensors_throughput.py --device cuda --worlds 4096 ${BENCH_EXTRA:-} \
  --out "$OUT/sensors_throughput_gpu.json" > "$OUT/sensors.log" 2>&1
echo "sensors rc=$?"; grep -v "^Module" "$OUT/sensors.log" | tail -12; pack bench
AVOID_EVAL=${AVOID_EVAL:-512} TEACHER_EVAL=${TEACHER_EVAL:-600} bash scripts/device/train.sh "$1" \
  avoid:configs/train_avoid.yaml:avoid_v1 teacher:configs/train_parkour_teacher.yaml:teacher_v1 | grep -v "^Module" | tail -60
pack train
STUDENT_EVAL=${STUDENT_EVAL:-512} D2R_EVAL=${D2R_EVAL:-512} bash scripts/device/student_d2r.sh "$2" "$3" teacher_v1 avoid_v1 | tail -40
pack student_d2r
SEL_EXTRA=${SEL_EXTRA:---num-envs 1024 --steps 400} EVAL_EXTRA=${EVAL_EXTRA:---episodes 512} EVAL1_S=${EVAL1_S:-90} \
  EVAL2_S=${EVAL2_S:-45} GRID_EPISODES=${GRID_EPISODES:-128} bash scripts/device/selector_eval.sh "$4" avoid_v1 | tail -40
pack selector_eval
ls -la "$REAL_OUT"
