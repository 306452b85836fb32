"""PPOLagrangianRunner: exact resume, atomic and validated checkpoints, NaN guard, time limit,
TensorBoard logging, progress line, TorchScript export. Uses the toy env of test_ppo_lagrangian."""

from __future__ import annotations

import contextlib
import io
import os
import re

import pytest
import torch

from test_ppo_lagrangian import PointEnv, make_runner, toy_train_cfg

from parkoursafe.rl import (
  CheckpointError,
  CheckpointNotFoundError,
  NonFiniteError,
  PPOLagrangianRunner,
  find_latest_checkpoint,
)
from parkoursafe.rl.checkpoint import load_checkpoint
from testlib import assert_identical


def _state(runner) -> dict:
  alg = runner.alg
  return {
    "actor": alg._raw_actor.state_dict(),
    "critic": alg.reward_critic.state_dict(),
    "cost_critic": alg.cost_critic.state_dict(),
    "optimizer": alg.optimizer.state_dict()["state"],
    "lr": alg.learning_rate,
    "lagrangian": alg.lagrangian.state_dict(),
    "tracker": alg.cost_tracker.state_dict(),
    "env": runner.env.state_dict(),
    "rng": torch.get_rng_state(),
    "iter": runner.current_learning_iteration,
  }




def test_resume_2_plus_2_equals_4_bit_for_bit(tmp_path):
  straight = make_runner(seed=7, lambda_lr=0.2, cost_limit=0.0)
  straight.learn(4)
  first = make_runner(log_dir=str(tmp_path), seed=7, lambda_lr=0.2, cost_limit=0.0)
  summary = first.learn(2)
  ckpt = tmp_path / "model_2.pt"
  assert summary.checkpoint == ckpt and ckpt.is_file() and summary.total_iterations == 2
  # a fresh process: new env, new runner built from another seed; the checkpoint restores it all
  resumed = make_runner(env=PointEnv(seed=99), seed=12345, lambda_lr=0.2, cost_limit=0.0)
  resumed.load(str(ckpt))
  assert resumed.current_learning_iteration == 2
  resumed.learn(2)
  assert resumed.current_learning_iteration == 4
  assert straight.alg.lagrangian.num_updates == 4 and straight.alg.lagrangian.value > 0.1
  assert_identical(_state(straight), _state(resumed))


def test_checkpoint_contents_and_atomic_write(tmp_path, monkeypatch):
  runner = make_runner(log_dir=str(tmp_path))
  runner.learn(1)
  data = load_checkpoint(tmp_path / "model_1.pt")
  assert data["iter"] == 1 and data["format"] == "parkoursafe.ppo_lagrangian"
  for key in ("actor_state_dict", "critic_state_dict", "cost_critic_state_dict", "optimizer_state_dict"):
    assert data[key]
  assert data["lagrangian_state"]["type"] == "Lagrangian"
  assert data["config"]["safety_cfg"]["lagrangian"]["cost_limit"] == 5.0
  assert data["config"]["train_cfg"]["cost_critic"]["hidden_dims"] == [16]
  assert data["config"]["obs_shapes"] == {"policy": [2]}
  assert set(data["rng_state"]) >= {"torch", "numpy", "python"}
  assert data["env_state"] is not None
  assert not list(tmp_path.glob("*.tmp"))

  # a crash during the write leaves the previous checkpoint untouched and no stray file
  target = tmp_path / "model_1.pt"
  before = target.read_bytes()

  def boom(obj, f, *a, **k):
    f.write(b"partial")
    raise OSError("disk full")

  monkeypatch.setattr(torch, "save", boom)
  with pytest.raises(OSError, match="disk full"):
    runner.save(str(target))
  assert target.read_bytes() == before
  assert not list(tmp_path.glob("*.tmp"))
  assert find_latest_checkpoint(tmp_path) == target


def test_env_state_must_be_plain_data(tmp_path):
  import numpy as np

  class NumpyStateEnv(PointEnv):
    def state_dict(self):
      return {**super().state_dict(), "extra": np.zeros(3)}

  runner = make_runner(env=NumpyStateEnv())
  with pytest.raises(TypeError, match=r"only tensors and plain Python data.*\['extra'\]: ndarray"):
    runner.save(str(tmp_path / "x.pt"))
  assert not list(tmp_path.iterdir())


def test_load_fails_loudly_and_leaves_runner_unchanged(tmp_path):
  src = make_runner(log_dir=str(tmp_path / "run"))
  src.learn(1)
  good = tmp_path / "run" / "model_1.pt"
  runner = make_runner(seed=3)
  before = {k: v.clone() for k, v in runner.alg._raw_actor.state_dict().items()}

  with pytest.raises(CheckpointNotFoundError, match="not found"):
    runner.load(str(tmp_path / "nope.pt"))

  truncated = tmp_path / "truncated.pt"
  truncated.write_bytes(good.read_bytes()[:1000])
  with pytest.raises(CheckpointError, match="corrupt, truncated"):
    runner.load(str(truncated))
  garbage = tmp_path / "garbage.pt"
  garbage.write_bytes(os.urandom(4096))
  with pytest.raises(CheckpointError, match="corrupt, truncated"):
    runner.load(str(garbage))

  foreign = tmp_path / "rsl_rl.pt"
  torch.save({"actor_state_dict": {}, "critic_state_dict": {}, "iter": 3}, foreign)
  with pytest.raises(CheckpointError, match="not a parkoursafe.ppo_lagrangian checkpoint"):
    runner.load(str(foreign))

  # a checkpoint of a runner whose cost critic has other hidden sizes
  cfg = toy_train_cfg()
  cfg["cost_critic"]["hidden_dims"] = [8, 8]
  with contextlib.redirect_stdout(io.StringIO()):
    wide = PPOLagrangianRunner(PointEnv(), cfg, log_dir=str(tmp_path / "wide"))
  wide.learn(1)
  with pytest.raises(CheckpointError, match=r"does not fit this runner .*size mismatch"):
    runner.load(str(tmp_path / "wide" / "model_1.pt"))
  after = runner.alg._raw_actor.state_dict()
  assert all(torch.equal(before[k], after[k]) for k in before)  # rolled back: actor untouched
  assert runner.current_learning_iteration == 0

  runner.load(str(good))  # and a good checkpoint still loads
  assert runner.current_learning_iteration == 1


def test_nan_from_env_raises_with_iteration():
  runner = make_runner(env=PointEnv(nan_at_step=25))  # 20 steps per iteration: step 25 is in iteration 2
  with pytest.raises(NonFiniteError, match=r"iteration 2: .*NaN/Inf .*rollout step 4") as info:
    runner.learn(5)
  assert info.value.iteration == 2
  assert runner.current_learning_iteration == 1


def test_nan_in_losses_or_parameters_raises_with_iteration(monkeypatch):
  runner = make_runner()
  runner.learn(1)
  original = runner.alg.update

  def nan_loss():
    losses = original()
    losses["cost_value"] = float("nan")
    return losses

  monkeypatch.setattr(runner.alg, "update", nan_loss)
  with pytest.raises(NonFiniteError, match=r"iteration 2: non-finite loss\(es\) \['cost_value'\]"):
    runner.learn(3)

  runner = make_runner()
  original = runner.alg.update

  def nan_param():
    losses = original()
    with torch.no_grad():
      next(runner.alg.cost_critic.parameters())[0, 0] = float("nan")
    return losses

  monkeypatch.setattr(runner.alg, "update", nan_param)
  with pytest.raises(NonFiniteError, match=r"iteration 1: non-finite parameters in the cost_critic"):
    runner.learn(3)


def test_time_limit_stops_after_a_whole_iteration(tmp_path, capsys):
  runner = make_runner(log_dir=str(tmp_path))
  summary = runner.learn(100_000, max_minutes=0.01)  # 0.6 s
  assert summary.stopped_by_time_limit
  assert 1 <= summary.iterations_done < 100_000
  assert summary.elapsed_s < 30
  ckpt = find_latest_checkpoint(tmp_path)
  assert ckpt == summary.checkpoint
  assert load_checkpoint(ckpt)["iter"] == summary.total_iterations == runner.current_learning_iteration
  assert "Time limit" in capsys.readouterr().out


def test_progress_line_tensorboard_and_export(tmp_path, capsys):
  runner = make_runner(log_dir=str(tmp_path))
  runner.cfg["export_formats"] = ["jit", "onnx"]
  runner.logger.print_progress = True
  summary = runner.learn(2)
  out = capsys.readouterr().out
  lines = [l for l in out.splitlines() if l.startswith("[")]
  assert len(lines) == 2
  pattern = r"\[1/2\] [\d,]+ steps/s \| reward -?[\d.]+ \| J_c [\d.]+ \(limit 5\) \| lambda [\d.]+ .*ETA"
  assert re.match(pattern, lines[0])

  from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

  acc = EventAccumulator(str(tmp_path))
  acc.Reload()
  tags = set(acc.Tags()["scalars"])
  for tag in (
    "Safety/lambda",
    "Safety/episode_cost",
    "Safety/cost_limit",
    "Safety/mean_cost_return",
    "Loss/cost_value",
    "Loss/value",
    "Loss/surrogate",
    "Train/mean_reward",
    "Perf/total_fps",
    "/toy/x",
  ):
    assert tag in tags, tag
  assert [e.step for e in acc.Scalars("Safety/lambda")] == [1, 2]

  policy = torch.jit.load(str(summary.exported_policy))
  obs = runner.env.get_observations()
  with torch.inference_mode():
    expected = runner.alg.actor(obs)
    got = policy(obs["policy"])
  assert torch.allclose(expected, got, atol=1e-6)
  assert summary.exported["onnx"].is_file() and summary.exported["onnx"].stat().st_size > 0
  assert not list((tmp_path / "exported").glob("*.tmp"))


def test_file_sha256_matches_hashlib_across_blocks(tmp_path):
  import hashlib

  from parkoursafe.rl.checkpoint import file_sha256

  data = bytes(range(256)) * 5000  # 1.2 MiB: more than one 1 MiB block
  (tmp_path / "f.bin").write_bytes(data)
  assert file_sha256(tmp_path / "f.bin") == hashlib.sha256(data).hexdigest()


def test_time_limit_ignores_a_slow_first_iteration(tmp_path, monkeypatch):
  """A first iteration that pays the compiles must not stop the run when the rest would fit. The
  runner's clock is a virtual one that only the updates advance (60 s for the first, 1 s for the
  others), so a loaded machine cannot change the outcome."""
  import time as time_mod

  from parkoursafe.rl.runners import runner as runner_module

  class VirtualClock:
    t = 0.0

    def monotonic(self):
      return self.t

    def __getattr__(self, name):  # everything else of the time module
      return getattr(time_mod, name)

  clock = VirtualClock()
  runner = make_runner()
  original = runner.alg.update
  calls = {"n": 0}

  def slow_first_update():
    calls["n"] += 1
    clock.t += 60.0 if calls["n"] == 1 else 1.0
    return original()

  monkeypatch.setattr(runner.alg, "update", slow_first_update)
  monkeypatch.setattr(runner_module, "time", clock)
  summary = runner.learn(100_000, max_minutes=70.0 / 60)  # 70 s: the first iteration and ~10 more
  assert summary.stopped_by_time_limit
  # judged by the first iteration (60 s) it would stop after it; by the typical one (1 s), at 70 s
  assert summary.iterations_done == 11, summary
  assert summary.elapsed_s == 70.0


def test_stop_on_signal_sets_a_flag_and_a_second_signal_interrupts():
  """The training loops' handler (rl/runners/stop.py): the first SIGTERM only sets a flag the loop checks between
  iterations; a second one stops at once; leaving the block restores the previous handler."""
  import os
  import signal

  from parkoursafe.rl.runners.stop import StopOnSignal, exit_status, signal_pending

  before = signal.getsignal(signal.SIGTERM)
  with StopOnSignal() as stop:
    assert stop.requested is None and signal_pending() is None
    os.kill(os.getpid(), signal.SIGTERM)
    assert stop.requested == signal.SIGTERM and signal_pending() == "SIGTERM"
    with pytest.raises(KeyboardInterrupt):
      os.kill(os.getpid(), signal.SIGTERM)
  assert signal.getsignal(signal.SIGTERM) is before and signal_pending() is None
  assert exit_status(signal.SIGTERM) == 143 and exit_status(None) == 0
