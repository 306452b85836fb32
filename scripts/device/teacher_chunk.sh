#!/usr/bin/env bash
# A lease's job (detached like pipeline.sh, watched with watch.sh): one resumable chunk of the parkour
# teacher alone, and beside it Table I (+ baselines) with the shipped checkpoints at the GPU's episode
# count, with videos. The evaluation ends first, so the first watch call already brings it back
# (shipped.tgz). The teacher's newest checkpoint is split into /tmp/pipe/big (teacher_parts.sh fetches).
# usage: TRAIN_MIN=.. [TEACHER_NAME=teacher_v2] [TEACHER_RESUME=1 | TEACHER_FROM=DIR] [EVAL_S=..] bash scripts/device/teacher_chunk.sh
set -u
export OUT=/tmp/pipe/out
source scripts/device/env.sh
stage start
name=${TEACHER_NAME:-teacher_v2}
# TEACHER_FROM=DIR (carried, e.g. .devrun/teacher_v3 with config.yaml and model_K.pt): the run folder to
# resume on a fresh machine; copied once into the runs tree (implies TEACHER_RESUME)
if [ -n "${TEACHER_FROM:-}" ]; then
  mkdir -p "$RUNS/parkour_teacher" && cp -rn "$TEACHER_FROM" "$RUNS/parkour_teacher/$name" && TEACHER_RESUME=1
  stage "resuming from $TEACHER_FROM: $(ls "$RUNS/parkour_teacher/$name" | tr '\n' ' ')"
fi
if [ "${EVAL_S:-480}" -gt 0 ]; then
  ( timeout "${EVAL_S:-480}" python scripts/evaluate.py --device "${DEVICE:-cuda}" --methods "${METHODS:-table1,baselines}" \
      ${EVAL_EXTRA:-} --out "$RUNS/results" > "$OUT/evaluate.log" 2>&1
    stage "evaluation done (rc $?)"
    tar czf "$OUT/shipped.tgz" -C "$RUNS" results ) &
fi
TEACHER_EVAL=${TEACHER_EVAL:-600} NO_TAR=1 bash scripts/device/train.sh "${TRAIN_MIN:-15}" \
  "teacher:${TEACHER_CONFIG:-configs/train_parkour_teacher.yaml}:$name${TEACHER_RESUME:+:resume}" > "$OUT/train_stage.log" 2>&1
stage "teacher done"
split_latest_checkpoint "$RUNS/parkour_teacher/$name" "$name"
stage "teacher checkpoint split: $(ls /tmp/pipe/big | tr '\n' ' ')"
wait
touch "$OUT/DONE"
