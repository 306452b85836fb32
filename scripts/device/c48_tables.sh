#!/usr/bin/env bash
# Issue 8's GPU tables with the clip-4.8 teacher as the parkour policy, from the tree alone (nothing carried
# but .devassets; .gl for EGL videos). Side by side from the start, detached like from_shipped.sh and
# followed with watch.sh (runs_light.tgz brings every result back):
#   - Table I + baselines at EPISODES (1024) per method on paper_tracks and mixed, "ours" the shipped
#     200-step ray selector at theta 0.011 (configs/eval/teacher_clip48_selector_h200_theta011.yaml), bounded by EVAL_S;
#   - the selector's ray grid for that teacher (configs/train_selector_teacher_clip48_ray_h200_gpu.yaml:
#     2048 worlds of rollouts, theta of each cell in closed loop on 128 mixed_val tracks) for SEL_MIN, its
#     cells shipped into assets/policies/selector_teacher_clip48_h200/, then Table II at GRID_EPISODES
#     (1024) on paper_tracks (configs/eval/teacher_clip48_grid_h200.yaml), bounded by GRID_S.
# usage: (EVAL_S=.. SEL_MIN=.. GRID_S=.. setsid nohup bash scripts/device/c48_tables.sh > /tmp/pipe/job.log 2>&1 < /dev/null &)
# A CPU dry run (in a clone: it writes into assets/policies): DEVICE=cpu EPISODES=4 SEL_EXTRA="--num-envs 16 --steps 300" GRID_EPISODES=4
set -u
export OUT=/tmp/pipe/out
source scripts/device/env.sh
dev=${DEVICE:-cuda}
stage start
( timeout "${EVAL_S:-480}" python scripts/evaluate.py --config configs/eval/teacher_clip48_selector_h200_theta011.yaml --device "$dev" \
    --methods table1,baselines --episodes "${EPISODES:-1024}" --out "$RUNS/results_c48" > "$OUT/evaluate_c48.log" 2>&1
  stage "table I done (rc $?)" ) &
e1=$!
grid=$RUNS/selector/c48_grid_h200
python scripts/train_selector.py --config configs/train_selector_teacher_clip48_ray_h200_gpu.yaml --collect --grid --device "$dev" \
  --max-minutes "${SEL_MIN:-9}" ${SEL_EXTRA:-} --run-root "$RUNS/selector" --name c48_grid_h200 > "$OUT/selector.log" 2>&1
stage "selector grid done (rc $?)"
ship_selector_cells "$grid" assets/policies/selector_teacher_clip48_h200  # predictors with their closed-loop theta
cp "$grid"/results.md "$grid"/results.json assets/policies/selector_teacher_clip48_h200/ 2>/dev/null  # every cell's result
cp -r assets/policies/selector_teacher_clip48_h200 "$RUNS/shipped_grid_h200"
timeout "${GRID_S:-300}" python scripts/evaluate.py --config configs/eval/teacher_clip48_grid_h200.yaml --device "$dev" --methods table2 \
  --suite paper_tracks --episodes "${GRID_EPISODES:-1024}" --no-videos --out "$RUNS/results_grid_h200" > "$OUT/evaluate_grid.log" 2>&1
stage "table II done (rc $?)"
wait $e1
touch "$OUT/DONE"
