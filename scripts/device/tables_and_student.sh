#!/usr/bin/env bash
# A short lease's job (detached, followed with watch.sh): Table I + baselines with the shipped checkpoints at
# the GPU's episode count, once with the privileged rays (with videos) and once with Depth2Ray's rays,
# side by side with the depth student distilled from the shipped teacher export (STUDENT_MIN, then
# STUDENT_EVAL episodes of student vs teacher on the same tracks). Everything starts at once, so the
# kernel compiles of a fresh machine overlap.
# usage: STUDENT_MIN=.. [EVAL_S=..] bash scripts/device/tables_and_student.sh
set -u
export OUT=/tmp/pipe/out
source scripts/device/env.sh
dev=${DEVICE:-cuda}
stage start
( timeout "${EVAL_S:-420}" python scripts/evaluate.py --device "$dev" --methods table1,baselines --out "$RUNS/results" \
    > "$OUT/evaluate.log" 2>&1; stage "table I done (rc $?)" ) &
e1=$!
( timeout "${EVAL_S:-420}" python scripts/evaluate.py --device "$dev" --methods table1,baselines --avoid-rays depth2ray \
    --no-videos --out "$RUNS/results_d2r" > "$OUT/evaluate_d2r.log" 2>&1; stage "table I depth2ray done (rc $?)" ) &
e2=$!
if [ "${STUDENT_MIN:-6}" != 0 ]; then  # STUDENT_MIN=0: the tables alone
python scripts/train_parkour.py --phase student --teacher assets/policies/parkour_teacher --device "$dev" \
  --num-envs "${STUDENT_ENVS:-4096}" --iterations 100000 --max-minutes "${STUDENT_MIN:-6}" \
  --eval-episodes "${STUDENT_EVAL:-512}" --run-root "$RUNS/parkour_student" --name student_v2 > "$OUT/student.log" 2>&1
stage "student done (rc $?)"
student=$RUNS/parkour_student/student_v2
save_student "$student" "$student/student.pt"
fi
wait $e1 $e2
tar czf "$OUT/shipped.tgz" -C "$RUNS" $(cd "$RUNS" && ls -d results results_d2r 2>/dev/null)
stage "all done"
touch "$OUT/DONE"
