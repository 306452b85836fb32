"""Configs: YAML -> typed dataclasses, with errors that name the file and the key."""

import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest
import yaml

from parkoursafe.config import ConfigError, base_chain, bounded, choice, from_dict, load, load_merged_yaml, to_dict
from parkoursafe.sim.config import SimConfig

REPO = Path(__file__).resolve().parents[1]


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


# ------------------------------------------------------------------------------ base + overrides
@dataclasses.dataclass(frozen=True)
class Inner:
  a: int = bounded(1, 0, 10)
  b: float = 2.0


@dataclasses.dataclass(frozen=True)
class Outer:
  inner: Inner = dataclasses.field(default_factory=Inner)
  tags: tuple[str, ...] = ()
  name: str | None = "x"
  train: dict[str, Any] = dataclasses.field(default_factory=dict)


def _files(tmp_path, **texts):
  """Writes name=text pairs (a '__' in the name is a '/': a subfolder) and returns their paths."""
  paths = {}
  for name, text in texts.items():
    p = tmp_path / (name.replace("__", "/") + ".yaml")
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    paths[name] = p
  return paths


def test_base_merges_mappings_and_replaces_everything_else(tmp_path):
  f = _files(tmp_path,
    base="inner: {a: 3, b: 4.0}\ntags: [p, q]\nname: base\n"
         "train: {algorithm: {lr: 0.1, gamma: 0.9, safety: {limit: 1}}, steps: 24}\n",
    child="base: base.yaml\ninner: {a: 5}\ntags: [r]\nname: null\n"
          "train: {algorithm: {lr: 0.2, safety: {start: 3}}}\n")
  assert load_merged_yaml(f["child"]) == {
    "inner": {"a": 5, "b": 4.0}, "tags": ["r"], "name": None,
    "train": {"algorithm": {"lr": 0.2, "gamma": 0.9, "safety": {"limit": 1, "start": 3}}, "steps": 24}}
  cfg = load(Outer, f["child"])
  assert cfg == Outer(Inner(5, 4.0), ("r",), None, cfg.train) and cfg.train["algorithm"]["gamma"] == 0.9


def test_two_level_chain_resolves_each_base_from_its_own_folder(tmp_path):
  f = _files(tmp_path,
    configs__sub__root="inner: {a: 1, b: 1.0}\ntags: [root]\n",
    configs__mid="base: sub/root.yaml\ninner: {b: 2.0}\nname: mid\n",
    other__top="base: ../configs/mid.yaml\ninner: {a: 7}\n")
  assert to_dict(load(Outer, f["other__top"])) == {
    "inner": {"a": 7, "b": 2.0}, "tags": ["root"], "name": "mid", "train": {}}
  mid = tmp_path / "other" / ".." / "configs" / "mid.yaml"  # as named: relative to the child's folder
  assert base_chain(f["other__top"]) == [mid, mid.parent / "sub" / "root.yaml"]
  absolute = _files(tmp_path, abs=f"base: {f['configs__mid'].resolve()}\n")["abs"]
  assert load(Outer, absolute).name == "mid"


def test_delete_removes_an_inherited_key(tmp_path):
  f = _files(tmp_path, base="train: {lagrangian: {lr: 0.03, init: 0.1}}\n",
             child="base: base.yaml\ntrain:\n  lagrangian:\n    lr: !delete\n    method: pid\n",
             typo="base: base.yaml\ntrain:\n  lagrangian:\n    lrr: !delete\n")
  assert load_merged_yaml(f["child"])["train"] == {"lagrangian": {"init": 0.1, "method": "pid"}}
  with pytest.raises(ConfigError) as err:
    load_merged_yaml(f["typo"])
  assert err.value.source == str(f["typo"]) and err.value.key == "train.lagrangian.lrr"


def test_a_deleted_required_key_is_blamed_on_the_file_that_deleted_it(tmp_path):
  @dataclasses.dataclass(frozen=True)
  class Needs:
    size: int
    extra: int = 0

  f = _files(tmp_path, root="size: 3\n", mid="base: root.yaml\nsize: !delete\n", top="base: mid.yaml\nextra: 1\n")
  with pytest.raises(ConfigError, match="required key is missing") as err:
    load(Needs, f["top"])
  assert (err.value.source, err.value.key) == (f"{f['mid']} (via base of {f['top']})", "size")


def test_base_errors_name_the_child_and_key_base(tmp_path):
  f = _files(tmp_path, missing="base: nope.yaml\n", number="base: 3\n",
             a="base: b.yaml\n", b="base: a.yaml\n", bad_yaml="pd: [\n", uses_bad="base: bad_yaml.yaml\n")
  with pytest.raises(ConfigError, match="base file not found") as err:
    load(Outer, f["missing"])
  assert (err.value.source, err.value.key) == (str(f["missing"]), "base")
  with pytest.raises(ConfigError, match="expected a path string, got 3") as err:
    load(Outer, f["number"])
  assert err.value.key == "base"
  with pytest.raises(ConfigError) as err:
    load(Outer, f["a"])
  assert err.value.key == "base" and f"cycle of bases: {f['a']} -> {f['b']} -> {f['a']}" in str(err.value)
  with pytest.raises(ConfigError, match="invalid YAML") as err:
    load(Outer, f["uses_bad"])
  assert err.value.source == f"{f['bad_yaml']} (via base of {f['uses_bad']})"


def test_errors_name_the_file_that_set_the_key(tmp_path):
  f = _files(tmp_path,
    root="inner: {a: 11}\n",                                    # out of range, set in the base's base
    mid="base: root.yaml\ntags: [ok]\ninner: {b: fast}\n",       # wrong type, set in the base
    top="base: mid.yaml\ninner: {c: 1}\n",                       # unknown key, set in the top file
    fixed="base: mid.yaml\ninner: {a: 2, b: 3.0}\n")             # overrides both bad values
  with pytest.raises(ConfigError) as err:
    load(Outer, f["top"])
  assert (err.value.source, err.value.key) == (str(f["top"]), "inner.c")
  f["top"].write_text("base: mid.yaml\n")
  with pytest.raises(ConfigError, match="expected a number") as err:
    load(Outer, f["top"])
  assert (err.value.source, err.value.key) == (f"{f['mid']} (via base of {f['top']})", "inner.b")
  f["mid"].write_text("base: root.yaml\n")
  with pytest.raises(ConfigError, match="outside the allowed range") as err:
    load(Outer, f["top"])
  assert err.value.source == f"{f['root']} (via base of {f['mid']}, base of {f['top']})"
  assert str(err.value).startswith(f"{f['root']} (via base of {f['mid']}, base of {f['top']}): key 'inner.a'")
  assert load(Outer, f["fixed"]).inner == Inner(2, 3.0)


def test_a_replaced_value_is_blamed_on_the_file_that_replaced_it(tmp_path):
  # the base's list items were fine; the child's replacement list holds the bad item
  f = _files(tmp_path, base="tags: [a, b]\ninner: {a: 1}\n", child="base: base.yaml\ntags: [a, 3]\ninner: 4\n")
  with pytest.raises(ConfigError) as err:
    load(Outer, f["child"])
  assert (err.value.source, err.value.key) == (str(f["child"]), "inner")
  f["child"].write_text("base: base.yaml\ntags: [a, 3]\n")
  with pytest.raises(ConfigError) as err:
    load(Outer, f["child"])
  assert (err.value.source, err.value.key) == (str(f["child"]), "tags[1]")


def test_snapshot_config_writes_the_merged_config_on_its_own(tmp_path):
  from parkoursafe.train_common import snapshot_config

  f = _files(tmp_path, configs__base="inner: {a: 3, b: 4.0}\ntags: [p]\ntrain: {algorithm: {lr: 0.1, gamma: 0.9}}\n",
             configs__child="base: base.yaml\ninner: {a: 5}\ntrain: {algorithm: {lr: 0.2}}\n")
  cfg = load(Outer, f["configs__child"])
  run_dir = tmp_path / "run"
  run_dir.mkdir()
  snapshot_config(run_dir, str(f["configs__child"]), cfg)
  f["configs__base"].unlink()  # the run folder must not need the base any more
  text = (run_dir / "config.yaml").read_text()
  assert text.startswith(f"# {f['configs__child']} with its bases merged in\n"
                         f"# base chain: {f['configs__child']} -> {f['configs__base']}\n")
  assert "base" not in yaml.safe_load(text) and load(Outer, run_dir / "config.yaml") == cfg
  assert load_merged_yaml(run_dir / "config.yaml")["train"] == {"algorithm": {"lr": 0.2, "gamma": 0.9}}
  assert json.loads((run_dir / "config_resolved.json").read_text()) == to_dict(cfg)


def test_every_training_config_loads_into_its_typed_config():
  """Each shipped configs/train_*.yaml resolves (bases included) into its script's dataclass, so a
  typo in a rarely run variant fails here and not an hour into a GPU run."""
  import testlib

  from parkoursafe.rl.models.depth2ray import camera_view
  from parkoursafe.selector.config import TrainSelectorConfig

  avoid, parkour = testlib.load_script("train_avoid"), testlib.load_script("train_parkour")
  kinds = {"train_avoid": avoid.TrainAvoidConfig, "train_parkour_teacher": parkour.TrainParkourTeacherConfig,
           "train_parkour_student": parkour.TrainParkourStudentConfig,
           "train_depth2ray": parkour.TrainDepth2RayConfig, "train_selector": TrainSelectorConfig}
  files = sorted((REPO / "configs").glob("train_*.yaml"))
  assert len(files) >= 17
  for f in files:
    cls = next(c for prefix, c in sorted(kinds.items(), key=lambda kv: -len(kv[0])) if f.stem.startswith(prefix))
    cfg = load(cls, f)
    if cls is parkour.TrainDepth2RayConfig:  # the net's depth range is one of the camera's views
      camera_view(cfg.model, cfg.env.depth, f.name)


def test_running_start_configs_change_only_the_starts_of_their_bases():
  """configs/train_parkour_{teacher,student}_running.yaml: the shipped teacher's and student's commands and
  worlds, with half of the episodes started running forward at 0-3.5 m/s (as the avoid-first switch hands
  the robot over); resolved, each differs from what it claims to vary only in those keys."""
  import testlib

  parkour = testlib.load_script("train_parkour")
  shipped_teacher = load(parkour.TrainParkourTeacherConfig, REPO / "assets/policies/parkour_teacher_clip48_cpu/config.yaml")
  pairs = [(parkour.TrainParkourStudentConfig, "train_parkour_student_running.yaml", "train_parkour_student_gpu.yaml",
            {"start_speed_range", "start_speed_fraction"}),
           (parkour.TrainParkourTeacherConfig, "train_parkour_teacher_running.yaml", "train_parkour_teacher_fast.yaml",
            {"speed_range", "start_speed_fraction"})]
  for cls, name, base, varied in pairs:
    cfg, ref = load(cls, REPO / "configs" / name), load(cls, REPO / "configs" / base)
    p, q = to_dict(cfg.env.parkour), to_dict(ref.env.parkour)
    assert {k for k in p if p[k] != q[k]} <= varied, name
    assert to_dict(dataclasses.replace(cfg.env, parkour=ref.env.parkour)) == to_dict(ref.env), name
    assert tuple(cfg.env.parkour.start_speed_range) == (0.0, 3.5) and cfg.env.parkour.start_speed_fraction == 0.5, name
    assert tuple(cfg.env.parkour.speed_range) == tuple(shipped_teacher.env.parkour.speed_range), name


def test_handover_student_config_adds_only_the_lead_in_to_its_base():
  """configs/train_parkour_student_handover.yaml: the GPU student config plus the avoid policy's lead-in (its
  observation, and the goal heading the evaluation gives it); nothing else of the env or of DAgger moves."""
  import testlib

  parkour = testlib.load_script("train_parkour")
  cls = parkour.TrainParkourStudentConfig
  cfg = load(cls, REPO / "configs" / "train_parkour_student_handover.yaml")
  ref = load(cls, REPO / "configs" / "train_parkour_student_gpu.yaml")
  env = dataclasses.replace(cfg.env, obs=dataclasses.replace(cfg.env.obs, use_rays=ref.env.obs.use_rays),
                            task=dataclasses.replace(cfg.env.task, heading_target_range=ref.env.task.heading_target_range))
  assert to_dict(env) == to_dict(ref.env)
  assert to_dict(dataclasses.replace(cfg.distill, lead_in=ref.distill.lead_in)) == to_dict(ref.distill)
  lead = cfg.distill.lead_in
  assert lead.enabled and not ref.distill.lead_in.enabled and (REPO / lead.avoid_policy).is_file()
  assert lead.kinds == ("obstacle_track",) and lead.kinds[0] in cfg.env.terrain.kinds
  assert cfg.env.obs.use_rays and cfg.env.task.heading_target_range == 0.0


def test_every_config_path_the_docs_and_scripts_name_exists():
  """A configs/*.yaml named in the README, docs/usage.md, results/README.md or scripts/reproduce.sh must
  exist (a renamed config would otherwise fail only on a GPU), and each eval config there must load."""
  import re

  from parkoursafe.eval.config import load_eval_config

  texts = [REPO / "README.md", REPO / "docs" / "usage.md", REPO / "results" / "README.md",
           REPO / "scripts" / "reproduce.sh"]
  named = {m for t in texts for m in re.findall(r"configs/[\w/-][\w/.-]*?\.yaml", t.read_text())}
  assert {"configs/eval/default.yaml", "configs/eval/paper_deployable.yaml"} <= named
  missing = sorted(p for p in named if not (REPO / p).is_file())
  assert not missing, f"named but missing: {missing}"
  for p in sorted(n for n in named if n.startswith("configs/eval/") and "/suites/" not in n):
    load_eval_config(REPO / p)


def _bounded_float_keys(cls, prefix=""):
  """Dotted keys of every float field with a declared range, through nested dataclasses."""
  import typing

  hints = typing.get_type_hints(cls)
  for f in dataclasses.fields(cls):
    tp = hints[f.name]
    if dataclasses.is_dataclass(tp):
      yield from _bounded_float_keys(tp, prefix + f.name + ".")
    elif f.metadata.get("range") is not None and tp in (float, float | None):
      yield prefix + f.name, f.metadata["range"]


@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf"])
def test_nan_and_inf_fail_every_range_check_naming_file_and_key(tmp_path, value):
  """NaN compares false with both bounds: `max_roll: .nan` or `health.max_qvel: .nan` would switch off
  terminations and the explosion check. Every bounded float of the sim and env configs refuses it, and
  inf too where a bound is finite."""
  from parkoursafe.envs.avoid import AvoidEnvConfig
  from parkoursafe.envs.parkour import ParkourEnvConfig

  checked = 0
  for cls in (SimConfig, AvoidEnvConfig, ParkourEnvConfig):
    for key, (lo, hi) in _bounded_float_keys(cls):
      if value != ".nan" and lo is None and hi is None:
        continue
      *parents, leaf = key.split(".")
      text = "".join(f"{'  ' * i}{p}:\n" for i, p in enumerate(parents)) + f"{'  ' * len(parents)}{leaf}: {value}\n"
      path = _write(tmp_path, text)
      with pytest.raises(ConfigError, match="not a finite number") as err:
        load(cls, path)
      assert str(path) in str(err.value) and f"'{key}'" in str(err.value)
      checked += 1
  assert checked > 40
  with pytest.raises(ConfigError, match=r"'health.max_qvel'.*not a finite number"):
    load(SimConfig, _write(tmp_path, "health:\n  max_qvel: .nan\n"))


@pytest.mark.parametrize("path, value, key, words", [
  (("algorithm", "learning_rte"), 1e-3, "train.algorithm.learning_rte", "unknown key for PPOLagrangianAlgorithmConfig"),
  (("num_steps_per_env",), 0, "train.num_steps_per_env", "outside the allowed range"),
  (("num_steps_per_env",), 2.5, "train.num_steps_per_env", "expected an int"),
  (("algorithm", "gamma"), float("nan"), "train.algorithm.gamma", "not a finite number"),
  (("algorithm", "schedule"), "cosine", "train.algorithm.schedule", "not one of"),
  (("algorithm", "safety_cfg", "lagrangian", "cost_limt"), 0.5, "train.algorithm.safety_cfg.lagrangian.cost_limt",
   "unknown key"),
  (("actor", "hidden_dim"), [32], "train.actor.hidden_dim", "unknown key for MLPModelConfig"),
  (("actor", "activation"), "elu2", "train.actor.activation", "not one of"),
  (("actor", "distribution_cfg", "init_sd"), 1.0, "train.actor.distribution_cfg.init_sd", "unknown key"),
  (("critic", "class_name"), "NoSuchModel", "train.critic.class_name", "cannot resolve"),
  (("save_intervall",), 10, "train.save_intervall", "unknown key for TrainConfig"),
  (("export_formats",), ["pt"], "train", "unknown format"),
])
def test_rsl_rl_train_block_errors_name_file_and_key(tmp_path, path, value, key, words):
  """The rsl-rl train: block was an unchecked dict: `learning_rte` or `num_steps_per_env: 0` surfaced
  as raw TypeErrors from inside rsl-rl. It is checked on load against rsl-rl 5.5.1's keys."""
  import testlib

  cls = testlib.load_script("train_avoid").TrainAvoidConfig
  cfg = yaml.safe_load((REPO / "configs" / "train_avoid.yaml").read_text())
  node = cfg["train"]
  for p in path[:-1]:
    node = node.setdefault(p, {})
  node[path[-1]] = value
  child = tmp_path / "child.yaml"  # a base carries the rest: the error names the file that set the key
  (tmp_path / "full.yaml").write_text(yaml.safe_dump(cfg))
  child.write_text("base: full.yaml\n")
  with pytest.raises(ConfigError, match=words) as err:
    load(cls, child)
  assert err.value.key == key and "full.yaml" in err.value.source, str(err.value)


def test_teacher_train_block_is_checked_against_roa_classes(tmp_path):
  import testlib

  cls = testlib.load_script("train_parkour").TrainParkourTeacherConfig
  cfg = yaml.safe_load((REPO / "configs" / "train_parkour_teacher.yaml").read_text())
  cfg["train"]["actor"]["scan_encoder_dimz"] = [8]
  path = _write(tmp_path, yaml.safe_dump(cfg))
  with pytest.raises(ConfigError, match=r"'train.actor.scan_encoder_dimz': unknown key for parkoursafe.rl.algorithms.roa:ROAActor"):
    load(cls, path)
  del cfg["train"]["actor"]["scan_encoder_dimz"]
  cfg["train"]["algorithm"]["roa_cfg"]["adaptation_lr"] = -1.0
  with pytest.raises(ConfigError, match=r"'train.algorithm.roa_cfg.adaptation_lr'.*outside the allowed range"):
    load(cls, _write(tmp_path, yaml.safe_dump(cfg)))
