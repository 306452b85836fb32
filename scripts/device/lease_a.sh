#!/usr/bin/env bash
# Device call A (after p2 is staged): sensor throughput alone on the card (4096 worlds, every depth
# backend), then avoid + parkour teacher trainings side by side for MINUTES.
# usage: bash scripts/device/lease_a.sh MINUTES
set -u
source scripts/device/env.sh
timeout "${BENCH_S:-150}" python benchmarks/sensors_throughput.py --device cuda --worlds 4096 ${BENCH_EXTRA:-} --out "$OUT/sensors_throughput_gpu.json" > "$OUT/sensors.log" 2>&1
echo "sensors rc=$?"; grep -v "^Module" "$OUT/sensors.log" | tail -20
bash scripts/device/train.sh "$1" avoid:configs/train_avoid.yaml:avoid_v1 teacher:configs/train_parkour_teacher.yaml:teacher_v1
