#!/usr/bin/env bash
# One device call, no training: Table I (+ baselines) with the shipped checkpoints at the GPU's episode
# count, and the avoid run AVOID_RUN (a folder with exported/policy.pt) on its training tracks, side by
# side. Everything comes back as one results.tgz (a call returns at most 8 files).
# usage: AVOID_RUN=.devinit5/avoid2050 EVAL_S=420 bash scripts/device/eval_only.sh
set -u
source scripts/device/env.sh
work=/tmp/eval_only; mkdir -p "$work/avoid"
if [ -n "${AVOID_RUN:-}" ]; then
  cp -r "$AVOID_RUN"/. "$work/avoid/"
  python scripts/train_avoid.py --eval-only --config "${AVOID_CONFIG:-configs/train_avoid_progress.yaml}" \
    --resume "$work/avoid" --device cuda --eval-episodes "${AVOID_EPISODES:-1024}" > "$work/avoid_eval.log" 2>&1 &
fi
timeout "${EVAL_S:-420}" python scripts/evaluate.py --device cuda --methods "${METHODS:-table1,baselines}" \
  ${EVAL_EXTRA:---no-videos} --out "$work/results" > "$work/evaluate.log" 2>&1
echo "evaluate rc $?"
wait
cp "$OUT/card.txt" "$work/" 2>/dev/null
tar czf "$OUT/results.tgz" -C "$work" .
grep -a "success\|done in" "$work/evaluate.log" | tail -12; grep -a "success rate\|mean episode cost" "$work/avoid_eval.log"
