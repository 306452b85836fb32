"""Configs: YAML -> typed dataclasses, with errors that name the file and the key."""

import dataclasses

import pytest

from parkoursafe.config import ConfigError, bounded, choice, from_dict, load, to_dict
from parkoursafe.sim.config import SimConfig


def _write(tmp_path, text):
  p = tmp_path / "cfg.yaml"
  p.write_text(text)
  return p


def test_shipped_sim_config_is_the_default():
  assert load(SimConfig, "configs/sim.yaml") == SimConfig()


def test_nested_values_are_typed(tmp_path):
  cfg = load(SimConfig, _write(tmp_path, "pd:\n  kp: 20\nrobot:\n  camera_pos: [0.3, 0, 0.05]\n"))
  assert cfg.pd.kp == 20.0 and isinstance(cfg.pd.kp, float)
  assert cfg.robot.camera_pos == (0.3, 0.0, 0.05)
  assert to_dict(cfg)["pd"]["kp"] == 20.0


@pytest.mark.parametrize(
  "text, key, words",
  [
    ("pd:\n  kpp: 20\n", "pd.kpp", "unknown key"),
    ("physics:\n  decimation: 2.5\n", "physics.decimation", "expected an int"),
    ("physics:\n  native_ccd: 1\n", "physics.native_ccd", "expected a bool"),
    ("pd:\n  kp: fast\n", "pd.kp", "expected a number"),
    ("physics:\n  dt: 1.0\n", "physics.dt", "outside the allowed range"),
    ("physics:\n  integrator: rk4\n", "physics.integrator", "not one of"),
    ("robot:\n  camera_pos: [0.1, 0.2]\n", "robot.camera_pos", "expected 3 items"),
    ("reset: 3\n", "reset", "expected a mapping"),
  ],
)
def test_bad_values_name_file_and_key(tmp_path, text, key, words):
  path = _write(tmp_path, text)
  with pytest.raises(ConfigError) as err:
    load(SimConfig, path)
  msg = str(err.value)
  assert str(path) in msg and f"'{key}'" in msg and words in msg, msg


def test_missing_file_and_bad_yaml(tmp_path):
  with pytest.raises(FileNotFoundError):
    load(SimConfig, tmp_path / "nope.yaml")
  with pytest.raises(ConfigError, match="invalid YAML"):
    load(SimConfig, _write(tmp_path, "pd: [\n"))
  with pytest.raises(ConfigError, match="mapping at the top level"):
    load(SimConfig, _write(tmp_path, "- 1\n- 2\n"))


def test_required_keys_and_cross_field_checks():
  @dataclasses.dataclass(frozen=True)
  class Window:
    lo: float = bounded(0.0, 0.0, None)
    hi: float = bounded(1.0, 0.0, None)
    mode: str = choice("a", ("a", "b"))
    name: str = dataclasses.field(default=None)  # type: ignore[assignment]

    def __post_init__(self):
      if self.hi < self.lo:
        raise ValueError(f"hi ({self.hi}) must be >= lo ({self.lo})")

  @dataclasses.dataclass(frozen=True)
  class Needs:
    size: int

  assert from_dict(Window, {"lo": 0.5}).lo == 0.5
  with pytest.raises(ConfigError, match=r"x\.yaml: key 'Window': hi \(0.1\) must be >= lo"):
    from_dict(Window, {"lo": 0.5, "hi": 0.1}, "x.yaml")
  with pytest.raises(ConfigError, match="'size': required key is missing"):
    from_dict(Needs, {}, "n.yaml")
