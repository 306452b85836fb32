#!/usr/bin/env bash
# One device call: trainings side by side on one GPU, each time-boxed, then their evaluations; the
# run folders (last checkpoint, TensorBoard events, exports, evaluations) are tarred into $OUT.
# usage: bash scripts/device/train.sh MINUTES JOB...   JOB = avoid:CONFIG:NAME[:resume] | teacher:CONFIG:NAME[:resume]
set -u
source scripts/device/env.sh
minutes=$1; shift
pids=()
for job in "$@"; do
  IFS=: read -r kind cfg name resume <<< "$job"
  if [ "$kind" = avoid ]; then script=scripts/train_avoid.py; root=$RUNS/avoid; ev="--eval-episodes ${AVOID_EVAL:-1024}"
  else script="scripts/train_parkour.py --phase teacher"; root=$RUNS/parkour_teacher; ev="--eval-episodes ${TEACHER_EVAL:-1200}"; fi
  if [ -n "${resume:-}" ]; then where="--resume $root/$name"; else where="--run-root $root --name $name"; fi
  python $script --config "$cfg" --device "${DEVICE:-cuda}" --max-minutes "$minutes" $where $ev ${EXTRA:-} > "$OUT/$name.log" 2>&1 &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; echo "job $p rc=$?"; done
for f in "$OUT"/*.log; do echo "== $f"; grep -v "^\[" "$f" | tail -25; grep "^\[" "$f" | tail -2; done
# keep the newest checkpoint of each run only (the others are GBs of history we do not need here)
for d in "$RUNS"/*/*/; do ls -1v "$d"model_*.pt 2>/dev/null | head -n -1 | xargs -r rm -f; done
[ -n "${NO_TAR:-}" ] || for k in avoid parkour_teacher; do [ -d "$RUNS/$k" ] && tar czf "$OUT/runs_$k.tgz" -C "$RUNS" "$k"; done
ls -la "$OUT"
