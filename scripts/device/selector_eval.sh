#!/usr/bin/env bash
# One device call: ship the trained runs into assets/policies, collect the selector dataset with the
# student, train the Table II grid, then the full evaluation (Table I + II) into $OUT/results.
# usage: bash scripts/device/selector_eval.sh SELECTOR_MIN AVOID_RUN
set -u
source scripts/device/env.sh
cmin=$1; avoid=$RUNS/avoid/$2
mkdir -p assets/policies/parkour_student assets/policies/avoid assets/policies/depth2ray assets/policies/selector
save_student "$RUNS/parkour_student/student_v1" assets/policies/parkour_student/student.pt
cp "$avoid/exported/policy.pt" assets/policies/avoid/policy.pt
cp "$RUNS/depth2ray/d2r_v1/depth2ray.pt" assets/policies/depth2ray/depth2ray.pt
python scripts/train_selector.py --collect --grid --parkour-policy "$RUNS/parkour_student/student_v1" \
  --depth2ray "$RUNS/depth2ray/d2r_v1/depth2ray.pt" --device "${DEVICE:-cuda}" --max-minutes "$cmin" ${SEL_EXTRA:-} \
  --run-root "$RUNS/selector" --name grid_v1 > "$OUT/selector.log" 2>&1
echo "selector rc=$?"; grep -v "^Module" "$OUT/selector.log" | tail -30
ship_selector_cells "$RUNS/selector/grid_v1"
# Table I and the baselines first (1024 episodes per method and suite on a GPU), then the Table II
# grid with fewer episodes; each bounded so the outputs are tarred before the call ends
timeout "${EVAL1_S:-200}" python scripts/evaluate.py --device "${DEVICE:-cuda}" --methods table1,baselines \
  ${EVAL_EXTRA:-} --out "$RUNS/results" > "$OUT/evaluate.log" 2>&1
echo "evaluate rc=$?"; grep -v "^Module" "$OUT/evaluate.log" | tail -25
timeout "${EVAL2_S:-120}" python scripts/evaluate.py --device "${DEVICE:-cuda}" --methods table2 --suite paper_tracks \
  --episodes "${GRID_EPISODES:-256}" --no-videos --out "$RUNS/results_grid" > "$OUT/evaluate_grid.log" 2>&1
echo "evaluate grid rc=$?"; grep -v "^Module" "$OUT/evaluate_grid.log" | tail -8
tar czf "$OUT/shipped.tgz" assets/policies/parkour_student assets/policies/avoid assets/policies/depth2ray assets/policies/selector \
  -C "$RUNS" --exclude=dataset --exclude="*.npz" --exclude="shard*" selector results results_grid
ls -la "$OUT"
