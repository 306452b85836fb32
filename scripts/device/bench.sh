#!/usr/bin/env bash
# One device call: sensor and simulator throughput on the GPU (alone on the card), then the sensor
# tests on CUDA if pytest is there. Results land in $OUT.
set -u
source scripts/device/env.sh
python benchmarks/sensors_throughput.py --device cuda --worlds 1024 4096 --out "$OUT/sensors_throughput_gpu.json" > "$OUT/sensors.log" 2>&1
echo "sensors rc=$?"; tail -25 "$OUT/sensors.log"
python benchmarks/sim_throughput.py --device cuda --variant urdf_boxprim --worlds 4096 8192 --out "$OUT/sim_throughput_gpu_v2.json" > "$OUT/sim.log" 2>&1
echo "sim rc=$?"; tail -12 "$OUT/sim.log"
if python -c "import pytest" 2>/dev/null; then
  PARKOURSAFE_TEST_DEVICE=cuda timeout 150 python -m pytest -q -x tests/test_sensors.py > "$OUT/test_sensors_cuda.log" 2>&1
  echo "pytest rc=$?"; tail -5 "$OUT/test_sensors_cuda.log"
else
  echo "no pytest on the device"
fi
