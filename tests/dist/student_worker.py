"""One rank of a torchrun job (tests/test_distributed_more.py): `train_parkour.py --phase student ARGS`, and
after every learn() call this rank's student parameters plus a statistic of its own worlds (the GRU state)
-> OUT/rank<r>_it<k>.pt, so the test can check that the ranks hold one student but saw different data."""

import importlib.util
import os
import sys
from pathlib import Path

import torch

import parkoursafe.rl.distill as distill

ROOT = Path(__file__).resolve().parents[2]
out, argv = Path(sys.argv[1]), sys.argv[2:]
rank = int(os.environ["RANK"])
learn = distill.DistillRunner.learn


def learn_and_dump(self, *args, **kwargs):
  summary = learn(self, *args, **kwargs)
  state = {k: v.detach().clone() for k, v in self.actor.state_dict().items()}
  state["__hidden_sum"] = self.hidden.detach().sum()
  torch.save(state, out / f"rank{rank}_it{self.current_learning_iteration}.pt")
  return summary


distill.DistillRunner.learn = learn_and_dump
spec = importlib.util.spec_from_file_location("train_parkour", ROOT / "scripts" / "train_parkour.py")
mod = importlib.util.module_from_spec(spec)
sys.modules[spec.name] = mod  # dataclasses look their module up
spec.loader.exec_module(mod)
mod.main(argv)
