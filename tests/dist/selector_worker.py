"""One rank of a torchrun job (tests/test_distributed_more.py): `train_selector.py ARGS`, then the final
parameters of the predictor this rank trained -> OUT/rank<r>.pt (rank 0's checkpoint.pt holds the same
last-epoch parameters)."""

import importlib.util
import os
import sys
from pathlib import Path

import torch

import parkoursafe.selector.train as selector_train

ROOT = Path(__file__).resolve().parents[2]
out, argv = Path(sys.argv[1]), sys.argv[2:]
rank = int(os.environ["RANK"])
models = []
make_predictor = selector_train.make_predictor


def make_and_keep(*args, **kwargs):
  models.append(make_predictor(*args, **kwargs))
  return models[-1]


selector_train.make_predictor = make_and_keep
spec = importlib.util.spec_from_file_location("train_selector", ROOT / "scripts" / "train_selector.py")
mod = importlib.util.module_from_spec(spec)
sys.modules[spec.name] = mod  # dataclasses look their module up
spec.loader.exec_module(mod)
mod.main(argv)
torch.save({k: v.clone() for k, v in models[-1].state_dict().items()}, out / f"rank{rank}.pt")
