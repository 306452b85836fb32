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
