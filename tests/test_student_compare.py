"""The student-against-teacher comparison (eval/student_compare.py) against numbers worked by hand."""

import pytest

from parkoursafe.eval.student_compare import comparison_markdown, kind_rows, level_rows


def record(levels: dict) -> dict:
  """An evaluate_teacher record holding only what the comparison reads."""
  by = {kind: {str(lv): {"episodes": n, "waypoint_fraction": w, "fall_rate": f} for lv, (n, w, f) in cells.items()}
        for kind, cells in levels.items()}
  cells = [c for kind in levels.values() for c in kind.values()]
  n = sum(c[0] for c in cells)
  return {"episodes": n, "waypoint_fraction": sum(c[0] * c[1] for c in cells) / n,
          "fall_rate": sum(c[0] * c[2] for c in cells) / n, "by_terrain": by}


def test_ratio_falls_and_goal_by_hand():
  # steps level 0: 10 episodes, student 45 % of the waypoints and 30 % falls, teacher 50 % and 20 %
  #   -> ratio 0.90 (meets), +10 pp falls (fails); level 1: 30 episodes, 20 %/10 % against 40 %/20 % -> 0.5
  # steps pooled: student (10*45 + 30*20)/40 = 26.25 %, teacher (10*50 + 30*40)/40 = 42.5 % -> 0.6176
  # hurdles 0: 20 episodes, 60 %/0 % against 60 %/4 % -> 1.00, -4 pp: meets
  student = record({"steps": {0: (10, 0.45, 0.3), 1: (30, 0.2, 0.1)}, "hurdles": {0: (20, 0.6, 0.0)}})
  teacher = record({"steps": {0: (10, 0.5, 0.2), 1: (30, 0.4, 0.2)}, "hurdles": {0: (20, 0.6, 0.04)}})
  res = {"student": student, "teacher": teacher, "seed": 7, "student_checkpoint": "s.pt",
         "student_checkpoint_sha256": "ab" * 32, "teacher_checkpoint": {"path": "t.pt"}}
  rows = {(r["kind"], r["level"]): r for r in level_rows(res)}
  assert rows["steps", 0]["ratio"] == pytest.approx(0.9) and rows["steps", 0]["falls_diff_pp"] == pytest.approx(10.0)
  assert not rows["steps", 0]["meets"] and not rows["steps", 1]["meets"] and rows["hurdles", 0]["meets"]
  kinds = {k["kind"]: k for k in kind_rows(res)}
  assert kinds["steps"]["student_waypoints"] == pytest.approx(26.25) and kinds["steps"]["ratio"] == pytest.approx(26.25 / 42.5)
  assert kinds["steps"]["episodes"] == 40 and kinds["hurdles"]["meets"]
  md = comparison_markdown(res)
  assert "| steps | 0 | 10 | 45.0 | 50.0 | 0.90 | 30.0 | 20.0 | +10.0 | **no** |" in md
  assert "kinds meeting the goal: 1 of 2; kind-and-level cells: 1 of 3" in md and "seed 7" in md
  # different episode counts mean different worlds: refused
  teacher["by_terrain"]["hurdles"]["0"]["episodes"] = 19
  with pytest.raises(ValueError, match="same worlds"):
    level_rows(res)


def test_evaluations_on_two_seeds_pool_by_episodes_by_hand(tmp_path):
  # seed 1: steps 0 with 10 episodes, student 40 % waypoints / 20 % falls, teacher 50 % / 10 %;
  # seed 2: steps 0 with 30 episodes, student 60 % / 0 %, teacher 50 % / 10 %; hurdles 0 only in seed 2
  # pooled steps 0: student (10*40 + 30*60)/40 = 55 % and (10*20 + 0)/40 = 5 % falls, teacher 50 % and 10 %
  #   -> ratio 1.1, -5 pp: meets (seed 1 alone: ratio 0.8, +10 pp)
  from parkoursafe.eval.student_compare import pooled_comparison

  def res(seed, s, t):
    return {"student": record(s), "teacher": record(t), "seed": seed, "student_checkpoint_sha256": "ab",
            "teacher_checkpoint": {"sha256": "cd", "path": "t.pt"}, "student_checkpoint": "s.pt"}

  one = res(1, {"steps": {0: (10, 0.4, 0.2)}}, {"steps": {0: (10, 0.5, 0.1)}})
  two = res(2, {"steps": {0: (30, 0.6, 0.0)}, "hurdles": {0: (5, 1.0, 0.0)}},
            {"steps": {0: (30, 0.5, 0.1)}, "hurdles": {0: (5, 0.8, 0.2)}})
  pooled = pooled_comparison([one, two])
  rows = {(r["kind"], r["level"]): r for r in level_rows(pooled)}
  assert rows["steps", 0]["episodes"] == 40 and rows["steps", 0]["student_waypoints"] == pytest.approx(55.0)
  assert rows["steps", 0]["student_falls"] == pytest.approx(5.0) and rows["steps", 0]["ratio"] == pytest.approx(1.1)
  assert rows["steps", 0]["meets"] and not level_rows(one)[0]["meets"]
  assert rows["hurdles", 0]["episodes"] == 5 and pooled["student"]["episodes"] == 45 and pooled["seed"] == "1+2"
  # overall: student waypoints (10*40 + 30*60 + 5*100)/45 = 60 %
  assert pooled["student"]["waypoint_fraction"] == pytest.approx(0.6)
  assert "seed 1+2" in comparison_markdown(pooled)
  # the command line: the same pooling from the records' files, gzipped or not
  import gzip
  import json

  from parkoursafe.eval.student_compare import main

  (tmp_path / "one.json").write_text(json.dumps(one))
  with gzip.open(tmp_path / "two.json.gz", "wt") as f:
    json.dump(two, f)
  assert main([str(tmp_path / "one.json"), str(tmp_path / "two.json.gz"), "--out", str(tmp_path / "pooled")]) == 0
  written = json.loads((tmp_path / "pooled" / "eval_pooled.json").read_text())
  assert written["student"] == json.loads(json.dumps(pooled["student"])) and len(written["records"]) == 2
  assert (tmp_path / "pooled" / "eval_by_level_pooled.md").read_text() == comparison_markdown(pooled)
  with pytest.raises(ValueError, match="repeat"):
    pooled_comparison([one, one])
  with pytest.raises(ValueError, match="another student"):
    pooled_comparison([one, {**two, "student_checkpoint_sha256": "ef"}])
  with pytest.raises(ValueError, match="another teacher"):
    pooled_comparison([one, {**two, "teacher_checkpoint": {"sha256": "ef"}}])


def test_the_teacher_against_its_own_other_evaluation_by_hand():
  # the same worlds twice: hurdles 0 falls 20 % then 26 % (+6 pp the second against the first: a miss),
  # waypoints 50 % both; steps 0 falls 30 % both, waypoints 40 % then 35 % (ratio 0.875 the second: a miss)
  from parkoursafe.eval.student_compare import teacher_self_agreement

  def res(t):
    return {"teacher": record(t), "seed": 12345, "teacher_checkpoint": {"sha256": "cd"}}

  a = res({"hurdles": {0: (50, 0.5, 0.20)}, "steps": {0: (50, 0.40, 0.3)}})
  b = res({"hurdles": {0: (50, 0.5, 0.26)}, "steps": {0: (50, 0.35, 0.3)}})
  rows = teacher_self_agreement([a, b])
  assert [(r["first"], r["second"], r["meets"], r["cells"]) for r in rows] == [(0, 1, 2, 2), (1, 0, 0, 2)]
  (k1, l1, d1, r1), (k2, l2, d2, r2) = rows[1]["misses"]
  assert (k1, l1, k2, l2) == ("hurdles", 0, "steps", 0)
  assert d1 == pytest.approx(6.0) and r2 == pytest.approx(0.875)
  with pytest.raises(ValueError, match="same worlds"):
    teacher_self_agreement([a, {**b, "seed": 1}])
