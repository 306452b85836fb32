#!/usr/bin/env bash
# One device call that watches the detached pipeline (scripts/device/pipeline.sh) for up to SECONDS
# or until it is done, then packs what exists into the call's $OUT (<= 8 files, < 16 MiB each):
# stage logs and JSON results, the run folders without checkpoints, the newest checkpoints.
# usage: bash scripts/device/watch.sh SECONDS
set -u
P=/tmp/pipe/out; R=/tmp/runs; end=$((SECONDS + $1))
while [ $SECONDS -lt $end ] && [ ! -e $P/DONE ]; do
  sleep 20
  [ $((SECONDS % 120)) -lt 20 ] && { cat $P/stages.txt; for f in $P/*.log; do echo "-- $f: $(grep -a "^\[\|it \|iter" $f | tail -1 | cut -c1-200)"; done; } 2>/dev/null
done
cat $P/stages.txt 2>/dev/null
tar czf "$OUT/pipe_out.tgz" --exclude="*.tgz" -C /tmp/pipe out 2>/dev/null
tar czf "$OUT/runs_light.tgz" --exclude="model_*.pt" --exclude="*/exported/student.pt" --exclude="dataset*" --exclude="*.npz" --exclude="shard*" -C / tmp/runs 2>/dev/null
for d in $R/avoid/*/ $R/parkour_teacher/*/ $R/parkour_student/*/; do
  c=$(ls -1v "$d"model_*.pt 2>/dev/null | tail -1)
  [ -n "$c" ] && [ $(stat -c %s "$c") -lt 16000000 ] && cp "$c" "$OUT/$(basename "$d")_$(basename "$c")"
done 2>/dev/null
cp $P/shipped.tgz "$OUT/" 2>/dev/null
ls -la "$OUT"; nvidia-smi --query-gpu=name,utilization.gpu,memory.used --format=csv,noheader
for f in $P/*.log; do echo "== $f"; grep -av "^Module" "$f" | tail -6 | cut -c1-300; done
