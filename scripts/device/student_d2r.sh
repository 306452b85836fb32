#!/usr/bin/env bash
# One device call: the depth student (DAgger from the teacher run) and Depth2Ray (data from the avoid
# run's policy) side by side, each time-boxed, then their evaluations; results tarred into $OUT.
# usage: bash scripts/device/student_d2r.sh STUDENT_MIN D2R_MIN TEACHER_RUN AVOID_RUN
set -u
source scripts/device/env.sh
smin=$1; dmin=$2; teacher=$RUNS/parkour_teacher/$3; avoid=$RUNS/avoid/$4
python scripts/train_parkour.py --phase student --teacher "$teacher" --device "${DEVICE:-cuda}" --num-envs "${STUDENT_ENVS:-4096}" \
  --iterations 100000 --max-minutes "$smin" --eval-episodes "${STUDENT_EVAL:-1024}" --run-root "$RUNS/parkour_student" \
  --name student_v1 > "$OUT/student.log" 2>&1 &
p1=$!
python scripts/train_parkour.py --phase depth2ray --avoid-policy "$avoid/exported/policy.pt" --device "${DEVICE:-cuda}" \
  --num-envs "${D2R_ENVS:-2048}" --max-minutes "$dmin" --eval-episodes "${D2R_EVAL:-1024}" --run-root "$RUNS/depth2ray" \
  --name d2r_v1 > "$OUT/d2r.log" 2>&1 &
p2=$!
wait $p1; echo "student rc=$?"; wait $p2; echo "d2r rc=$?"
for f in "$OUT"/student.log "$OUT"/d2r.log; do echo "== $f"; grep -v "^\[\|^Module" "$f" | tail -30; grep "^\[" "$f" | tail -2; done
for d in "$RUNS"/parkour_student/*/; do ls -1v "$d"model_*.pt 2>/dev/null | head -n -1 | xargs -r rm -f; done
tar czf "$OUT/runs_student_d2r.tgz" --exclude=dataset.pt -C "$RUNS" parkour_student depth2ray
ls -la "$OUT"
