#!/usr/bin/env bash
# A short lease's job (detached like pipeline.sh, watched with watch.sh): continue avoid checkpoints
# side by side, ship the best one (eval success, then ending nearest the goal) as
# assets/policies/avoid/policy.pt and run Table I with it. Outputs: /tmp/pipe/out (shipped.tgz holds
# the results and the shipped policy).
# usage: TRAIN_MIN=.. EVAL_S=.. bash scripts/device/avoid_continue.sh CONFIG:CHECKPOINT:NAME ...
set -u
export OUT=/tmp/pipe/out
source scripts/device/env.sh
stage() { echo "$(date +%T) [+${SECONDS}s] $*" | tee -a "$OUT/stages.txt"; }
stage start
jobs=()
for spec in "$@"; do
  IFS=: read -r cfg ckpt name <<< "$spec"
  mkdir -p "$RUNS/avoid/$name" && cp "$ckpt" "$RUNS/avoid/$name/model_${ckpt##*model_}"
  jobs+=("avoid:$cfg:$name:resume")
done
AVOID_EVAL=${AVOID_EVAL:-512} NO_TAR=1 bash scripts/device/train.sh "${TRAIN_MIN:-5}" "${jobs[@]}" > "$OUT/train_stage.log" 2>&1
stage "trainings done"
best=$(python scripts/device/best_avoid.py "$RUNS/avoid")
echo "$best" > "$OUT/best_avoid.txt"; stage "best avoid run: $best"
cp "$RUNS/avoid/$best/exported/policy.pt" assets/policies/avoid/policy.pt
timeout "${EVAL_S:-150}" python scripts/evaluate.py --device "${DEVICE:-cuda}" --methods table1,baselines \
  ${EVAL_EXTRA:-} --out "$RUNS/results" > "$OUT/evaluate.log" 2>&1
stage "evaluation done (rc $?)"
tar czf "$OUT/shipped.tgz" assets/policies/avoid -C "$RUNS" results
touch "$OUT/DONE"
