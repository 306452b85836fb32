"""ROA (rl/algorithms/roa.py): losses and schedule by hand, the loss injection into PPO's backward, the actor
and its export, the adaptation step, PPO updates with lambda > 0, save/load."""

from __future__ import annotations

import copy

import pytest
import torch
from tensordict import TensorDict

from rsl_rl.models import MLPModel
from rsl_rl.storage import RolloutStorage

from parkoursafe.rl.algorithms.roa import (
  ROAActor,
  ROAConfig,
  ROAPPO,
  RegularizationSchedule,
  StateHistoryEncoder,
  action_bound_loss,
  adaptation_loss,
  add_loss,
  latent_gap,
  make_history_encoder,
  regularization_loss,
  teacher_policy,
)

N, PROP, SCAN, PRIV, H = 16, 53, 132, 29, 10
GROUPS = {"actor": ["proprio", "scan", "priv", "history", "lin_vel"], "critic": ["proprio", "scan", "priv", "lin_vel"]}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def make_obs(n=N, seed=0) -> TensorDict:
  g = torch.Generator().manual_seed(seed)
  r = lambda d: torch.randn(n, d, generator=g)  # noqa: E731
  return TensorDict({"proprio": r(PROP), "scan": r(SCAN), "priv": r(PRIV), "history": r(PROP * H), "lin_vel": r(3)},
                    batch_size=[n])


def make_actor(obs=None, groups=None, **kw) -> ROAActor:
  torch.manual_seed(0)
  obs = make_obs() if obs is None else obs
  cfg = dict(scan_encoder_dims=(16, 8), priv_encoder_dims=(16, 4), hidden_dims=(32,),
             distribution_cfg={"class_name": "GaussianDistribution", "init_std": 1.0})
  cfg.update(kw)
  return ROAActor(obs, groups or GROUPS, "actor", 12, **cfg)


def make_alg(roa_cfg=None, steps=4, **ppo):
  obs = make_obs()
  actor = make_actor(obs)
  critic = MLPModel(obs, GROUPS, "critic", 1, hidden_dims=[16])
  storage = RolloutStorage("rl", N, steps, obs, [12])
  kw = dict(learning_rate=1e-3, num_learning_epochs=2, num_mini_batches=2, schedule="fixed")
  kw.update(ppo)
  return ROAPPO(actor, critic, storage, roa_cfg=roa_cfg, **kw)


# ----------------------------------------------------------------------------- losses, schedule
def test_losses_by_hand():
  z_priv = torch.tensor([[3.0, 4.0], [0.0, 0.0]], requires_grad=True)
  z_hist = torch.tensor([[0.0, 0.0], [1.0, 0.0]], requires_grad=True)
  assert latent_gap(z_priv, z_hist).item() == pytest.approx((5.0 + 1.0) / 2)
  reg = regularization_loss(z_priv, z_hist)
  reg.backward()
  # d/dz_priv mean_i ||z_priv_i - z_hist_i|| = (z_priv_i - z_hist_i) / ||.|| / 2; z_hist is stopped
  assert torch.allclose(z_priv.grad, torch.tensor([[0.3, 0.4], [-0.5, 0.0]]))
  assert z_hist.grad is None
  z_priv.grad = None
  adaptation_loss(z_priv, z_hist).backward()
  assert z_priv.grad is None
  assert torch.allclose(z_hist.grad, torch.tensor([[-0.3, -0.4], [0.5, 0.0]]))


def test_regularization_schedule():
  s = RegularizationSchedule(start_value=0.0, end_value=0.1, start_iteration=2000, ramp_iterations=3000)
  assert [s.value(k) for k in (0, 2000, 3500, 5000, 10**6)] == pytest.approx([0.0, 0.0, 0.05, 0.1, 0.1])
  step = RegularizationSchedule(start_value=0.0, end_value=0.1, start_iteration=10, ramp_iterations=0)
  assert (step.value(9), step.value(10)) == (0.0, 0.1)
  assert RegularizationSchedule(start_value=0.2, end_value=0.0, start_iteration=0, ramp_iterations=4).value(1) == pytest.approx(0.15)


def test_add_loss_injects_the_gradient_of_coef_times_loss():
  torch.manual_seed(0)
  x = torch.randn(5, 3, requires_grad=True)
  p = torch.randn(4, requires_grad=True)
  loss = (p**3).sum()
  y = add_loss(x, loss, 0.5)
  assert torch.equal(y, x)
  (y**2).sum().backward()
  assert torch.allclose(x.grad, 2 * x)
  assert torch.allclose(p.grad, 0.5 * 3 * p.detach() ** 2)


# ----------------------------------------------------------------------------- encoders, actor
def test_history_encoders():
  enc = StateHistoryEncoder(PROP, 10, 20)
  assert enc(torch.randn(7, PROP * 10)).shape == (7, 20)
  with pytest.raises(ValueError, match="10-step"):
    StateHistoryEncoder(PROP, 5, 20)
  assert make_history_encoder("mlp", PROP, 5, 20, hidden_dims=(8,))(torch.randn(3, PROP * 5)).shape == (3, 20)
  with pytest.raises(ValueError):
    make_history_encoder("gru", PROP, 10, 20)


def test_actor_latents_extras_and_export():
  obs = make_obs()
  actor = make_actor(obs)
  assert actor.history_len == H and actor.extra_groups == ["lin_vel"]
  assert actor.backbone_dim == PROP + 8 + 3 + 4
  with torch.no_grad():
    a_priv = actor.act_inference(obs, latent="priv")
    a_hist = actor.act_inference(obs, latent="history")
    assert a_priv.shape == (N, 12) and not torch.allclose(a_priv, a_hist)
    actor.latent_source = "history"
    assert torch.equal(actor(obs), a_hist)
    assert torch.equal(teacher_policy(actor, "priv")(obs), a_priv)
    flat = torch.cat([obs[g] for g in GROUPS["actor"]], dim=1)
    for latent, ref in (("history", a_hist), ("priv", a_priv)):
      jit = torch.jit.script(actor.as_jit(latent))
      assert torch.allclose(jit(flat), ref, atol=1e-6)
  with pytest.raises(ValueError, match="history group"):
    ROAActor(obs, {"actor": ["proprio", "scan", "priv"]}, "actor", 12)


def test_regularization_reaches_the_privileged_encoder_inside_the_forward():
  obs = make_obs()
  actor = make_actor(obs)
  actions = torch.randn(N, 12)
  coef = 0.7

  def grads(with_reg: bool):
    actor.zero_grad()
    actor.regularization_coef = coef if with_reg else 0.0
    actor(obs, stochastic_output=True)
    loss = -actor.get_output_log_prob(actions).mean()
    if not with_reg:  # the reference: the same loss plus coef * reg, written out
      loss = loss + coef * regularization_loss(actor.encode_priv(obs), actor.encode_history(obs))
    loss.backward()
    return {n: p.grad.clone() for n, p in actor.named_parameters() if p.grad is not None}

  injected, explicit = grads(True), grads(False)
  assert injected.keys() == explicit.keys()
  assert not any(n.startswith("history_encoder") for n in injected), "sg(z_hist): no gradient into the history encoder"
  for n in injected:
    assert torch.allclose(injected[n], explicit[n], atol=1e-6), n
  stats = actor.pop_update_stats()
  assert stats["roa_regularization"] > 0 and set(stats) == {"roa_regularization", "action_bound_loss",
                                                            "action_mean_saturated"}
  assert actor.pop_update_stats() == {}  # popped: reset


def test_action_bound_loss_by_hand():
  mean = torch.tensor([[0.5, -1.5, 2.0], [1.2, -1.2, -3.2]])
  # row 0: (1.5 - 1.2)^2 + (2.0 - 1.2)^2 = 0.09 + 0.64; row 1: (3.2 - 1.2)^2 = 4; mean of the rows
  assert action_bound_loss(mean, 1.2).item() == pytest.approx((0.73 + 4.0) / 2)
  assert action_bound_loss(torch.full((4, 12), 1.19), 1.2).item() == 0.0


def test_action_bound_loss_reaches_the_backbone_inside_the_forward():
  obs = make_obs()
  actions = torch.randn(N, 12)
  coef = 0.3

  def grads(actor, explicit: bool):
    actor.zero_grad()
    actor(obs, stochastic_output=True)
    loss = -actor.get_output_log_prob(actions).mean()
    if explicit:
      mean = actor.mlp(actor.backbone_input(obs, actor.encode_priv(obs)))
      loss = loss + coef * action_bound_loss(mean, 0.2)
    loss.backward()
    return {n: p.grad.clone() for n, p in actor.named_parameters() if p.grad is not None}

  injected = grads(make_actor(obs, action_bound=0.2, action_bound_coef=coef), False)
  explicit = grads(make_actor(obs, action_bound=0.2), True)
  assert injected.keys() == explicit.keys()
  for n in injected:
    assert torch.allclose(injected[n], explicit[n], atol=1e-6), n
  with pytest.raises(ValueError, match="action_bound"):
    make_actor(obs, action_bound=0.0)


def test_ppo_update_pulls_saturated_means_back_inside_the_bound():
  """Means far past the clip: with the bound loss PPO's updates bring them back and report the share
  still beyond it; without it they stay out (nothing in PPO's surrogate cares)."""
  def run(coef):
    alg = make_alg({"adaptation_interval": 0}, learning_rate=0.05)
    actor = alg.roa_actor
    actor.action_bound, actor.action_bound_coef = 1.2, coef
    with torch.no_grad():
      actor.mlp[-1].bias.fill_(6.0)
    outs = []
    for it in range(15):
      _rollout(alg, seed=it)
      outs.append(alg.update())
    with torch.no_grad():
      mean = actor.mlp(actor.backbone_input(make_obs(seed=5), actor.encode_priv(make_obs(seed=5))))
    return outs, mean

  outs, mean = run(1.0)
  assert outs[0]["action_mean_saturated"] > 0.95  # averaged over the first update's mini-batches
  assert outs[0]["action_bound_loss"] > 12 * 4.0 ** 2 * 0.5
  assert outs[-1]["action_bound_loss"] < 0.05 * outs[0]["action_bound_loss"]
  assert mean.abs().mean() < 2.5
  outs_off, mean_off = run(0.0)
  assert outs_off[-1]["action_mean_saturated"] > 0.9 and mean_off.abs().mean() > 4.0
  assert outs_off[-1]["action_bound_loss"] > 10 * outs[-1]["action_bound_loss"]


# ----------------------------------------------------------------------------- the algorithm
def _frozen(actor):
  return {n: p.detach().clone() for n, p in actor.named_parameters() if not n.startswith("history_encoder")}


def test_adaptation_step_lowers_the_gap_and_leaves_the_actor_alone():
  alg = make_alg({"adaptation_lr": 3e-3})
  actor = alg.roa_actor
  hist_ids = {id(p) for p in actor.history_encoder.parameters()}
  assert not hist_ids & {id(p) for g in alg.optimizer.param_groups for p in g["params"]}, \
    "PPO's optimizer must not hold the history encoder"
  batch = make_obs(64, seed=1)
  before = _frozen(actor)
  with torch.no_grad():
    gap0 = latent_gap(actor.encode_priv(batch), actor.encode_history(batch)).item()
  losses = [alg.update_history_encoder(batch, num_epochs=1, num_mini_batches=1) for _ in range(30)]
  with torch.no_grad():
    gap1 = latent_gap(actor.encode_priv(batch), actor.encode_history(batch)).item()
  assert losses[0] == pytest.approx(gap0, rel=1e-5)
  assert gap1 < 0.5 * gap0
  after = _frozen(actor)
  assert all(torch.equal(before[n], after[n]) for n in before), "the adaptation step changed more than the history encoder"


def _rollout(alg, steps=4, seed=0):
  g = torch.Generator().manual_seed(seed)
  for t in range(steps):
    obs = make_obs(seed=100 * seed + t)
    with torch.inference_mode():
      alg.act(obs)
      alg.process_env_step(obs, torch.randn(N, generator=g), torch.zeros(N, dtype=torch.bool), {})
  with torch.inference_mode():
    alg.compute_returns(make_obs(seed=999))


def test_ppo_update_with_regularization_schedule_and_latent_alternation():
  roa = {"regularization": {"start_value": 0.0, "end_value": 0.1, "start_iteration": 1, "ramp_iterations": 2},
         "adaptation_interval": 0, "history_rollout_interval": 2}
  alg = make_alg(roa)
  actor = alg.roa_actor
  hist0 = {n: p.clone() for n, p in actor.history_encoder.named_parameters()}
  lams, sources = [], []
  for it in range(4):
    sources.append(actor.latent_source)
    priv_before = copy.deepcopy(actor.priv_encoder.state_dict())
    _rollout(alg, seed=it)
    out = alg.update()
    lams.append(alg.roa_stats["lambda"])
    assert out["roa_regularization"] > 0 and out["roa_adaptation"] is None
    changed = any(not torch.equal(priv_before[k], v) for k, v in actor.priv_encoder.state_dict().items())
    # the privileged encoder learns from PPO when the backbone saw z_priv, and from lambda * reg:
    # a z_hist rollout at lambda = 0 (iteration 0) leaves it alone, one at lambda > 0 (iteration 2) does not
    assert changed == (sources[-1] == "priv" or lams[-1] > 0), it
  assert lams == pytest.approx([0.0, 0.0, 0.05, 0.1])
  assert sources == ["history", "priv", "history", "priv"]  # every 2nd rollout acts on z_hist (EP: 20th)
  assert alg.num_updates == 4
  for n, p in actor.history_encoder.named_parameters():
    assert torch.equal(p, hist0[n]), "without adaptation steps the history encoder must not move"


def test_no_stale_history_gradients_reach_ppos_clipping():
  # PPO clips the norm of ALL actor gradients; leftover history-encoder gradients from the adaptation
  # step would change that norm (and break exact resumes): the update must leave none behind
  alg = make_alg({"adaptation_interval": 1})
  _rollout(alg)
  out = alg.update()
  assert out["roa_adaptation"] is not None
  assert all(p.grad is None for p in alg.roa_actor.history_encoder.parameters())


def test_save_load_roundtrip():
  alg = make_alg({"history_rollout_interval": 3})
  _rollout(alg)
  alg.update()
  saved = alg.save()
  assert "history_optimizer_state_dict" in saved and saved["roa_state"] == {"num_updates": 1}
  assert any(k.startswith("history_encoder.") for k in saved["actor_state_dict"])
  other = make_alg({"history_rollout_interval": 3})
  assert other.roa_actor.latent_source == "history"
  assert other.load(saved) is True
  assert other.num_updates == 1 and other.roa_actor.latent_source == "priv"
  s1, s2 = alg.history_optimizer.state_dict(), other.history_optimizer.state_dict()
  for k in s1["state"]:
    assert torch.equal(s1["state"][k]["exp_avg"], s2["state"][k]["exp_avg"])
  for k, v in alg.roa_actor.state_dict().items():
    assert torch.equal(v, other.roa_actor.state_dict()[k])


def test_config_validation():
  with pytest.raises(Exception, match="adaptation_lr"):
    make_alg({"adaptation_lr": -1.0})
  with pytest.raises(Exception, match="unknown key"):
    make_alg({"lambda": 0.1})
  assert ROAConfig().regularization.end_value == 0.1


# ----------------------------------------------------------------------------- issue 28: EP's velocity estimator
NO_VEL = {"actor": ["proprio", "scan", "priv", "history"], "critic": GROUPS["critic"]}

def test_ep_adaptation_defaults():
  c = ROAConfig()
  assert (c.adaptation_interval, c.adaptation_epochs, c.history_rollout_interval, c.estimator_lr) == (20, 5, 20, 1e-4)


def test_velocity_estimator_feeds_the_backbone_estimate_in_rollouts_true_value_in_updates():
  obs = make_obs()
  actor = make_actor(obs, velocity_group="lin_vel", estimator_dims=(16,))
  plain = make_actor(obs, groups=NO_VEL)
  assert actor.backbone_dim == plain.backbone_dim + 3 and "lin_vel" not in actor.extra_groups
  z = actor.encode_priv(obs)
  est = actor.estimate_velocity(obs)
  with torch.no_grad():  # a rollout, an evaluation: the estimate
    assert torch.allclose(actor.backbone_input(obs, z)[:, -3:], est)
    a_roll = actor.act_inference(obs, latent="priv")
    changed = obs.clone()
    changed["lin_vel"] = changed["lin_vel"] + 5.0
    assert torch.equal(actor.act_inference(changed, latent="priv"), a_roll)  # the true value is not read
  # PPO's update (gradients on): the true value, as EP's train_with_estimated_states
  assert torch.allclose(actor.backbone_input(obs, z, true_velocity=True)[:, -3:], obs["lin_vel"])
  out = actor(obs)
  assert not torch.allclose(out, actor(changed))
  # the export acts on the estimate, as the deployable teacher must
  exported = torch.jit.script(actor.as_jit(latent="priv"))
  flat = torch.cat([changed[g] for g in GROUPS["actor"]], dim=1)
  assert torch.allclose(exported(flat), a_roll, atol=1e-5)


def test_velocity_estimator_trains_on_the_true_value_with_its_own_optimizer():
  obs = make_obs(n=64)
  actor = make_actor(obs, velocity_group="lin_vel", estimator_dims=(32,))
  critic = MLPModel(obs, GROUPS, "critic", 1, hidden_dims=[16])
  alg = ROAPPO(actor, critic, RolloutStorage("rl", 64, 2, obs, [12]), learning_rate=1e-3, num_learning_epochs=5,
               num_mini_batches=4, schedule="fixed")
  est_ids = {id(p) for p in actor.estimator.parameters()}
  assert not any(id(p) in est_ids for g in alg.optimizer.param_groups for p in g["params"])
  target = obs["proprio"][:, :3] * 0.5  # a velocity the proprio determines
  data = obs.clone()
  data["lin_vel"] = target
  others = {k: v.clone() for k, v in actor.state_dict().items() if not k.startswith("estimator.")}
  first = alg.update_velocity_estimator(data)
  for _ in range(30):
    last = alg.update_velocity_estimator(data)
  assert last < 0.5 * first
  assert all(torch.equal(v, actor.state_dict()[k]) for k, v in others.items())  # the estimator alone learns
  saved = alg.save()
  assert "estimator_optimizer_state_dict" in saved


def test_warm_start_from_an_export_without_estimator_acts_as_the_export(tmp_path):
  from parkoursafe.rl.export.teacher_export import load_actor_from_export

  obs = make_obs()
  old = make_actor(obs, groups=NO_VEL)  # a teacher before issue 28: no velocity anywhere in its actor
  path = tmp_path / "policy.pt"
  torch.jit.script(old.as_jit()).save(str(path))
  new = make_actor(obs, velocity_group="lin_vel", estimator_dims=(16,))
  load_actor_from_export(new, path)
  with torch.no_grad():
    assert torch.allclose(new.act_inference(obs), old.act_inference(obs), atol=1e-6)
    assert new.mlp[0].weight[:, -3:].abs().max() == 0.0  # zero weights on the velocity columns
