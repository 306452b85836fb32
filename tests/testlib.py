"""Helpers shared by the test modules (not collected: the name does not start with test_)."""

from __future__ import annotations

import importlib
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]


def load_script(stem: str, module_name: str | None = None):
  """The program behind scripts/<stem>.py: the package module parkoursafe.cli.<stem> (`module_name` is
  accepted for the callers written when scripts were loaded from their files)."""
  return importlib.import_module(f"parkoursafe.cli.{stem}")


def assert_identical(a, b, path="state"):
  """Nested dicts / lists / tensors equal bit for bit (tensors: same dtype too), naming the first difference."""
  if isinstance(a, torch.Tensor):
    assert isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b), f"{path} differs"
  elif isinstance(a, dict):
    assert a.keys() == b.keys(), f"{path}: keys differ"
    for k in a:
      assert_identical(a[k], b[k], f"{path}.{k}")
  elif isinstance(a, (list, tuple)):
    assert len(a) == len(b), f"{path}: lengths differ"
    for i, (x, y) in enumerate(zip(a, b)):
      assert_identical(x, y, f"{path}[{i}]")
  else:
    assert a == b, f"{path}: {a!r} != {b!r}"


def eval_config_dict() -> dict:
  """configs/eval/default.yaml as a mapping, with the paper's switching rules (no hand-over gate, the trained
  theta), the avoid policy on the privileged ray fan and animated-PNG videos of every suite: the evaluation env the tests
  shorten and fill with their own checkpoints."""
  import yaml

  cfg = yaml.safe_load((ROOT / "configs" / "eval" / "default.yaml").read_text())
  cfg.update(avoid_rays="privileged", handover_max_speed=None, selector_theta=None)
  cfg["videos"].update(format="apng", suites=[])
  return cfg


def short_eval_config(tmp_path: Path) -> Path:
  """The teacher and the avoid policy on the default evaluation env, 0.6 s episodes (a CPU test), gate 1.2 m/s:
  eval.yaml in tmp_path."""
  import yaml

  cfg = eval_config_dict()
  cfg["checkpoints"].update(parkour="assets/policies/parkour_teacher_clip48_cpu/policy.pt",
                            avoid="assets/policies/avoid/policy.pt")
  cfg["env"]["task"].update(episode_length_s=0.6, stall_terminate_s=0.3)
  cfg["handover_max_speed"] = 1.2
  path = tmp_path / "eval.yaml"
  path.write_text(yaml.safe_dump(cfg))
  return path
