"""Evaluation inputs and outputs fail early and cleanly: --out is checked writable before any rollout,
the outputs are written atomically as a set, a policy of the wrong size is refused at load naming its
file, and an infinite action is refused instead of clamped."""

from __future__ import annotations

import errno
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

import testlib

ROOT = Path(__file__).resolve().parents[1]
AVOID = ROOT / "assets" / "policies" / "avoid" / "policy.pt"


def test_out_folder_is_checked_writable_before_any_rollout(tmp_path, monkeypatch):
  from parkoursafe.eval import navigation

  blocker = tmp_path / "a_file"
  blocker.write_text("")
  monkeypatch.setattr(navigation, "evaluate_suite", lambda *a, **k: pytest.fail("rollouts ran before the check"))
  mod = testlib.load_script("evaluate", "evaluate_script")
  with pytest.raises(OSError, match=r"--out .*a_file/out is not writable"):
    mod.main(["--device", "cpu", "--episodes", "1", "--out", str(blocker / "out"), "--no-videos"])
  with pytest.raises(SystemExit):
    mod.main(["--device", "cpu", "--episodes", "0", "--out", str(tmp_path / "x")])


def test_outputs_are_written_as_a_set_or_not_at_all(tmp_path, monkeypatch):
  """A full disk while writing evaluation.json used to leave a new table1.md beside an old (or no) JSON."""
  import dataclasses

  from parkoursafe.eval import report
  from parkoursafe.eval.config import load_eval_config

  cfg = load_eval_config(ROOT / "configs" / "eval" / "default.yaml")
  cfg = dataclasses.replace(cfg, videos=dataclasses.replace(cfg.videos, enabled=False))
  monkeypatch.setattr(report, "bar_chart", lambda results, methods, path: Path(path).write_bytes(b"png"))  # no rows
  out = tmp_path / "out"
  first = report.write_outputs(cfg, [], [], "cpu", 1, out)
  before = {p.name: p.read_bytes() for p in out.iterdir()}
  assert {"table1.md", "evaluation.json"} <= set(before)

  def full_disk(*a, **k):
    raise OSError(errno.ENOSPC, "No space left on device")

  monkeypatch.setattr(report, "json_record", full_disk)
  with pytest.raises(OSError, match="No space left"):
    report.write_outputs(cfg, [], [], "cpu", 1, out, pending=("mixed",))
  assert {p.name: p.read_bytes() for p in out.iterdir()} == before, "a failed write changed or left files"
  assert first["table1"].read_bytes() == before["table1.md"]


def test_apng_is_written_atomically(tmp_path, monkeypatch):
  import os

  import numpy as np

  from parkoursafe.eval import video

  path = tmp_path / "v.png"
  video.write_apng(path, [np.zeros((4, 4, 3), np.uint8)] * 2, 10)
  good = path.read_bytes()
  monkeypatch.setattr(os, "fsync", lambda fd: (_ for _ in ()).throw(OSError(errno.ENOSPC, "No space left")))
  with pytest.raises(OSError):
    video.write_apng(path, [np.ones((4, 4, 3), np.uint8)] * 3, 10)
  assert path.read_bytes() == good and sorted(p.name for p in tmp_path.iterdir()) == ["v.png"]


def test_policies_of_the_wrong_size_are_refused_at_load_naming_the_file():
  from parkoursafe.rl.models.policies import AvoidPolicy

  policy = AvoidPolicy(AVOID)
  n_obs = next(p for p in policy.module.parameters()).shape[1]
  policy.check_fits(TensorDict({"avoid": torch.zeros(3, n_obs)}, batch_size=[3]), 12)
  with pytest.raises(ValueError, match=rf"avoid policy {AVOID} does not take this env's input \({n_obs + 3} observation"):
    policy.check_fits(TensorDict({"avoid": torch.zeros(3, n_obs + 3)}, batch_size=[3]), 12)
  with pytest.raises(ValueError, match=r"outputs shape \(1, 12\), the env takes 10 actions"):
    policy.check_fits(TensorDict({"avoid": torch.zeros(3, n_obs)}, batch_size=[3]), 10)


def test_an_infinite_parkour_action_is_refused_not_clamped():
  from parkoursafe.rl.models.student import ParkourPolicy

  teacher = lambda x: torch.tensor([[float("inf"), -1e30, 0.5]]).expand(x.shape[0], 3)  # noqa: E731
  policy = ParkourPolicy(teacher=teacher, teacher_groups=["proprio"], clip_actions=4.8)
  a = policy.act(TensorDict({"proprio": torch.zeros(2, 4)}, batch_size=[2]))
  assert torch.isnan(a[:, 0]).all() and (a[:, 1] == -4.8).all() and (a[:, 2] == 0.5).all()
