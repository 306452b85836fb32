"""The parkour depth student: ParkourEnv/AvoidEnv optional sensors (depth and its per-world freshness,
rays, the shared avoid observation), Extreme Parkour's DAgger loss by hand, the student's parts
(started from the teacher, blind to the waypoints and the terrain class, its recurrent depth encoder
stepping on new frames only), ParkourPolicy's reset semantics and teacher fallback, and
`train_parkour.py --phase student` end to end (trains from a 1-iteration teacher, checkpoints,
exports, resumes bit for bit, evaluates)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
import torch
import yaml

from parkoursafe.rl.checkpoint import CheckpointError
from parkoursafe.envs.avoid import AvoidEnv, AvoidEnvConfig, AvoidObsConfig, avoid_policy_observation
from parkoursafe.envs.parkour import ParkourEnv, ParkourEnvConfig, ParkourObsConfig
from parkoursafe.rl.models.student import (ParkourPolicy, StudentActor, StudentConfig, distillation_loss,
                                          student_config_for_teacher)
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


def test_depth_fresh_marks_refreshes_and_reset_worlds():
  env = parkour_env(use_depth=True)
  obs = env.reset()
  assert obs["depth_fresh"].dtype == torch.bool and obs["depth_fresh"].all()  # every world's first frame
  fresh = []
  for t in range(6):
    obs, _, done, _ = env.step(torch.zeros(N, 12))
    assert not done.any()
    fresh.append(obs["depth_fresh"].tolist())
  assert fresh == [[f] * N for f in (True, False, False) * 2]  # update_every = 3
  obs, _, _, _ = env.step(torch.zeros(N, 12))
  assert env.depth_refreshed and obs["depth_fresh"].all()
  # a world that ends its episode between refreshes gets its fresh frame at once, alone
  env.time_left[2] = 0.0
  obs, _, done, _ = env.step(torch.zeros(N, 12))
  assert env.depth_refreshed is False and done.tolist() == [False, False, True, False]
  assert obs["depth_fresh"].tolist() == [False, False, True, False]


# ----------------------------------------------------------------------------- losses, the student
def test_dagger_loss_by_hand():
  # Extreme Parkour's: batch means of the L2 norms of the errors (algorithms/ppo.py update_depth_actor)
  a = torch.tensor([[3.0, 4.0], [0.0, 0.0]])
  t = torch.tensor([[0.0, 0.0], [1.0, 0.0]])
  yaw, yaw_t = torch.tensor([[0.6, 0.0], [0.0, 0.0]]), torch.tensor([[0.0, 0.8], [0.0, 2.0]])
  total, la, ly = distillation_loss(a, t, yaw, yaw_t, yaw_weight=2.0)
  assert la.item() == pytest.approx((5.0 + 1.0) / 2)
  assert ly.item() == pytest.approx((1.0 + 2.0) / 2)
  assert total.item() == pytest.approx(3.0 + 2.0 * 1.5)
  # the yaw is scored where the encoder stepped only
  _, _, ly_masked = distillation_loss(a, t, yaw, yaw_t, yaw_mask=torch.tensor([True, False]))
  assert ly_masked.item() == pytest.approx(1.0)
  assert distillation_loss(a, t, yaw, yaw_t, yaw_mask=torch.tensor([False, False]))[2].item() == 0.0
  # the teacher's labels through the env's clip: [[0, 0], [3, -5]] -> [[0, 0], [1.2, -1.2]]
  t_far = torch.tensor([[0.0, 0.0], [3.0, -5.0]])
  _, la_clip, _ = distillation_loss(a, t_far, yaw, yaw_t, label_clip=1.2)
  assert la_clip.item() == pytest.approx((5.0 + (1.2 ** 2 + 1.2 ** 2) ** 0.5) / 2)
  # under a lead-in the action term averages over the rows the student drives (here the first: 5)
  _, la_masked, _ = distillation_loss(a, t, yaw, yaw_t, action_mask=torch.tensor([True, False]))
  assert la_masked.item() == pytest.approx(5.0)
  assert distillation_loss(a, t, yaw, yaw_t, action_mask=torch.tensor([False, False]))[1].item() == 0.0


def test_lead_in_hands_over_once_at_the_drawn_distance_by_hand():
  from parkoursafe.rl.runners.lead_in import lead_in_continues

  inf = float("inf")
  driving = torch.tensor([True, True, True, False, True])
  gap = torch.tensor([2.5, 1.0, inf, 5.0, -0.1])  # m to the next box's near edge (inf: none ahead)
  at = torch.tensor([2.0, 1.5, 1.0, 1.0, 0.0])
  # 2.5 >= 2.0 keeps it; 1.0 < 1.5 hands over; no box ahead hands over; a handed-over world stays so;
  # beside the box (negative gap) hands over even at distance 0
  assert lead_in_continues(driving, gap, at).tolist() == [True, False, False, False, False]


SMALL_STUDENT = dict(depth_height=16, depth_width=24, conv_channels=(4, 4, 4), gru_hidden=16, mlp_dims=(32,),
                     history_latent_dim=20)


def test_dagger_beta_schedule_by_hand():
  from parkoursafe.rl.runners.distill import dagger_beta

  assert [dagger_beta(i, 2, 3) for i in range(7)] == [1.0, 1.0, 0.75, 0.5, 0.25, 0.0, 0.0]
  assert [dagger_beta(i, 0, 0) for i in range(2)] == [0.0, 0.0]  # EP: the student steps from the start
  assert [dagger_beta(i, 1, 0) for i in range(3)] == [1.0, 0.0, 0.0]


def small_student(**kw) -> StudentActor:
  torch.manual_seed(0)
  return StudentActor(StudentConfig(**{**SMALL_STUDENT, **kw})).eval()


def student_obs(n: int = 3, seed: int = 0) -> dict:
  g = torch.Generator().manual_seed(seed)
  return {"proprio": torch.randn(n, 53, generator=g), "history": torch.randn(n, 530, generator=g),
          "depth": torch.rand(n, 16, 24, generator=g) - 0.5, "depth_fresh": torch.ones(n, dtype=torch.bool),
          "goal_direction": torch.rand(n, 1, generator=g) - 0.5}


def small_teacher():
  from tensordict import TensorDict

  from parkoursafe.rl.algorithms.roa import ROAActor

  obs = TensorDict({"proprio": torch.zeros(2, 53), "scan": torch.zeros(2, 132), "priv": torch.zeros(2, 29),
                    "history": torch.zeros(2, 530)}, batch_size=[2])
  torch.manual_seed(1)
  return ROAActor(obs, {"actor": ["proprio", "scan", "priv", "history"]}, "actor", 12, hidden_dims=(32, 16)).eval()


def test_student_starts_as_its_teacher():
  # EP's depth actor is deepcopy(teacher's actor): fed the teacher's scan latent and the true yaw, the
  # student acts exactly as the teacher (on a history whose heading slots are 0, as EP keeps it)
  teacher = small_teacher()
  cfg = student_config_for_teacher(StudentConfig(**SMALL_STUDENT), teacher)
  assert cfg.mlp_dims == (32, 16) and cfg.history_encoder == "conv" and cfg.history_latent_dim == 20
  student = StudentActor(dataclasses.replace(cfg, hide_terrain_class=False)).eval()
  student.load_teacher_weights(teacher)
  obs = student_obs(4)
  obs["history"].view(4, 10, 53)[:, :, 6:8] = 0.0
  obs["scan"], obs["priv"] = torch.randn(4, 132), torch.randn(4, 29)
  with torch.no_grad():
    latent = teacher.scan_encoder(obs["scan"])
    latent_yaw = torch.cat([latent, obs["proprio"][:, 6:8] / student.yaw_scale], dim=1)
    actions, yaw = student.act(obs["proprio"], obs["history"], obs["goal_direction"], latent_yaw)
    assert torch.allclose(yaw, obs["proprio"][:, 6:8])
    assert torch.allclose(actions, teacher.act_inference(obs, latent="history"), atol=1e-6)
  # a fresh student does not: its backbone is its own
  with torch.no_grad():
    other = StudentActor(cfg).act(obs["proprio"], obs["history"], obs["goal_direction"], latent_yaw)[0]
  assert not torch.allclose(other, actions, atol=1e-3)
  with pytest.raises(ValueError, match="does not fit"):
    StudentActor(dataclasses.replace(cfg, mlp_dims=(64,))).load_teacher_weights(teacher)


def test_student_sees_neither_the_waypoints_nor_the_terrain_class():
  actor = small_student()
  obs = student_obs()
  moved = {k: v.clone() for k, v in obs.items()}
  moved["proprio"][:, 6:8] = 5.0  # the env's waypoint yaw errors
  moved["history"].view(3, 10, 53)[:, :, 6:8] = -3.0  # ... and their past values
  moved["proprio"][:, 11:13] = torch.tensor([0.0, 1.0])  # the "flat terrain" flags
  moved["history"].view(3, 10, 53)[:, :, 11:13] = torch.tensor([0.0, 1.0])
  state = actor.initial_state(3)
  with torch.no_grad():
    a = actor(obs["depth"], obs["depth_fresh"].float(), obs["proprio"], obs["history"], obs["goal_direction"], state[1], state[0])
    b = actor(moved["depth"], moved["depth_fresh"].float(), moved["proprio"], moved["history"], moved["goal_direction"], state[1], state[0])
  assert all(torch.equal(x, y) for x, y in zip(a, b))
  # with the class shown (hide_terrain_class false), the flags reach it; the waypoints still do not
  shown = small_student(hide_terrain_class=False)
  with torch.no_grad():
    c = shown(obs["depth"], obs["depth_fresh"].float(), obs["proprio"], obs["history"], obs["goal_direction"], state[1],
              state[0])
    d = shown(moved["depth"], moved["depth_fresh"].float(), moved["proprio"], moved["history"], moved["goal_direction"],
              state[1], state[0])
  assert not torch.equal(c[0], d[0])
  # its yaw is its own prediction, written into the proprio its backbone reads; with yaw_source
  # goal_corrected, a correction to the goal's direction; with goal, the goal's direction
  assert torch.allclose(a[1], actor.yaw_scale * a[3][:, -2:])
  goal = small_student(yaw_source="goal_corrected")
  with torch.no_grad():
    e = goal(obs["depth"], obs["depth_fresh"].float(), obs["proprio"], obs["history"], obs["goal_direction"], state[1],
             state[0])
    turned = goal(obs["depth"], obs["depth_fresh"].float(), obs["proprio"], obs["history"], obs["goal_direction"] + 0.3,
                  state[1], state[0])
  assert torch.allclose(e[1], goal.yaw_scale * e[3][:, -2:] + obs["goal_direction"])
  assert torch.allclose(turned[1], e[1] + 0.3) and not torch.equal(turned[0], e[0])
  exact = small_student(yaw_source="goal")
  with torch.no_grad():
    f = exact(obs["depth"], obs["depth_fresh"].float(), obs["proprio"], obs["history"], obs["goal_direction"], state[1],
              state[0])
  assert torch.equal(f[1], obs["goal_direction"].expand(-1, 2))


def test_recurrent_depth_encoder_steps_on_new_frames_only():
  policy = ParkourPolicy(actor=small_student())
  obs = student_obs()
  policy.act(obs)
  h, ly = policy._hidden.clone(), policy._latent_yaw.clone()
  held = dict(obs, depth=torch.rand(3, 16, 24) - 0.5, depth_fresh=torch.tensor([False, True, False]))
  policy.act(held)
  # worlds 0 and 2 keep their state and latent though their frame changed; world 1 steps
  assert torch.equal(policy._hidden[0], h[0]) and torch.equal(policy._latent_yaw[2], ly[2])
  assert not torch.allclose(policy._hidden[1], h[1])
  # the CPU runtime's encoder on the fresh rows alone equals the exported step's batched one
  ref = small_student()
  state = ref.initial_state(3)
  with torch.no_grad():
    out = ref(obs["depth"], obs["depth_fresh"].float(), obs["proprio"], obs["history"], obs["goal_direction"], state[1],
              state[0])
    out = ref(held["depth"], held["depth_fresh"].float(), held["proprio"], held["history"], held["goal_direction"], out[3],
              out[2])
  assert torch.allclose(out[2], policy._hidden, atol=1e-6) and torch.allclose(out[3], policy._latent_yaw, atol=1e-6)


def test_parkour_policy_resets_only_masked_worlds():
  policy = ParkourPolicy(actor=small_student())
  obs = student_obs()
  first = policy.act(obs)
  assert first.shape == (3, 12) and policy.depth_latent.shape == (3, 32) and policy.latent_dim == 32
  policy.act(obs)
  h, ly = policy._hidden.clone(), policy._latent_yaw.clone()
  assert (h != 0).any(dim=1).all()
  policy.reset(torch.tensor([False, True, False]))
  assert torch.equal(policy._hidden[0], h[0]) and torch.equal(policy._hidden[2], h[2])
  assert (policy._hidden[1] == 0).all() and (policy._latent_yaw[1] == 0).all() and torch.equal(policy._latent_yaw[0], ly[0])
  # a world after its reset acts as on its very first step; the others carry their state on
  again = policy.act(obs)
  assert torch.allclose(again[1], first[1]) and not torch.allclose(again[0], first[0])
  with pytest.raises(KeyError, match="depth_fresh"):
    ParkourPolicy(actor=small_student()).act({k: v for k, v in obs.items() if k != "depth_fresh"})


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
  shipped = yaml.safe_load((ROOT / "assets" / "policies" / "parkour_teacher_clip48_cpu" / "config.yaml").read_text())
  assert student["env"]["terrain"]["kinds"] == shipped["env"]["terrain"]["kinds"], "the student meets its teacher's worlds"
  for key in ("track_length", "hurdles", "steps"):
    assert student["env"]["terrain"]["terrain"][key] == shipped["env"]["terrain"]["terrain"][key], key
  _small_env(student["env"])
  student["env"]["depth"].update(SMALL_DEPTH, update_every=2)
  student["distill"].update(num_steps_per_env=6, gradient_length=3, save_interval=1, print_progress=False,
                            teacher_steps_iterations=1)
  student["distill"]["student"].update(depth_height=16, depth_width=24, conv_channels=[4, 4, 4], gru_hidden=16)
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
  assert not (run_dir / "exported" / "depth_encoder.pt").exists()
  stud = torch.jit.load(str(run_dir / "exported" / "student.pt"))
  ckpt3 = torch.load(run_dir / "model_3.pt", weights_only=True)
  assert ckpt3["distill_cfg"]["teacher_steps_iterations"] == 1  # iteration 1 stepped the teacher, 2 and 3 the student
  # while the teacher steps, the depth encoder alone learns: the backbone is still the teacher's after
  # iteration 1, and the student's own after iteration 2
  from parkoursafe.rl.runners.parkour_runner import load_roa_checkpoint

  teacher_sd = load_roa_checkpoint(Path(teacher["run_dir"]) / "model_1.pt", map_location="cpu")["actor_state_dict"]
  it1 = torch.load(run_dir / "model_1.pt", weights_only=True)["student_state_dict"]
  it2 = torch.load(run_dir / "model_2.pt", weights_only=True)["student_state_dict"]
  for key in ("mlp.0.weight", "history_encoder.encoder.0.weight"):
    assert torch.equal(it1[key], teacher_sd[key]) and not torch.equal(it2[key], teacher_sd[key]), key
  assert not torch.equal(it1["depth_encoder.gru.weight_hh"], it2["depth_encoder.gru.weight_hh"])
  # the student started as the teacher: its backbone took the teacher's shapes (hidden_dims [32] above)
  assert ckpt3["student_cfg"]["mlp_dims"] == [32] and ckpt3["student_cfg"]["history_latent_dim"] == 20

  half = run(*common, "--teacher", teacher["run_dir"], "--name", "chained", "--iterations", 2)
  resumed = run(*common, "--resume", half["run_dir"], "--iterations", 3)  # the checkpoint names the teacher
  assert resumed["iterations_done"] == 1 and resumed["total_iterations"] == 3
  a = torch.load(run_dir / "model_3.pt", weights_only=True)
  b = torch.load(Path(half["run_dir"]) / "model_3.pt", weights_only=True)
  for key in ("student_state_dict", "optimizer_state_dict", "hidden", "latent_yaw", "env_state", "rng_state", "iter",
              "tot_steps"):
    assert_identical(a[key], b[key], key)
  # the checkpoint's runtime equals the export, and it clips as the teacher trained (inherited by the student)
  teacher_clip = yaml.safe_load((configs / "teacher.yaml").read_text())["env"]["parkour"]["clip_actions"]
  assert a["action_clip"] == teacher_clip == 4.8 == a["teacher"]["action_clip"]
  policy = ParkourPolicy.load(run_dir)
  assert policy.clip_actions == teacher_clip
  x = {"proprio": torch.randn(2, 53), "depth": torch.rand(2, 16, 24) - 0.5, "history": torch.randn(2, 530),
       "depth_fresh": torch.ones(2, dtype=torch.bool), "goal_direction": torch.randn(2, 1)}
  h0, ly0 = policy.actor.initial_state(2)
  scripted = stud(x["depth"], torch.ones(2), x["proprio"], x["history"], x["goal_direction"], ly0, h0)[0]
  scripted = scripted.clamp(-teacher_clip, teacher_clip)
  assert torch.allclose(policy.act(x), scripted, atol=1e-6)
  # the deployable copy: no optimizer/env/RNG state, same policy
  from parkoursafe.rl.models.student import save_deployable_student
  slim = save_deployable_student(run_dir / "model_3.pt", tmp_path / "ship" / "student.pt")
  assert "optimizer_state_dict" not in torch.load(slim, weights_only=True)
  assert slim.stat().st_size < (run_dir / "model_3.pt").stat().st_size / 2
  assert torch.allclose(ParkourPolicy.load(slim).act(x), ParkourPolicy.load(run_dir).act(x))  # both fresh: same first step
  assert ParkourPolicy.load(slim).clip_actions == teacher_clip
  # ... and its float16 copy: half the file, float32 parameters, actions within the weights' rounding
  half = save_deployable_student(run_dir / "model_3.pt", tmp_path / "ship16" / "student.pt", dtype="float16")
  assert torch.load(half, weights_only=True)["stored_dtype"] == "float16"
  assert half.stat().st_size < 0.6 * slim.stat().st_size
  p16 = ParkourPolicy.load(half)
  assert all(t.dtype == torch.float32 for t in p16.actor.state_dict().values() if t.is_floating_point())
  a32, a16 = ParkourPolicy.load(slim).act(x), p16.act(x)
  assert not torch.equal(a32, a16) and torch.allclose(a32, a16, atol=2e-2)
  with pytest.raises(ValueError, match="dtype"):
    save_deployable_student(run_dir / "model_3.pt", tmp_path / "bad.pt", dtype="bfloat8")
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
  assert json.loads((run_dir / "eval.json").read_text())["student_checkpoint_sha256"] == sha  # the record holds it too
  assert "kind-and-level cells:" in (run_dir / "eval_by_level.md").read_text()
  # --eval-seed: the same comparison on other worlds, into files of its own (the first record stays)
  first = (run_dir / "eval.json").read_bytes()
  other = run(*common, "--resume", run_dir, "--eval-only", "--eval-episodes", 4, "--eval-seed", 777)
  assert other["seed"] == 777 and json.loads((run_dir / "eval_seed777.json").read_text())["seed"] == 777
  assert "seed 777" in (run_dir / "eval_by_level_seed777.md").read_text() and (run_dir / "eval_seed777.md").exists()
  assert (run_dir / "eval.json").read_bytes() == first and json.loads(first)["seed"] == 12345
  train_seed = json.loads((run_dir / "config_resolved.json").read_text())["env"]["seed"]
  with pytest.raises(ValueError, match="training seed"):
    run(*common, "--resume", run_dir, "--eval-only", "--eval-episodes", 4, "--eval-seed", train_seed)
  with pytest.raises(ValueError, match="--eval-seed is for"):
    run(*common, "--resume", run_dir, "--iterations", 4, "--eval-seed", 777)

  # --init-from: a new student whose depth encoder starts as an earlier student's (its float16 deployable copy,
  # negated: as far from this seed's initial weights as the weights are large); after one iteration, in
  # which the encoder alone learns, that encoder is still near its source and the backbone is the teacher's
  data = torch.load(half, weights_only=True)
  for k in data["student_state_dict"]:
    if k.startswith("depth_encoder."):
      data["student_state_dict"][k] *= -1
  torch.save(data, tmp_path / "far.pt")
  far = tmp_path / "far.pt"
  warm = run(*common, "--teacher", teacher["run_dir"], "--name", "warm", "--iterations", 1, "--init-from", far)
  assert warm["depth_encoder_from"] == {"path": str(far), "sha256": hashlib.sha256(far.read_bytes()).hexdigest()}
  gap = lambda name, key: (torch.load(tmp_path / name / "model_1.pt", weights_only=True)["student_state_dict"][key]  # noqa: E731
                           - data["student_state_dict"][key].float()).norm()
  assert gap("warm", "depth_encoder.combine.0.weight") < 0.05 * gap("straight", "depth_encoder.combine.0.weight")
  assert gap("warm", "depth_encoder.combine.0.weight") > 0  # and it learnt
  it1 = torch.load(tmp_path / "warm" / "model_1.pt", weights_only=True)["student_state_dict"]
  assert torch.equal(it1["mlp.0.weight"], teacher_sd["mlp.0.weight"])
  with pytest.raises(ValueError, match="--init-from starts a new student"):
    run(*common, "--resume", Path(warm["run_dir"]), "--iterations", 2, "--init-from", half)
  with pytest.raises(CheckpointError):
    run(*common, "--teacher", teacher["run_dir"], "--name", "not_a_student", "--iterations", 1,
        "--init-from", Path(teacher["run_dir"]) / "model_1.pt")
  assert not (tmp_path / "not_a_student").exists()


def test_depth_encoder_warm_start_copies_only_the_encoder_and_checks_shapes():
  cfg = StudentConfig(depth_height=16, depth_width=24, conv_channels=(4, 4, 4), gru_hidden=16)
  torch.manual_seed(0)
  src, dst = StudentActor(cfg), StudentActor(cfg)
  before = {k: v.clone() for k, v in dst.state_dict().items()}
  half = {k: v.half() for k, v in src.state_dict().items()}
  dst.load_depth_encoder({"student_state_dict": half}, "src.pt")
  for k, v in dst.state_dict().items():
    if k.startswith("depth_encoder."):
      assert v.dtype == torch.float32 and torch.equal(v, half[k].float()), k
    else:
      assert torch.equal(v, before[k]), f"{k} is not the depth encoder's"
  other = StudentActor(StudentConfig(depth_height=16, depth_width=24, conv_channels=(4, 4, 4), gru_hidden=8))
  with pytest.raises(CheckpointError, match=r"other.pt: its depth encoder does not fit .*gru"):
    other.load_depth_encoder({"student_state_dict": src.state_dict()}, "other.pt")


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


def test_exported_student_refuses_frames_of_another_size(tmp_path):
  from parkoursafe.rl.models.student import export_student

  actor = small_student()
  stud = torch.jit.load(str(export_student(actor, tmp_path, onnx=False)["student"]))
  h, ly = actor.initial_state(2)
  args = (torch.ones(2), torch.zeros(2, 53), torch.zeros(2, 530), torch.zeros(2, 1), ly, h)
  assert stud(torch.zeros(2, 16, 24), *args)[0].shape == (2, 12)
  with pytest.raises(Exception, match="the encoder takes"):
    stud(torch.zeros(2, 58, 87), *args)


def lead_in_student_config(configs, tmp_path, **lead_in) -> Path:
  """The test student config with the avoid policy driving the start of every hurdle episode."""
  cfg = yaml.safe_load((configs / "student.yaml").read_text())
  cfg["env"]["obs"]["use_rays"] = True
  cfg["env"]["task"]["episode_length_s"] = 2.0  # long enough to reach the first hurdle under the avoid policy
  cfg["distill"]["lead_in"] = {"avoid_policy": str(ROOT / "assets" / "policies" / "avoid" / "policy.pt"),
                               "kinds": ["hurdles"], **lead_in}
  path = tmp_path / "lead_in.yaml"
  path.write_text(yaml.safe_dump(cfg))
  return path


def test_student_lead_in_steps_the_avoid_policy_then_the_student(configs, tmp_path):
  from parkoursafe.cli.train_parkour import TrainParkourStudentConfig, with_teacher_clip
  from parkoursafe.config import load
  from parkoursafe.envs.parkour import ParkourEnv
  from parkoursafe.rl.runners.distill import DistillRunner, load_teacher
  from parkoursafe.terrain.ahead import next_box_gap

  mod = load_script()
  teacher = mod.main(["--phase", "teacher", "--config", str(configs / "teacher.yaml"), "--device", "cpu",
                      "--run-root", str(tmp_path), "--name", "teacher", "--iterations", "1"])["run_dir"]
  path = lead_in_student_config(configs, tmp_path, fraction=1.0, handover_distance=[1.0, 2.0])
  cfg = with_teacher_clip(load(TrainParkourStudentConfig, path), path, teacher)
  env = ParkourEnv(cfg.env, device="cpu")
  actor, _ = load_teacher(teacher, env.get_observations(), "cpu")
  runner = DistillRunner(env, actor, dataclasses.replace(cfg.distill, teacher_steps_iterations=0), device="cpu")
  lead = runner.lead_in
  on_hurdles = env.bank_kind[env.sim.world_terrain] == env.bank.kind_index("hurdles")
  assert torch.equal(lead.driving, on_hurdles) and on_hurdles.any() and not on_hurdles.all()
  seen = []
  step = env.step

  def recording_step(actions):
    obs = env.get_observations()
    terrain = env.sim.world_terrain
    gap, _ = next_box_gap(lead.x_start[terrain], lead.x_end[terrain], lead.active[terrain], env.base_pos[:, 0])
    seen.append((lead.driving.clone(), actions.clone(), lead.act(obs), gap, lead.handover_at.clone()))
    return step(actions)

  env.step = recording_step
  for _ in range(15):  # 1.8 s
    runner._rollout_and_update()
  driving = torch.stack([d for d, *_ in seen])
  assert driving.any() and (~driving).any()
  for d, actions, avoid, gap, at in seen:
    assert torch.equal(actions[d], avoid[d])  # the avoid policy's actions where it drives
    assert (gap[d] >= at[d]).all()  # ... and only until the next box comes within the drawn distance
  handed = driving[:-1] & ~driving[1:]  # a world's lead-in ends once, at a hand-over or its episode's end
  assert handed.any()


def test_student_lead_in_resumes_exactly_and_names_its_avoid_policy(configs, tmp_path):
  import hashlib

  mod = load_script()
  run = lambda *a: mod.main([*map(str, a)])  # noqa: E731
  teacher = run("--phase", "teacher", "--config", configs / "teacher.yaml", "--device", "cpu", "--run-root", tmp_path,
                "--name", "teacher", "--iterations", 1)["run_dir"]
  path = lead_in_student_config(configs, tmp_path, fraction=0.5)
  common = ["--phase", "student", "--config", path, "--device", "cpu", "--run-root", tmp_path, "--teacher", teacher]
  straight = Path(run(*common, "--name", "straight", "--iterations", 3)["run_dir"])
  half = Path(run(*common, "--name", "half", "--iterations", 2)["run_dir"])
  run("--phase", "student", "--resume", half, "--iterations", 3, "--device", "cpu")
  a = torch.load(straight / "model_3.pt", weights_only=True)
  b = torch.load(half / "model_3.pt", weights_only=True)
  for key in ("student_state_dict", "optimizer_state_dict", "hidden", "env_state", "lead_in_state", "iter"):
    assert_identical(a[key], b[key], key)
  avoid = ROOT / "assets" / "policies" / "avoid" / "policy.pt"
  assert a["lead_in"]["avoid_sha256"] == hashlib.sha256(avoid.read_bytes()).hexdigest()
  # a checkpoint written without the lead-in cannot resume a run with it
  plain = Path(run("--phase", "student", "--config", configs / "student.yaml", "--device", "cpu", "--run-root", tmp_path,
                   "--teacher", teacher, "--name", "plain", "--iterations", 1)["run_dir"])
  from parkoursafe.cli.train_parkour import TrainParkourStudentConfig, with_teacher_clip
  from parkoursafe.config import load
  from parkoursafe.envs.parkour import ParkourEnv
  from parkoursafe.rl.runners.distill import DistillRunner, load_teacher

  cfg = with_teacher_clip(load(TrainParkourStudentConfig, path), path, teacher)
  env = ParkourEnv(cfg.env, device="cpu")
  runner = DistillRunner(env, load_teacher(teacher, env.get_observations(), "cpu")[0], cfg.distill, device="cpu")
  with pytest.raises(CheckpointError, match="without distill.lead_in"):
    runner.load(plain / "model_1.pt")


def test_lead_in_config_fails_on_bad_values(tmp_path):
  from parkoursafe.rl.runners.lead_in import AvoidLeadInConfig

  with pytest.raises(ValueError, match="handover_distance"):
    AvoidLeadInConfig(avoid_policy="x.pt", handover_distance=(2.0, 1.0))
  with pytest.raises(ValueError, match="kinds"):
    AvoidLeadInConfig(avoid_policy="x.pt", kinds=())
  env = parkour_env(use_rays=True)
  from parkoursafe.rl.runners.lead_in import AvoidLeadIn

  avoid = str(ROOT / "assets" / "policies" / "avoid" / "policy.pt")
  with pytest.raises(ValueError, match=r"\['steps'\] not among the env's terrain kinds"):
    AvoidLeadIn(AvoidLeadInConfig(avoid_policy=avoid, kinds=("steps",)), env, "cpu")
  with pytest.raises(ValueError, match="use_rays"):
    AvoidLeadIn(AvoidLeadInConfig(avoid_policy=avoid), parkour_env(), "cpu")
