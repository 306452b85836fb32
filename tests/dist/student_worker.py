"""One rank of a torchrun job (tests/test_distributed_more.py): `train_parkour.py --phase student ARGS`, and
after every learn() call this rank's student parameters plus a statistic of its own worlds (the GRU state)
-> OUT/rank<r>_it<k>.pt, so the test can check that the ranks hold one student but saw different data."""

import importlib
import os
import sys
from pathlib import Path

import torch

import parkoursafe.rl.runners.distill as distill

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
mod = importlib.import_module("parkoursafe.cli.train_parkour")  # after the patch above
mod.main(argv)
