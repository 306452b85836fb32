"""One rank of a torchrun job (tests/test_distributed_more.py): `train_parkour.py --phase depth2ray ARGS`, then
the parameters and BatchNorm statistics of the Depth2Ray this rank fitted -> OUT/rank<r>.pt."""

import importlib
import os
import sys
from pathlib import Path

import torch

import parkoursafe.rl.models.depth2ray as depth2ray

out, argv = Path(sys.argv[1]), sys.argv[2:]
rank = int(os.environ["RANK"])
fit = depth2ray.fit_depth2ray


def fit_and_dump(model, *args, **kwargs):
  result = fit(model, *args, **kwargs)
  torch.save({k: v.clone() for k, v in model.state_dict().items()}, out / f"rank{rank}.pt")
  return result


depth2ray.fit_depth2ray = fit_and_dump
mod = importlib.import_module("parkoursafe.cli.train_parkour")  # after the patch above
mod.main(argv)
