"""ONNX exports of the deployable policies (rl/export/onnx_export.py): checked against torch on random inputs, any
batch size, and the runtimes (AvoidPolicy, ParkourPolicy) act the same on either format."""

from __future__ import annotations

import shutil

import pytest
import torch
from tensordict import TensorDict

pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")

from parkoursafe.rl.export.onnx_export import OnnxModule, check_onnx, convert_torchscript, export_onnx, load_exported  # noqa: E402
from parkoursafe.rl.models.policies import AvoidPolicy  # noqa: E402
from parkoursafe.rl.models.student import ParkourPolicy, StudentActor, StudentConfig, export_student  # noqa: E402
from test_ppo_lagrangian import make_runner  # noqa: E402
from testlib import ROOT  # noqa: E402

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_runner_onnx_export_takes_any_batch_and_matches_the_actor(tmp_path):
  runner = make_runner(log_dir=None)
  out = runner.export_policy(tmp_path, ["jit", "onnx"])
  onnx, jit = OnnxModule(out["onnx"]), torch.jit.load(str(out["jit"]))
  dim = runner.env.get_observations()["policy"].shape[1]
  for n in (1, 3, 64):
    x = torch.randn(n, dim)
    with torch.no_grad():
      assert torch.allclose(onnx(x), jit(x), atol=1e-5)
  assert not list(tmp_path.glob("*.tmp"))


def test_check_refuses_a_file_that_disagrees_with_torch(tmp_path):
  torch.manual_seed(0)
  a, b = torch.nn.Linear(4, 2), torch.nn.Linear(4, 2)
  path = export_onnx(a, (torch.zeros(1, 4),), tmp_path / "a.onnx", ["x"], ["y"])
  assert check_onnx(path, a, (torch.zeros(1, 4),)) < 1e-5
  with pytest.raises(ValueError, match="differs from torch"):
    check_onnx(path, b, (torch.zeros(1, 4),))


def test_shipped_avoid_policy_as_onnx_acts_like_its_torchscript(tmp_path):
  folder = tmp_path / "avoid"
  folder.mkdir()
  shutil.copy(ROOT / "assets" / "policies" / "avoid" / "policy.pt", folder / "policy.pt")
  onnx_file = convert_torchscript(folder / "policy.pt", 57)
  assert onnx_file == folder / "policy.onnx"
  jit, onnx = AvoidPolicy(folder / "policy.pt"), AvoidPolicy(onnx_file)
  obs = TensorDict({"avoid": torch.randn(9, 57)}, batch_size=[9])
  assert torch.allclose(onnx.act(obs), jit.act(obs), atol=1e-4)
  (folder / "policy.pt").unlink()  # a folder with only policy.onnx
  assert AvoidPolicy(folder).path == onnx_file
  onnx.check_fits(obs, 12)


def test_teacher_export_as_onnx_is_a_parkour_policy(tmp_path):
  src = ROOT / "assets" / "policies" / "parkour_teacher_clip48_cpu"
  shutil.copy(src / "config.yaml", tmp_path / "config.yaml")
  dim = torch.jit.load(str(src / "policy.pt")).input_size
  path = convert_torchscript(src / "policy.pt", dim, tmp_path / "policy.onnx")
  ref = ParkourPolicy.load(src / "policy.pt")
  pol = ParkourPolicy.load(path)
  assert not pol.is_student and pol.clip_actions == ref.clip_actions
  groups = {"proprio": 53, "scan": 132, "priv": 29}
  groups["history"] = dim - sum(groups.values())
  torch.manual_seed(1)
  obs = TensorDict({g: torch.randn(5, d) for g, d in groups.items()}, batch_size=[5])
  assert torch.allclose(pol.act(obs), ref.act(obs), atol=1e-4)


def test_student_onnx_export_steps_like_the_actor(tmp_path):
  cfg = StudentConfig(depth_height=16, depth_width=24, conv_channels=(4, 4, 4), latent_dim=8, gru_hidden=16,
                      mlp_dims=(32,))
  torch.manual_seed(0)
  actor = StudentActor(cfg).eval()
  paths = export_student(actor, tmp_path / "exported", action_clip=0.7, onnx=True)
  assert {"student", "student_onnx", "runtime"} <= set(paths)
  onnx = ParkourPolicy.load(paths["student_onnx"])
  assert onnx.is_student and onnx.clip_actions == 0.7 and onnx.latent_dim == 8
  ref = ParkourPolicy(actor=actor, clip_actions=0.7)
  scripted = torch.jit.load(str(paths["student"]))
  state = actor.initial_state(3)
  g = torch.Generator().manual_seed(3)
  for step in range(5):
    fresh = torch.tensor([True, step % 2 == 0, step == 3])
    obs = TensorDict({"depth": torch.rand(3, 16, 24, generator=g), "proprio": torch.randn(3, 53, generator=g),
                      "history": torch.randn(3, 530, generator=g), "depth_fresh": fresh,
                      "goal_direction": torch.randn(3, 1, generator=g)}, batch_size=[3])
    assert torch.allclose(onnx.act(obs), ref.act(obs), atol=1e-4), step
    assert torch.allclose(onnx.depth_latent, ref.depth_latent, atol=1e-4)
    with torch.no_grad():  # the TorchScript step, fed its own state back
      out = scripted(obs["depth"], fresh.float(), obs["proprio"], obs["history"], obs["goal_direction"], state[1],
                     state[0])
    state = (out[2], out[3])
    assert torch.allclose(out[3][:, :8], ref.depth_latent, atol=1e-5), step
    if step == 1:
      done = torch.tensor([True, False, True])
      onnx.reset(done)
      ref.reset(done)
      keep = (~done)[:, None].float()
      state = (state[0] * keep, state[1] * keep)
