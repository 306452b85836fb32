"""eval/cost_breakdown.py: the per-source split of Eq. 16 adds up to the env's own cost."""

import torch

from parkoursafe.envs.avoid import COST_SOURCES, AvoidEnv, AvoidEnvConfig
from parkoursafe.envs.nav import NavTaskConfig
from parkoursafe.eval.cost_breakdown import cost_breakdown, format_table
from parkoursafe.terrain.config import ObstacleTrackConfig, TerrainBankConfig, TerrainConfig

N = 6


def make_env(seed=0):
  # boxes 1 m ahead and flailing actions: falls, body and foot contacts within a second or two
  terrain = TerrainBankConfig(kinds=("obstacle_track", "flat"), num_levels=1, num_variants=3, seed=0,
                              terrain=TerrainConfig(max_boxes=2, obstacle_track=ObstacleTrackConfig(x_range=(1.0, 1.0))))
  task = NavTaskConfig(episode_length_s=1.5, timer_randomization_s=0.0)
  return AvoidEnv(AvoidEnvConfig(num_envs=N, seed=seed, terrain=terrain, task=task), device="cpu")


def flailing(seed):
  g = torch.Generator().manual_seed(seed)
  return lambda obs: 4.0 * torch.randn(N, 12, generator=g)


def test_cost_sources_are_the_split_of_each_steps_cost():
  env, act = make_env(), flailing(0)
  assert COST_SOURCES == ("trunk", "thigh", "calf", "foot_side")
  seen = torch.zeros(len(COST_SOURCES))
  obs = env.get_observations()
  for _ in range(150):
    obs, _, dones, extras = env.step(act(obs))
    s = env.cost_sources
    info = extras["episode_end"]
    failure = (info["terminated"] & ~info["time_out"]).float()
    # Eq. 16 per step: any body group + any foot on a box side + a failure termination
    expected = s[:, :3].any(1).float() + s[:, 3].float() + failure
    assert torch.equal(extras["cost"], expected)
    seen += s.float().sum(0)
  assert seen[2] > 0 and seen.sum() > seen[2], "the rollout must exercise more than one source"


def test_breakdown_records_one_episode_per_world_and_bounds_its_cost():
  env = make_env(seed=1)
  ep = cost_breakdown(env, flailing(1), steps=200)
  assert len(ep["cost"]) == N  # 1.5-s episodes all end within 200 steps
  sources = torch.stack([ep[s] for s in COST_SOURCES], 1)
  body_any_max = sources[:, :3].sum(1)  # a step with two groups in contact counts once in the cost
  assert (ep["cost"] <= body_any_max + sources[:, 3] + ep["terminated"] + 1e-6).all()
  assert (ep["cost"] >= sources.max(1).values).all()
  assert set(ep["kind"].tolist()) <= {0.0, 1.0}
  table = format_table(ep, ("obstacle_track", "flat"), "flailing")
  assert f"| all | {N} |" in table and "calf steps" in table
