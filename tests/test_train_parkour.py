"""scripts/train_parkour.py --phase teacher end to end on CPU: trains, checkpoints, exports, and a
2-iteration run resumed for 1 more equals a straight 3-iteration run bit for bit; the exported
policy drives evaluate_teacher."""

from __future__ import annotations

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
def small_config(tmp_path_factory):
  cfg = yaml.safe_load((ROOT / "configs" / "train_parkour_teacher.yaml").read_text())
  env = cfg["env"]
  env["num_envs"] = 4
  env["terrain"].update(kinds=["flat", "hurdles", "gaps"], num_levels=2, num_variants=1)
  env["terrain"]["terrain"]["max_boxes"] = 5
  env["task"]["episode_length_s"] = 0.5  # episodes end inside the run: resets and curriculum moves happen
  tr = cfg["train"]
  tr.update(num_steps_per_env=8, save_interval=1, print_progress=False)
  tr["actor"].update(hidden_dims=[32, 32], scan_encoder_dims=[16, 8])
  tr["critic"]["hidden_dims"] = [32, 32]
  tr["algorithm"].update(num_learning_epochs=2, num_mini_batches=2)
  # lambda ramps within the run and the 2nd rollout acts on z_hist, so the resume crosses both
  tr["algorithm"]["roa_cfg"].update(regularization={"start_value": 0.0, "end_value": 0.1, "start_iteration": 1,
                                                    "ramp_iterations": 2},
                                    history_rollout_interval=2, adaptation_mini_batches=2)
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
  with pytest.raises(ValueError, match=r"bad.yaml: train.actor.action_bound = 1.2 must equal env.parkour.clip_actions = 2.0"):
    run(mod, "--phase", "teacher", "--config", bad, "--device", "cpu", "--run-root", tmp_path, "--iterations", 1)
