#!/usr/bin/env bash
# Device call B (same warm machine as A): student + Depth2Ray, then selector grid + full evaluation.
# usage: bash scripts/device/lease_b.sh STUDENT_MIN D2R_MIN SELECTOR_MIN
set -u
bash scripts/device/student_d2r.sh "$1" "$2" teacher_v1 avoid_v1
mkdir -p "$OUT/a"; mv "$OUT"/*.log "$OUT"/*.tgz "$OUT/a/" 2>/dev/null
bash scripts/device/selector_eval.sh "$3" avoid_v1
