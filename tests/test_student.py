"""The parkour depth student on Warp's CPU backend: ParkourEnv/AvoidEnv optional sensors (depth, rays,
the shared avoid observation), the DAgger loss by hand, ParkourPolicy's reset semantics and teacher
fallback, and `train_parkour.py --phase student` end to end (trains from a 1-iteration teacher,
checkpoints, exports the student and its depth encoder, resumes bit for bit, evaluates)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import torch
import yaml

from parkoursafe.envs.avoid import AvoidEnv, AvoidEnvConfig, AvoidObsConfig, avoid_policy_observation
from parkoursafe.envs.parkour import ParkourEnv, ParkourEnvConfig, ParkourObsConfig
from parkoursafe.rl.models.student import ParkourPolicy, StudentActor, StudentConfig, distillation_loss
from parkoursafe.sensors import DepthCameraConfig
from parkoursafe.terrain.config import ObstacleTrackConfig, TerrainBankConfig, TerrainConfig

import testlib
from testlib import assert_identical

ROOT = Path(__file__).resolve().parents[1]
N = 4
SMALL_DEPTH = dict(width=32, height=20, crop=[1, 1, 0, 1], out_width=24, out_height=16)


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def parkour_env(**obs) -> ParkourEnv:
  terrain = TerrainBankConfig(kinds=("flat", "obstacle_track"), num_levels=2, num_variants=2, seed=0,
                              terrain=TerrainConfig(max_boxes=4))
  cfg = ParkourEnvConfig(num_envs=N, terrain=terrain, depth=DepthCameraConfig(update_every=3, **SMALL_DEPTH),
                         obs=ParkourObsConfig(**obs))
  return ParkourEnv(cfg, device="cpu")


# ----------------------------------------------------------------------------- env sensors
def test_parkour_env_optional_groups_and_shared_avoid_obs():
  plain = parkour_env()
  assert "depth" not in plain.get_observations().keys() and plain.depth_camera is None and plain.ray_fan is None
  env = parkour_env(use_depth=True, use_rays=True)
  obs = env.reset()
  assert obs["depth"].shape == (N, 16, 24) and obs["rays"].shape == (N, 11) and obs["avoid"].shape == (N, 57)
  assert ((obs["depth"] >= -0.5) & (obs["depth"] <= 0.5)).all()
  # the avoid goal is the track's final waypoint (the env's goal): 8 m ahead, times goal_scale 0.2
  assert torch.equal(env.goal_xy, env.bank_waypoints[env.sim.world_terrain, -1])
  assert obs["avoid"][:, 42].tolist() == pytest.approx([0.2 * 8.0] * N, abs=0.05)
  for _ in range(3):
    obs, _, _, _ = env.step(0.1 * torch.ones(N, 12))
  assert torch.equal(obs["avoid"], avoid_policy_observation(env, env.ray_fan.encoded, env.env_cfg.avoid_obs))
  assert torch.equal(obs["rays"], env.ray_fan.encoded) and torch.equal(obs["avoid"][:, -11:], obs["rays"])
  # the avoid policy's proprio part: gravity in the base frame and q - q_default from the same state
  assert torch.allclose(obs["avoid"][:, 3:6], env.projected_gravity)
  assert torch.allclose(obs["avoid"][:, 6:18], env.sim.joint_pos - env.q_default)


def test_avoid_time_input_uses_the_avoid_policys_horizon():
  import dataclasses
  from parkoursafe.envs.avoid import AvoidObsConfig
  env = parkour_env(use_rays=True)
  env.reset()
  t = env.task.episode_length_s
  env.time_left[:] = torch.linspace(0.0, t, N)
  own = avoid_policy_observation(env, env.ray_fan.encoded, AvoidObsConfig())
  assert own[:, 45].tolist() == pytest.approx((env.time_left / t).tolist())
  nine = avoid_policy_observation(env, env.ray_fan.encoded, dataclasses.replace(AvoidObsConfig(), time_horizon_s=9.0))
  assert nine[:, 45].tolist() == pytest.approx([min(x, 9.0) / 9.0 for x in env.time_left.tolist()])


def test_depth_frames_arrive_at_the_configured_rate():
  env = parkour_env(use_depth=True)
  env.reset()
  start = env.depth_camera.frames_rendered
  flags, changed = [], []
  prev = env.get_observations()["depth"].clone()
  for _ in range(9):
    obs, _, done, _ = env.step(0.3 * torch.randn(N, 12, generator=torch.Generator().manual_seed(1)))
    assert not done.any()
    flags.append(env.depth_refreshed)
    changed.append(not torch.equal(obs["depth"], prev))
    prev = obs["depth"].clone()
  assert flags == [True, False, False] * 3  # update_every = 3: refreshes at steps 0, 3, 6
  assert env.depth_camera.frames_rendered - start == 3
  assert not any(c for c, f in zip(changed, flags) if not f), "frames only change at refreshes"


def test_depth_state_resumes_exactly():
  a = parkour_env(use_depth=True)
  acts = [0.3 * torch.randn(N, 12, generator=torch.Generator().manual_seed(i)) for i in range(8)]
  for x in acts[:4]:
    a.step(x)
  state = a.state_dict()
  out_a = [a.step(x)[0]["depth"] for x in acts[4:]]
  b = parkour_env(use_depth=True)
  b.load_state_dict(state)
  out_b = [b.step(x)[0]["depth"] for x in acts[4:]]
  assert all(torch.equal(x, y) for x, y in zip(out_a, out_b))


def test_avoid_env_depth_group_and_depth_ray_source():
  terrain = TerrainBankConfig(kinds=("obstacle_track",), num_levels=1, num_variants=4, seed=0,
                              terrain=TerrainConfig(max_boxes=2, obstacle_track=ObstacleTrackConfig(x_range=(3.0, 3.0))))
  base = AvoidEnvConfig(num_envs=N, terrain=terrain, depth=DepthCameraConfig(**SMALL_DEPTH))
  priv = AvoidEnv(dataclasses.replace(base, obs=AvoidObsConfig(use_depth=True)), device="cpu")
  obs = priv.get_observations()
  assert obs["depth"].shape == (N, 16, 24) and obs["policy"].shape == (N, 57)
  seen = []

  def fake_depth2ray(env):  # a stand-in callable of the right signature: rays from the frame's mean
    seen.append(env.depth_camera.image.shape)
    return env.depth_camera.image.mean(dim=(1, 2))[:, None].expand(-1, 11)

  env = AvoidEnv(dataclasses.replace(base, obs=AvoidObsConfig(use_depth=True, ray_source="depth")), device="cpu",
                 depth_to_rays=fake_depth2ray)
  obs, _, _, _ = env.step(torch.zeros(N, 12))
  assert seen and torch.allclose(obs["policy"][:, -1], obs["depth"].mean(dim=(1, 2)))
  assert torch.equal(obs["policy"][:, :46], avoid_policy_observation(env, env.rays.encoded)[:, :46])
  with pytest.raises(ValueError, match="use_depth"):
    AvoidEnv(dataclasses.replace(base, obs=AvoidObsConfig(ray_source="depth")), device="cpu", depth_to_rays=fake_depth2ray)


# ----------------------------------------------------------------------------- losses, runtime
def test_dagger_loss_by_hand():
  a = torch.tensor([[1.0, 2.0], [0.0, 0.0]])
  t = torch.tensor([[0.0, 0.0], [1.0, 1.0]])
  yaw, yaw_t = torch.tensor([[0.5, 0.0]]), torch.tensor([[0.0, 1.0]])
  total, la, ly = distillation_loss(a, t, yaw, yaw_t, yaw_weight=2.0)
  assert la.item() == pytest.approx((1 + 4 + 1 + 1) / 4)  # 1.75
  assert ly.item() == pytest.approx((0.25 + 1.0) / 2)  # 0.625
  assert total.item() == pytest.approx(1.75 + 2.0 * 0.625)
  # the teacher's labels through the env's clip: [[0, 0], [3, -5]] -> [[0, 0], [1.2, -1.2]]
  t_far = torch.tensor([[0.0, 0.0], [3.0, -5.0]])
  _, la_clip, _ = distillation_loss(a, t_far, yaw, yaw_t, label_clip=1.2)
  assert la_clip.item() == pytest.approx((1 + 4 + 1.2 ** 2 + 1.2 ** 2) / 4)


def small_student() -> StudentActor:
  torch.manual_seed(0)
  return StudentActor(StudentConfig(depth_height=16, depth_width=24, gru_hidden=16, mlp_dims=(32,))).eval()


def test_student_ignores_waypoint_yaw_and_uses_its_own():
  actor = small_student()
  p = torch.randn(3, 53)
  q = p.clone()
  q[:, 6:8] = 5.0  # the env's waypoint yaw errors are hidden from the student
  h = actor.initial_hidden(3)
  depth = torch.rand(3, 16, 24) - 0.5
  with torch.no_grad():
    assert all(torch.equal(x, y) for x, y in zip(actor(depth, p, h), actor(depth, q, h)))


def test_parkour_policy_resets_only_masked_worlds():
  policy = ParkourPolicy(actor=small_student())
  obs = {"proprio": torch.randn(3, 53), "depth": torch.rand(3, 16, 24) - 0.5}
  first = policy.act(obs)
  assert first.shape == (3, 12) and policy.depth_latent.shape == (3, 32) and policy.latent_dim == 32
  policy.act(obs)
  h = policy._hidden.clone()
  assert (h != 0).any(dim=1).all()
  policy.reset(torch.tensor([False, True, False]))
  assert torch.equal(policy._hidden[0], h[0]) and torch.equal(policy._hidden[2], h[2])
  assert (policy._hidden[1] == 0).all()
  # a world after its reset acts as on its very first step; the others carry their state on
  again = policy.act(obs)
  assert torch.allclose(again[1], first[1]) and not torch.allclose(again[0], first[0])


def test_teacher_fallback_has_no_depth_latent(tmp_path):
  lin = torch.nn.Linear(53 + 3, 12)
  path = tmp_path / "policy.pt"
  torch.jit.script(lin).save(str(path))
  (tmp_path / "config.yaml").write_text("train: {}\n")  # a teacher export sits beside its run's config
  policy = ParkourPolicy.load(path, teacher_groups=("proprio", "lin_vel"))
  assert not policy.is_student
  out = policy.act({"proprio": torch.zeros(2, 53), "lin_vel": torch.zeros(2, 3)})
  assert out.shape == (2, 12)
  with pytest.raises(AttributeError, match="no depth latent"):
    policy.depth_latent
  with pytest.raises(AttributeError, match="no depth latent"):
    policy.latent_dim


# ----------------------------------------------------------------------------- training script
def load_script():
  return testlib.load_script("train_parkour")


def _small_env(env: dict) -> dict:
  env["num_envs"] = N
  env["terrain"].update(kinds=["flat", "hurdles"], num_levels=2, num_variants=1)
  env["terrain"]["terrain"]["max_boxes"] = 6  # EP's 6 hurdles
  env["task"]["episode_length_s"] = 0.5  # episodes end inside the run: resets happen
  return env


@pytest.fixture(scope="module")
def configs(tmp_path_factory):
  d = tmp_path_factory.mktemp("cfg")
  teacher = yaml.safe_load((ROOT / "configs" / "train_parkour_teacher.yaml").read_text())
  _small_env(teacher["env"])
  tr = teacher["train"]
  tr.update(num_steps_per_env=4, save_interval=1, print_progress=False)
  tr["actor"].update(hidden_dims=[32], scan_encoder_dims=[16, 8])
  tr["critic"]["hidden_dims"] = [32]
  tr["algorithm"].update(num_learning_epochs=1, num_mini_batches=1)
  tr["algorithm"]["roa_cfg"].update(adaptation_mini_batches=1)
  (d / "teacher.yaml").write_text(yaml.safe_dump(teacher))
  student = yaml.safe_load((ROOT / "configs" / "train_parkour_student.yaml").read_text())
  assert student["env"]["terrain"] == yaml.safe_load((ROOT / "configs" / "train_parkour_teacher.yaml").read_text())[
    "env"]["terrain"], "the student's env block must stay the teacher's"
  _small_env(student["env"])
  student["env"]["depth"].update(SMALL_DEPTH, update_every=2)
  student["distill"].update(num_steps_per_env=6, gradient_length=3, save_interval=1, print_progress=False)
  student["distill"]["student"].update(depth_height=16, depth_width=24, gru_hidden=16, mlp_dims=[32])
  (d / "student.yaml").write_text(yaml.safe_dump(student))
  return d




def test_student_trains_exports_resumes_exactly_and_evaluates(configs, tmp_path):
  mod = load_script()
  run = lambda *a: mod.main([*map(str, a)])  # noqa: E731
  teacher = run("--phase", "teacher", "--config", configs / "teacher.yaml", "--device", "cpu", "--run-root", tmp_path,
                "--name", "teacher", "--iterations", 1)
  common = ["--phase", "student", "--config", configs / "student.yaml", "--device", "cpu", "--run-root", tmp_path]
  straight = run(*common, "--teacher", teacher["run_dir"], "--name", "straight", "--iterations", 3)
  assert straight["total_iterations"] == 3 and straight["teacher"]["iter"] == 1
  run_dir = Path(straight["run_dir"])
  assert (run_dir / "model_3.pt").exists() and list(run_dir.glob("events.out.tfevents.*"))
  enc = torch.jit.load(str(run_dir / "exported" / "depth_encoder.pt"))
  assert enc(torch.zeros(5, 16, 24)).shape == (5, 32)
  stud = torch.jit.load(str(run_dir / "exported" / "student.pt"))
  assert [t.shape[1] for t in stud(torch.zeros(2, 16, 24), torch.zeros(2, 53), torch.zeros(2, 16))] == [12, 2, 16, 32]

  half = run(*common, "--teacher", teacher["run_dir"], "--name", "chained", "--iterations", 2)
  resumed = run(*common, "--resume", half["run_dir"], "--iterations", 3)  # the checkpoint names the teacher
  assert resumed["iterations_done"] == 1 and resumed["total_iterations"] == 3
  a = torch.load(run_dir / "model_3.pt", weights_only=True)
  b = torch.load(Path(half["run_dir"]) / "model_3.pt", weights_only=True)
  for key in ("student_state_dict", "optimizer_state_dict", "hidden", "env_state", "rng_state", "iter", "tot_steps"):
    assert_identical(a[key], b[key], key)
  # the checkpoint's runtime equals the export, and it clips as the teacher trained (inherited by the student)
  teacher_clip = yaml.safe_load((configs / "teacher.yaml").read_text())["env"]["parkour"]["clip_actions"]
  assert a["action_clip"] == teacher_clip == 4.8 == a["teacher"]["action_clip"]
  policy = ParkourPolicy.load(run_dir)
  assert policy.clip_actions == teacher_clip
  x = {"proprio": torch.randn(2, 53), "depth": torch.rand(2, 16, 24) - 0.5}
  assert torch.allclose(policy.act(x), stud(x["depth"], x["proprio"], torch.zeros(2, 16))[0], atol=1e-6)
  # the deployable copy: no optimizer/env/RNG state, same policy
  from parkoursafe.rl.models.student import save_deployable_student
  slim = save_deployable_student(run_dir / "model_3.pt", tmp_path / "ship" / "student.pt")
  assert "optimizer_state_dict" not in torch.load(slim, weights_only=True)
  assert slim.stat().st_size < (run_dir / "model_3.pt").stat().st_size / 2
  assert torch.allclose(ParkourPolicy.load(slim).act(x), ParkourPolicy.load(run_dir).act(x))  # both fresh: same first step
  assert ParkourPolicy.load(slim).clip_actions == teacher_clip
  # a student config that sets another clip than its teacher's fails, naming the key and the file
  other = yaml.safe_load((configs / "student.yaml").read_text())
  other["env"]["parkour"]["clip_actions"] = 1.2
  (tmp_path / "clip12.yaml").write_text(yaml.safe_dump(other))
  with pytest.raises(ValueError, match=r"clip12.yaml: key 'env.parkour.clip_actions': 1.2 differs from the clip 4.8"):
    run("--phase", "student", "--config", tmp_path / "clip12.yaml", "--device", "cpu", "--run-root", tmp_path,
        "--teacher", teacher["run_dir"], "--name", "clip12", "--iterations", 1)

  res = run(*common, "--resume", run_dir, "--eval-only", "--eval-episodes", 4)
  assert res["student"]["episodes"] == 4 and res["teacher"]["episodes"] == 4
  assert res["difference_student_minus_teacher"]["fall_rate"] == pytest.approx(
    res["student"]["fall_rate"] - res["teacher"]["fall_rate"])
  assert (run_dir / "eval.json").exists() and "student - teacher" in (run_dir / "eval.md").read_text()
  import hashlib

  sha = hashlib.sha256(Path(res["student_checkpoint"]).read_bytes()).hexdigest()
  assert res["student_checkpoint_sha256"] == sha and f"policy sha256 {sha[:12]}" in (run_dir / "eval.md").read_text()


def test_student_needs_a_teacher_and_depth(configs, tmp_path):
  mod = load_script()
  with pytest.raises(ValueError, match="--teacher"):
    mod.main(["--phase", "student", "--config", str(configs / "student.yaml"), "--device", "cpu",
              "--run-root", str(tmp_path)])
  cfg = yaml.safe_load((configs / "student.yaml").read_text())
  cfg["env"]["obs"]["use_depth"] = False
  (tmp_path / "nodepth.yaml").write_text(yaml.safe_dump(cfg))
  with pytest.raises(ValueError, match="use_depth"):
    mod.main(["--phase", "student", "--config", str(tmp_path / "nodepth.yaml"), "--device", "cpu",
              "--run-root", str(tmp_path), "--teacher", str(tmp_path)])


def test_parkour_runtime_clips_its_actions_as_its_training_env(tmp_path):
  # the runtime, not the env, clips (an evaluation env hosts the unclipped avoid policy as well), at the clip
  # the policy trained with: a teacher's from its run's config.yaml, a student's from its checkpoint
  from parkoursafe.envs.parkour import ParkourTaskConfig
  from parkoursafe.rl.models.student import LEGACY_STUDENT_ACTION_CLIP, student_action_clip

  lin = torch.nn.Linear(4, 12)
  with torch.no_grad():
    lin.weight.zero_()
    lin.bias.copy_(torch.linspace(-3.0, 3.0, 12))
  obs = {"proprio": torch.zeros(2, 4)}
  for folder, config, clip in (("legacy", {"env": {"parkour": {"clip_actions": 1.2}}}, 1.2),
                               ("two", {"env": {"parkour": {"clip_actions": 2.0}}}, 2.0),
                               ("default", {"train": {}}, ParkourTaskConfig().clip_actions)):
    (tmp_path / folder).mkdir()
    path = tmp_path / folder / "policy.pt"
    torch.jit.script(lin).save(str(path))
    (tmp_path / folder / "config.yaml").write_text(yaml.safe_dump(config))
    policy = ParkourPolicy.load(path, teacher_groups=("proprio",))
    assert policy.clip_actions == clip
    assert torch.allclose(policy.act(obs)[0], torch.linspace(-3.0, 3.0, 12).clamp(-clip, clip))
  assert ParkourTaskConfig().clip_actions == 4.8  # Extreme Parkour's 1.2 rad at action_scale 0.25
  (tmp_path / "bare").mkdir()
  torch.jit.script(lin).save(str(tmp_path / "bare" / "policy.pt"))
  with pytest.raises(FileNotFoundError, match="config.yaml"):
    ParkourPolicy.load(tmp_path / "bare" / "policy.pt", teacher_groups=("proprio",))
  (tmp_path / "bad").mkdir()
  torch.jit.script(lin).save(str(tmp_path / "bad" / "policy.pt"))
  (tmp_path / "bad" / "config.yaml").write_text(yaml.safe_dump({"env": {"parkour": {"clip_actions": "wide"}}}))
  with pytest.raises(ValueError, match=r"bad/config.yaml: key 'env.parkour.clip_actions'"):
    ParkourPolicy.load(tmp_path / "bad" / "policy.pt", teacher_groups=("proprio",))
  # students written before the clip was recorded all trained under the old 1.2
  assert student_action_clip({}) == LEGACY_STUDENT_ACTION_CLIP == 1.2 and student_action_clip({"action_clip": 4.8}) == 4.8
  raw = ParkourPolicy(teacher=torch.jit.load(str(tmp_path / "two" / "policy.pt")), teacher_groups=["proprio"]).act(obs)
  assert raw.abs().max() == pytest.approx(3.0)
