"""On-policy runner for PPO-Lagrangian, a subclass of rsl-rl 5.5.1's :class:`OnPolicyRunner`.

Kept from rsl-rl: the train-cfg dict (``num_steps_per_env``, ``save_interval``, ``obs_groups``,
``actor``/``critic``/``algorithm`` blocks, ``logger``, ``check_for_nan``, ``torch_compile_mode``),
multi-GPU configuration (``WORLD_SIZE``/``RANK``/``LOCAL_RANK``, ``cfg["multi_gpu"]``, parameter
broadcast, gradient all-reduce inside PPO), the TensorBoard/W&B/Neptune writer set-up, git-state
logging and the TorchScript/ONNX exporters. Added or changed:

* ``learn(num_iterations, max_minutes=None)``: stops cleanly after the iteration in which the time
  budget runs out, or earlier if the next iteration is not expected to fit, judged by the fastest
  iteration after the first (the first pays the compiles); at least one iteration always runs. Returns a :class:`LearnSummary`.
* Iteration counting: ``current_learning_iteration`` is the number of COMPLETED iterations, and
  ``model_<k>.pt`` is written after iteration k (1-based). (rsl-rl stores the 0-based index of the
  last iteration and repeats it on resume; here a resumed run continues exactly where it stopped.)
* Checkpoints are atomic (``path.tmp`` + ``os.replace``) and hold the models, optimizer, lambda,
  episode-cost tracker, iteration, RNG states (torch/CUDA/NumPy/random), the env's state if the env
  has ``state_dict()``/``load_state_dict()``, and the config. ``load`` validates and fails with
  :class:`~parkoursafe.rl.checkpoint.CheckpointError` (the runner is left as it was).
  Resuming from a checkpoint of an env with ``state_dict`` reproduces an uninterrupted run
  bit-for-bit on CPU.
* Non-finite env outputs (obs, rewards, costs), losses or parameters raise :class:`NonFiniteError`
  naming the iteration (env outputs are checked once per rollout, without per-step host syncs).
* A progress line per iteration and Safety/* TensorBoard scalars (lambda, J_c, cost limit,
  cost-value loss, mean cost return).
* Ctrl-C or SIGTERM (rl/runners/stop.py) stops after the iteration in flight, with the final checkpoint and
  the export written as at the end of the run (``LearnSummary.stopped_by_signal``).
* The actor is exported (TorchScript ``<log_dir>/exported/policy.pt``, optionally ONNX) when
  ``learn`` ends.

Extra train-cfg keys: ``seed`` (int, optional: seeds torch/NumPy/random with ``seed + rank``
before the networks are built), ``print_progress`` (bool, default True), ``export_formats``
(list of "jit"/"onnx", default ["jit"]; [] for none).
"""

from __future__ import annotations

import copy
import dataclasses
import datetime
import math
import os
import random
import time
import warnings
from pathlib import Path

import numpy as np
import torch

from rsl_rl.env import VecEnv
from rsl_rl.runners import OnPolicyRunner
from rsl_rl.utils.logger import Logger

import parkoursafe
from parkoursafe.config import to_dict
from parkoursafe.rl.checkpoint import (
  CHECKPOINT_FORMAT,
  CHECKPOINT_VERSION,
  CheckpointError,
  atomic_save,
  capture_rng_state,
  load_checkpoint,
  plain,
  restore_rng_state,
)
from parkoursafe.rl.algorithms.ppo_lagrangian import COST_KEY, EpisodeCostTracker, PPOLagrangian
from parkoursafe.rl.runners.stop import StopOnSignal

__all__ = ["PPOLagrangianRunner", "NonFiniteError", "LearnSummary", "SafeLogger", "seed_everything"]

DEFAULT_ALGORITHM = "parkoursafe.rl.algorithms.ppo_lagrangian:PPOLagrangian"


class NonFiniteError(FloatingPointError):
  """NaN/Inf in env outputs, losses or parameters; ``iteration`` is the 1-based iteration."""

  def __init__(self, iteration: int, message: str):
    self.iteration = iteration
    super().__init__(f"iteration {iteration}: {message}")


def nonfinite_parameters(module: torch.nn.Module) -> list[str]:
  """Names of `module`'s parameters holding a NaN or inf (one host sync for all of them)."""
  params = dict(module.named_parameters())
  if not params:
    return []
  finite = torch.stack([torch.isfinite(p).all() for p in params.values()]).tolist()
  return [n for n, ok in zip(params, finite) if not ok]


@dataclasses.dataclass
class LearnSummary:
  iterations_done: int  # in this call
  total_iterations: int  # completed, over all calls and resumes
  stopped_by_time_limit: bool
  elapsed_s: float
  checkpoint: Path | None  # the last checkpoint written (None without log_dir)
  exported: dict[str, Path]  # format ("jit", "onnx") -> file; empty without log_dir
  stopped_by_signal: str | None = None  # "SIGTERM" / "SIGINT": stopped early, checkpoint and export written

  @property
  def exported_policy(self) -> Path | None:
    """The TorchScript export, if one was written."""
    return self.exported.get("jit")


def seed_everything(seed: int) -> None:
  random.seed(seed)
  np.random.seed(seed % 2**32)
  torch.manual_seed(seed)


class SafeLogger(Logger):
  """rsl-rl's Logger (writer set-up, code state, uploads) with sync-free episode statistics and a
  one-line progress print plus the algorithm's scalars (``<scalar_prefix>/*``)."""

  scalar_prefix = "Safety"

  def __init__(self, *args, episode_window: int = 1, print_progress: bool = True, **kwargs) -> None:
    super().__init__(*args, **kwargs)
    self.reward_tracker = EpisodeCostTracker(self.num_envs, episode_window, self.device)
    self.length_tracker = EpisodeCostTracker(self.num_envs, episode_window, self.device)
    self._ones = torch.ones(self.num_envs, device=self.device)
    self.print_progress = print_progress

  def process_env_step(self, rewards, dones, extras, intrinsic_rewards=None) -> None:
    if self.writer is not None:
      if "episode" in extras:
        self.ep_extras.append(extras["episode"])
      elif "log" in extras:
        self.ep_extras.append(extras["log"])
    self.reward_tracker.step(rewards, dones)
    self.length_tracker.step(self._ones, dones)

  def end_iteration(self) -> None:
    self.reward_tracker.end_iteration()
    self.length_tracker.end_iteration()

  def _log_extras(self, it: int) -> None:
    for key in dict.fromkeys(k for info in self.ep_extras for k in info):
      values = []
      for info in self.ep_extras:
        if key in info:
          v = torch.as_tensor(info[key], dtype=torch.float, device=self.device)
          values.append(v.reshape(-1))
      if values:
        value = torch.cat(values).mean()
        self.writer.add_scalar(key if "/" in key else "Episode/" + key, value, it)  # type: ignore
    self.ep_extras.clear()

  def log_iteration(
    self,
    it: int,
    start_it: int,
    total_it: int,
    collect_time: float,
    learn_time: float,
    loss_dict: dict,
    safety: dict,
    learning_rate: float,
    action_std: torch.Tensor,
    eta_s: float = 0.0,
  ) -> None:
    """``it`` is the number of completed iterations (the global step of the scalars)."""
    collection_size = self.cfg["num_steps_per_env"] * self.num_envs * self.gpu_world_size
    iteration_time = collect_time + learn_time
    self.tot_timesteps += collection_size
    self.tot_time += iteration_time
    fps = collection_size / max(iteration_time, 1e-9)
    mean_reward, mean_length = self.reward_tracker.mean(), self.length_tracker.mean()
    if self.writer is not None:
      w = self.writer
      self._log_extras(it)
      for key, value in loss_dict.items():
        if value is not None:
          w.add_scalar(f"Loss/{key}", value, it)
      w.add_scalar("Loss/learning_rate", learning_rate, it)
      w.add_scalar("Policy/mean_std", action_std.mean().item(), it)
      w.add_scalar("Perf/total_fps", fps, it)
      w.add_scalar("Perf/collection_time", collect_time, it)
      w.add_scalar("Perf/learning_time", learn_time, it)
      if mean_reward is not None:
        w.add_scalar("Train/mean_reward", mean_reward, it)
        w.add_scalar("Train/mean_episode_length", mean_length, it)
      for key, value in safety.items():
        if value is not None:
          w.add_scalar(f"{self.scalar_prefix}/{key}", value, it)
    if self.print_progress and not self.disable_logs:
      print(self._progress_line(it, total_it, fps, mean_reward, mean_length, loss_dict, safety, eta_s), flush=True)

  def _progress_line(self, it, total_it, fps, mean_reward, mean_length, loss_dict, safety, eta_s) -> str:
    j_c, lam = safety.get("episode_cost"), safety.get("lambda", float("nan"))
    return (
      f"[{it}/{total_it}] {fps:,.0f} steps/s | reward {_fmt(mean_reward, '.3f')} | "
      f"J_c {_fmt(j_c, '.3f')} (limit {safety.get('cost_limit', float('nan')):g}) | lambda {lam:.4f} | "
      f"cost-value loss {_fmt(loss_dict.get('cost_value'), '.4g')} | "
      f"ETA {datetime.timedelta(seconds=int(eta_s))}"
    )


def _fmt(value, spec: str) -> str:
  return "n/a" if value is None else format(value, spec)


def _non_plain_leaves(obj, path: str) -> list[str]:
  if isinstance(obj, torch.Tensor) or obj is None or isinstance(obj, (bool, int, float, str)):
    return []
  if isinstance(obj, dict):
    return [p for k, v in obj.items() for p in _non_plain_leaves(v, f"{path}[{k!r}]")]
  if isinstance(obj, (list, tuple)):
    return [p for i, v in enumerate(obj) for p in _non_plain_leaves(v, f"{path}[{i}]")]
  return [f"{path}: {type(obj).__name__}"]


class PPOLagrangianRunner(OnPolicyRunner):
  """rsl-rl's OnPolicyRunner for :class:`PPOLagrangian` with time-boxed, exactly resumable runs."""

  alg: PPOLagrangian
  # what a subclass swaps (ROARunner): the algorithm it builds and checks, and its logger
  default_algorithm = DEFAULT_ALGORITHM
  algorithm_type: type = PPOLagrangian
  logger_type: type = SafeLogger
  # the script's whole typed config (to_dict), saved in every checkpoint: a resume compares it with the
  # config given then (train_common.prepare_run_folder) instead of trusting the run folder's files
  run_config: dict | None = None

  def __init__(self, env: VecEnv, train_cfg: dict, log_dir: str | None = None, device: str = "cpu") -> None:
    cfg = copy.deepcopy(train_cfg)
    cfg.setdefault("algorithm", {}).setdefault("class_name", self.default_algorithm)
    cfg.setdefault("obs_groups", {})
    cfg.setdefault("save_interval", 50)
    if "num_steps_per_env" not in cfg:
      raise KeyError("train_cfg needs 'num_steps_per_env'")
    self.seed = cfg.get("seed")
    if self.seed is not None:
      seed_everything(int(self.seed) + int(os.getenv("RANK", "0")))
    super().__init__(env, cfg, log_dir=log_dir, device=device)
    if not isinstance(self.alg, self.algorithm_type):
      raise TypeError(f"{type(self).__name__} needs a {self.algorithm_type.__name__} algorithm, "
                      f"got {type(self.alg).__name__}")
    self.log_dir = log_dir
    self.logger = self.logger_type(
      log_dir=log_dir,
      cfg=self.cfg,
      env_cfg=self.env.cfg,
      num_envs=self.env.num_envs,
      is_distributed=self.is_distributed,
      gpu_world_size=self.gpu_world_size,
      gpu_global_rank=self.gpu_global_rank,
      device=self.device,
      episode_window=self._episode_window(),
      print_progress=bool(self.cfg.get("print_progress", True)),
    )
    self.logger.git_status_repos.append(parkoursafe.__file__)
    self.current_learning_iteration = 0  # completed iterations
    self.last_checkpoint: Path | None = None

  def _episode_window(self) -> int:
    """How many finished episodes the logger averages the episode cost over."""
    return self.alg.safety_cfg.episode_cost_window

  def _configure_multi_gpu(self) -> None:
    """rsl-rl's multi-GPU set-up (NCCL, one GPU per process), plus the same on CPU processes over gloo
    (tests and laptops): every rank steps its own env, PPO all-reduces the gradients."""
    world = int(os.getenv("WORLD_SIZE", "1"))
    if world <= 1 or str(self.device).startswith("cuda"):
      if world > 1 and torch.distributed.is_initialized():
        raise RuntimeError("torch.distributed is already initialised; let the runner set it up")
      return super()._configure_multi_gpu()
    self.gpu_world_size, self.is_distributed = world, True
    self.gpu_local_rank = int(os.getenv("LOCAL_RANK", "0"))
    self.gpu_global_rank = int(os.getenv("RANK", "0"))
    if self.gpu_global_rank >= world:
      raise ValueError(f"RANK {self.gpu_global_rank} must be < WORLD_SIZE {world}")
    self.cfg["multi_gpu"] = {"global_rank": self.gpu_global_rank, "local_rank": self.gpu_local_rank, "world_size": world}
    if not torch.distributed.is_initialized():
      torch.distributed.init_process_group(backend="gloo", rank=self.gpu_global_rank, world_size=world)

  # -- training -------------------------------------------------------------------------------------

  @property
  def is_main_process(self) -> bool:
    return self.gpu_global_rank == 0

  def _sync_flag(self, flag: bool) -> bool:
    """Rank 0's decision on every rank (a time limit must stop all ranks together)."""
    if not self.is_distributed:
      return flag
    t = torch.tensor(float(flag), device=self.device)
    torch.distributed.broadcast(t, src=0)
    return bool(t.item())

  def _env_nonfinite(self, obs, rewards, extras) -> torch.Tensor:
    bad = ~torch.isfinite(rewards).all()
    for value in obs.values():
      bad = bad | ~torch.isfinite(value).all()
    if COST_KEY in extras:
      bad = bad | ~torch.isfinite(torch.as_tensor(extras[COST_KEY])).all().to(bad.device)
    return bad

  def _check_finite(self, iteration: int, loss_dict: dict) -> None:
    bad = sorted(k for k, v in loss_dict.items() if v is not None and not math.isfinite(v))
    if bad:
      raise NonFiniteError(iteration, f"non-finite loss(es) {bad}: { {k: loss_dict[k] for k in bad} }")
    for name, module in (
      ("actor", self.alg._raw_actor),
      ("critic", self.alg.reward_critic),
      ("cost_critic", self.alg.cost_critic),
    ):
      bad = nonfinite_parameters(module)
      if bad:
        raise NonFiniteError(iteration, f"non-finite parameters in the {name} after the update: {bad}")
    if not math.isfinite(self.alg.lagrangian.value):
      raise NonFiniteError(iteration, f"non-finite Lagrange multiplier {self.alg.lagrangian.value}")

  def learn(
    self, num_learning_iterations: int, max_minutes: float | None = None, init_at_random_ep_len: bool = False
  ) -> LearnSummary:
    """Runs up to ``num_learning_iterations`` iterations, at most ``max_minutes`` (see module doc)."""
    if num_learning_iterations < 0:
      raise ValueError("num_learning_iterations must be >= 0")
    t_start = time.monotonic()
    budget_s = None if max_minutes is None else 60.0 * float(max_minutes)
    if init_at_random_ep_len:
      self.env.episode_length_buf = torch.randint_like(
        self.env.episode_length_buf, high=int(self.env.max_episode_length)
      )
    obs = self.env.get_observations().to(self.device)
    self.alg.train_mode()
    if self.is_distributed:
      print(f"Synchronizing parameters for rank {self.gpu_global_rank}...")
      self.alg.broadcast_parameters()
    self.logger.init_logging_writer()

    try:
      with StopOnSignal() as stop:
        return self._learn(num_learning_iterations, budget_s, max_minutes, t_start, obs, stop)
    finally:
      # rsl-rl never closes its SummaryWriter (a new one is opened per learn() call): close it here
      writer = self.logger.writer
      if writer is not None and type(writer).__name__ == "SummaryWriter":
        writer.close()

  def _any_rank(self, flag: bool) -> bool:
    """True on every rank if true on any (a signal may reach one rank only)."""
    if not self.is_distributed:
      return flag
    t = torch.tensor(float(flag), device=self.device)
    torch.distributed.all_reduce(t, op=torch.distributed.ReduceOp.MAX)
    return bool(t.item())

  def _learn(self, num_learning_iterations, budget_s, max_minutes, t_start, obs, stop) -> LearnSummary:
    check = self.cfg.get("check_for_nan", True)
    num_steps = self.cfg["num_steps_per_env"]
    start_it = self.current_learning_iteration
    total_it = start_it + num_learning_iterations
    stopped_by_time = False
    stopped_by_signal = None
    last_iter_s = 0.0
    # the next iteration's expected time: the fastest one after the first. The first pays the kernel
    # compiles and graph captures (80 s on a fresh GPU machine against 0.4 s later), and predicting
    # from it stopped a 2.7-min chunk after one iteration.
    typical_iter_s = math.inf
    for it in range(start_it, total_it):
      iteration = it + 1
      t0 = time.monotonic()
      with torch.inference_mode():
        flags = []
        for _ in range(num_steps):
          actions = self.alg.act(obs)
          obs, rewards, dones, extras = self.env.step(actions.to(self.env.device))
          if check:
            flags.append(self._env_nonfinite(obs, rewards, extras))
          obs, rewards, dones = obs.to(self.device), rewards.to(self.device), dones.to(self.device)
          self.alg.process_env_step(obs, rewards, dones, extras)
          self.logger.process_env_step(rewards, dones, extras)
        if check and flags:
          bad_steps = torch.stack([f.to(self.device) for f in flags]).nonzero().flatten().tolist()
          if bad_steps:
            raise NonFiniteError(
              iteration,
              f"the env returned NaN/Inf observations, rewards or costs (first at rollout step {bad_steps[0]}, 0-based,"
              f" of {num_steps}); this is a bug in the env's step()/reset()",
            )
        t1 = time.monotonic()
        self.alg.compute_returns(obs)
      loss_dict = self.alg.update()
      self._check_finite(iteration, loss_dict)
      self.logger.end_iteration()
      t2 = time.monotonic()
      self.current_learning_iteration = iteration
      elapsed = time.monotonic() - t_start
      eta = elapsed / (iteration - start_it) * (total_it - iteration)
      if budget_s is not None:
        eta = min(eta, max(budget_s - elapsed, 0.0))
      self.logger.log_iteration(
        it=iteration,
        start_it=start_it,
        total_it=total_it,
        collect_time=t1 - t0,
        learn_time=t2 - t1,
        loss_dict=loss_dict,
        safety=self.alg.safety_stats,
        learning_rate=self.alg.learning_rate,
        action_std=self.alg.get_policy().output_std,
        eta_s=eta,
      )
      if self.log_dir is not None and iteration % self.cfg["save_interval"] == 0:
        self.save(os.path.join(self.log_dir, f"model_{iteration}.pt"))
      last_iter_s = time.monotonic() - t0
      if iteration > start_it + 1:
        typical_iter_s = min(typical_iter_s, last_iter_s)
      if self._any_rank(stop.requested is not None):
        stopped_by_signal = stop.name or "a signal to another rank"
        if self.is_main_process:
          print(f"{stopped_by_signal}: stopping after iteration {iteration}", flush=True)
        break
      if budget_s is not None and iteration < total_it:
        elapsed = time.monotonic() - t_start
        expected = 0.0 if math.isinf(typical_iter_s) else typical_iter_s
        if self._sync_flag(elapsed >= budget_s or elapsed + expected > budget_s):
          stopped_by_time = True
          if self.is_main_process:
            print(
              f"Time limit of {max_minutes:g} min: stopping after iteration {iteration} "
              f"({elapsed / 60:.2f} min elapsed, last iteration {last_iter_s:.1f} s)",
              flush=True,
            )
          break

    if stopped_by_signal is None and stop.requested is not None:  # it came after the last iteration
      stopped_by_signal = stop.name
    exported: dict[str, Path] = {}
    if self.log_dir is not None:
      final = os.path.join(self.log_dir, f"model_{self.current_learning_iteration}.pt")
      if self.last_checkpoint is None or Path(final) != self.last_checkpoint or not Path(final).is_file():
        self.save(final)
      formats = self.cfg.get("export_formats", ["jit"])
      if formats and self.is_main_process:
        exported = self.export_policy(os.path.join(self.log_dir, "exported"), formats)
      self.logger.stop_logging_writer()
    return LearnSummary(
      iterations_done=self.current_learning_iteration - start_it,
      total_iterations=self.current_learning_iteration,
      stopped_by_time_limit=stopped_by_time,
      elapsed_s=time.monotonic() - t_start,
      checkpoint=self.last_checkpoint,
      exported=exported,
      stopped_by_signal=stopped_by_signal,
    )

  # -- checkpoints ----------------------------------------------------------------------------------

  def _algorithm_config_record(self) -> dict:
    """The algorithm's own settings in the config record (a subclass's algorithm names its own)."""
    return {"safety_cfg": to_dict(self.alg.safety_cfg)}

  def _config_record(self) -> dict:
    return {
      "train_cfg": plain({k: v for k, v in self.cfg.items() if k != "multi_gpu"}),
      **self._algorithm_config_record(),
      "num_envs": int(self.env.num_envs),
      "num_actions": int(self.env.num_actions),
      "obs_shapes": {k: list(v.shape[2:]) for k, v in self.alg.storage.observations.items()},
      "world_size": int(self.gpu_world_size),
      "seed": self.seed,
    }

  def _env_state(self):
    if not callable(getattr(self.env, "state_dict", None)):
      return None
    state = self.env.state_dict()
    bad = _non_plain_leaves(state, "env.state_dict()")
    if bad:
      raise TypeError(
        f"{type(self.env).__name__}.state_dict() must hold only tensors and plain Python data (checkpoints "
        f"are read with torch.load(weights_only=True)); offending entries: {bad[:5]}"
      )
    return state

  def checkpoint_dict(self, infos: dict | None = None) -> dict:
    """Everything a checkpoint holds (tensors and plain data only)."""
    data = self.alg.save()
    data.update(
      format=CHECKPOINT_FORMAT,
      format_version=CHECKPOINT_VERSION,
      iter=int(self.current_learning_iteration),
      infos=plain(infos),
      rng_state=capture_rng_state(),
      env_state=self._env_state(),
      config=self._config_record(),
      run_config=self.run_config,
      logger_state={"tot_timesteps": int(self.logger.tot_timesteps), "tot_time": float(self.logger.tot_time)},
    )
    return data

  def save(self, path: str, infos: dict | None = None) -> None:
    """Atomically writes a checkpoint (main process only) and uploads it to W&B/Neptune if used."""
    if not self.is_main_process:
      return
    self.last_checkpoint = atomic_save(self.checkpoint_dict(infos), path)
    self.logger.save_model(str(path), self.current_learning_iteration)

  def _restore_state(self, data: dict) -> None:
    self.alg.load(data, None, strict=True)
    restore_rng_state(data["rng_state"])
    if data.get("env_state") is not None:
      self.env.load_state_dict(data["env_state"])
    self.current_learning_iteration = int(data["iter"])
    self.logger.tot_timesteps = data["logger_state"]["tot_timesteps"]
    self.logger.tot_time = data["logger_state"]["tot_time"]

  def load(
    self, path: str, load_cfg: dict | None = None, strict: bool = True, map_location: str | None = None
  ) -> dict | None:
    """Loads a checkpoint written by :meth:`save`; returns its ``infos``.

    ``load_cfg`` selects parts as in rsl-rl (None: everything): actor, critic, cost_critic,
    optimizer, iteration, rnd, lagrangian, cost_tracker, plus rng and env. A checkpoint taken with a
    different number of envs loads without the per-env parts (cost tracker, env state), with a
    warning. Raises CheckpointError (and leaves the runner unchanged) if the file is missing,
    unreadable, not ours, or does not fit the current models.
    """
    data = load_checkpoint(path, map_location=map_location or self.device)
    full = load_cfg is None
    parts = {
      k: bool(full or (load_cfg or {}).get(k, False))
      for k in (
        "actor",
        "critic",
        "cost_critic",
        "optimizer",
        "iteration",
        "rnd",
        "lagrangian",
        "cost_tracker",
        "rng",
        "env",
      )
    }
    saved_envs = data["config"].get("num_envs")
    if saved_envs != self.env.num_envs and (parts["cost_tracker"] or parts["env"]):
      warnings.warn(
        f"checkpoint {path} was taken with {saved_envs} envs, this run has {self.env.num_envs}: "
        "the per-env episode-cost sums and the env state are not restored"
      )
      parts["cost_tracker"] = parts["env"] = False
    if self.is_distributed and parts["env"]:
      # the checkpoint holds rank 0's env state only; restoring it on every rank would make all ranks
      # replay the same episodes (per-rank env/RNG states are issue 9's job)
      parts["env"] = False
    has_env_state = data.get("env_state") is not None
    if parts["env"] and has_env_state and not callable(getattr(self.env, "load_state_dict", None)):
      raise CheckpointError(
        f"checkpoint {path} holds an env state but {type(self.env).__name__} has no load_state_dict"
      )

    return self._apply_checkpoint(data, parts, strict, path)

  def _apply_checkpoint(self, data: dict, parts: dict, strict: bool, path) -> dict | None:
    """Loads the selected `parts` of a read checkpoint; on any failure restores the runner as it was
    and raises CheckpointError. Shared by every runner built on this one (ROARunner)."""
    has_env_state = data.get("env_state") is not None
    backup = copy.deepcopy(self.checkpoint_dict())
    try:
      resume = self.alg.load(data, parts, strict)
      if parts["rng"]:
        restore_rng_state(data["rng_state"])
      if parts["env"] and has_env_state:
        self.env.load_state_dict(data["env_state"])
      if resume:
        self.current_learning_iteration = int(data["iter"])
        self.logger.tot_timesteps = data["logger_state"]["tot_timesteps"]
        self.logger.tot_time = data["logger_state"]["tot_time"]
    except Exception as e:
      self._restore_state(backup)
      if isinstance(e, CheckpointError):
        raise
      detail = str(e).strip().replace("\n", " ")
      raise CheckpointError(
        f"checkpoint {path} does not fit this runner ({type(e).__name__}: {detail[:2000]}); was it written "
        "with other network sizes, observations, actions or Lagrangian method? The runner was left unchanged."
      ) from e
    if self.is_distributed and parts["rng"]:
      # every rank restored rank 0's RNG streams: decorrelate them again
      seed_everything(int(self.seed or 0) + 1_000_003 * self.gpu_global_rank + self.current_learning_iteration)
    return data.get("infos")

  # -- export ---------------------------------------------------------------------------------------

  def export_policy(self, directory: str | os.PathLike, formats=("jit",)) -> dict[str, Path]:
    """Exports the deterministic actor with rsl-rl's exporters, each file written atomically.

    "jit" -> ``policy.pt`` (TorchScript), "onnx" -> ``policy.onnx`` (input "obs", output
    "actions", any batch size; checked against the torch actor on random inputs, rl/export/onnx_export.py).
    The input is the actor's observation groups concatenated in ``obs_groups["actor"]`` order;
    observation normalisation is included.
    """
    directory = Path(directory)
    exporters = {"jit": ("policy.pt", self.export_policy_to_jit), "onnx": ("policy.onnx", self.export_policy_to_onnx)}
    out = {}
    for fmt in formats:
      if fmt not in exporters:
        raise ValueError(f"unknown export format {fmt!r}; use {sorted(exporters)}")
      filename, export = exporters[fmt]
      export(str(directory), filename + ".tmp")
      os.replace(directory / (filename + ".tmp"), directory / filename)
      out[fmt] = directory / filename
    return out

  def export_policy_to_onnx(self, path: str, filename: str = "policy.onnx", verbose: bool = False) -> None:
    """rsl-rl's ONNX export with a dynamic batch axis (one file for any number of worlds), checked
    against the torch module on random inputs before it is kept."""
    from parkoursafe.rl.export.onnx_export import export_onnx

    model = self.alg.get_policy().as_onnx(verbose=verbose)
    model.to("cpu")
    model.eval()
    export_onnx(model, model.get_dummy_inputs(), Path(path) / filename, model.input_names, model.output_names)
