# Sourced by the device job scripts: the staged wheels, our sources, the A1 URDF carried in .devassets.
export PYTHONPATH=/tmp/site:$PWD/src PYTHONUNBUFFERED=1 PARKOURSAFE_A1_URDF=$PWD/.devassets/a1.urdf
export OUT=${OUT:-/tmp/out} RUNS=${RUNS:-/tmp/runs}
mkdir -p "$OUT" "$RUNS"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > "$OUT/card.txt" 2>/dev/null || true
