"""scripts/train_parkour.py --phase teacher end to end on CPU: trains, checkpoints, exports, and a
2-iteration run resumed for 1 more equals a straight 3-iteration run bit for bit; the exported
policy drives evaluate_teacher."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
import torch
import yaml

import testlib
from testlib import assert_identical

ROOT = Path(__file__).resolve().parents[1]


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def load_script():
  return testlib.load_script("train_parkour")


@pytest.fixture(scope="module")
def small_config(tmp_path_factory, sim_backend):
  cfg = yaml.safe_load((ROOT / "configs" / "train_parkour_teacher.yaml").read_text())
  env = cfg["env"]
  env["num_envs"] = 4
  env["terrain"].update(kinds=["flat", "hurdles", "gaps"], num_levels=2, num_variants=1)
  env["terrain"]["terrain"]["max_boxes"] = 6  # EP's 6 hurdles
  env["task"]["episode_length_s"] = 0.5  # episodes end inside the run: resets and curriculum moves happen
  # (EP's random initial episode lengths reset worlds before the first checkpoint: the resume crosses resets)
  env.setdefault("sim", {})["backend"] = sim_backend
  tr = cfg["train"]
  tr.update(num_steps_per_env=8, save_interval=1, print_progress=False)
  tr["actor"].update(hidden_dims=[32, 32], scan_encoder_dims=[16, 8])
  tr["critic"]["hidden_dims"] = [32, 32]
  tr["algorithm"].update(num_learning_epochs=2, num_mini_batches=2)
  # lambda ramps within the run and the 2nd rollout acts on z_hist, so the resume crosses both
  tr["algorithm"]["roa_cfg"].update(regularization={"start_value": 0.0, "end_value": 0.1, "start_iteration": 1,
                                                    "ramp_iterations": 2},
                                    history_rollout_interval=2, adaptation_interval=2, adaptation_epochs=1,
                                    adaptation_mini_batches=2)
  path = tmp_path_factory.mktemp("cfg") / "train_parkour_small.yaml"
  path.write_text(yaml.safe_dump(cfg))
  return path


def run(mod, *args):
  return mod.main([*map(str, args)])




def test_teacher_trains_checkpoints_and_resumes_exactly(small_config, tmp_path):
  mod = load_script()
  common = ["--phase", "teacher", "--config", small_config, "--device", "cpu", "--run-root", tmp_path]
  straight = run(mod, *common, "--name", "straight", "--iterations", 3)
  assert straight["total_iterations"] == 3 and straight["phase"] == "teacher"
  run_dir = Path(straight["run_dir"])
  assert (run_dir / "model_3.pt").exists() and (run_dir / "exported" / "policy.pt").exists()
  assert list(run_dir.glob("events.out.tfevents.*")), "no TensorBoard log"

  half = run(mod, *common, "--name", "chained", "--iterations", 2)
  assert half["total_iterations"] == 2
  resumed = run(mod, *common, "--resume", half["run_dir"], "--iterations", 3)
  assert resumed["iterations_done"] == 1 and resumed["total_iterations"] == 3

  a = torch.load(run_dir / "model_3.pt", weights_only=True)
  b = torch.load(Path(half["run_dir"]) / "model_3.pt", weights_only=True)
  assert a["format"] == "parkoursafe.roa_ppo" and a["roa_state"] == {"num_updates": 3}
  assert any(k.startswith("history_encoder.") for k in a["actor_state_dict"])
  for key in ("actor_state_dict", "critic_state_dict", "optimizer_state_dict", "history_optimizer_state_dict",
              "roa_state", "env_state", "rng_state", "iter"):
    assert_identical(a[key], b[key], key)

  # the exported (history-latent) policy takes the actor groups concatenated: 53 + 132 + 29 + 530
  policy = torch.jit.load(str(run_dir / "exported" / "policy.pt"))
  assert policy(torch.zeros(2, 53 + 132 + 29 + 530)).shape == (2, 12)

  # --eval-only: the exported policy through evaluate_teacher, per terrain kind and level
  res = run(mod, "--config", small_config, "--device", "cpu", "--resume", run_dir, "--eval-only", "--eval-episodes", 4)
  assert res["complete"] and res["episodes"] == 4 and res["num_envs"] == 4
  assert sum(s["episodes"] for kind in res["by_terrain"].values() for s in kind.values()) == 4
  assert (run_dir / "eval.json").exists() and "| all | all | 4 |" in (run_dir / "eval.md").read_text()
  # --teacher-latent priv: the rebuilt actor on the privileged latent, same worlds, its own files
  history_eval = (run_dir / "eval.json").read_text()
  priv = run(mod, "--config", small_config, "--device", "cpu", "--resume", run_dir, "--eval-only", "--eval-episodes", 4,
             "--teacher-latent", "priv")
  assert priv["latent"] == "priv" and res["latent"] == "history" and priv["episodes"] == 4
  assert json.loads((run_dir / "eval_priv.json").read_text())["latent"] == "priv"
  assert "priv latent" in (run_dir / "eval_priv.md").read_text()
  assert (run_dir / "eval.json").read_text() == history_eval
  # --eval-start-speed: the same worlds taken over in motion, its own files; out of range fails by name
  fast = run(mod, "--config", small_config, "--device", "cpu", "--resume", run_dir, "--eval-only", "--eval-episodes", 4,
             "--eval-start-speed", 3)
  assert fast["start_speed"] == 3 and res["start_speed"] == 0 and fast["episodes"] == 4
  assert "starting at 3 m/s" in (run_dir / "eval_start3.md").read_text()
  assert (run_dir / "eval.json").read_text() == history_eval
  with pytest.raises(ValueError, match="start_speed_range"):
    run(mod, "--config", small_config, "--device", "cpu", "--resume", run_dir, "--eval-only", "--eval-episodes", 4,
        "--eval-start-speed", 9)


def test_bad_resume_fails_loudly(small_config, tmp_path):
  mod = load_script()
  with pytest.raises(FileNotFoundError):
    run(mod, "--config", small_config, "--device", "cpu", "--resume", tmp_path / "nope")
  bad = tmp_path / "bad"
  bad.mkdir()
  (bad / "model_3.pt").write_bytes(b"not a checkpoint")
  with pytest.raises(Exception, match="(?i)checkpoint"):
    run(mod, "--config", small_config, "--device", "cpu", "--resume", bad, "--iterations", 4)


def test_action_bound_must_match_the_env_clip(small_config, tmp_path):
  mod = load_script()
  cfg = yaml.safe_load(Path(small_config).read_text())
  assert cfg["train"]["actor"]["action_bound"] == cfg["env"]["parkour"]["clip_actions"]
  assert cfg["train"]["actor"]["action_bound_coef"] > 0
  cfg["env"]["parkour"]["clip_actions"] = 2.0
  bad = tmp_path / "bad.yaml"
  bad.write_text(yaml.safe_dump(cfg))
  with pytest.raises(ValueError, match=r"bad.yaml: train.actor.action_bound = 4.8 must equal env.parkour.clip_actions = 2.0"):
    run(mod, "--phase", "teacher", "--config", bad, "--device", "cpu", "--run-root", tmp_path, "--iterations", 1)


def _fake_obs(run_dir: Path, n: int = 5):
  from tensordict import TensorDict

  shapes = torch.load(run_dir / "model_1.pt", weights_only=True)["config"]["obs_shapes"]
  g = torch.Generator().manual_seed(0)
  return TensorDict({k: torch.randn(n, *s, generator=g) for k, s in shapes.items()}, batch_size=[n])


def test_teacher_export_rebuilds_the_actor_and_warm_starts_a_run(small_config, tmp_path):
  """The shipped export (policy.pt + config.yaml) stands in for the 42 MB checkpoint: the student's
  teacher rebuilt from it acts exactly as the checkpoint's, and --init-from copies its actor into a new
  run whose first updates (warm_start_critic_iterations) change the critic alone."""
  from parkoursafe.rl.checkpoint import CheckpointError
  from parkoursafe.rl.runners.distill import load_teacher
  from parkoursafe.rl.export.teacher_export import is_torchscript_file, load_actor_from_export

  mod = load_script()
  common = ["--phase", "teacher", "--device", "cpu", "--run-root", tmp_path]
  src = Path(run(mod, *common, "--config", small_config, "--name", "src", "--iterations", 1)["run_dir"])
  export = src / "exported" / "policy.pt"
  assert is_torchscript_file(export) and not is_torchscript_file(src / "model_1.pt")
  obs = _fake_obs(src)
  from_ckpt, info_ckpt = load_teacher(src / "model_1.pt", obs, "cpu")
  from_export, info_export = load_teacher(export, obs, "cpu")
  assert info_export["sha256"] != info_ckpt["sha256"] and info_export["config"].endswith("config.yaml")
  clip = yaml.safe_load(Path(small_config).read_text())["env"]["parkour"]["clip_actions"]
  assert info_export["action_clip"] == info_ckpt["action_clip"] == clip  # from the run folder's config.yaml
  state_c, state_e = from_ckpt.state_dict(), from_export.state_dict()
  for k in state_c:
    if not k.startswith("distribution."):  # the export holds no action std
      assert torch.equal(state_c[k], state_e[k]), k
  for latent in ("history", "priv"):
    assert torch.equal(from_ckpt.act_inference(obs, latent=latent), from_export.act_inference(obs, latent=latent))
  jit = torch.jit.load(str(export))
  assert torch.allclose(jit(torch.cat([obs[g] for g in from_export.obs_groups], 1)), from_export.act_inference(obs))
  assert load_teacher(src / "exported", obs, "cpu")[1]["path"] == str(export)  # the folder holding it

  # an actor of another architecture, or an export without its config, is refused by name
  cfg = yaml.safe_load(Path(small_config).read_text())
  wide = torch.load(src / "model_1.pt", weights_only=True)["config"]["train_cfg"]
  from parkoursafe.rl.algorithms.roa import ROAActor

  other = ROAActor(obs, wide["obs_groups"], "actor", 12, hidden_dims=[16, 16], scan_encoder_dims=[16, 8])
  before = {k: v.clone() for k, v in other.state_dict().items()}
  with pytest.raises(CheckpointError, match=r"shape mismatches \['mlp.0.weight"):
    load_actor_from_export(other, export)
  assert all(torch.equal(before[k], v) for k, v in other.state_dict().items()), "a refused load changed the actor"
  lone = tmp_path / "lone"
  lone.mkdir()
  (lone / "policy.pt").write_bytes(export.read_bytes())
  with pytest.raises(FileNotFoundError, match="config.yaml"):
    load_teacher(lone, obs, "cpu")

  # --init-from: 2 critic-only iterations, then 1 normal one
  cfg["warm_start_critic_iterations"] = 2
  warm_cfg = tmp_path / "warm.yaml"
  warm_cfg.write_text(yaml.safe_dump(cfg))
  res = run(mod, *common, "--config", warm_cfg, "--name", "warm", "--init-from", src / "exported", "--iterations", 3)
  assert res["warm_start"]["critic_iterations"] == 2 and res["total_iterations"] == 3
  warm_dir = Path(res["run_dir"])
  assert (warm_dir / "warm_start.json").exists()
  a1, a2, a3 = (torch.load(warm_dir / f"model_{k}.pt", weights_only=True) for k in (1, 2, 3))
  for k, v in state_e.items():
    # ROA's adaptation step trains the history encoder, EP's estimator step the velocity estimator
    if not k.startswith(("distribution.", "history_encoder.", "estimator.")):
      assert torch.equal(a2["actor_state_dict"][k], v), f"{k} moved during the critic-only updates"
  assert not torch.equal(a1["critic_state_dict"]["mlp.0.weight"], a2["critic_state_dict"]["mlp.0.weight"])
  assert not torch.equal(a2["actor_state_dict"]["mlp.0.weight"], a3["actor_state_dict"]["mlp.0.weight"])
  lr = cfg["train"]["algorithm"]["learning_rate"]
  assert a2["optimizer_state_dict"]["param_groups"][0]["lr"] == lr, "the adaptive schedule ran while held"
  with pytest.raises(ValueError, match="--init-from"):
    run(mod, *common, "--config", warm_cfg, "--resume", warm_dir, "--init-from", export, "--iterations", 4)


def test_handover_teacher_config_is_the_teacher_with_start_speeds():
  from parkoursafe.config import load, to_dict

  cls = load_script().TrainParkourTeacherConfig
  base = to_dict(load(cls, ROOT / "configs" / "train_parkour_teacher.yaml"))
  handover = to_dict(load(cls, ROOT / "configs" / "train_parkour_teacher_handover.yaml"))
  assert handover["env"]["parkour"]["start_speed_range"] == [0.0, 3.5]
  assert handover["env"]["parkour"]["start_speed_fraction"] == 0.5
  for key in ("start_speed_range", "start_speed_fraction"):
    del base["env"]["parkour"][key], handover["env"]["parkour"][key]
  assert handover == base


def test_run_folders_record_their_phase_and_refuse_another_before_writing(small_config, tmp_path):
  """--resume of an avoid run as a teacher used to overwrite the avoid run's config_resolved.json before
  failing. Folders record their phase (phase.txt; older ones by their checkpoint's format) and another
  phase's folder is refused with nothing written; a missing --teacher says so."""
  mod = load_script()
  avoid = tmp_path / "avoid_run"
  avoid.mkdir()
  (avoid / "phase.txt").write_text("avoid\n")
  (avoid / "config_resolved.json").write_text('{"env": {}}')
  (avoid / "config.yaml").write_text("env: {}\n")
  legacy = tmp_path / "legacy_avoid_run"  # no phase.txt: its checkpoint's format tells
  legacy.mkdir()
  torch.save({"format": "parkoursafe.ppo_lagrangian"}, legacy / "model_7.pt")
  for folder in (avoid, legacy):
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    with pytest.raises(ValueError, match=rf"{folder} holds a run of phase 'avoid', this run is phase 'teacher'"):
      run(mod, "--phase", "teacher", "--config", small_config, "--device", "cpu", "--resume", folder)
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
  with pytest.raises(FileNotFoundError, match=r"--teacher .*no_teacher: not found"):
    run(mod, "--phase", "student", "--device", "cpu", "--run-root", tmp_path, "--name", "s",
        "--teacher", tmp_path / "no_teacher")
  assert not (tmp_path / "s").exists()


FAST_KEYS = ("speed_range", "start_speed_range", "start_speed_fraction")


def _parkour_speeds_removed(cfg: dict) -> dict:
  for key in FAST_KEYS:
    del cfg["env"]["parkour"][key]
  return cfg


def test_fast_teacher_config_is_the_shipped_teacher_with_faster_commands_and_moving_starts():
  """The fast fine-tune changes the shipped teacher's commands and starts; the rest is its recipe, with the
  pre-issue-28 defaults it trained on pinned as the student's config pins them."""
  from parkoursafe.config import load, to_dict

  cls = load_script().TrainParkourTeacherConfig
  shipped = to_dict(load(cls, ROOT / "assets" / "policies" / "parkour_teacher_clip48_cpu" / "config.yaml"))
  fast = to_dict(load(cls, ROOT / "configs" / "train_parkour_teacher_fast.yaml"))
  assert fast["env"]["parkour"]["speed_range"] == [0.8, 2.0]
  assert fast["env"]["parkour"]["start_speed_range"] == [0.0, 3.5]
  assert fast["env"]["parkour"]["start_speed_fraction"] == 0.33
  student = to_dict(load(load_script().TrainParkourStudentConfig, ROOT / "configs" / "train_parkour_student.yaml"))
  for section, key in [("parkour", "joint_reset_noise"), ("parkour", "random_initial_episode_length"),
                       ("curriculum", "rule"), ("reward", "feet_edge_source"), ("reward", "lin_vel_z_off_flat"),
                       ("reward", "orientation_off_flat")]:
    assert fast["env"][section][key] == student["env"][section][key] != shipped["env"][section][key], key
    del fast["env"][section][key], shipped["env"][section][key]
  del fast["env"]["num_envs"], shipped["env"]["num_envs"], fast["train"]["save_interval"], shipped["train"]["save_interval"]
  assert _parkour_speeds_removed(fast) == _parkour_speeds_removed(shipped)


@pytest.mark.parametrize("name", ["train_parkour_student_fast.yaml", "train_parkour_student_fast_cpu.yaml"])
def test_fast_student_config_meets_the_fast_teachers_worlds(name):
  """A fast student is its base config's student with the fast teacher's commands and starts, and its worlds
  are the fast teacher's: only the camera, the world count and the student-only waypoint rule differ."""
  from parkoursafe.config import load, to_dict

  mod = load_script()
  fast = to_dict(load(mod.TrainParkourStudentConfig, ROOT / "configs" / name))
  base_name = yaml.safe_load((ROOT / "configs" / name).read_text())["base"]
  base = to_dict(load(mod.TrainParkourStudentConfig, ROOT / "configs" / base_name))
  teacher = to_dict(load(mod.TrainParkourTeacherConfig, ROOT / "configs" / "train_parkour_teacher_fast.yaml"))
  for key in FAST_KEYS:
    assert fast["env"]["parkour"][key] == teacher["env"]["parkour"][key] != base["env"]["parkour"][key], key
  assert _parkour_speeds_removed(copy.deepcopy(fast))["env"] == _parkour_speeds_removed(base)["env"]
  s_env, t_env = fast["env"], teacher["env"]
  for env in (s_env, t_env):
    for key in ("depth", "obs", "num_envs"):
      env.pop(key)
    env["parkour"].pop("waypoint_pass")
    env["terrain"]["terrain"].pop("gaps")  # not among the kinds either trains on
  assert "gaps" not in t_env["terrain"]["kinds"]
  assert s_env == t_env
