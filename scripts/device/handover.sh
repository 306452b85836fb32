#!/usr/bin/env bash
# A short lease's job (detached, followed with watch.sh): the teacher warm-started from the shipped export
# with configs/train_parkour_teacher_handover.yaml (half of the episodes start at 0-3.5 m/s), TEACHER_MIN;
# then the new export on TEACHER_EVAL episodes from rest and at a 3.2 m/s start (the avoid policy's speed
# at the oracle's hand-over), the shipped export at 3.2 m/s on the same worlds, and Table I with the new
# export as the parkour policy (teacher_as_parkour.yaml's methods), bounded by EVAL_S.
# usage: TEACHER_MIN=.. [TEACHER_EVAL=1024] [EVAL_S=240] bash scripts/device/handover.sh
set -u
export OUT=/tmp/pipe/out
source scripts/device/env.sh
dev=${DEVICE:-cuda}
n=${TEACHER_EVAL:-1024}
run=$RUNS/parkour_teacher/handover
stage start
python scripts/train_parkour.py --phase teacher --init-from assets/policies/parkour_teacher --device "$dev" \
  --config configs/train_parkour_teacher_handover.yaml --max-minutes "${TEACHER_MIN:-5}" ${TEACHER_ENVS:+--num-envs "$TEACHER_ENVS"} \
  --eval-episodes "$n" --run-root "$RUNS/parkour_teacher" --name handover > "$OUT/teacher.log" 2>&1
stage "teacher trained and evaluated from rest (rc $?)"
python scripts/train_parkour.py --phase teacher --eval-only --resume "$run" --eval-episodes "$n" --eval-start-speed 3.2 \
  --device "$dev" --config configs/train_parkour_teacher_handover.yaml >> "$OUT/teacher.log" 2>&1
stage "new teacher at 3.2 m/s (rc $?)"
mkdir -p "$RUNS/shipped_teacher/exported" && cp assets/policies/parkour_teacher/policy.pt "$RUNS/shipped_teacher/exported/"
python scripts/train_parkour.py --phase teacher --eval-only --resume "$RUNS/shipped_teacher" --eval-episodes "$n" --eval-start-speed 3.2 \
  --device "$dev" --config assets/policies/parkour_teacher/config.yaml > "$OUT/shipped_teacher.log" 2>&1
stage "shipped teacher at 3.2 m/s (rc $?)"
cp "$run"/eval*.json "$run"/eval*.md "$run"/last_run.json "$run"/warm_start.json "$OUT/" 2>/dev/null
for f in "$RUNS"/shipped_teacher/eval*.json "$RUNS"/shipped_teacher/eval*.md; do cp "$f" "$OUT/shipped_$(basename "$f")"; done 2>/dev/null
printf 'base: %s\ncheckpoints:\n  parkour: %s\n' "$PWD/configs/eval/default.yaml" "$run/exported/policy.pt" > "$RUNS/handover_eval.yaml"
timeout "${EVAL_S:-240}" python scripts/evaluate.py --config "$RUNS/handover_eval.yaml" --device "$dev" --no-videos \
  ${EVAL_EPISODES:+--episodes "$EVAL_EPISODES"} --methods parkour_only,avoid_only,oracle,reach_avoid --out "$RUNS/results_handover" > "$OUT/evaluate.log" 2>&1
stage "table I with the new teacher (rc $?)"
tar czf "$OUT/handover.tgz" -C "$RUNS" results_handover parkour_teacher/handover/exported shipped_teacher 2>/dev/null
touch "$OUT/DONE"
