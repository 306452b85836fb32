"""parkoursafe-train STAGE [options]: every training stage behind one command.

  parkoursafe-train avoid [--config configs/train_avoid.yaml] ...        the avoid policy (PPO-Lagrangian)
  parkoursafe-train teacher [--config configs/train_parkour_teacher.yaml] ...   the parkour teacher (ROA)
  parkoursafe-train student --teacher TEACHER ...                          the depth student (DAgger)
  parkoursafe-train depth2ray ...                                          Depth2Ray (depth -> rays)
  parkoursafe-train selector [--collect] ...                               the policy selector
  parkoursafe-train selector-theta --cells ... --out ...                   cells' theta for another system
  parkoursafe-train selector-ship --grid RUN --out FOLDER                  a grid's cells, at half precision

`parkoursafe-train STAGE --help` lists a stage's options. A config is a file of yours or, when no such
file exists, the package's own of that name (configs/...).
"""

from __future__ import annotations

import importlib
import os
import sys

# stage -> (module of parkoursafe.cli, arguments put before the user's)
STAGES = {
  "avoid": ("train_avoid", []),
  "teacher": ("train_parkour", ["--phase", "teacher"]),
  "student": ("train_parkour", ["--phase", "student"]),
  "depth2ray": ("train_parkour", ["--phase", "depth2ray"]),
  "selector": ("train_selector", []),
  "selector-theta": ("choose_selector_theta", []),
  "selector-ship": ("ship_selector_cells", []),
}


def cli(argv=None) -> int:
  from_command_line = argv is None
  argv = list(sys.argv[1:] if argv is None else argv)
  if not argv or argv[0] in ("-h", "--help"):
    print(__doc__)
    return 0 if argv else 2
  stage, rest = argv[0], argv[1:]
  if stage not in STAGES:
    print(f"error: unknown stage {stage!r}; one of {', '.join(STAGES)}", file=sys.stderr)
    return 2
  name, first = STAGES[stage]
  if first and any(a == "--phase" or a.startswith("--phase=") for a in rest):
    print(f"error: the stage {stage!r} sets --phase itself", file=sys.stderr)
    return 2
  if from_command_line:  # the stage's --help and errors name the command as typed
    sys.argv[0] = f"{os.path.basename(sys.argv[0])} {stage}"
  module = importlib.import_module(f"parkoursafe.cli.{name}")
  return module.cli([*first, *rest])


if __name__ == "__main__":
  sys.exit(cli())
