"""The depth student against its teacher on the same worlds, by terrain kind and by kind and level.

The student's goal: at least RATIO_GOAL of the teacher's waypoint fraction with at most FALLS_GOAL_PP more
falls (percentage points), over all episodes, per kind and per kind and level. `evaluate_student`
(cli/train_parkour.py) writes eval.json; `comparison_markdown` turns its two `evaluate_teacher` records
into eval_by_level.md; `pooled_comparison` joins evaluations on worlds of several seeds into one, and
`teacher_self_agreement` measures how many cells the teacher itself meets against its own other evaluations of
the same worlds (the goal's noise floor).
"""

from __future__ import annotations

RATIO_GOAL = 0.9
FALLS_GOAL_PP = 5.0


def _cell(student: dict, teacher: dict) -> dict:
  if student["episodes"] != teacher["episodes"]:
    raise ValueError(f"student and teacher met different episode counts ({student['episodes']} and "
                     f"{teacher['episodes']}): the comparison needs the same worlds")
  sw, tw = 100.0 * student["waypoint_fraction"], 100.0 * teacher["waypoint_fraction"]
  sf, tf = 100.0 * student["fall_rate"], 100.0 * teacher["fall_rate"]
  ratio = sw / tw if tw > 0 else (1.0 if sw == 0 else float("inf"))
  return {"episodes": int(student["episodes"]), "student_waypoints": sw, "teacher_waypoints": tw, "ratio": ratio,
          "student_falls": sf, "teacher_falls": tf, "falls_diff_pp": sf - tf,
          "meets": ratio >= RATIO_GOAL and sf - tf <= FALLS_GOAL_PP}


def _pooled(cells: list[dict]) -> dict:
  """Episode-weighted waypoint fraction and fall rate of several level cells (one record's shape)."""
  n = sum(c["episodes"] for c in cells)
  mean = lambda key: sum(c[key] * c["episodes"] for c in cells) / n if n else float("nan")  # noqa: E731
  return {"episodes": n, "waypoint_fraction": mean("waypoint_fraction"), "fall_rate": mean("fall_rate")}


def level_rows(res: dict) -> list[dict]:
  """One row per (kind, level) both policies met, in the record's kind order and level order."""
  s, t = res["student"]["by_terrain"], res["teacher"]["by_terrain"]
  rows = []
  for kind, levels in s.items():
    for level in sorted(levels, key=int):
      rows.append({"kind": kind, "level": int(level), **_cell(levels[level], t[kind][level])})
  return rows


def kind_rows(res: dict) -> list[dict]:
  """One row per kind, its levels pooled by episode count."""
  s, t = res["student"]["by_terrain"], res["teacher"]["by_terrain"]
  return [{"kind": kind, **_cell(_pooled(list(levels.values())), _pooled(list(t[kind].values())))}
          for kind, levels in s.items()]


def _teacher_sha256(record: dict):
  return (record.get("teacher_checkpoint") or {}).get("sha256")


def _require_one(records: list[dict], value, what: str, caller: str) -> None:
  """Fails unless `value(record)` is the same for every record."""
  if len({value(r) for r in records}) != 1:
    raise ValueError(f"{caller}: the records differ in {what}")


def pooled_comparison(records: list[dict]) -> dict:
  """One comparison record from evaluations of the same student and teacher on worlds of different seeds
  (`train_parkour.py --eval-only --eval-seed`): every count pooled by episodes, overall, per kind and per kind
  and level, as if the worlds had been one evaluation. Fails on another student or teacher, or a seed twice."""
  if not records:
    raise ValueError("pooled_comparison: no evaluation record")
  seeds = [r.get("seed") for r in records]
  if len(set(seeds)) != len(seeds):
    raise ValueError(f"pooled_comparison: the seeds {seeds} repeat: the same worlds would count twice")
  _require_one(records, lambda r: r.get("student_checkpoint_sha256"), "student_checkpoint_sha256: another student",
               "pooled_comparison")
  _require_one(records, _teacher_sha256, "teacher_checkpoint.sha256: another teacher", "pooled_comparison")

  def pool(side: str) -> dict:
    sides = [r[side] for r in records]
    cells: dict[str, dict[str, list[dict]]] = {}  # kind -> level -> that cell of every record that has it
    for one in sides:
      for kind, levels in one["by_terrain"].items():
        for level, cell in levels.items():
          cells.setdefault(kind, {}).setdefault(level, []).append(cell)
    by_terrain = {kind: {level: _pooled(levels[level]) for level in sorted(levels, key=int)}
                  for kind, levels in cells.items()}
    return {**_pooled(sides), "by_terrain": by_terrain}

  return {"student": pool("student"), "teacher": pool("teacher"), "seed": "+".join(str(s) for s in seeds),
          "student_checkpoint": records[0].get("student_checkpoint"),
          "student_checkpoint_sha256": records[0].get("student_checkpoint_sha256"),
          "teacher_checkpoint": records[0].get("teacher_checkpoint"), "pooled_from": len(records)}


def teacher_self_agreement(records: list[dict]) -> list[dict]:
  """The goal's noise floor: the teacher of each record against the teacher of every other record of the same
  worlds (the same seed and world count; a GPU run is not bit-reproducible, so the same policy meets the same
  worlds with other outcomes). One row per ordered pair: the kind-and-level cells that identical policy meets
  and the ones it misses (kind, level, falls difference in pp, waypoint ratio)."""
  _require_one(records, lambda r: (r.get("seed"), r["teacher"]["episodes"]),
               "seed and episode count: not the same worlds", "teacher_self_agreement")
  _require_one(records, _teacher_sha256, "teacher_checkpoint.sha256: another teacher", "teacher_self_agreement")
  rows = []
  for i, a in enumerate(records):
    for j, b in enumerate(records):
      if i != j:
        cells = level_rows({"student": a["teacher"], "teacher": b["teacher"]})
        rows.append({"first": i, "second": j, "cells": len(cells), "meets": sum(c["meets"] for c in cells),
                     "misses": [(c["kind"], c["level"], c["falls_diff_pp"], c["ratio"]) for c in cells if not c["meets"]]})
  return rows


def comparison_markdown(res: dict) -> str:
  """eval_by_level.md: overall, per kind, per kind and level, and how many cells meet the goal."""
  overall = _cell(res["student"], res["teacher"])
  kinds, levels = kind_rows(res), level_rows(res)
  yes = lambda c: "yes" if c["meets"] else "**no**"  # noqa: E731

  def line(label, c):
    return (f"| {label} | {c['episodes']} | {c['student_waypoints']:.1f} | {c['teacher_waypoints']:.1f} | "
            f"{c['ratio']:.2f} | {c['student_falls']:.1f} | {c['teacher_falls']:.1f} | {c['falls_diff_pp']:+.1f} | "
            f"{yes(c)} |")

  head = ["| {} | episodes | student waypoints (%) | teacher waypoints (%) | ratio | student falls (%) | "
          "teacher falls (%) | falls diff (pp) | goal |", "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
  out = [f"# Student against teacher ({overall['episodes']} episodes, seed {res.get('seed', '?')}, the same worlds)", "",
         f"Goal: at least {RATIO_GOAL:g} of the teacher's waypoint fraction with at most {FALLS_GOAL_PP:g} pp more falls.",
         f"Student: `{res.get('student_checkpoint', '?')}` (sha256 {str(res.get('student_checkpoint_sha256', ''))[:12]}); "
         f"teacher: `{res.get('teacher_checkpoint', {}).get('path', '?')}`.", "",
         head[0].format("scope"), head[1], line("all", overall), *(line(k["kind"], k) for k in kinds), "",
         head[0].format("kind | level"), "| --- " + head[1]]
  out += [line(f"{r['kind']} | {r['level']}", r) for r in levels]
  met = sum(r["meets"] for r in levels)
  out += ["", f"kinds meeting the goal: {sum(k['meets'] for k in kinds)} of {len(kinds)}; kind-and-level cells: "
          f"{met} of {len(levels)}", ""]
  return "\n".join(out)


def main(argv=None) -> int:
  """python -m parkoursafe.eval.student_compare EVAL.json [EVAL.json ...] [--out DIR]: the records of one student
  and teacher on worlds of different seeds pooled into one comparison (eval_pooled.json, eval_by_level_pooled.md
  in DIR; printed without it). gzipped records (.json.gz) are read as they are (`eval.report.read_record`)."""
  import argparse
  import json
  from pathlib import Path

  from parkoursafe.eval.report import read_record

  ap = argparse.ArgumentParser(description=main.__doc__.split(":")[0])
  ap.add_argument("records", nargs="+", help="eval.json files of evaluate_student (train_parkour.py --eval-only)")
  ap.add_argument("--out", default=None, help="folder for eval_pooled.json and eval_by_level_pooled.md")
  args = ap.parse_args(argv)
  pooled = {**pooled_comparison([read_record(p) for p in args.records]), "records": list(args.records)}
  md = comparison_markdown(pooled)
  if args.out:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "eval_pooled.json").write_text(json.dumps(pooled, indent=2))
    (out / "eval_by_level_pooled.md").write_text(md)
  print(md)
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
