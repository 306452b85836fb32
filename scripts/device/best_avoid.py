"""Prints the name of the best avoid run under a runs folder: highest eval success, ties to the run
that ends nearest the goal's distance (a policy running past the goal has the most progress)."""
import json
import pathlib
import sys

runs = []
for p in pathlib.Path(sys.argv[1]).glob("*/eval.json"):
  e = json.loads(p.read_text())
  goal = json.loads((p.parent / "config_resolved.json").read_text())["env"]["terrain"]["terrain"]["obstacle_track"]["goal_x"]
  runs.append((e["success_rate"][0], -abs(e["mean_progress_m"][0] - goal), p.parent.name))
print(max(runs)[2] if runs else "none")
