#!/usr/bin/env bash
# After watch.sh in the same call: the teacher's checkpoint parts (split by teacher_chunk.sh or, for a
# run still going, split now from its newest checkpoint) into $OUT, so a lease taken back later still
# leaves a checkpoint to --resume. Reassemble with `cat NAME_model_K.part* > model_K.pt`.
# usage: bash scripts/device/teacher_parts.sh [NAME]
set -u
name=${1:-teacher_v2}
if [ ! -e /tmp/pipe/out/DONE ]; then
  rm -rf /tmp/pipe/big; source scripts/device/env.sh; split_latest_checkpoint "/tmp/runs/parkour_teacher/$name" "$name"
fi
cp /tmp/pipe/big/* "$OUT/" 2>/dev/null; ls -la "$OUT"
