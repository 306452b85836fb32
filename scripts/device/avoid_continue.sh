#!/usr/bin/env bash
# A short lease's job (detached like pipeline.sh, watched with watch.sh): continue avoid checkpoints
# side by side (optionally beside a teacher run), evaluate every avoid run on the SAME tracks, ship the
# best one (eval success, then ending nearest the goal) as assets/policies/avoid/policy.pt and run
# Table I with it. Outputs: /tmp/pipe/out (shipped.tgz holds the results and the shipped policy), the
# teacher checkpoint in 15 MiB parts under /tmp/pipe/big (fetch them with a call of their own).
# usage: TRAIN_MIN=.. EVAL_S=.. [TEACHER=CONFIG:NAME[:resume]] [EVAL_CONFIG=configs/...yaml]
#        bash scripts/device/avoid_continue.sh CONFIG:CHECKPOINT:NAME ...
set -u
export OUT=/tmp/pipe/out
source scripts/device/env.sh
stage start
jobs=()
for spec in "$@"; do
  IFS=: read -r cfg ckpt name <<< "$spec"
  mkdir -p "$RUNS/avoid/$name" && cp "$ckpt" "$RUNS/avoid/$name/model_${ckpt##*model_}"
  jobs+=("avoid:$cfg:$name:resume")
done
[ -n "${TEACHER:-}" ] && jobs+=("teacher:$TEACHER")
# the runs' own evaluations are replaced by the common one below (each config has its own tracks)
AVOID_EVAL=0 TEACHER_EVAL=${TEACHER_EVAL:-600} NO_TAR=1 bash scripts/device/train.sh "${TRAIN_MIN:-5}" "${jobs[@]}" \
  > "$OUT/train_stage.log" 2>&1
stage "trainings done"
if [ -n "${TEACHER:-}" ]; then
  IFS=: read -r _ tname _ <<< "$TEACHER"
  split_latest_checkpoint "$RUNS/parkour_teacher/$tname" "$tname"
  stage "teacher checkpoint split: $(ls /tmp/pipe/big | tr '\n' ' ')"
fi
# every avoid run on the same tracks (EVAL_CONFIG, default the shipped policy's config), side by side
pids=()
for spec in "$@"; do
  IFS=: read -r cfg ckpt name <<< "$spec"
  python scripts/train_avoid.py --eval-only --config "${EVAL_CONFIG:-$cfg}" --resume "$RUNS/avoid/$name" \
    --device "${DEVICE:-cuda}" --eval-episodes "${AVOID_EVAL_EPISODES:-1024}" > "$OUT/eval_$name.log" 2>&1 &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done
stage "avoid evaluations done"
best=$(python scripts/device/best_avoid.py "$RUNS/avoid")
echo "$best" > "$OUT/best_avoid.txt"; stage "best avoid run: $best"
cp "$RUNS/avoid/$best/exported/policy.pt" assets/policies/avoid/policy.pt
timeout "${EVAL_S:-150}" python scripts/evaluate.py --device "${DEVICE:-cuda}" --methods table1,baselines \
  ${EVAL_EXTRA:-} --out "$RUNS/results" > "$OUT/evaluate.log" 2>&1
stage "evaluation done (rc $?)"
tar czf "$OUT/shipped.tgz" assets/policies/avoid -C "$RUNS" results
touch "$OUT/DONE"
