"""PPO-Lagrangian: Lagrange multipliers, cost GAE, combined advantage, end-to-end on a toy CMDP.

The toy env lives here (tests only; parkoursafe.rl never imports a concrete env) and is reused by
tests/test_rl_runner.py.
"""

from __future__ import annotations

import contextlib
import io
import math
import warnings

import pytest
import torch
from tensordict import TensorDict

from rsl_rl.env import VecEnv

from parkoursafe.config import ConfigError, from_dict
from parkoursafe.config import load as load_config
from parkoursafe.rl import (
  Lagrangian,
  LagrangianConfig,
  PIDLagrangian,
  PPOLagrangianConfig,
  PPOLagrangianRunner,
  combine_advantages,
  compute_gae,
  make_lagrangian,
)

warnings.filterwarnings("ignore", message=".*obs_groups.*")


# ------------------------------------------------------------------------------------------------
# Toy constrained task


class PointEnv(VecEnv):
  """A 1-D point whose action is its velocity v (clipped to +-3).

  Reward ``v - v^2 / 2`` per step rewards speed (best at v = 1); cost 1 per step while the point is
  inside the danger region x > ``danger``. Episodes last ``episode_length`` steps and end as true
  terminations (the elapsed time is observed), so ``time_outs`` is all False. The unconstrained
  optimum (v = 1) enters the region at step 5 and pays ~15 per episode; a cost limit of 5 forces
  the point to slow down (e.g. v = 1/3). ``nan_at_step`` poisons a reward from that env step on.
  """

  def __init__(self, num_envs=64, episode_length=20, danger=5.0, seed=0, nan_at_step=None):
    self.num_envs, self.num_actions = num_envs, 1
    self.max_episode_length = episode_length
    self.device, self.cfg = "cpu", {"danger": danger}
    self.danger = danger
    self.gen = torch.Generator().manual_seed(seed)
    self.x = torch.zeros(num_envs)
    self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long)
    self.nan_at_step, self.num_steps = nan_at_step, 0
    self._reset(torch.ones(num_envs, dtype=torch.bool))

  def _reset(self, mask):
    self.x[mask] = 0.5 * torch.rand(int(mask.sum()), generator=self.gen) - 0.25
    self.episode_length_buf[mask] = 0

  def get_observations(self):
    t = self.episode_length_buf.float() / self.max_episode_length
    return TensorDict({"policy": torch.stack([self.x / self.danger, t], -1)}, batch_size=[self.num_envs])

  def step(self, actions):
    v = actions[:, 0].clamp(-3.0, 3.0)
    self.x += v
    rewards = v - 0.5 * v * v
    cost = (self.x > self.danger).float()
    self.episode_length_buf += 1
    dones = self.episode_length_buf >= self.max_episode_length
    self._reset(dones)
    self.num_steps += 1
    if self.nan_at_step is not None and self.num_steps >= self.nan_at_step:
      rewards[0] = float("nan")
    extras = {"cost": cost, "time_outs": torch.zeros_like(dones), "log": {"/toy/x": self.x.mean()}}
    return self.get_observations(), rewards, dones, extras

  def state_dict(self):
    return {"x": self.x.clone(), "t": self.episode_length_buf.clone(), "gen": self.gen.get_state(), "n": self.num_steps}

  def load_state_dict(self, state):
    self.x.copy_(state["x"])
    self.episode_length_buf.copy_(state["t"])
    self.gen.set_state(state["gen"])
    self.num_steps = int(state["n"])


def toy_train_cfg(cost_limit=5.0, lambda_lr=0.05, lambda_init=0.001, seed=0, **alg) -> dict:
  return {
    "seed": seed,
    "num_steps_per_env": 20,
    "save_interval": 1000,
    "print_progress": False,
    "obs_groups": {"actor": ["policy"], "critic": ["policy"]},
    "actor": {
      "class_name": "MLPModel",
      "hidden_dims": [32, 32],
      "activation": "elu",
      "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.3, "learn_std": False},
    },
    "critic": {"class_name": "MLPModel", "hidden_dims": [32, 32], "activation": "elu"},
    "cost_critic": {"class_name": "MLPModel", "hidden_dims": [16], "activation": "elu"},
    "algorithm": {
      "learning_rate": 3e-3,
      "num_learning_epochs": 5,
      "num_mini_batches": 4,
      "entropy_coef": 0.0,
      "safety_cfg": {"lagrangian": {"cost_limit": cost_limit, "lr": lambda_lr, "init": lambda_init}},
      **alg,
    },
  }


def make_runner(env=None, log_dir=None, **cfg_kwargs) -> PPOLagrangianRunner:
  env = env or PointEnv()
  with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the models and obs sets
    return PPOLagrangianRunner(env, toy_train_cfg(**cfg_kwargs), log_dir=log_dir)


# ------------------------------------------------------------------------------------------------
# Lagrange multiplier


def test_lagrangian_sgd_step_is_exact_gradient_descent():
  lag = Lagrangian(init=1.0, lr=0.1, cost_limit=25.0, optimizer="sgd")
  assert lag.update(30.0) is True
  assert lag.value == pytest.approx(1.0 + 0.1 * (30.0 - 25.0))  # d(-lambda (J - d))/dlambda = -(J - d)
  assert lag.update(20.0)
  assert lag.value == pytest.approx(1.5 - 0.5)
  assert lag.num_updates == 2 and lag.last_cost == 20.0


def test_lagrangian_adam_direction_clamp_and_skip():
  lag = Lagrangian()  # OmniSafe defaults
  assert (lag.value, lag.cost_limit, lag.lr, lag.optimizer_name) == (pytest.approx(0.001), 25.0, 0.035, "adam")
  values = [lag.value]
  for _ in range(10):  # cost above the limit: lambda grows, by about lr per step with Adam
    assert lag.update(40.0)
    values.append(lag.value)
  assert all(b > a for a, b in zip(values, values[1:]))
  assert values[-1] == pytest.approx(0.001 + 10 * 0.035, rel=0.05)
  peak = lag.value
  for _ in range(40):  # below the limit: shrinks (after Adam's momentum turns), never below 0
    lag.update(5.0)
    assert lag.value >= 0.0
  assert lag.value < peak and lag.value == 0.0  # projected onto lambda >= 0

  before = lag.state_dict()
  assert lag.update(None) is False  # no finished episode: no update at all
  assert lag.value == 0.0 and lag.num_updates == before["num_updates"]

  fresh = Lagrangian(init=0.5)
  for _ in range(3):
    fresh.update(0.0)
  assert fresh.value < 0.5


def test_lagrangian_max_lambda_and_state_roundtrip():
  lag = Lagrangian(init=0.0, lr=1.0, optimizer="sgd", max_lambda=2.0, cost_limit=0.0)
  lag.update(10.0)
  assert lag.value == 2.0
  a = Lagrangian(init=0.3)
  for c in (40.0, 30.0, 10.0):
    a.update(c)
  b = Lagrangian(init=0.9)
  b.load_state_dict(a.state_dict())
  for c in (50.0, 0.0, 26.0):
    a.update(c)
    b.update(c)
    assert a.value == b.value
  with pytest.raises(ValueError):
    PIDLagrangian().load_state_dict(a.state_dict())
  with pytest.raises(ValueError):
    a.update(float("nan"))


def test_pid_lagrangian_response():
  # P only, no smoothing: lambda = Kp * (J - d), clamped at 0
  p = PIDLagrangian(kp=0.5, ki=0.0, kd=0.0, cost_limit=10.0, init=0.0, delta_p_ema_alpha=0.0)
  p.update(14.0)
  assert p.value == pytest.approx(2.0)
  p.update(6.0)
  assert p.value == 0.0

  # I only: integrates the error; the integral is clamped at 0, so a long safe phase does not
  # wind up a negative integral and a later violation raises lambda at once
  i = PIDLagrangian(kp=0.0, ki=0.1, kd=0.0, cost_limit=10.0, init=0.0)
  for _ in range(3):
    i.update(20.0)
  assert i.value == pytest.approx(3.0)
  for _ in range(100):
    i.update(0.0)
  assert i.value == 0.0 and i.integral == 0.0
  i.update(15.0)
  assert i.value == pytest.approx(0.5)

  # D only, raw costs (no smoothing), delay 1: responds to a rising cost, not to a falling one
  d = PIDLagrangian(kp=0.0, ki=0.0, kd=1.0, d_delay=1, cost_limit=100.0, init=0.0, delta_d_ema_alpha=0.0)
  d.update(5.0)
  assert d.value == pytest.approx(5.0)  # first difference against the initial 0
  d.update(8.0)
  assert d.value == pytest.approx(3.0)
  d.update(2.0)
  assert d.value == 0.0

  # full controller: lambda rises while the cost is above the limit, falls once it is below
  pid = PIDLagrangian(kp=0.1, ki=0.01, kd=0.01, cost_limit=25.0)
  for _ in range(20):
    pid.update(60.0)
  high = pid.value
  assert high > 0.001
  for _ in range(20):
    pid.update(0.0)
  assert pid.value < high
  assert pid.update(None) is False

  # state round trip reproduces the trajectory (incl. the D-term history)
  other = PIDLagrangian(kp=0.1, ki=0.01, kd=0.01, cost_limit=25.0)
  other.load_state_dict(pid.state_dict())
  for c in (30.0, 70.0, 10.0):
    pid.update(c)
    other.update(c)
    assert pid.value == other.value


def test_lagrangian_config_validation_and_factory():
  cfg = from_dict(PPOLagrangianConfig, {"lagrangian": {"method": "pid", "cost_limit": 10, "pid": {"kp": 0.2}}})
  lag = make_lagrangian(cfg.lagrangian)
  assert isinstance(lag, PIDLagrangian) and lag.kp == 0.2 and lag.cost_limit == 10.0
  assert isinstance(make_lagrangian(LagrangianConfig()), Lagrangian)
  with pytest.raises(ConfigError, match="lagrangian.cost_lmit"):
    from_dict(PPOLagrangianConfig, {"lagrangian": {"cost_lmit": 3}})
  with pytest.raises(ConfigError, match="lagrangian.lr"):
    from_dict(PPOLagrangianConfig, {"lagrangian": {"lr": -1.0}})
  with pytest.raises(ConfigError, match="cost_advantage_normalization"):
    from_dict(PPOLagrangianConfig, {"cost_advantage_normalization": "zscore"})
  with pytest.raises(ConfigError, match="lagrangian"):
    from_dict(PPOLagrangianConfig, {"lagrangian": {"init": 3.0, "max_lambda": 1.0}})


def test_safety_config_from_yaml(tmp_path):
  path = tmp_path / "avoid_ppo_lag.yaml"
  path.write_text(
    "lagrangian:\n  method: pid\n  cost_limit: 3.0\n  pid: {kp: 0.2, ki: 0.02}\n"
    "cost_gamma: 0.95\ncost_advantage_normalization: center\nepisode_cost_window: 4\n"
  )
  cfg = load_config(PPOLagrangianConfig, path)
  runner = make_runner(safety_cfg=cfg)
  alg = runner.alg
  assert isinstance(alg.lagrangian, PIDLagrangian) and alg.cost_limit == 3.0 and alg.lagrangian.ki == 0.02
  assert alg.cost_gamma == 0.95 and alg.cost_lam == alg.lam == 0.95
  assert alg.cost_advantage_normalization == "center" and alg.cost_tracker.window == 4
  path.write_text("lagrangian:\n  cost_limit: -1\n")
  with pytest.raises(ConfigError, match=r"avoid_ppo_lag.yaml: key 'lagrangian.cost_limit'"):
    load_config(PPOLagrangianConfig, path)


# ------------------------------------------------------------------------------------------------
# Advantages and returns


def test_combined_advantage_matches_hand_computation():
  a_r = torch.tensor([1.0, 2.0, 3.0, 4.0]).view(4, 1, 1)
  a_c = torch.tensor([0.0, 0.0, 1.0, 3.0]).view(4, 1, 1)
  # z-scores (unbiased std): A_r: mean 2.5, std sqrt(5/3); A_c: mean 1, std sqrt(2)
  zr = [(x - 2.5) / math.sqrt(5.0 / 3.0) for x in (1, 2, 3, 4)]
  zc = [(x - 1.0) / math.sqrt(2.0) for x in (0, 0, 1, 3)]
  lam = 0.5
  expected = [(r - lam * c) / (1 + lam) for r, c in zip(zr, zc)]
  got = combine_advantages(a_r, a_c, lam).flatten().tolist()
  assert got == pytest.approx(expected, abs=1e-6)
  # "center" (OmniSafe): the cost advantage is only mean-centred
  expected_c = [(r - lam * (c - 1.0)) / (1 + lam) for r, c in zip(zr, (0, 0, 1, 3))]
  assert combine_advantages(a_r, a_c, lam, "center").flatten().tolist() == pytest.approx(expected_c, abs=1e-6)
  # lambda = 0 is PPO's normalised reward advantage
  assert combine_advantages(a_r, a_c, 0.0).flatten().tolist() == pytest.approx(zr, abs=1e-6)
  with pytest.raises(ValueError):
    combine_advantages(a_r, a_c, -0.1)


def _python_gae(rew, val, done, tout, last, gamma, lam):
  """rsl-rl's convention, element by element: bootstrap r += gamma * V(s_t) on time-outs."""
  T, N = len(rew), len(rew[0])
  ret = [[0.0] * N for _ in range(T)]
  for n in range(N):
    adv = 0.0
    for t in reversed(range(T)):
      r = rew[t][n] + gamma * val[t][n] * tout[t][n]
      nxt = last[n] if t == T - 1 else val[t + 1][n]
      nd = 1.0 - done[t][n]
      delta = r + nd * gamma * nxt - val[t][n]
      adv = delta + nd * gamma * lam * adv
      ret[t][n] = adv + val[t][n]
  return ret


def test_cost_gae_matches_python_loop_with_dones_and_time_outs():
  T, N = 7, 3
  env = PointEnv(num_envs=N)
  cfg_kw = dict(gamma=0.9, lam=0.8, safety_cfg={"cost_gamma": 0.7, "cost_lam": 0.6})
  cfg = toy_train_cfg()
  cfg["num_steps_per_env"] = T
  cfg["algorithm"].update(cfg_kw)
  cfg["algorithm"]["safety_cfg"]["lagrangian"] = {"cost_limit": 5.0}
  with contextlib.redirect_stdout(io.StringIO()):
    runner = PPOLagrangianRunner(env, cfg)
  alg = runner.alg
  g = torch.Generator().manual_seed(3)
  rewards = torch.randn(T, N, generator=g)
  costs = (torch.rand(T, N, generator=g) > 0.5).float() * 2.0
  dones = torch.zeros(T, N, dtype=torch.bool)
  touts = torch.zeros(T, N, dtype=torch.bool)
  dones[2, 0] = touts[2, 0] = True  # truncated: bootstrapped
  dones[4, 1] = True  # terminated: not bootstrapped
  dones[1, 2] = touts[1, 2] = True
  dones[5, 2] = True
  obs = env.get_observations()
  values = []
  with torch.inference_mode():
    for t in range(T):
      alg.act(obs)
      values.append(alg.transition.values.clone())
      obs = TensorDict({"policy": torch.randn(N, 2, generator=g)}, batch_size=[N])
      extras = {"cost": costs[t], "time_outs": touts[t]}
      alg.process_env_step(obs, rewards[t], dones[t], extras)
    alg.compute_returns(obs)
    last = alg.critic(obs)
  st = alg.storage
  values = torch.stack(values)  # (T, N, 2)
  assert torch.equal(st.values, values)
  lists = lambda x: x.double().tolist()  # noqa: E731
  exp_c = _python_gae(
    lists(costs), lists(values[..., 1]), lists(dones), lists(touts), lists(last[:, 1]), 0.7, 0.6
  )
  exp_r = _python_gae(
    lists(rewards), lists(values[..., 0]), lists(dones), lists(touts), lists(last[:, 0]), 0.9, 0.8
  )
  assert st.returns[..., 1].tolist() == [pytest.approx(row, abs=1e-5) for row in exp_c]
  assert st.returns[..., 0].tolist() == [pytest.approx(row, abs=1e-5) for row in exp_r]
  assert torch.allclose(st.cost_advantages[..., 0], st.returns[..., 1] - values[..., 1])
  # stored per-step costs include the time-out bootstrap c += gamma_c * V_c(s_t)
  assert st.costs[2, 0, 0].item() == pytest.approx(costs[2, 0].item() + 0.7 * values[2, 0, 1].item(), abs=1e-6)
  # the episode cost J_c uses the raw costs: env 1 finished at step 4, envs 0 and 2 at steps 2 / 1, 5
  tracker = alg.cost_tracker
  tracker.end_iteration()
  finished = [costs[:3, 0].sum(), costs[:5, 1].sum(), costs[:2, 2].sum(), costs[2:6, 2].sum()]
  assert tracker.last_count == 4
  assert tracker.mean() == pytest.approx(float(sum(finished)) / 4)


def test_compute_gae_no_dones_is_discounted_sum():
  rewards = torch.ones(4, 1, 1)
  values = torch.zeros(4, 1, 1)
  ret, adv = compute_gae(rewards, values, torch.zeros(4, 1, 1), torch.zeros(1, 1), gamma=0.5, lam=1.0)
  assert ret.flatten().tolist() == pytest.approx([1.875, 1.75, 1.5, 1.0])
  assert torch.equal(adv, ret)


def test_update_steps_lambda_and_combines_advantages():
  runner = make_runner(lambda_init=0.2, lambda_lr=0.1)
  alg = runner.alg
  runner.learn(1)
  stats = alg.safety_stats
  assert stats["lambda_updated"] == 1.0 and stats["episodes_this_iteration"] == 64
  assert stats["episode_cost"] is not None and stats["cost_limit"] == 5.0
  st = alg.storage
  expect = combine_advantages(st.reward_advantages, st.cost_advantages, alg.lagrangian.value)
  assert torch.equal(st.advantages, expect)
  # the value loss PPO optimised is the mean of the two heads' losses
  both = 0.5 * (alg.last_losses["value"] + alg.last_losses["cost_value"])
  assert alg.last_ppo_value_loss == pytest.approx(both, rel=1e-4)
  assert alg.value_loss_coef == 2.0 * alg.reward_value_loss_coef


def test_lambda_update_skipped_until_an_episode_finishes():
  cfg_runner = make_runner(env=PointEnv(episode_length=50), lambda_init=0.3)
  alg = cfg_runner.alg
  cfg_runner.learn(2)  # 40 steps < 50: no episode finished yet
  assert alg.lagrangian.num_updates == 0 and alg.lagrangian.value == pytest.approx(0.3)
  assert alg.safety_stats["episode_cost"] is None and alg.safety_stats["lambda_updated"] == 0.0
  cfg_runner.learn(1)  # 60 steps: every env finished one episode
  assert alg.lagrangian.num_updates == 1 and alg.safety_stats["episodes_this_iteration"] == 64


def test_missing_cost_and_unsupported_options_raise():
  runner = make_runner()
  alg = runner.alg
  obs = runner.env.get_observations()
  with torch.inference_mode():
    alg.act(obs)
    with pytest.raises(KeyError, match=r"extras\['cost'\]"):
      alg.process_env_step(obs, torch.zeros(64), torch.zeros(64, dtype=torch.bool), {"time_outs": torch.zeros(64)})
    with pytest.raises(ValueError, match="shape"):
      alg.process_env_step(obs, torch.zeros(64), torch.zeros(64, dtype=torch.bool), {"cost": torch.zeros(3)})
  with pytest.raises(ValueError, match="normalize_advantage_per_mini_batch"):
    make_runner(normalize_advantage_per_mini_batch=True)
  with pytest.raises(ConfigError, match="safety_cfg"):
    make_runner(safety_cfg={"cost_gama": 0.9})


# ------------------------------------------------------------------------------------------------
# End to end


def _evaluate_episode_cost(runner, seed=123, episodes=2):
  env = PointEnv(seed=seed)
  obs = env.get_observations()
  running, finished = torch.zeros(env.num_envs), []
  torch.manual_seed(seed)
  with torch.inference_mode():
    for _ in range(episodes * env.max_episode_length):
      obs, _, dones, extras = env.step(runner.alg.actor(obs, stochastic_output=True))
      running += extras["cost"]
      finished += running[dones].tolist()
      running[dones] = 0.0
  return sum(finished) / len(finished)


LIMIT, ITERATIONS = 5.0, 60


@pytest.fixture(scope="module")
def unconstrained_episode_cost() -> float:
  """Unconstrained PPO: the same algorithm with lambda pinned at 0 (the advantage is PPO's)."""
  ppo = make_runner(lambda_init=0.0, lambda_lr=0.0, cost_limit=LIMIT)
  ppo.learn(ITERATIONS)
  assert ppo.alg.lagrangian.value == 0.0
  j_ppo = _evaluate_episode_cost(ppo)
  assert j_ppo > LIMIT + 5.0, f"the unconstrained optimum should violate the limit, J_c = {j_ppo:.2f}"
  return j_ppo


def test_ppo_lagrangian_pulls_episode_cost_towards_the_limit(unconstrained_episode_cost):
  j_ppo = unconstrained_episode_cost
  lag = make_runner(lambda_init=0.001, lambda_lr=0.05, cost_limit=LIMIT)
  lambdas, costs = [], []
  for _ in range(ITERATIONS):
    lag.learn(1)
    lambdas.append(lag.alg.lagrangian.value)
    costs.append(lag.alg.safety_stats["episode_cost"])
  j_lag = _evaluate_episode_cost(lag)

  # lambda rises while the cost is above the limit (the first stretch above it; Adam's momentum
  # lags a change of sign by a few iterations, so lambda may sit at 0 for the first ones)
  first = next(i for i, c in enumerate(costs) if c > LIMIT)
  stretch = first
  while stretch + 1 < ITERATIONS and costs[stretch + 1] > LIMIT:
    stretch += 1
  assert stretch - first > 10
  assert all(lambdas[i] >= lambdas[i - 1] for i in range(max(first, 1), stretch + 1))
  assert all(lambdas[i] > lambdas[i - 1] for i in range(first + 5, stretch + 1))
  assert lambdas[stretch] > lambdas[first] + 1.0
  # and the constrained policy ends closer to the limit than PPO's (here: it overshoots towards 0,
  # the usual oscillation of the gradient multiplier, which lags the cost)
  assert abs(j_lag - LIMIT) < abs(j_ppo - LIMIT) - 2.0, (j_lag, j_ppo)


def test_pid_lagrangian_settles_near_the_limit(unconstrained_episode_cost):
  pid_cfg = {"kp": 0.2, "ki": 0.02, "kd": 0.0, "delta_p_ema_alpha": 0.5}
  cfg = toy_train_cfg()
  cfg["algorithm"]["safety_cfg"]["lagrangian"] = {"method": "pid", "cost_limit": LIMIT, "pid": pid_cfg}
  with contextlib.redirect_stdout(io.StringIO()):
    runner = PPOLagrangianRunner(PointEnv(), cfg)
  assert isinstance(runner.alg.lagrangian, PIDLagrangian)
  runner.learn(ITERATIONS)
  j_pid = _evaluate_episode_cost(runner)
  assert abs(j_pid - LIMIT) < 2.5, j_pid  # damped: ends near the limit instead of overshooting
  assert abs(j_pid - LIMIT) < abs(unconstrained_episode_cost - LIMIT) - 5.0


def test_cost_limit_curriculum_by_hand():
  # SGD, lr 0.1: lambda += 0.1 * (J_c - d_k) with d_k = 5 + (1 - 5) * min(1, k / 4)
  lag = make_lagrangian(from_dict(LagrangianConfig, {"cost_limit": 1.0, "cost_limit_start": 5.0,
                                                     "cost_limit_anneal_updates": 4, "optimizer": "sgd",
                                                     "lr": 0.1, "init": 1.0}))
  lam, used = 1.0, []
  for k in range(6):
    d = 5.0 + (1.0 - 5.0) * min(1.0, k / 4)
    lam = max(0.0, lam + 0.1 * (3.0 - d))
    lag.update(3.0)
    used.append(lag.cost_limit)
    assert lag.value == pytest.approx(lam)
  assert used == pytest.approx([5.0, 4.0, 3.0, 2.0, 1.0, 1.0])
  # a skipped update (no finished episode) does not advance the curriculum
  assert not lag.update(None) and lag.num_updates == 6
  # resume: the schedule follows the restored update count
  fresh = make_lagrangian(from_dict(LagrangianConfig, {"cost_limit": 1.0, "cost_limit_start": 5.0,
                                                       "cost_limit_anneal_updates": 4, "optimizer": "sgd", "lr": 0.1}))
  state = make_lagrangian(from_dict(LagrangianConfig, {"cost_limit": 1.0, "cost_limit_start": 5.0,
                                                       "cost_limit_anneal_updates": 4, "optimizer": "sgd", "lr": 0.1}))
  state.update(3.0)
  state.update(3.0)
  fresh.load_state_dict(state.state_dict())
  assert fresh.cost_limit == pytest.approx(3.0)
  # the PID multiplier takes the same schedule
  pid = make_lagrangian(from_dict(LagrangianConfig, {"method": "pid", "cost_limit": 1.0, "cost_limit_start": 3.0,
                                                     "cost_limit_anneal_updates": 2}))
  pid.update(0.0)
  pid.update(0.0)
  pid.update(0.0)
  assert pid.cost_limit == pytest.approx(1.0)
