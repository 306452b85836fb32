"""The TorchScript exports are scripted, never traced: each exporter's file, read back with torch.jit.load,
acts like the eager module at any batch size (a trace bakes in what it saw), and no torch.jit.trace is left
in the package. The shipped exports (made by earlier, traced exporters) still load and act."""

from __future__ import annotations

import inspect
import re
import types

import pytest
import torch

from parkoursafe.rl.models.student import StudentActor, StudentConfig, export_student
from parkoursafe.rl.runners.parkour_runner import ROARunner
from test_ppo_lagrangian import make_runner
from test_roa import GROUPS, make_alg, make_obs
from testlib import ROOT

pytestmark = pytest.mark.usefixtures("one_torch_thread")

BATCHES = (1, 2, 5, 17)  # 2: the batch the student exporter used to trace with


def test_the_package_traces_nothing():
  pattern = re.compile(r"\bjit\s*\.\s*trace\b|\btrace_module\b")
  hits = [f"{p.relative_to(ROOT)}:{i}" for p in sorted((ROOT / "src" / "parkoursafe").rglob("*.py"))
          for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
  assert not hits, "torch.jit.trace is deprecated (script instead):\n" + "\n".join(hits)


def _small_student() -> StudentActor:
  cfg = StudentConfig(depth_height=16, depth_width=24, conv_channels=(4, 4, 4), latent_dim=8, gru_hidden=16,
                      mlp_dims=(32,))
  torch.manual_seed(0)
  return StudentActor(cfg).eval()


def _random_inputs(module: torch.nn.Module, cfg: StudentConfig, n: int, g: torch.Generator) -> tuple[torch.Tensor, ...]:
  """Random inputs of n worlds for ``module.forward``, by its argument names."""
  make = {
    "depth": lambda: torch.rand(n, cfg.depth_height, cfg.depth_width, generator=g),
    "fresh": lambda: torch.randint(0, 2, (n,), generator=g).float(),
    "proprio": lambda: torch.randn(n, cfg.proprio_dim, generator=g),
    "history": lambda: torch.randn(n, cfg.history_len * cfg.proprio_dim, generator=g),
    "goal_direction": lambda: torch.randn(n, 1, generator=g),
    "latent_yaw": lambda: torch.randn(n, cfg.latent_dim + 2, generator=g),
    "hidden": lambda: torch.randn(n, cfg.gru_hidden, generator=g),
  }
  return tuple(make[name]() for name in inspect.signature(module.forward).parameters)


def test_student_export_acts_like_the_actor_at_any_batch_size(tmp_path):
  actor = _small_student()
  paths = export_student(actor, tmp_path, onnx=False)
  pairs = [(actor, torch.jit.load(str(paths["student"])))]
  if "depth_encoder" in paths:
    pairs.append((actor.depth_encoder, torch.jit.load(str(paths["depth_encoder"]))))
  g = torch.Generator().manual_seed(1)
  for eager, loaded in pairs:
    assert isinstance(loaded, torch.jit.ScriptModule)
    for n in BATCHES:
      inputs = _random_inputs(eager, actor.cfg, n, g)
      with torch.no_grad():
        want, got = eager(*inputs), loaded(*inputs)
      want, got = (want, got) if isinstance(want, tuple) else ((want,), (got,))
      assert len(got) == len(want)
      for i, (w, x) in enumerate(zip(want, got)):
        assert x.shape == w.shape and torch.allclose(x, w, atol=1e-6), (type(eager).__name__, n, i)


def test_avoid_export_acts_like_the_actor_at_any_batch_size(tmp_path):
  runner = make_runner(log_dir=None)
  path = runner.export_policy(tmp_path, ["jit"])["jit"]
  loaded = torch.jit.load(str(path))
  eager = runner.alg.get_policy().as_jit().cpu().eval()
  dim = runner.env.get_observations()["policy"].shape[1]
  for n in BATCHES:
    x = torch.randn(n, dim)
    with torch.no_grad():
      assert torch.allclose(loaded(x), eager(x), atol=1e-6), n


def test_teacher_export_acts_like_the_actor_at_any_batch_size(tmp_path):
  alg = make_alg()
  ROARunner.export_policy_to_jit(types.SimpleNamespace(alg=alg), str(tmp_path), "policy.pt")  # the runner's exporter
  loaded = torch.jit.load(str(tmp_path / "policy.pt"))
  actor = alg.get_policy()
  for n in BATCHES:
    obs = make_obs(n, seed=n)
    flat = torch.cat([obs[g] for g in GROUPS["actor"]], dim=1)
    with torch.no_grad():
      want = actor.act_inference(obs, latent="history")
      assert torch.allclose(loaded(flat), want, atol=1e-6), n


@pytest.mark.parametrize("name", ["avoid", "parkour_teacher_clip48_cpu"])
def test_shipped_exports_still_load_and_act_at_any_batch_size(name):
  loaded = torch.jit.load(str(ROOT / "assets" / "policies" / name / "policy.pt"))
  dim = 57 if name == "avoid" else loaded.input_size
  for n in BATCHES:
    with torch.no_grad():
      out = loaded(torch.randn(n, dim))
    assert out.shape == (n, 12) and torch.isfinite(out).all(), n
