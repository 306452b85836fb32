"""Training of the reward predictors (paper Sec. IV-C) and the choice of the switching threshold theta.

One cell = (model, history n, input). Samples come from `SelectorData.samples` (Eq. 19, split by episode);
the loss is the MSE on the z-scored target (Adam, lr 1e-3, weight decay 1e-4). After every epoch the
model is scored on the validation episodes; the epoch with the lowest validation MSE is kept. Theta is then
chosen on the validation samples' predictions: the rule "parkour iff r_hat > theta" is scored against the
label "the parkour episode does not fail within this sample's horizon" and theta maximises the balanced
accuracy (mean of the true-parkour and true-avoid rates; plain accuracy as an option). It is the midpoint
between two neighbouring predictions, so it never sits on a validation value. Theta never sees test tracks.

A cell writes ``cells/<name>/``: ``checkpoint.pt`` (atomic, every epoch: model, optimizer, best state, RNG,
history; a resumed cell continues from it bit for bit on CPU), ``predictor.pt`` (the final predictor with
its normalisation, theta and metrics: what the runtime loads), ``result.json``, and TensorBoard scalars.

Under ``torchrun`` every rank holds the whole dataset and draws the same epoch permutation; rank r trains on
its contiguous 1/G of it (a rank-sharded sampler: per-rank batches of ``batch_size``, G times the samples per
optimizer step) and the gradients are averaged over ranks, so the predictors stay identical. Rank 0 alone
scores the validation episodes, keeps the best epoch, writes the checkpoint, the predictor and the result;
every rank resumes from the same checkpoint.
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
from pathlib import Path

import numpy as np
import torch

from parkoursafe.config import to_dict
from parkoursafe.rl.runners import distributed
from parkoursafe.rl.checkpoint import atomic_save, float32_state
from parkoursafe.rl.runners.stop import signal_pending
from parkoursafe.selector.config import Cell, TrainSelectorConfig
from parkoursafe.selector.dataset import window_indices
from parkoursafe.selector.predictors import PredictorConfig, make_predictor

PREDICTOR_FORMAT = "parkoursafe.selector_predictor"
PREDICTOR_VERSION = 1


# ------------------------------------------------------------------------------------------ theta
def choose_threshold(pred: np.ndarray, safe: np.ndarray, criterion: str = "balanced_accuracy") -> dict:
  """Best theta for "parkour iff pred > theta" against `safe` (True: parkour would not fail).

  Every split between two distinct sorted predictions is a candidate (plus below all and above all);
  returns theta (midpoint of the split), its score, accuracy, balanced accuracy and both class rates.
  Ties in the score go to the lowest theta (prefer parkour, the faster policy)."""
  pred, safe = np.asarray(pred, dtype=np.float64), np.asarray(safe, dtype=bool)
  if pred.ndim != 1 or len(pred) == 0 or pred.shape != safe.shape:
    raise ValueError("choose_threshold needs non-empty 1-D predictions and labels of the same length")
  order = np.argsort(pred, kind="stable")
  p, s = pred[order], safe[order]
  m = len(p)
  cs_safe = np.concatenate([[0], np.cumsum(s)])
  cs_fail = np.concatenate([[0], np.cumsum(~s)])
  n_safe, n_fail = int(cs_safe[-1]), int(cs_fail[-1])
  i = np.arange(m + 1)  # split: p[:i] -> avoid, p[i:] -> parkour
  valid = np.ones(m + 1, dtype=bool)
  valid[1:m] = p[1:] > p[:-1]
  parkour_safe = n_safe - cs_safe[i]  # safe samples sent to parkour (correct)
  avoid_fail = cs_fail[i]  # failing samples sent to avoid (correct)
  acc = (parkour_safe + avoid_fail) / m
  tpr = parkour_safe / n_safe if n_safe else np.ones(m + 1)
  tnr = avoid_fail / n_fail if n_fail else np.ones(m + 1)
  bal = 0.5 * (tpr + tnr)
  score = np.where(valid, bal if criterion == "balanced_accuracy" else acc, -np.inf)
  k = int(np.argmax(score))
  span = max(1.0, abs(p[-1] - p[0]))
  theta = p[0] - span if k == 0 else (p[-1] + span if k == m else 0.5 * (p[k - 1] + p[k]))
  return {"theta": float(theta), "criterion": criterion, "score": float(score[k]), "accuracy": float(acc[k]),
          "balanced_accuracy": float(bal[k]), "parkour_rate_safe": float(tpr[k]), "avoid_rate_failing": float(tnr[k]),
          "parkour_fraction": float((m - k) / m), "val_samples": m, "val_failing": n_fail}


# ------------------------------------------------------------------------------------------ one cell
class CellData:
  """The samples of one (n, input) on the device: frame features and (anchor, first, target) per split."""

  def __init__(self, data, cell: Cell, cfg: TrainSelectorConfig, device):
    if cell.input not in data.features:
      raise KeyError(f"the dataset has no input {cell.input!r}; it holds {sorted(data.features)}")
    sc = cfg.samples
    s = data.samples(cell.n, sc.horizon, sc.failure_reward, sc.pad_start, sc.target, sc.low_box_distance)
    val = data.ep_val[s.episode]
    self.n = cell.n
    self.frames = torch.from_numpy(data.features[cell.input]).to(device)
    as_t = lambda a, dt=torch.long: torch.from_numpy(np.ascontiguousarray(a)).to(device=device, dtype=dt)  # noqa: E731
    self.train = {k: as_t(getattr(s, k)[~val], dt) for k, dt in (("anchor", torch.long), ("first", torch.long),
                                                                  ("target", torch.float32))}
    self.val = {k: as_t(getattr(s, k)[val], dt) for k, dt in (("anchor", torch.long), ("first", torch.long),
                                                              ("target", torch.float32))}
    self.val_safe = ~s.fails[val]
    if len(self.train["anchor"]) == 0 or len(self.val["anchor"]) == 0:
      raise ValueError(f"cell {cell.name}: {len(self.train['anchor'])} training and {len(self.val['anchor'])} "
                       "validation samples; collect more episodes (or lower n / the horizon)")
    stats = data.meta["normalization"][cell.input]
    self.in_mean, self.in_std = np.asarray(stats["mean"]), np.asarray(stats["std"])
    t = s.target[~val].astype(np.float64)
    self.target_mean, self.target_std = float(t.mean()), float(max(t.std(), 1e-6))

  def windows(self, split: dict, idx: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    w = window_indices(split["anchor"][idx], split["first"][idx], self.n)
    return self.frames[w], split["target"][idx]


@torch.no_grad()
def predict_split(model, data: CellData, split: dict, batch: int = 8192) -> torch.Tensor:
  model.eval()
  out = []
  for i in range(0, len(split["anchor"]), batch):
    x, _ = data.windows(split, torch.arange(i, min(i + batch, len(split["anchor"])), device=data.frames.device))
    out.append(model(x))
  return torch.cat(out)


def train_cell(cell: Cell, data, cfg: TrainSelectorConfig, out_dir: Path, device="cpu", deadline: float | None = None,
               writer=None, log=print) -> dict:
  """Trains one cell (resuming its checkpoint if there is one); returns its result (status "done" or
  "stopped" when the deadline came first)."""
  out_dir.mkdir(parents=True, exist_ok=True)
  tc = cfg.train
  if (out_dir / "result.json").is_file():
    result = json.loads((out_dir / "result.json").read_text())
    if result.get("status") == "done" and result.get("epochs", 0) >= tc.epochs:
      return result
  cd = CellData(data, cell, cfg, device)
  torch.manual_seed(cfg.seed)
  model = make_predictor(cell.model, cell.n, cd.frames.shape[1], cfg.predictor).to(device)
  model.set_normalization(cd.in_mean, cd.in_std, cd.target_mean, cd.target_std)
  opt = torch.optim.Adam(model.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
  gen = torch.Generator(device="cpu").manual_seed(cfg.seed)
  state = {"epoch": 0, "best_mse": math.inf, "best_epoch": -1, "best_model": copy.deepcopy(model.state_dict()),
           "history": []}
  ckpt_path = out_dir / "checkpoint.pt"
  if ckpt_path.is_file():
    ck = torch.load(ckpt_path, map_location=device, weights_only=True)
    if ck.get("cell") != cell.name:
      raise ValueError(f"{ckpt_path} belongs to cell {ck.get('cell')!r}, not {cell.name!r}")
    model.load_state_dict(ck["model"])
    opt.load_state_dict(ck["optimizer"])
    gen.set_state(ck["generator"])
    torch.set_rng_state(ck["torch_rng"])
    state = ck["state"]
    log(f"[{cell.name}] resumed at epoch {state['epoch']}")
  rank, world = distributed.world()
  distributed.broadcast_module(model)
  if world > 1:  # dropout masks differ between ranks (the checkpoint's torch RNG is rank 0's)
    torch.manual_seed(cfg.seed + 1000 * rank + state["epoch"])
  n_train = len(cd.train["anchor"])
  per_epoch = min(n_train, tc.max_samples_per_epoch) if tc.max_samples_per_epoch else n_train
  per_rank = per_epoch // world  # equal shards: every rank takes the same batches
  if per_rank == 0:
    raise ValueError(f"cell {cell.name}: {per_epoch} training samples per epoch cannot be split over {world} ranks")
  status = "done"
  while state["epoch"] < tc.epochs:
    if deadline is not None and distributed.rank0_flag(time.monotonic() > deadline, device):
      status = "stopped"
      break
    if distributed.any_rank_flag(signal_pending() is not None, device):  # Ctrl-C / SIGTERM (the script's handler)
      status = "stopped"  # the checkpoint of the last epoch is on disk: a --resume continues from it
      break
    model.train()
    perm = torch.randperm(n_train, generator=gen)[:per_epoch].to(device)
    if world > 1:
      perm = perm[rank * per_rank:(rank + 1) * per_rank]  # this rank's shard of the epoch
    total, count = 0.0, 0
    for i in range(0, len(perm), tc.batch_size):
      x, y = cd.windows(cd.train, perm[i:i + tc.batch_size])
      loss = torch.mean((model.normalized_output(x) - (y - model.target_mean) / model.target_std) ** 2)
      if not torch.isfinite(loss):
        raise FloatingPointError(f"[{cell.name}] non-finite training loss at epoch {state['epoch']}")
      opt.zero_grad(set_to_none=True)
      loss.backward()
      distributed.average_gradients(model.parameters())
      opt.step()
      total += float(loss.detach()) * len(y)  # one sync per minibatch: training, not the env step path
      count += len(y)
    if world > 1:
      sums = distributed.all_reduce_sum(torch.tensor([total, float(count)], dtype=torch.float64, device=device))
      total, count = float(sums[0]), int(sums[1])
      if rank != 0:  # rank 0 alone validates, keeps the best epoch and checkpoints
        state["epoch"] += 1
        continue
    pred = predict_split(model, cd, cd.val)
    val_mse = float(torch.mean((pred - cd.val["target"]) ** 2))
    state["epoch"] += 1
    entry = {"epoch": state["epoch"], "train_loss": total / max(count, 1), "val_mse": val_mse}
    state["history"].append(entry)
    if val_mse < state["best_mse"]:
      state.update(best_mse=val_mse, best_epoch=state["epoch"], best_model=copy.deepcopy(model.state_dict()))
    if writer is not None:
      writer.add_scalar(f"{cell.name}/train_loss_normalized", entry["train_loss"], state["epoch"])
      writer.add_scalar(f"{cell.name}/val_mse", val_mse, state["epoch"])
    log(f"[{cell.name}] epoch {state['epoch']}/{tc.epochs} train {entry['train_loss']:.4f} (z-scored) "
        f"val MSE {val_mse:.3e}")
    atomic_save({"cell": cell.name, "model": model.state_dict(), "optimizer": opt.state_dict(),
                 "generator": gen.get_state(), "torch_rng": torch.get_rng_state(), "state": state}, ckpt_path)
  if rank != 0:
    return {"cell": to_dict(cell), "name": cell.name, "status": status, "epochs": state["epoch"], "rank": rank}
  if state["best_epoch"] < 0:  # stopped before the first epoch finished
    result = {"cell": to_dict(cell), "name": cell.name, "status": "stopped", "epochs": 0}
    (out_dir / "result.json").write_text(json.dumps(result, indent=2))
    return result
  model.load_state_dict(state["best_model"])
  pred = predict_split(model, cd, cd.val).cpu().numpy()
  choice = choose_threshold(pred, cd.val_safe, tc.threshold_criterion)
  result = {"cell": to_dict(cell), "name": cell.name, "status": status, "epochs": state["epoch"],
            "best_epoch": state["best_epoch"], "val_mse": state["best_mse"],
            "val_mse_constant": float(np.mean((cd.val["target"].cpu().numpy() - cd.target_mean) ** 2)),
            "train_samples": n_train, "val_samples": int(len(pred)), **choice,
            # what r_hat means: the mean of the next `horizon` rewards (failure_reward after a fall)
            "samples": to_dict(cfg.samples),
            # whose future r_hat predicts: the switch runs that policy iff r_hat > theta (runtime.PolicySelector)
            "driver": data.driver,
            # r_hat at the quantiles 0, 0.01, ..., 1 of the validation steps: candidate thetas in closed loop
            "val_prediction_quantiles": [float(v) for v in np.quantile(pred, np.linspace(0.0, 1.0, 101))]}
  if cell.input == "depth_latent" and data.parkour_sha256:  # a latent means nothing to another student
    result["latent_student_sha256"] = data.parkour_sha256
  save_predictor(out_dir / "predictor.pt", model, cell, cfg.predictor, choice["theta"], result)
  (out_dir / "result.json").write_text(json.dumps(result, indent=2))
  if writer is not None:
    writer.add_scalar(f"{cell.name}/theta", choice["theta"], state["epoch"])
    writer.add_scalar(f"{cell.name}/val_balanced_accuracy", choice["balanced_accuracy"], state["epoch"])
  return result


# ------------------------------------------------------------------------------------------ saved predictors
def save_predictor(path: Path, model, cell: Cell, pcfg: PredictorConfig, theta: float, metrics: dict) -> None:
  atomic_save({"format": PREDICTOR_FORMAT, "version": PREDICTOR_VERSION, "model": cell.model, "history": cell.n,
               "input": cell.input, "feature_dim": model.feature_dim, "predictor_config": to_dict(pcfg),
               "state_dict": model.state_dict(), "theta": float(theta), "metrics": metrics}, path)


HALF_MIN_ELEMENTS = 1024  # tensors at least this large (weight matrices) are the ones stored at half precision


def save_half_precision(src, dst) -> Path:
  """Writes predictor file `src` to `dst` with its weight matrices (tensors of HALF_MIN_ELEMENTS or more) at
  half precision: about half the file. load_predictor loads them back into float32 parameters, so the
  predictor computes in float32 and only those weights are rounded; biases and the normalisation stay
  float32. Records "stored_dtype"."""
  _, _, data = load_predictor(src)
  state = {k: v.half() if v.is_floating_point() and v.numel() >= HALF_MIN_ELEMENTS else v
           for k, v in data["state_dict"].items()}
  atomic_save({**data, "state_dict": state, "stored_dtype": "float16"}, Path(dst))
  return Path(dst)


THETA_CELL_FILE = "result.json"  # a theta-only cell: this file alone, with "theta" and "theta_source"


def is_theta_only_cell(path) -> bool:
  """A cell folder without weights of its own: result.json whose theta_source names the cell that holds them
  (scripts/choose_selector_theta.py writes these: the same predictor, theta chosen for another system)."""
  path = Path(path)
  if not path.is_dir() or (path / "predictor.pt").is_file() or not (path / THETA_CELL_FILE).is_file():
    return False
  return "theta_source" in json.loads((path / THETA_CELL_FILE).read_text())


def is_selector_cell(path) -> bool:
  """A folder `load_predictor` reads: predictor.pt, or a theta-only cell."""
  return (Path(path) / "predictor.pt").is_file() or is_theta_only_cell(path)


def predictor_weights(path) -> Path:
  """The file a selector path's weights come from: the file itself, a cell's predictor.pt, or the predictor.pt
  of the cell a theta-only cell names (relative to the theta-only cell)."""
  path = Path(path)
  if not path.is_dir():
    return path
  if not is_theta_only_cell(path):
    return path / "predictor.pt"
  source = json.loads((path / THETA_CELL_FILE).read_text())["theta_source"]
  return Path(os.path.normpath(path / source["cell"])) / "predictor.pt"


def load_predictor(path, device="cpu"):
  """-> (predictor in eval mode, theta, the saved record). `path`: a predictor file, a cell folder with
  predictor.pt, or a theta-only cell folder (its source's weights, checked by sha256, with its own theta
  and result as "theta" and "metrics"). Raises on a missing or foreign file, or a source changed since."""
  path = Path(path)
  if is_theta_only_cell(path):
    return _load_theta_only_cell(path, device)
  if path.is_dir():
    path = path / "predictor.pt"
  if not path.is_file():
    raise FileNotFoundError(f"selector predictor not found: {path}")
  data = torch.load(path, map_location=device, weights_only=True)
  if not isinstance(data, dict) or data.get("format") != PREDICTOR_FORMAT or data.get("version") != PREDICTOR_VERSION:
    raise ValueError(f"{path} is not a {PREDICTOR_FORMAT} v{PREDICTOR_VERSION} file")
  from parkoursafe.config import from_dict

  pcfg = from_dict(PredictorConfig, data["predictor_config"], str(path))
  model = make_predictor(data["model"], data["history"], data["feature_dim"], pcfg).to(device)
  # weights stored at half precision (save_half_precision) go back into the float32 parameters
  model.load_state_dict(float32_state(data["state_dict"]))
  return model.eval(), float(data["theta"]), data


def _load_theta_only_cell(cell_dir: Path, device):
  from parkoursafe.rl.checkpoint import file_sha256

  result = json.loads((cell_dir / THETA_CELL_FILE).read_text())
  source = result["theta_source"]
  weights = predictor_weights(cell_dir)
  if not weights.is_file():
    raise FileNotFoundError(f"{cell_dir}: its source predictor {weights} (theta_source.cell "
                            f"{source['cell']!r}, relative to the cell) is missing")
  if file_sha256(weights) != source["predictor_sha256"]:
    raise ValueError(f"{cell_dir}: its source predictor {weights} changed since theta was chosen "
                     f"(sha256 {source['predictor_sha256'][:16]}... expected); choose theta again")
  theta = result.get("theta")
  if not isinstance(theta, (int, float)) or not math.isfinite(theta):
    raise ValueError(f"{cell_dir / THETA_CELL_FILE}: theta must be a finite number, got {theta!r}")
  model, _, data = load_predictor(weights, device)
  return model, float(theta), {**data, "theta": float(theta), "metrics": result}


# ------------------------------------------------------------------------------------------ tables
def write_results(results: list[dict], run_dir: Path, meta: dict) -> None:
  """results.json and results.md (Table II layout: one row per cell) beside the cells."""
  (run_dir / "results.json").write_text(json.dumps({"dataset": meta, "cells": results}, indent=2, default=str))
  head = ("| model | n | input | status | epochs | val MSE | const. MSE | theta | bal. acc. | acc. | parkour frac. |"
          " train / val samples |")
  # from a trained cell: a cell stopped by the time budget before training has no criterion
  criterion = next((r["criterion"] for r in results if r.get("criterion")), "-")
  lines = [f"# Selector predictors (validation episodes; theta by {criterion})",
           "", f"Dataset: {meta.get('path', '?')}, {meta.get('episodes', '?')} episodes "
           f"({meta.get('val_episodes', '?')} validation), horizon m = {meta.get('horizon', '?')}.", "", head,
           "|" + "---|" * 12]
  if any(r.get("closed_loop") for r in results):
    lines[2:2] = ["theta*: chosen in closed loop (below); balanced accuracy and the rest are the offline theta's.", ""]
  for r in results:
    c = r["cell"]
    if r.get("epochs", 0) == 0:
      lines.append(f"| {c['model']} | {c['n']} | {c['input']} | {r['status']} | 0 |" + " - |" * 7)
      continue
    lines.append(f"| {c['model']} | {c['n']} | {c['input']} | {r['status']} | {r['epochs']} | {r['val_mse']:.3e} | "
                 f"{r['val_mse_constant']:.3e} | {r['theta']:.4g}{'*' if r.get('closed_loop') else ''} | "
                 f"{r['balanced_accuracy']:.3f} | "
                 f"{r['accuracy']:.3f} | "
                 f"{r['parkour_fraction']:.3f} | {r['train_samples']} / {r['val_samples']} |")
  for r in results:
    loop = r.get("closed_loop")
    if not loop:
      continue
    lines += ["", f"## {r['name']}: theta in closed loop ({loop['suite']}, {loop['episodes']} episodes, gate "
              f"{loop['handover_max_speed']} m/s); offline {r['theta_offline']:.4g}, chosen {r['theta']:.4g}", "",
              "| theta | success [95 % CI] | completion time (s) | parkour share | switches |", "|---|---|---|---|---|"]
    for row in loop["rows"]:
      rate, lo, hi = row["success_rate"]
      t = row["completion_time_s"][0]
      lines.append(f"| {row['theta']:.4g} | {100 * rate:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] | "
                   f"{'-' if math.isnan(t) else f'{t:.2f}'} | {row['parkour_share'][0]:.2f} | {row['switches'][0]:.2f} |")
  (run_dir / "results.md").write_text("\n".join(lines) + "\n")
