"""Outputs of the navigation evaluation: Table I and Table II as Markdown (the paper's numbers
beside ours), the per-episode CSV, the JSON record (config, seeds, episodes, checkpoint hashes,
device and card), a bar chart with 95 % CI whiskers (PNG) and rollout videos (APNG).

A method that could not run is listed as "not available: <why>"; no number is ever filled in.
"""

from __future__ import annotations

import csv
import datetime
import json
import math
import os
import platform
import sys
from pathlib import Path

import numpy as np

from parkoursafe.config import to_dict
from parkoursafe.eval.config import GRID_HISTORIES, GRID_INPUTS, GRID_MODELS, EvalConfig, grid_cell_name
from parkoursafe.eval.episodes import summarize
from parkoursafe.eval.navigation import SuiteResult, obstacle_heights
from parkoursafe.fileio import staging_path

# Paper Table I (success rate, average completion time in the paper's unit "s") and Table II
# ((model, history) -> input -> (success %, time)).
PAPER_TABLE1 = {"selector": (0.92, 93.2), "parkour_only": (0.78, 87.8), "avoid_only": (0.91, 105.6)}
PAPER_TABLE2 = {
  ("mlp", 50): {"depth_latent": (90, 92.4), "ray": (85, 96.3), "depth_image": (80, 98.1)},
  ("mlp", 20): {"depth_latent": (60, 95.6), "ray": (65, 97.4), "depth_image": (60, 99.2)},
  ("mlp", 10): {"depth_latent": (80, 85.7), "ray": (75, 89.0), "depth_image": (70, 91.5)},
  ("lstm", 50): {"depth_latent": (95, 80.5), "ray": (90, 85.0), "depth_image": (85, 87.6)},
  ("lstm", 20): {"depth_latent": (75, 78.4), "ray": (80, 79.5), "depth_image": (75, 81.3)},
  ("lstm", 10): {"depth_latent": (80, 83.5), "ray": (80, 86.7), "depth_image": (75, 89.2)},
}
METHOD_LABELS = {"selector": "Ours (selector)", "parkour_only": "Parkour Policy Only",
                 "avoid_only": "Avoid Policy Only",
                 "oracle": "Oracle selector (knows feasibility)",
                 "oracle_avoid": "Avoid-first oracle (parkour only for low boxes)", "reach_avoid": "Reach-avoid value switch"}
INPUT_LABELS = {"depth_latent": "Depth Latent", "ray": "2D Ray", "depth_image": "Depth Image"}
PAPER_NOTE = ("The paper's times are in its own unit over tracks whose length it does not state (Isaac Gym); "
              "ours are seconds of simulated time to reach the goal 8 m ahead, so compare the ordering, "
              "not the values.")


def _nan_to_none(x):
  if isinstance(x, float) and not math.isfinite(x):
    return None
  if isinstance(x, dict):
    return {str(k): _nan_to_none(v) for k, v in x.items()}
  if isinstance(x, (list, tuple)):
    return [_nan_to_none(v) for v in x]
  if isinstance(x, np.generic):
    return _nan_to_none(x.item())
  return x


def pct(ci) -> str:
  m, lo, hi = ci
  return "—" if m != m else f"{100 * m:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"


def num(ci, digits: int = 3) -> str:
  m, lo, hi = ci
  return "—" if m != m else f"{m:.{digits}g} [{lo:.{digits}g}, {hi:.{digits}g}]"


def summaries(result: SuiteResult) -> dict[str, dict]:
  return {name: summarize(ep) for name, ep in result.episodes.items()}


def by_level(result: SuiteResult, name: str) -> dict:
  """Success per bank level (the mixed suite's obstacle heights), with the heights it covers."""
  ep = result.episodes[name]
  heights = obstacle_heights(result.bank)[ep["terrain"]]
  out = {}
  for level in np.unique(ep["level"]):
    sel = ep["level"] == level
    sub = {k: v[sel] for k, v in ep.items()}
    s = summarize(sub)
    out[int(level)] = {"episodes": s["episodes"],
                       "obstacle_height_m": [float(heights[sel].min()), float(heights[sel].max())],
                       "success_rate": s["success_rate"], "completion_time_s": s["completion_time_s"],
                       "avoid_share": s["avoid_share"]}
  return out


# ------------------------------------------------------------------------------------------ Markdown
AVOID_RAYS = {"privileged": "the privileged 2-D ray fan",
              "depth2ray": "Depth2Ray's rays predicted from the depth camera (the paper's deployment)"}


# What each policy reads. Deployable: what the robot has (depth camera, proprioception, the goal);
# privileged: read from the simulator.
SELECTOR_INPUTS = {"depth_latent": (True, "the depth student's depth latent"),
                   "ray": (False, "the privileged 2-D ray fan"),
                   "depth_image": (True, "depth frames through Depth2Ray")}


def component_inputs(records: dict) -> dict[str, tuple[bool, str]]:
  """(deployable, what it reads) of the parkour and the avoid policy, from the checkpoint records."""
  out = {}
  p = records.get("parkour")
  if p is not None:
    out["parkour"] = ((True, "depth + proprioception (depth student)") if p.get("kind") == "student" else
                      (False, "terrain height samples + physics parameters (privileged teacher)"))
  a = records.get("avoid")
  if a is not None:
    out["avoid"] = ((True, "depth through Depth2Ray + proprioception") if "rays" in a else
                    (False, "the privileged 2-D ray fan + proprioception"))
  return out


def method_inputs(name: str, records: dict) -> tuple[bool | None, list[tuple[str, bool, str]]]:
  """Whether method `name` is deployable (None: unknown, its policies did not load) and, per component
  (parkour, avoid, selector or switch rule), (component, deployable, what it reads)."""
  comp = component_inputs(records)
  use = {"parkour_only": ("parkour",), "avoid_only": ("avoid",)}.get(name, ("parkour", "avoid"))
  parts = [(c, *comp[c]) for c in use if c in comp]
  if len(parts) < len(use):
    return None, parts
  if name == "selector" or name.startswith("selector/"):
    kind = records.get(name, {}).get("input")
    if kind not in SELECTOR_INPUTS:
      return None, parts
    parts.append(("selector", *SELECTOR_INPUTS[kind]))
  elif name.split("/")[0] in ("oracle", "oracle_avoid"):
    parts.append(("switch", False, "every box's position and height (privileged)"))
  elif name == "reach_avoid":
    parts.append(("switch", comp["avoid"][0], "the avoid policy's rays"))
  return all(d for _, d, _ in parts), parts


def inputs_cell(name: str, records: dict) -> str:
  deployable, parts = method_inputs(name, records)
  if deployable is None:
    return "—"
  if deployable:
    return "deployable"
  return "**privileged**: " + ", ".join(c for c, d, _ in parts if not d)


def inputs_legend(results: list[SuiteResult]) -> list[str]:
  """One line per component: what it reads and whether the robot has it."""
  seen: dict[str, tuple[bool, str]] = {}
  for r in results:
    for c, v in component_inputs(r.checkpoints).items():
      seen.setdefault(c, v)
    for name, rec in r.checkpoints.items():
      if (name == "selector" or name.startswith("selector/")) and rec.get("input") in SELECTOR_INPUTS:
        d, what = SELECTOR_INPUTS[rec["input"]]
        if "trained_input" in rec:  # build_method records it only where it differs from the input read
          what += f" (trained on its {rec['trained_input']} input: {SELECTOR_INPUTS[rec['trained_input']][1]})"
        seen.setdefault(f"selector ({rec['input']})", (d, what))
  if not seen:
    return []
  lines = ["Inputs (deployable: the robot has them; privileged: read from the simulator):"]
  lines += [f"- {c}: {'deployable' if d else '**privileged**'}, {what}" for c, (d, what) in seen.items()]
  return lines + [""]


def avoid_first_note(results: list[SuiteResult]) -> list[str]:
  """A line naming the selectors that predict the avoid policy's future (the avoid-first rule), if any."""
  names = sorted({n for r in results for n, rec in r.checkpoints.items() if rec.get("driver") == "avoid"})
  if not names:
    return []
  return [f"{', '.join(f'`{n}`' for n in names)}: the avoid-first rule: avoid while the avoid policy's predicted "
          "future is above theta, then the parkour policy to the episode's end (a predictor trained on the avoid "
          "policy's rollouts, `collect.driver: avoid`)."]


def table1_markdown(results: list[SuiteResult], methods: list[str], avoid_rays: str = "privileged",
                    handover_max_speed: float | None = None, selector_theta: float | None = None,
                    blend_steps: int = 0, label: str = "") -> str:
  gate = ("The switching methods hand a world from avoid back to parkour only at or below "
          f"{handover_max_speed:g} m/s of base speed (`handover_max_speed`)." if handover_max_speed is not None else
          "The switching methods hand over at any speed (`handover_max_speed: null`, the paper's rule).")
  lines = ["# Table I: navigation methods", "", *([f"System: {label}", ""] if label else []), *inputs_legend(results),
           "Success = goal reached (base within the goal radius) with no fall and no prolonged stall before the "
           "time limit; completion time over successful episodes. 95 % CIs: Wilson for rates, bootstrap for means.",
           f"The avoid policy acts on {AVOID_RAYS[avoid_rays]} (`avoid_rays: {avoid_rays}`).", gate,
           *([f"\"Ours\" acts on theta = {selector_theta:g}, not its trained theta (`selector_theta`)."]
             if selector_theta is not None else []),
           *([f"After a switch the executed action moves to the new policy's over {blend_steps} steps "
              f"(`handover_blend_steps`)."] if blend_steps else []),
           *avoid_first_note(results),
           PAPER_NOTE, ""]
  head = ("| Method | Inputs | Success rate | Avg. completion time (s) | Collision rate | Episode cost (Eq. 16) | "
          "Time in parkour | Switches / episode | Episodes | Paper success | Paper time |")
  for r in results:
    s = summaries(r)
    lines += [f"## Suite `{r.suite.name}`", "", r.suite.description or "", "",
              f"{episode_count_text(r)} per method, schedule seed {r.suite.seed}; {tracks_text(r)}.", "",
              head, "|" + " --- |" * 11]
    for name in methods:
      paper = PAPER_TABLE1.get(name)
      ps, pt = (f"{100 * paper[0]:.0f} %", f"{paper[1]:.1f}") if paper else ("—", "—")
      mlabel = METHOD_LABELS.get(name, name)
      if name in s:
        m = s[name]
        lines.append(f"| {mlabel} | {inputs_cell(name, r.checkpoints)} | {pct(m['success_rate'])} | "
                     f"{num(m['completion_time_s'])} | "
                     f"{pct(m['collision_rate'])} | "
                     f"{num(m['episode_cost'])} | {pct(m['parkour_share'])} | {num(m['switches'])} | {m['episodes']} | "
                     f"{ps} | {pt} |")
      else:
        why = r.unavailable.get(name, "not run")
        lines.append(f"| {mlabel} | {inputs_cell(name, r.checkpoints)} | not available: {why} | — | — | — | — | — | 0 | "
                     f"{ps} | {pt} |")
    lines.append("")
  return "\n".join(lines) + "\n"


def table2_markdown(result: SuiteResult | None, suite_name: str, label: str = "") -> str:
  # selector_rays depth2ray: the 2D Ray column's cells (trained on the fan) switch on Depth2Ray's rays
  ray_on_d2r = result is not None and any(rec.get("trained_input") == "ray" for name, rec in result.checkpoints.items()
                                          if name.startswith("selector/"))
  ray_column = ("2D Ray is deployable here: its cells, trained on the simulator's ray fan, switch on Depth2Ray's rays "
                "from depth (`selector_rays: depth2ray`)" if ray_on_d2r else
                "2D Ray is **privileged** (the simulator's ray fan)")
  lines = ["# Table II: selector grid (model x history n x input)", "", *([f"System: {label}", ""] if label else []),
           *(inputs_legend([result]) if result is not None else []),
           f"Column inputs: Depth Latent and Depth Image are deployable, {ray_column}. Every cell also runs the "
           "parkour and the avoid policy listed above.", "",
           "Each cell: ours (success rate [95 % CI], mean completion time (s) [95 % CI], switches per episode) "
           "and the paper's (success %, time). " + PAPER_NOTE, ""]
  if result is None:
    return "\n".join(lines + [f"Suite `{suite_name}` was not evaluated, so no cell was run.", ""]) + "\n"
  s = summaries(result)
  cells = [grid_cell_name(m, n, i) for m in GRID_MODELS for n in GRID_HISTORIES for i in GRID_INPUTS]
  if not any(c in s or c in result.unavailable for c in cells):
    return "\n".join(lines + [f"No cell was run on suite `{result.suite.name}`: a CPU run of the main job skips "
                               "Table II (a GPU runs it; or pass --methods table2).", ""]) + "\n"
  lines += [f"Suite `{result.suite.name}`: {episode_count_text(result)} per cell; {tracks_text(result)}.", "",
            "| Model | History | " + " | ".join(INPUT_LABELS[i] for i in GRID_INPUTS) + " |", "|" + " --- |" * 5]
  reasons: dict[str, list[str]] = {}
  for model in GRID_MODELS:
    for n in GRID_HISTORIES:
      cells = []
      for inp in GRID_INPUTS:
        name = grid_cell_name(model, n, inp)
        ps, pt = PAPER_TABLE2[(model, n)][inp]
        paper = f"paper {ps} %, {pt}"
        if name in s:
          m = s[name]
          cells.append(f"{pct(m['success_rate'])}, {num(m['completion_time_s'])} s, {num(m['switches'])} sw. ({paper})")
        else:
          why = result.unavailable.get(name, "not run").replace(name.split("/", 1)[1], "<cell>")
          reasons.setdefault(why, []).append(name.split("/", 1)[1])
          cells.append(f"not available ({paper})")
      lines.append(f"| {model.upper()} | {n} | " + " | ".join(cells) + " |")
  if reasons:
    lines += ["", "Not available (<cell> = model_n<history>_input):", ""]
    lines += [f"- {', '.join(names)}: {why}" for why, names in reasons.items()]
  return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------ CSV and JSON
CSV_COLUMNS = ("suite", "method", "episode", "world", "slot", "terrain", "level", "obstacle_height_m", "outcome",
               "success", "completion_time_s", "episode_time_s", "collided", "cost", "parkour_share", "avoid_share", "switches",
               "policy_steps", "progress_m", "first_avoid_gap_m", "first_parkour_gap_m", "first_parkour_speed_mps")


def _blank_nan(x: float) -> str:
  return f"{x:.3f}" if math.isfinite(x) else ""


def write_episodes_csv(results: list[SuiteResult], path: Path) -> Path:
  with open(path, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(CSV_COLUMNS)
    for r in results:
      heights = obstacle_heights(r.bank)
      for name, ep in r.episodes.items():
        for i in range(len(ep["success"])):
          ok = bool(ep["success"][i])
          t = float(ep["episode_time"][i])
          w.writerow([r.suite.name, name, int(ep["episode"][i]), int(ep["world"][i]), int(ep["slot"][i]),
                      int(ep["terrain"][i]), int(ep["level"][i]), f"{heights[ep['terrain'][i]]:.4f}", ep["outcome"][i],
                      int(ok), f"{t:.3f}" if ok else "", f"{t:.3f}", int(bool(ep["collided"][i])),
                      f"{ep['cost'][i]:.1f}",
                      f"{ep['parkour_share'][i]:.4f}", f"{ep['avoid_share'][i]:.4f}", int(ep["switches"][i]),
                      int(ep["policy_steps"][i]), f"{ep['progress'][i]:.3f}", _blank_nan(ep["first_avoid_gap"][i]),
                      _blank_nan(ep["first_parkour_gap"][i]), _blank_nan(ep["first_parkour_speed"][i])])
  return path


def device_record(device: str) -> dict:
  import torch
  import warp as wp

  rec = {"device": device, "python": platform.python_version(), "torch": torch.__version__, "warp": wp.__version__,
         "platform": platform.platform(), "card": None}
  try:
    import mujoco_warp

    rec["mujoco_warp"] = getattr(mujoco_warp, "__version__", "unknown")
  except ImportError:
    pass
  if device.startswith("cuda") and torch.cuda.is_available():
    rec["card"] = torch.cuda.get_device_name(torch.device(device))
  return rec


def distinct_tracks(r) -> int:
  """How many different bank tracks the recorded episodes met (every method meets the same ones)."""
  ep = next(iter(r.episodes.values()), None)
  if ep is not None and len(ep["terrain"]):
    return int(np.unique(ep["terrain"]).size)
  return min(r.episode_count, len(r.bank))


def episode_count_text(r) -> str:
  """How many episodes a method ran: whole worlds, or the first E of them in schedule order."""
  e = r.episode_count
  if e == r.num_envs * r.quota:
    return f"{r.num_envs} worlds x {r.quota} episode(s) each"
  return f"{e} episodes (the first {e} in schedule order of {r.num_envs} worlds x {r.quota} episodes each)"


def tracks_text(r) -> str:
  """On how many distinct tracks: an episode is deterministic, so a track met twice only repeats its outcome."""
  e, m = r.episode_count, distinct_tracks(r)
  if m >= e:
    return "every episode on a track of its own"
  return (f"only {m} distinct tracks (the bank holds {len(r.bank)}): a repeated track repeats its "
          f"outcome, so the CIs, which count {e} episodes, are too narrow")


def json_record(cfg: EvalConfig, results: list[SuiteResult], methods: list[str], device: str, episodes: int,
                videos: list[dict], renderer: str | None) -> dict:
  suites = {}
  for r in results:
    s = summaries(r)
    suites[r.suite.name] = {
      "seed": r.suite.seed, "num_envs": r.num_envs, "episodes_per_world": r.quota,
      "episodes": r.episode_count, "distinct_tracks": distinct_tracks(r), "terrain": to_dict(r.suite.terrain),
      "methods": {name: {"summary": s[name], "by_level": by_level(r, name), "seconds": r.seconds[name],
                         "deployable": method_inputs(name, r.checkpoints)[0],
                         "inputs": {c: {"deployable": d, "reads": w} for c, d, w in method_inputs(name, r.checkpoints)[1]}}
                  for name in s},
      "not_available": r.unavailable, "checkpoints": r.checkpoints}
  return _nan_to_none({
    "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    "command": sys.argv, "episodes_requested": episodes, "methods": methods, "config": to_dict(cfg),
    "device": device_record(device), "suites": suites, "videos": videos, "video_renderer": renderer,
    "paper": {"table1": PAPER_TABLE1, "table2": {f"{m}_n{n}": v for (m, n), v in PAPER_TABLE2.items()}}})


def bar_chart(results: list[SuiteResult], methods: list[str], path: Path) -> Path:
  from parkoursafe.eval.plots import bar_chart_ci

  nan = (float("nan"),) * 3
  panels = []
  for r in results:
    s = summaries(r)
    lab = lambda n: METHOD_LABELS.get(n, n)  # noqa: E731
    rate = [(lab(n), *(100 * v for v in s[n]["success_rate"])) if n in s else (lab(n), *nan) for n in methods]
    time_ = [(lab(n), *s[n]["completion_time_s"]) if n in s else (lab(n), *nan) for n in methods]
    panels += [(f"{r.suite.name}: success rate (%)", rate), (f"{r.suite.name}: completion time (s)", time_)]
  return bar_chart_ci(panels, path)


def read_record(path: str | Path) -> dict:
  """A committed JSON record, plain or gzipped (``.json.gz``: the tracked tree keeps large records compressed)."""
  import gzip

  path = Path(path)
  text = gzip.decompress(path.read_bytes()).decode() if path.suffix == ".gz" else path.read_text()
  return json.loads(text)


def bar_chart_from_records(sources: list[tuple[str | Path, list[str]]], path: str | Path) -> Path:
  """Table I's bar chart (success rate and completion time per suite, 95 % CIs) from committed
  evaluation.json(.gz) files: `sources` = [(evaluation.json, methods to take from it)], in row order; a method
  met twice keeps its first record. For tables assembled from several runs (results/README.md)."""
  from parkoursafe.eval.plots import bar_chart_ci

  nan = (float("nan"),) * 3
  suites: dict[str, dict[str, dict]] = {}
  for src, methods in sources:
    rec = read_record(src)
    for suite, s in rec["suites"].items():
      for name in methods:
        if name in s["methods"]:
          suites.setdefault(suite, {}).setdefault(name, s["methods"][name]["summary"])
  panels = []
  for suite, ms in suites.items():
    label = lambda n: METHOD_LABELS.get(n, n)  # noqa: E731
    panels += [(f"{suite}: success rate (%)", [(label(n), *(100 * v if v is not None else float("nan")
                                                             for v in m["success_rate"])) for n, m in ms.items()]),
               (f"{suite}: completion time (s)", [(label(n), *((v if v is not None else float("nan"))
                                                               for v in (m["completion_time_s"] or nan)))
                                                  for n, m in ms.items()])]
  return bar_chart_ci(panels, path)


def write_videos(cfg: EvalConfig, results: list[SuiteResult], out_dir: Path,
                 log=print) -> tuple[list[dict], str | None]:
  """Per suite and recorded method: the recorded episode most in parkour and the one most in avoid
  (a detour), successful ones first; single-policy methods get one video."""
  from parkoursafe.eval.video import render_episode, write_video

  v = cfg.videos
  written, renderer, warned = [], None, False
  for r in results:
    for name, trajs in r.trajectories.items():
      ep = r.episodes[name]
      first = {int(w): i for i, w in enumerate(ep["world"]) if ep["slot"][i] == 0}
      picks = {}
      for label, col in (("parkour", 0), ("detour", 1)):
        cands = [t for t in trajs if t["world"] in first and (t["active"] == col).mean() > 0.5]
        if cands:
          key = lambda t: (bool(ep["success"][first[t["world"]]]), (t["active"] == col).mean())  # noqa: E731
          picks[label] = max(cands, key=key)
      for label, t in picks.items():
        i = first[t["world"]]
        frames, how = render_episode(cfg.env.sim, r.bank, int(ep["terrain"][i]), t, v.width, v.height, v.renderer)
        renderer = renderer or how
        fps = 1.0 / (cfg.env.sim.physics.dt * cfg.env.sim.physics.decimation * v.frame_every)
        path, fmt = write_video(out_dir / "videos" / f"{r.suite.name}_{name.replace('/', '_')}_{label}", frames, fps,
                                v.format)
        if fmt != v.format and not warned:
          log("videos as animated PNG: GIF needs Pillow (pip install -e \".[viz]\")")
          warned = True
        written.append({"path": str(path.relative_to(out_dir)), "suite": r.suite.name, "method": name, "kind": label,
                        "episode": int(ep["episode"][i]), "outcome": str(ep["outcome"][i]), "frames": len(frames),
                        "fps": fps, "renderer": how})
        log(f"video {path} ({label}, {ep['outcome'][i]}, {len(frames)} frames, {how})")
  return written, renderer


def write_outputs(cfg: EvalConfig, results: list[SuiteResult], methods: list[str], device: str, episodes: int,
                  out_dir: str | Path, log=print, pending: tuple[str, ...] = ()) -> dict[str, Path]:
  """Every output file for the suites in `results`. `pending`: suites still to run (a partial write after
  each suite, so a run cut short by a time limit keeps what it finished); the tables and the JSON say so."""
  out = Path(out_dir)
  out.mkdir(parents=True, exist_ok=True)
  table1_methods = [m for m in methods if not m.startswith("selector/")]
  t2 = next((r for r in results if r.suite.name == cfg.table2_suite), None)
  paths = {"table1": out / "table1.md", "table2": out / "table2.md", "csv": out / "episodes.csv",
           "json": out / "evaluation.json", "plot": out / "success_time.png"}
  note = (f"**Partial: suite(s) {', '.join(f'`{n}`' for n in pending)} not evaluated yet.**\n\n" if pending else "")
  # every file goes to a staging name first and all are renamed at the end: a full disk or a crash
  # leaves the previous set (or none), never table1.md without evaluation.json
  staged = {k: staging_path(p) for k, p in paths.items()}
  try:
    staged["table1"].write_text(note + table1_markdown(results, table1_methods, cfg.avoid_rays, cfg.handover_max_speed,
                                                       cfg.selector_theta, cfg.handover_blend_steps, cfg.label))
    staged["table2"].write_text(note + table2_markdown(t2, cfg.table2_suite, cfg.label))
    write_episodes_csv(results, staged["csv"])
    bar_chart(results, table1_methods, staged["plot"])
    videos, renderer = write_videos(cfg, results, out, log) if cfg.videos.enabled else ([], None)
    rec = json_record(cfg, results, methods, device, episodes, videos, renderer)
    rec["suites_pending"] = list(pending)
    staged["json"].write_text(json.dumps(rec, indent=1))
    for k, p in staged.items():
      if p.exists():
        os.replace(p, paths[k])
  finally:
    for p in staged.values():
      p.unlink(missing_ok=True)
  return paths
