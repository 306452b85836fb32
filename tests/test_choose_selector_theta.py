"""scripts/choose_selector_theta.py: a shipped cell copied with theta chosen in closed loop in another
system, the source untouched, a second run keeping what the first chose, and clear failures."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
import torch

from parkoursafe.eval.closed_loop import best_row
from parkoursafe.rl.checkpoint import file_sha256
from parkoursafe.selector.train import load_predictor

import testlib

ROOT = Path(__file__).resolve().parents[1]
CELL = ROOT / "assets" / "policies" / "selector_teacher_clip48_h200" / "lstm_n50_ray"

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_a_cell_is_copied_with_its_closed_loop_theta_and_kept_on_a_second_run(tmp_path, capsys):
  script = testlib.load_script("choose_selector_theta")
  before = file_sha256(CELL / "predictor.pt")
  _, source_theta, _ = load_predictor(CELL / "predictor.pt")
  out = tmp_path / "deployable"
  argv = ["--cells", str(CELL), "--out", str(out), "--eval-config", str(testlib.short_eval_config(tmp_path)),
          "--episodes", "2", "--thetas", "-1000000.0", "1000000.0"]
  assert script.main(argv)["cells"] == ["lstm_n50_ray"]
  copy = out / "lstm_n50_ray"
  assert sorted(f.name for f in copy.iterdir()) == ["result.json"], "a theta-only cell: no weights of its own"
  _, theta, record = load_predictor(copy)
  source_weights = torch.load(CELL / "predictor.pt", weights_only=True)["state_dict"]
  assert all(torch.equal(v, record["state_dict"][k]) for k, v in source_weights.items()), "the source's weights"
  result = json.loads((copy / "result.json").read_text())
  rows = result["closed_loop"]["rows"]
  assert [r["theta"] for r in rows] == [-1e6, 1e6] and all(r["episodes"] == 2 for r in rows)
  assert rows[0]["parkour_share"][0] == 1.0 and rows[1]["parkour_share"][0] == 0.0  # each theta acted on
  assert theta == result["theta"] == best_row(rows)["theta"] and record["metrics"]["theta"] == theta
  # the source relative to the copy: the pair moves together
  assert result["theta_source"] == {"cell": os.path.relpath(CELL, copy), "theta": source_theta, "predictor_sha256": before}
  assert file_sha256(CELL / "predictor.pt") == before, "the source cell must stay as it is"
  sweep = json.loads((out / "theta_sweep.json").read_text())
  assert sweep["cells"]["lstm_n50_ray"]["theta"] == theta and sweep["not_done"] == []
  assert "| lstm_n50_ray |" in (out / "theta_sweep.md").read_text()
  assert not list(out.glob("*.tmp"))

  capsys.readouterr()
  script.main(argv)  # nothing left to do: no episode runs, the choice stays
  assert "already chosen, kept" in capsys.readouterr().out
  assert load_predictor(out / "lstm_n50_ray")[1] == theta

  # another invocation into the same folder, of a cell without result.json (its predictor carries the result):
  # the summary keeps both cells
  other = tmp_path / "src" / "mlp_n10_ray"
  other.mkdir(parents=True)
  shutil.copy(CELL.parent / "mlp_n10_ray" / "predictor.pt", other / "predictor.pt")
  script.main([*argv[:1], str(other), *argv[2:]])
  assert json.loads((out / "mlp_n10_ray" / "result.json").read_text())["val_mse"] > 0
  assert sorted(json.loads((out / "theta_sweep.json").read_text())["cells"]) == ["lstm_n50_ray", "mlp_n10_ray"]
  assert "| mlp_n10_ray |" in (out / "theta_sweep.md").read_text() and "| lstm_n50_ray |" in (out / "theta_sweep.md").read_text()


def test_candidates_default_to_multiples_of_the_cell_theta():
  script = testlib.load_script("choose_selector_theta")
  args = script.parse_args(["--cells", "c", "--out", "o"])
  assert script.candidates(args, 0.01) == pytest.approx([0.006, 0.008, 0.01, 0.0125, 0.015])
  args = script.parse_args(["--cells", "c", "--out", "o", "--thetas", "0.3", "0.1", "0.3"])
  assert script.candidates(args, 9.0) == [0.1, 0.3]
  with pytest.raises(SystemExit):
    script.parse_args(["--cells", "c", "--out", "o", "--theta-factors", "0", "1"])


def test_a_pattern_finds_the_existing_cells_and_a_bad_folder_fails(tmp_path):
  script = testlib.load_script("choose_selector_theta")
  found = script.cell_folders([str(CELL.parent / "{model}_n{n}_{input}")])
  assert sorted(p.name for p in found) == sorted(
    f"{m}_n{n}_ray" for m in ("mlp", "lstm") for n in (10, 20, 50))
  with pytest.raises(FileNotFoundError, match="no cell"):
    script.cell_folders([str(tmp_path / "{model}_n{n}_{input}")])
  with pytest.raises(FileNotFoundError, match="no predictor.pt"):
    script.cell_folders([str(tmp_path)])


def test_a_theta_only_cell_fails_loudly_when_its_source_is_gone_or_changed(tmp_path):
  """The copy reads its source's weights: a source removed, or changed since theta was chosen, fails naming it."""
  src = tmp_path / "src" / "lstm_n50_ray"
  src.mkdir(parents=True)
  shutil.copy(CELL / "predictor.pt", src / "predictor.pt")
  out = tmp_path / "deployable"
  testlib.load_script("choose_selector_theta").main(
    ["--cells", str(src), "--out", str(out), "--eval-config", str(testlib.short_eval_config(tmp_path)),
     "--episodes", "1", "--thetas", "0.01"])
  assert load_predictor(out / "lstm_n50_ray")[1] == 0.01
  moved = tmp_path / "elsewhere"
  shutil.copytree(tmp_path / "src", moved / "src")
  shutil.copytree(out, moved / "deployable")
  assert load_predictor(moved / "deployable" / "lstm_n50_ray")[1] == 0.01, "the pair moves together"
  record = torch.load(src / "predictor.pt", weights_only=True)
  record["theta"] = 0.5  # any change to the file: the copy's theta was chosen for the old one
  torch.save(record, src / "predictor.pt")
  with pytest.raises(ValueError, match="changed since theta was chosen"):
    load_predictor(out / "lstm_n50_ray")
  (src / "predictor.pt").unlink()
  with pytest.raises(FileNotFoundError, match="source predictor .* is missing"):
    load_predictor(out / "lstm_n50_ray")
