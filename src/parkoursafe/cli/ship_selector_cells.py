"""Ship a selector grid's cells: each trained cell of a grid run copied into a policy folder, at half precision.

  python scripts/ship_selector_cells.py --grid runs/selector/af_uniform_grid --out assets/policies/selector_avoid_first

A grid run (`scripts/train_selector.py --grid`) writes each cell to <grid>/cells/<name>/ with predictor.pt at
float32, result.json and a training checkpoint. This writes <out>/<name>/predictor.pt with the weight matrices
at half precision (`selector.train.save_half_precision`: about half the file; the predictor still computes in
float32) beside a copy of result.json, for every cell whose training ended ("status": "done"), and
<out>/grid_cells.json: each cell's source file, both sha256, the stored precision and theta. A cell already in
--out with the same weights as the grid's (a cell shipped on its own before, e.g. at float32) is left as it is
and recorded; one with other weights fails unless --overwrite. Rounding the weights can move a prediction
across theta, so evaluate the shipped cells themselves (`selector_grid: "<out>/{model}_n{n}_{input}"`).
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from parkoursafe import resources
from parkoursafe.fileio import atomic_write_text
from parkoursafe.train_common import run_cli

MANIFEST = "grid_cells.json"


def parse_args(argv=None):
  ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 1)[1],
                               formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--grid", required=True, help="grid run folder (its cells/ sub-folder holds the cells)")
  ap.add_argument("--out", required=True, help="policy folder: one sub-folder per cell, and " + MANIFEST)
  ap.add_argument("--cells", nargs="+", default=None, help="cell names (default: every cell whose training ended)")
  ap.add_argument("--overwrite", action="store_true", help="replace a cell in --out whose weights differ")
  ap.add_argument("--debug", action="store_true", help="on an error, print the traceback too")
  return ap.parse_args(argv)


def trained_cells(grid: Path, names: list[str] | None) -> list[Path]:
  """The cell folders of a grid run to ship: `names`, or every cell whose result.json says "done"."""
  cells_dir = grid / "cells"
  if not cells_dir.is_dir():
    raise FileNotFoundError(f"{grid}: not a selector grid run (no cells/ folder)")
  folders = [cells_dir / n for n in names] if names else sorted(p for p in cells_dir.iterdir() if p.is_dir())
  chosen = []
  for folder in folders:
    result = folder / "result.json"
    if not (folder / "predictor.pt").is_file() or not result.is_file():
      raise FileNotFoundError(f"{folder}: no trained cell here (predictor.pt and result.json)")
    status = json.loads(result.read_text()).get("status")
    if status == "done":
      chosen.append(folder)
    elif names:
      raise ValueError(f"{result}: status {status!r}, not 'done': its training did not end")
  if not chosen:
    raise FileNotFoundError(f"{cells_dir}: no cell whose training ended")
  return chosen


def same_weights(a: Path, b: Path) -> bool:
  """Whether two predictor files hold the same weights, whatever precision each stores them at."""
  import torch

  from parkoursafe.rl.checkpoint import float32_state
  from parkoursafe.selector.train import load_predictor

  sa, sb = (float32_state(load_predictor(p)[2]["state_dict"]) for p in (a, b))
  return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)


def ship_cell(src: Path, dst: Path, overwrite: bool, log=print) -> dict:
  """Writes `dst` (predictor.pt at half precision, result.json) from the grid cell `src`, whole or not at all."""
  from parkoursafe.rl.checkpoint import file_sha256
  from parkoursafe.selector.train import load_predictor, save_half_precision

  record = {"source": str(src / "predictor.pt"), "source_sha256": file_sha256(src / "predictor.pt")}
  if (dst / "predictor.pt").is_file() and same_weights(dst / "predictor.pt", src / "predictor.pt"):
    log(f"[{dst.name}] already in {dst.parent} with the same weights: left as it is")
  elif dst.exists() and not overwrite:
    raise FileExistsError(f"{dst} holds other weights than {src}; pass --overwrite to replace it")
  else:
    tmp = dst.with_name(dst.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    save_half_precision(src / "predictor.pt", tmp / "predictor.pt")
    shutil.copy(src / "result.json", tmp / "result.json")
    shutil.rmtree(dst, ignore_errors=True)
    tmp.rename(dst)
    log(f"[{dst.name}] {record['source']}: {(src / 'predictor.pt').stat().st_size} -> "
        f"{(dst / 'predictor.pt').stat().st_size} bytes")
  _, theta, data = load_predictor(dst)
  return {**record, "sha256": file_sha256(dst / "predictor.pt"), "stored_dtype": data.get("stored_dtype", "float32"),
          "theta": theta}


def main(argv=None) -> dict:
  args = parse_args(argv)
  grid, out = resources.resolve(args.grid), Path(args.out)
  cells = trained_cells(grid, args.cells)
  out.mkdir(parents=True, exist_ok=True)
  shipped = {src.name: ship_cell(src, out / src.name, args.overwrite) for src in cells}
  manifest_path = out / MANIFEST
  manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {"cells": {}}
  manifest["cells"].update(shipped)
  manifest["grid"] = str(grid)
  atomic_write_text(manifest_path, json.dumps(manifest, indent=2, sort_keys=True) + "\n")
  print(f"shipped {len(shipped)} cells into {out} ({MANIFEST})")
  return manifest


def cli(argv=None) -> int:
  """The exit status of `main` (scripts/ship_selector_cells.py)."""
  return run_cli(main, argv)
