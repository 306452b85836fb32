"""Depth2Ray: the ResNet-style net's shapes and encoding round trip, the frame history, the split by
world, and `train_parkour.py --phase depth2ray` end to end on CPU (collects on a tiny AvoidEnv with
the depth camera, trains, reports per-ray errors in metres, drives AvoidEnv with ray_source depth)."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest
import torch
import yaml

from parkoursafe.rl.models.depth2ray import (Depth2Ray, Depth2RayConfig, FrameHistory, encoded_to_metres, load_depth2ray,
                                      ray_errors_m, save_depth2ray, split_by_world)
from parkoursafe.sensors.rays import encode_ray_distances

import testlib

ROOT = Path(__file__).resolve().parents[1]


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_shapes_range_and_encoding_round_trip(tmp_path):
  torch.manual_seed(0)
  one = Depth2Ray(Depth2RayConfig(depth_height=16, depth_width=24, widths=(4, 8, 8, 16))).eval()
  out = one(torch.rand(3, 16, 24) - 0.5)
  assert out.shape == (3, 11)
  assert (out >= math.log2(0.1) - 1e-6).all() and (out <= math.log2(6.0) + 1e-6).all()
  two = Depth2Ray(Depth2RayConfig(depth_height=16, depth_width=24, frames=2, widths=(4, 8, 8, 16)))
  assert two(torch.rand(3, 2, 16, 24)).shape == (3, 11)
  with pytest.raises(ValueError, match="frame"):
    two(torch.rand(3, 16, 24))
  # the output space is the RayFan's encoding: metres -> encode -> inverse gives the metres back
  d = torch.tensor([[0.1, 0.5, 1.0, 2.0, 6.0]])
  enc = encode_ray_distances(d)
  assert enc.tolist()[0] == pytest.approx([math.log2(v) for v in d[0].tolist()], abs=1e-6)
  assert torch.allclose(encoded_to_metres(enc), d, rtol=1e-6)
  save_depth2ray(one, tmp_path / "d2r.pt")
  back = load_depth2ray(tmp_path / "d2r.pt")
  x = torch.rand(2, 16, 24) - 0.5
  assert torch.equal(back(x), one(x))


def test_camera_view_picks_the_frames_of_the_nets_depth_range():
  from parkoursafe.rl.models.depth2ray import camera_view
  from parkoursafe.sensors.config import DepthCameraConfig

  assert camera_view(Depth2RayConfig(), DepthCameraConfig()) == "depth"  # both default to the student's 0-2 m
  assert camera_view(Depth2RayConfig(depth_far=6.0), DepthCameraConfig(far=6.0)) == "depth"
  assert camera_view(Depth2RayConfig(depth_far=6.0), DepthCameraConfig(far_view=6.0)) == "depth_far"
  assert camera_view(Depth2RayConfig(), DepthCameraConfig(far_view=6.0)) == "depth"
  with pytest.raises(ValueError, match=r"where: Depth2Ray was trained .* \[0.0, 6.0\] m, the camera gives \[0.0, 2.0\] m"):
    camera_view(Depth2RayConfig(depth_far=6.0), DepthCameraConfig(), "where")
  with pytest.raises(ValueError, match=r"camera gives \[0.0, 2.0\] m or \[0.0, 4.0\] m"):
    camera_view(Depth2RayConfig(depth_far=6.0), DepthCameraConfig(far_view=4.0))
  with pytest.raises(ValueError, match=r"camera gives \[0.5, 2.0\]"):
    camera_view(Depth2RayConfig(), DepthCameraConfig(near=0.5))


def test_ray_errors_in_metres_by_hand():
  model = Depth2Ray(Depth2RayConfig(depth_height=8, depth_width=8, num_rays=2, widths=(2, 2, 2, 2))).eval()
  with torch.no_grad():
    for p in model.parameters():
      p.zero_()
    model.head.bias.copy_(torch.tensor([1.0, 0.0]))  # predicts 2 m and 1 m for any image
  rays = encode_ray_distances(torch.tensor([[1.0, 1.0], [4.0, 0.5]]))
  e = ray_errors_m(model, torch.zeros(2, 1, 8, 8), rays)
  assert e["mae_m_per_ray"] == pytest.approx([(1.0 + 2.0) / 2, (0.0 + 0.5) / 2])
  assert e["mae_m"] == pytest.approx((1.5 + 0.25) / 2)


def test_frame_history_and_split():
  img = torch.zeros(2, 1, 1)
  h = FrameHistory(3, img)
  h.observe(torch.ones(2, 1, 1), True, None)
  h.observe(2 * torch.ones(2, 1, 1), False, None)  # no refresh: unchanged
  buf = h.observe(3 * torch.ones(2, 1, 1), True, torch.tensor([False, True]))
  assert buf[:, :, 0, 0].tolist() == [[0.0, 1.0, 3.0], [3.0, 3.0, 3.0]]  # world 1 reset: filled with its frame
  train, val = split_by_world(torch.tensor([0, 1, 2, 3, 0, 3]), 4, 0.25)
  assert val.tolist() == [False, False, False, True, False, True] and torch.equal(train, ~val)


def load_script():
  return testlib.load_script("train_parkour")


def test_depth2ray_phase_end_to_end(tmp_path):
  cfg = yaml.safe_load((ROOT / "configs" / "train_depth2ray.yaml").read_text())
  cfg["env"]["num_envs"] = 4
  cfg["env"]["terrain"]["num_variants"] = 4
  cfg["env"]["task"].update(episode_length_s=1.0, timer_randomization_s=0.5)  # short evaluation episodes
  cfg["env"]["depth"].update(width=32, height=20, crop=[1, 1, 0, 1], out_width=24, out_height=16, update_every=2)
  cfg["model"].update(depth_height=16, depth_width=24, widths=[4, 8, 8, 16])
  cfg["data"].update(num_samples=48, val_fraction=0.25)
  cfg["train"].update(epochs=2, batch_size=8)
  path = tmp_path / "d2r.yaml"
  path.write_text(yaml.safe_dump(cfg))
  mod = load_script()
  common = ["--phase", "depth2ray", "--config", str(path), "--device", "cpu", "--run-root", str(tmp_path)]
  res = mod.main(common + ["--name", "d2r"])
  run_dir = Path(res["run_dir"])
  assert res["train_samples"] == 36 and res["val_samples"] == 12 and res["data_actions"] == "smooth random actions"
  assert len(res["val_ray_error"]["mae_m_per_ray"]) == 11 and math.isfinite(res["val_ray_error"]["mae_m"])
  assert len(res["history"]) == 2
  saved = json.loads((run_dir / "depth2ray_eval.json").read_text())
  assert saved["val_ray_error"]["mae_m"] == pytest.approx(res["val_ray_error"]["mae_m"])
  # a resumed run reuses the collected dataset and the trained weights
  again = mod.main(common + ["--resume", str(run_dir), "--iterations", "1"])
  assert again["train_samples"] == 36 and len(again["history"]) == 1

  # the avoid policy from depth vs from privileged rays (a scripted stand-in policy: zeros)
  policy = tmp_path / "avoid.pt"
  torch.jit.script(torch.nn.Linear(57, 12)).save(str(policy))
  ev = mod.main(common + ["--resume", str(run_dir), "--eval-only", "--eval-episodes", "4", "--avoid-policy", str(policy)])
  assert ev["privileged_rays"]["episodes"] == 4 and ev["depth2ray_rays"]["episodes"] == 4
  assert ev["success_rate_difference"] == pytest.approx(ev["depth2ray_rays"]["success_rate"][0]
                                                        - ev["privileged_rays"]["success_rate"][0])
  assert "depth - privileged" in (run_dir / "avoid_depth_eval.md").read_text()

  # the config's camera gives the student's 2 m image and a 6 m far view; the net trained on the far
  # view, and collection took the far view's frames
  from parkoursafe.config import load
  from parkoursafe.envs.avoid import AvoidEnv
  from parkoursafe.rl.models.depth2ray import collect_depth_rays

  assert load_depth2ray(run_dir).cfg.depth_far == 6.0 and cfg["env"]["depth"]["far_view"] == 6.0
  env = AvoidEnv(load(mod.TrainDepth2RayConfig, path).env, device="cpu")
  data = collect_depth_rays(env, 8, view="depth_far")  # two refreshes of 4 worlds
  assert torch.equal(data["depth"][-4:, 0], env.depth_camera.image_far.to(torch.float16))
  assert not torch.equal(data["depth"][-4:, 0], env.depth_camera.image.to(torch.float16))

  # a depth range the camera has no view of fails before anything runs
  other = copy.deepcopy(cfg)
  other["model"]["depth_far"] = 4.0
  path_other = tmp_path / "d2r_other.yaml"
  path_other.write_text(yaml.safe_dump(other))
  with pytest.raises(ValueError, match=r"model.depth_near/depth_far: Depth2Ray was trained on depth frames of "
                                       r"\[near, far\] = \[0.0, 4.0\] m, the camera gives \[0.0, 2.0\] m or \[0.0, 6.0\] m"):
    mod.main(["--phase", "depth2ray", "--config", str(path_other), "--device", "cpu", "--run-root", str(tmp_path),
              "--name", "other"])
  # the net trained on 6 m frames refuses a camera without the far view: the same scene, other pixel values
  del other["env"]["depth"]["far_view"]
  other["model"]["depth_far"] = 2.0
  path_other.write_text(yaml.safe_dump(other))
  with pytest.raises(ValueError, match=r"ray_source depth: Depth2Ray was trained on depth frames of \[near, far\] = "
                                       r"\[0.0, 6.0\] m, the camera gives \[0.0, 2.0\] m"):
    mod.main(["--phase", "depth2ray", "--config", str(path_other), "--device", "cpu", "--resume", str(run_dir),
              "--eval-only", "--eval-episodes", "4", "--avoid-policy", str(policy)])
  # ... and a net on 2 m frames trains and drives from the camera's 2 m image
  two = mod.main(["--phase", "depth2ray", "--config", str(path_other), "--device", "cpu", "--run-root", str(tmp_path),
                  "--name", "two_metres", "--eval-episodes", "4", "--avoid-policy", str(policy)])
  assert two["avoid_eval"]["depth2ray_rays"]["episodes"] == 4
  assert load_depth2ray(Path(two["run_dir"])).cfg.depth_far == 2.0

  # --max-minutes bounds the whole phase: with no time left, collection keeps what one refresh gave
  # (one sample per world) instead of the 10000 asked for, and training stops after one epoch
  cfg["data"]["num_samples"] = 10000
  path.write_text(yaml.safe_dump(cfg))
  quick = mod.main(common + ["--name", "d2r_budget", "--max-minutes", "0"])
  assert quick["train_samples"] + quick["val_samples"] == 4 and len(quick["history"]) == 1


def test_overshooting_predictions_still_learn():
  """Most rays sit at max range: a net whose outputs start above the encoded range must still get
  gradients (a clamp inside training froze a GPU run at one loss value for every epoch)."""
  from parkoursafe.rl.models.depth2ray import fit_depth2ray

  torch.manual_seed(0)
  cfg = Depth2RayConfig(depth_height=8, depth_width=8, num_rays=2, widths=(4, 4, 4, 4))
  model = Depth2Ray(cfg)
  hi = math.log2(cfg.max_range)
  with torch.no_grad():
    model.head.bias.fill_(hi + 1.0)  # every prediction overshoots the top of the range
  x = torch.rand(256, 1, 8, 8)
  # ray 0 always at max range (a miss), ray 1 closer the brighter the image
  y = torch.stack([torch.full((256,), hi), hi - 2.0 * x.mean(dim=(1, 2, 3))], dim=1)
  model.train()
  loss = torch.mean((model(x[:, 0]) - y) ** 2)
  loss.backward()
  assert model.head.bias.grad.abs().min() > 0.1
  model.zero_grad()
  before = ray_errors_m(model, x[200:], y[200:])["mse_encoded"]
  out = fit_depth2ray(model, (x[:200], y[:200]), (x[200:], y[200:]), epochs=15, batch_size=32, lr=3e-3, log=lambda s: None)
  losses = [h["train_mse_encoded"] for h in out["history"]]
  assert len(set(round(v, 9) for v in losses)) > 1
  assert out["best_val_mse_encoded"] < 0.1 * before
  model.eval()
  p = model(x[:4, 0])
  assert (p <= hi + 1e-6).all() and (p >= math.log2(cfg.min_range) - 1e-6).all()


def test_policy_noise_is_smooth_noise_added_to_the_policys_actions():
  """collect_depth_rays with a policy: policy_noise=0 steps the env with the policy's actions exactly;
  policy_noise > 0 adds an AR(1) process of that std (correlated from step to step) on top."""
  from parkoursafe.envs.avoid import AvoidEnv
  from parkoursafe.rl.models.depth2ray import collect_depth_rays

  mod = load_script()
  cfg = yaml.safe_load((ROOT / "configs" / "train_depth2ray.yaml").read_text())
  cfg["env"].update(num_envs=64)
  cfg["env"]["terrain"]["num_variants"] = 2
  cfg["env"]["depth"].update(width=16, height=12, crop=[0, 0, 0, 0], out_width=16, out_height=12, update_every=1)
  from parkoursafe.config import from_dict

  env_cfg = from_dict(mod.TrainDepth2RayConfig, cfg, "<test>").env
  env = AvoidEnv(env_cfg, device="cpu")
  applied = []
  step = env.step
  env.step = lambda a: (applied.append(a.clone()), step(a))[1]  # the real env, its actions recorded
  policy = lambda obs: torch.full((obs.shape[0], 12), 0.2)  # noqa: E731
  collect_depth_rays(env, 64 * 3, policy=policy, seed=0, policy_noise=0.0)
  assert all(torch.equal(a, torch.full_like(a, 0.2)) for a in applied)
  applied.clear()
  collect_depth_rays(env, 64 * 30, policy=policy, seed=0, policy_noise=0.5)
  noise = torch.stack(applied) - 0.2  # (T, N, 12)
  assert noise.abs().min() > 0
  late = noise[10:]  # the AR(1) process started at zero; after 10 steps its std is near 0.5 * sqrt(1 - 0.9^20)
  assert 0.35 < late.std().item() < 0.6
  lag1 = torch.corrcoef(torch.stack([late[1:].flatten(), late[:-1].flatten()]))[0, 1]
  assert lag1 > 0.8  # smooth: 0.9 step to step


def test_a_signal_stops_the_fit_after_the_epoch_in_flight():
  """SIGTERM mid-fit: the epoch finishes, the best weights so far are kept, and the fit says why it
  stopped (the script then saves depth2ray.pt and exits 128 + 15)."""
  import os
  import signal

  from parkoursafe.rl.models.depth2ray import fit_depth2ray

  torch.manual_seed(0)
  model = Depth2Ray(Depth2RayConfig(depth_height=8, depth_width=8, num_rays=2, widths=(4, 4, 4, 4)))
  x, y = torch.rand(64, 1, 8, 8), torch.rand(64, 2)
  lines = []

  def log(s):
    lines.append(s)
    if len(lines) == 2:  # during epoch 2's log line: the signal arrives mid-run
      os.kill(os.getpid(), signal.SIGTERM)

  out = fit_depth2ray(model, (x[:48], y[:48]), (x[48:], y[48:]), epochs=50, batch_size=16, lr=1e-3, log=log)
  assert out["stopped_by_signal"] == "SIGTERM" and len(out["history"]) == 2
  assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL or callable(signal.getsignal(signal.SIGTERM))
