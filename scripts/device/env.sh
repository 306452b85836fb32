# Sourced by the device job scripts: the staged wheels, our sources, the A1 URDF carried in .devassets.
# The URDF is copied out of the tree once: a later call that does not carry .devassets removes it
# from the working copy, and a detached job (pipeline.sh) still running then lost its robot model.
[ -f "$PWD/.devassets/a1.urdf" ] && cp -n "$PWD/.devassets/a1.urdf" /tmp/a1.urdf
export PYTHONPATH=/tmp/site:$PWD/src PYTHONUNBUFFERED=1 PARKOURSAFE_A1_URDF=/tmp/a1.urdf
# PyOpenGL for MuJoCo's EGL renderer (the rollout videos), when its wheel is carried in .whl
if ls .whl/pyopengl-*.whl >/dev/null 2>&1 && [ ! -d /tmp/site/OpenGL ]; then
  python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site .whl/pyopengl-*.whl
fi
export OUT=${OUT:-/tmp/out} RUNS=${RUNS:-/tmp/runs}
mkdir -p "$OUT" "$RUNS"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > "$OUT/card.txt" 2>/dev/null || true
# the GL loaders (libEGL, libGL, glvnd) the machine lacks, when carried in .gl (see README.md)
if ls .gl/*.deb >/dev/null 2>&1 && ! ldconfig -p 2>/dev/null | grep -q "libEGL.so"; then
  for f in .gl/*.deb; do dpkg -x "$f" /; done; ldconfig
fi
v=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
[ -f "$v" ] && export __EGL_VENDOR_LIBRARY_FILENAMES=$v
# MuJoCo's EGL renderer only where libEGL exists: with MUJOCO_GL=egl and PyOpenGL but no libEGL,
# `import mujoco` itself fails (seen on an H100 machine), and every script with it
if ldconfig -p 2>/dev/null | grep -q "libEGL.so"; then export MUJOCO_GL=egl; else unset MUJOCO_GL; fi
# stage MESSAGE: a time-stamped line in the job's log and in $OUT/stages.txt, which watch.sh prints
stage() { echo "$(date +%T) [+${SECONDS}s] $*" | tee -a "$OUT/stages.txt"; }
# split_latest_checkpoint RUN_DIR NAME: the run's newest model_*.pt (a teacher's is > 16 MiB, too big
# for one returned file) in 15 MiB parts under /tmp/pipe/big, for a device call of its own to fetch
split_latest_checkpoint() {
  local c; c=$(ls -1v "$1"/model_*.pt 2>/dev/null | tail -1)
  mkdir -p /tmp/pipe/big && [ -n "$c" ] && split -b 15M -d "$c" "/tmp/pipe/big/$2_$(basename "$c" .pt).part"
}
# save_student RUN_DIR DEST: the run's newest student checkpoint as a deployable student.pt (weights and config)
save_student() {
  python -c "import sys; from parkoursafe.rl.student import save_deployable_student as s; s(sys.argv[1], sys.argv[2])" \
    "$(ls -1v "$1"/model_*.pt | tail -1)" "$2"
}
# ship_selector_cells GRID_RUN [DEST]: each trained cell's predictor.pt (its record and theta inside) into
# DEST/<cell>/ (default assets/policies/selector)
ship_selector_cells() {
  local c n dest=${2:-assets/policies/selector}
  for c in "$1"/cells/*/; do
    n=$(basename "$c"); [ -f "$c/predictor.pt" ] && mkdir -p "$dest/$n" && cp "$c/predictor.pt" "$dest/$n/"
  done
  return 0
}
