"""parkoursafe.rl's sub-packages: the public names of parkoursafe.rl, and the flat layout's module paths
(which configs and checkpoints name in class_name) importing as their new homes."""

from __future__ import annotations

import importlib
from pathlib import Path

import parkoursafe.rl as rl

RL = Path(rl.__file__).parent


def test_the_public_names_import_from_parkoursafe_rl():
  for name in rl.__all__:
    assert getattr(rl, name) is not None, name


def test_each_moved_module_is_where_moved_says():
  for name, sub in rl.MOVED.items():
    assert (RL / sub / f"{name}.py").is_file(), (name, sub)
  flat = sorted(p.stem for p in RL.glob("*.py"))
  assert flat == ["__init__", "checkpoint", "train_config"], flat


def test_the_flat_module_paths_are_aliases_of_the_new_ones():
  from rsl_rl.utils import resolve_callable

  for name, sub in rl.MOVED.items():
    assert importlib.import_module(f"parkoursafe.rl.{name}") is importlib.import_module(f"parkoursafe.rl.{sub}.{name}")
  from parkoursafe.rl.algorithms.roa import ROAActor, ROAPPO

  # the shipped teacher's config.yaml names its classes by the flat paths
  assert resolve_callable("parkoursafe.rl.roa:ROAActor") is ROAActor
  assert resolve_callable("parkoursafe.rl.roa:ROAPPO") is ROAPPO
  assert resolve_callable("parkoursafe.rl.algorithms.roa:ROAPPO") is ROAPPO


def test_a_config_naming_the_flat_paths_is_checked_as_the_new_ones():
  from parkoursafe.rl.train_config import current_class_name

  assert current_class_name("parkoursafe.rl.roa:ROAPPO") == "parkoursafe.rl.algorithms.roa:ROAPPO"
  assert current_class_name("parkoursafe.rl.ppo_lagrangian:PPOLagrangian") == \
      "parkoursafe.rl.algorithms.ppo_lagrangian:PPOLagrangian"
  assert current_class_name("PPO") == "PPO"
  assert current_class_name("parkoursafe.rl.algorithms.roa:ROAPPO") == "parkoursafe.rl.algorithms.roa:ROAPPO"
