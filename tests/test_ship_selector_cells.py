"""scripts/ship_selector_cells.py: a grid run's trained cells copied into a policy folder at half precision,
a cell shipped before with the same weights kept, other weights refused, unfinished cells left out."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import torch

from parkoursafe.rl.checkpoint import file_sha256
from parkoursafe.selector.train import load_predictor

import testlib

ROOT = Path(__file__).resolve().parents[1]
# two real trained cells of different models and inputs, float32 as a grid run writes them
LSTM = ROOT / "assets" / "policies" / "selector_avoid_first" / "lstm_n10_depth_latent"
MLP = ROOT / "assets" / "policies" / "selector_teacher_clip48_h200" / "mlp_n50_ray"

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def make_grid(tmp_path: Path, unfinished: bool = False) -> Path:
  grid = tmp_path / "grid"
  for src in (LSTM, MLP):
    shutil.copytree(src, grid / "cells" / src.name)
  if unfinished:  # a cell stopped before its training ended
    cell = grid / "cells" / "mlp_n20_ray"
    shutil.copytree(MLP, cell)
    result = json.loads((cell / "result.json").read_text())
    (cell / "result.json").write_text(json.dumps({**result, "status": "stopped"}))
  return grid


def test_cells_ship_at_half_precision_and_predict_as_the_grid_did(tmp_path):
  script = testlib.load_script("ship_selector_cells")
  grid, out = make_grid(tmp_path, unfinished=True), tmp_path / "out"
  manifest = script.main(["--grid", str(grid), "--out", str(out)])
  assert sorted(manifest["cells"]) == [LSTM.name, MLP.name], "the unfinished cell is not shipped"
  torch.manual_seed(0)
  for src in (LSTM, MLP):
    dst = out / src.name
    rec = manifest["cells"][src.name]
    assert rec["stored_dtype"] == "float16" and rec["sha256"] == file_sha256(dst / "predictor.pt")
    assert rec["source_sha256"] == file_sha256(src / "predictor.pt")
    assert (dst / "predictor.pt").stat().st_size < 0.6 * (src / "predictor.pt").stat().st_size
    assert (dst / "result.json").read_text() == (src / "result.json").read_text()
    model_src, theta_src, data = load_predictor(src)
    model_dst, theta_dst, _ = load_predictor(dst)
    assert theta_dst == theta_src == rec["theta"]
    x = torch.randn(64, data["history"], data["feature_dim"])
    with torch.no_grad():
      a, b = model_src(x), model_dst(x)
    assert not torch.equal(a, b), "the weights were not rounded"
    assert torch.allclose(a, b, atol=2e-3 * float(a.abs().max()) + 1e-6), src.name
  assert json.loads((out / "grid_cells.json").read_text()) == json.loads(json.dumps(manifest))


def test_a_cell_shipped_before_is_kept_and_other_weights_are_refused(tmp_path):
  script = testlib.load_script("ship_selector_cells")
  grid, out = make_grid(tmp_path), tmp_path / "out"
  shutil.copytree(LSTM, out / LSTM.name)  # shipped on its own before, at float32: the same weights
  manifest = script.main(["--grid", str(grid), "--out", str(out)])
  assert manifest["cells"][LSTM.name]["stored_dtype"] == "float32"
  assert file_sha256(out / LSTM.name / "predictor.pt") == file_sha256(LSTM / "predictor.pt")
  # the grid trained again into other weights: refused unless asked
  other = grid / "cells" / LSTM.name / "predictor.pt"
  data = torch.load(other, weights_only=True)
  data["state_dict"] = {k: v + 0.01 if v.is_floating_point() else v for k, v in data["state_dict"].items()}
  torch.save(data, other)
  with pytest.raises(FileExistsError, match="--overwrite"):
    script.main(["--grid", str(grid), "--out", str(out), "--cells", LSTM.name])
  manifest = script.main(["--grid", str(grid), "--out", str(out), "--cells", LSTM.name, "--overwrite"])
  assert manifest["cells"][LSTM.name]["stored_dtype"] == "float16"
  assert manifest["cells"][MLP.name]["stored_dtype"] == "float16", "the manifest keeps the cells of earlier runs"


def test_a_bad_grid_or_an_unfinished_cell_named_fails_clearly(tmp_path):
  script = testlib.load_script("ship_selector_cells")
  with pytest.raises(FileNotFoundError, match="not a selector grid run"):
    script.main(["--grid", str(tmp_path), "--out", str(tmp_path / "out")])
  grid = make_grid(tmp_path, unfinished=True)
  with pytest.raises(ValueError, match="did not end"):
    script.main(["--grid", str(grid), "--out", str(tmp_path / "out"), "--cells", "mlp_n20_ray"])
  with pytest.raises(FileNotFoundError, match="no trained cell"):
    script.main(["--grid", str(grid), "--out", str(tmp_path / "out"), "--cells", "lstm_n99_ray"])
