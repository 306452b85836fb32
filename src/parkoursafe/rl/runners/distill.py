"""DAgger distillation of the parkour teacher into the depth student (Extreme Parkour's phase 2,
rsl_rl/runners/on_policy_runner.py ``learn_vision``).

The student (:class:`~parkoursafe.rl.models.student.StudentActor`) starts from the teacher's history
encoder and backbone (``init_from_teacher``, EP's ``deepcopy(actor)``) and drives the env (its actions
are stepped, DAgger with beta = 0, as EP); at every step the frozen teacher labels the action from the
privileged observations (ROA actor, history latent by default) and the env's waypoint yaw errors
(proprio slots delta_yaw, delta_next_yaw) label the student's own yaw. The loss is EP's: the mean L2
norm of the action error plus ``yaw_weight`` times that of the yaw error (scored at the frames where
the recurrent depth encoder stepped), over a chunk of ``gradient_length`` steps (0: the whole
iteration, as EP), back-propagated through the GRU over that chunk; the recurrent state is detached
between chunks and zeroed for done worlds.

The recurrent depth encoder steps only on new frames (obs ``depth_fresh``): at the camera's refresh
steps for every world, and between them for worlds just reset, on those rows alone, so the graph holds
one encoder pass per frame delivered, and the values are exactly those of the runtime
(:class:`~parkoursafe.rl.models.student.ParkourPolicy`).

With ``lead_in`` (:mod:`parkoursafe.rl.runners.lead_in`) some episodes start under the avoid policy, which
hands the robot to the student in front of a box, as the avoid-first system does; the loss scores only the
steps the student drives.

:class:`DistillRunner` follows PPOLagrangianRunner's conventions: ``learn(n, max_minutes)``,
atomic checkpoints ``model_<k>.pt`` (format ``parkoursafe.depth_student``) with the optimizer, the
recurrent state, the env state and the RNG, so a resumed run equals an uninterrupted one bit for bit
on CPU; TensorBoard scalars and a progress line; a TorchScript export of the student at the end.

Under ``torchrun`` (see :mod:`parkoursafe.rl.runners.distributed`) every rank steps its own env (its own seed) on
its own device; the student's parameters are broadcast from rank 0 at the start and after a resume, and
the gradients of every truncated-BPTT chunk are averaged over ranks before clipping and the Adam step, so
the ranks keep identical students. Only the rank with a ``log_dir`` (rank 0) writes TensorBoard,
checkpoints and exports; the statistics it logs are means over all ranks. A distributed resume restores
the student, optimizer and iteration on every rank; the env, recurrent state and RNG streams of a checkpoint
are rank 0's alone, so every rank restarts its worlds from its own seed instead (as the teacher's runner does).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from pathlib import Path

import torch

from parkoursafe.config import bounded, choice, from_dict, to_dict
from parkoursafe.rl.runners import distributed
from parkoursafe.rl.checkpoint import CheckpointError, atomic_save, capture_rng_state, file_sha256, restore_rng_state
from parkoursafe.rl.runners.lead_in import AvoidLeadIn, AvoidLeadInConfig
from parkoursafe.rl.runners.runner import LearnSummary, NonFiniteError, nonfinite_parameters, seed_everything
from parkoursafe.rl.runners.stop import StopOnSignal
from parkoursafe.rl.models.student import (STUDENT_CHECKPOINT_FORMAT, STUDENT_CHECKPOINT_VERSION, StudentActor,
                                          StudentConfig, distillation_loss, export_student, load_student_checkpoint,
                                          student_config_for_teacher)


@dataclasses.dataclass(frozen=True)
class DistillConfig:
  seed: int = bounded(0, 0, None)
  num_steps_per_env: int = bounded(120, 1, None)  # env steps per iteration (EP: 24 frames at update_interval 5)
  gradient_length: int = bounded(0, 0, None)  # truncated-BPTT chunk (steps); 0: the whole iteration (EP)
  learning_rate: float = bounded(1e-3, 0.0, None)  # EP's depth_encoder.learning_rate
  max_grad_norm: float = bounded(1.0, 0.0, None)  # 0: no clipping
  yaw_weight: float = bounded(1.0, 0.0, None)
  teacher_latent: str = choice("history", ("history", "priv"))  # the teacher's deployable latent by default
  init_from_teacher: bool = True  # EP: the student's history encoder and backbone start as the teacher's
  # DAgger's beta (the chance that a world steps the teacher's action rather than the student's, per step):
  # 1 for the first `teacher_steps_iterations` (EP's num_pretrain_iter, 0 there), then down to 0 linearly
  # over `beta_decay_iterations`. While beta is 1 only the depth encoder learns: the copied backbone waits
  # for a latent it can read.
  teacher_steps_iterations: int = bounded(0, 0, None)
  beta_decay_iterations: int = bounded(0, 0, None)
  latent_weight: float = bounded(0.0, 0.0, None)  # + w * mean ||depth latent - teacher's scan latent|| at new
  #                                                 frames (EP's update_depth_encoder; 0: EP's default, off)
  save_interval: int = bounded(50, 1, None)
  print_progress: bool = True
  student: StudentConfig = dataclasses.field(default_factory=StudentConfig)
  # episodes that start under the avoid policy and are handed to the student before a box (the avoid-first
  # system's hand-over; rl/runners/lead_in.py). Off by default.
  lead_in: AvoidLeadInConfig = dataclasses.field(default_factory=AvoidLeadInConfig)


def load_teacher(path: str | os.PathLike, obs, device) -> tuple[torch.nn.Module, dict]:
  """The ROA actor of a teacher checkpoint (model_*.pt, or a run folder: its latest) or of a teacher
  export (policy.pt with its config.yaml, e.g. the shipped assets/policies/parkour_teacher_clip48_cpu; see
  rl/export/teacher_export.py), frozen. Returns (actor, info with path and sha256)."""
  from parkoursafe.rl import find_latest_checkpoint
  from parkoursafe.rl.runners.parkour_runner import load_roa_checkpoint
  from parkoursafe.rl.export.teacher_export import (export_in_folder, export_train_cfg, find_teacher_export,
                                             is_torchscript_file, load_actor_from_export, teacher_action_clip,
                                             teacher_run_config)

  p = Path(path)
  if p.is_dir():
    found = find_latest_checkpoint(p)
    if found is None and export_in_folder(p) is None:
      raise FileNotFoundError(f"--teacher {p}: no model_*.pt teacher checkpoint or policy.pt export in this folder")
    p = found or p
  if p.is_dir() or is_torchscript_file(p):
    export, config = find_teacher_export(p)
    actor = _frozen_teacher(export_train_cfg(config), obs, device, lambda a: load_actor_from_export(a, export),
                            f"teacher export {export} ({config})")
    return actor, {"path": str(export), "sha256": file_sha256(export), "iter": None, "config": str(config),
                   "action_clip": teacher_action_clip(config)}
  data = load_roa_checkpoint(p, map_location=device)
  actor = _frozen_teacher(data["config"]["train_cfg"], obs, device,
                          lambda a: a.load_state_dict(data["actor_state_dict"]), f"teacher checkpoint {p}")
  return actor, {"path": str(p), "sha256": file_sha256(p), "iter": int(data["iter"]),
                 "action_clip": teacher_action_clip(teacher_run_config(p))}


def _frozen_teacher(train_cfg: dict, obs, device, load_weights, source: str) -> torch.nn.Module:
  """ROAActor from a train config (``actor``, ``obs_groups``), its weights set by `load_weights`, frozen."""
  from parkoursafe.rl.algorithms.roa import ROAActor

  actor_cfg = {k: v for k, v in dict(train_cfg["actor"]).items() if k != "class_name"}
  try:
    actor = ROAActor(obs, train_cfg["obs_groups"], "actor", 12, **actor_cfg)
    load_weights(actor)
  except CheckpointError:
    raise
  except Exception as e:
    raise CheckpointError(f"{source} does not fit this env's observations ({type(e).__name__}: "
                          f"{str(e)[:500]})") from e
  actor = actor.to(device).eval()
  for q in actor.parameters():
    q.requires_grad_(False)
  return actor


def dagger_beta(iteration: int, teacher_iterations: int, decay_iterations: int) -> float:
  """DAgger's beta at a 0-based iteration: 1 for the first `teacher_iterations`, then 1 - j / (decay + 1)
  at the j-th iteration after them (j = 1 .. decay), then 0."""
  if iteration < teacher_iterations:
    return 1.0
  j = iteration - teacher_iterations + 1
  return max(0.0, 1.0 - j / (decay_iterations + 1))


class DistillRunner:
  """Online DAgger: see the module doc. `teacher`: the frozen teacher actor (ROAActor:
  ``act_inference(obs, latent)`` gives the labels; its parts seed the student); env: ParkourEnv with
  depth on."""

  run_config: dict | None = None  # the script's typed config, saved in each checkpoint (resume check)

  def __init__(self, env, teacher, cfg: DistillConfig, log_dir: str | None = None, device: str = "cpu",
               teacher_info: dict | None = None):
    self.env, self.teacher, self.cfg = env, teacher, cfg
    self.device = torch.device(device)
    self.log_dir = log_dir
    self.teacher_info = teacher_info or {}
    self.rank, self.world_size = distributed.world()
    distributed.init(self.device)
    seed_everything(cfg.seed + self.rank)
    obs = env.get_observations()
    if "depth" not in obs.keys():
      raise ValueError("the student needs the env's depth frames: set env.obs.use_depth: true")
    h, w = obs["depth"].shape[-2:]
    # the parts copied from the teacher take the teacher's architecture
    s = student_config_for_teacher(cfg.student, teacher) if cfg.init_from_teacher else cfg.student
    if (s.depth_height, s.depth_width) != (h, w) or s.proprio_dim != obs["proprio"].shape[-1]:
      raise ValueError(f"student config takes depth {(s.depth_height, s.depth_width)} and proprio {s.proprio_dim}, "
                       f"the env gives depth {(h, w)} and proprio {obs['proprio'].shape[-1]}")
    if s.history_len * s.proprio_dim != obs["history"].shape[-1]:
      raise ValueError(f"student config takes a history of {s.history_len} x {s.proprio_dim}, the env gives "
                       f"{obs['history'].shape[-1]} values")
    self.student_cfg = s
    self.actor = StudentActor(s).to(self.device)
    if cfg.init_from_teacher:
      self.actor.load_teacher_weights(teacher)
    # labels as the env executes them: the teacher's actions through the env's own clip
    self.label_clip = float(env.env_cfg.parkour.clip_actions)
    distributed.broadcast_module(self.actor)
    self.optimizer = torch.optim.Adam(self.actor.parameters(), lr=cfg.learning_rate)
    self.hidden, self.latent_yaw = self.actor.initial_state(env.num_envs, self.device)
    self.lead_in = AvoidLeadIn(cfg.lead_in, env, self.device, self.rank) if cfg.lead_in.enabled else None
    self._beta_gen = torch.Generator(device=self.device)  # its own stream: beta's draws move no other RNG
    self._beta_gen.manual_seed(cfg.seed + 7919 * self.rank)
    self.current_learning_iteration = 0
    self.last_checkpoint: Path | None = None
    self.tot_steps = 0
    self._writer = None

  def beta(self, iteration: int) -> float:
    return dagger_beta(iteration, self.cfg.teacher_steps_iterations, self.cfg.beta_decay_iterations)

  def _labels(self, obs) -> torch.Tensor:
    with torch.no_grad():
      return self.teacher.act_inference(obs, latent=self.cfg.teacher_latent)

  def _encode(self, obs, fresh: torch.Tensor) -> None:
    """The recurrent depth encoder's step where the frame is new: every world at a refresh (no mask to
    read), else only the fresh rows (a world just reset), so the graph keeps one pass per delivered frame."""
    if self.env.depth_refreshed:
      self.latent_yaw, self.hidden = self.actor.encode(obs["depth"], obs["proprio"], self.hidden)
    else:
      self.latent_yaw, self.hidden = self.actor.encode_fresh(obs["depth"], fresh, obs["proprio"], self.latent_yaw,
                                                             self.hidden)

  # -- one iteration
  def _rollout_and_update(self) -> dict:
    cfg, env, actor = self.cfg, self.env, self.actor
    a, b = actor.yaw_slots
    steps = cfg.num_steps_per_env
    chunk = cfg.gradient_length or steps
    obs = env.get_observations()
    zero = torch.zeros((), device=self.device)
    sums = {"action": zero.clone(), "yaw": zero.clone()}
    ends = torch.zeros(4, device=self.device)  # episodes, waypoint fraction, success, fall
    sums["latent"] = zero.clone()
    beta = self.beta(self.current_learning_iteration)
    warm_up = self.current_learning_iteration < cfg.teacher_steps_iterations  # the encoder alone learns
    frozen = [p for n, p in actor.named_parameters() if not n.startswith("depth_encoder.")] if warm_up else []
    latent_dim = actor.latent_dim
    action_loss, yaw_err, latent_err, yaw_rows, in_chunk = zero.clone(), zero.clone(), zero.clone(), zero.clone(), 0
    lead_in = self.lead_in
    avoid_steps = zero.clone()
    for t in range(steps):
      teacher_actions = self._labels(obs)
      fresh = obs["depth_fresh"]
      self._encode(obs, fresh)
      actions, yaw = actor.act(obs["proprio"], obs["history"], obs["goal_direction"], self.latent_yaw)
      # under a lead-in the avoid policy drives some worlds: the loss scores the student's rows only
      student_rows = None if lead_in is None else ~lead_in.update()
      _, la, _ = distillation_loss(actions, teacher_actions, yaw, obs["proprio"][:, a:b], label_clip=self.label_clip,
                                   action_mask=student_rows)
      yaw_norm = torch.linalg.vector_norm(yaw - obs["proprio"][:, a:b], dim=1)
      scored = fresh if student_rows is None else fresh & student_rows
      action_loss = action_loss + la
      yaw_err = yaw_err + (yaw_norm * scored).sum()
      yaw_rows = yaw_rows + scored.sum()
      if cfg.latent_weight > 0:
        with torch.no_grad():
          scan_latent = self.teacher.scan_encoder(obs[self.teacher.roles["scan"]])
        latent_norm = torch.linalg.vector_norm(self.latent_yaw[:, :latent_dim] - scan_latent, dim=1)
        latent_err = latent_err + (latent_norm * fresh).sum()
      in_chunk += 1
      if beta >= 1.0:
        stepped = teacher_actions
      elif beta > 0.0:
        teacher_rows = torch.rand(env.num_envs, 1, device=self.device, generator=self._beta_gen) < beta
        stepped = torch.where(teacher_rows, teacher_actions, actions.detach())
      else:
        stepped = actions.detach()
      if lead_in is not None:
        stepped = torch.where(student_rows[:, None], stepped, lead_in.act(obs))
        avoid_steps = avoid_steps + (~student_rows).sum()
      obs, _, dones, extras = env.step(stepped)
      if lead_in is not None:
        lead_in.start(dones.bool())
      info = extras["episode_end"]
      d = info["done"].float()
      ends += torch.stack([d.sum(), (d * info["waypoint_fraction"]).sum(), (d * info["success"].float()).sum(),
                           (d * info["fell"].float()).sum()])
      keep = (1.0 - dones.float())[:, None]
      self.hidden, self.latent_yaw = self.hidden * keep, self.latent_yaw * keep
      if in_chunk == chunk or t == steps - 1:
        la_mean, ly_mean = action_loss / in_chunk, yaw_err / yaw_rows.clamp(min=1.0)
        lz_mean = latent_err / yaw_rows.clamp(min=1.0)
        self.optimizer.zero_grad(set_to_none=True)
        (la_mean + cfg.yaw_weight * ly_mean + cfg.latent_weight * lz_mean).backward()
        for p in frozen:
          p.grad = None  # Adam leaves a parameter without a gradient as it is
        distributed.average_gradients(actor.parameters())
        if cfg.max_grad_norm > 0:
          torch.nn.utils.clip_grad_norm_(actor.parameters(), cfg.max_grad_norm)
        self.optimizer.step()
        sums["action"] += la_mean.detach() * in_chunk
        sums["yaw"] += ly_mean.detach() * in_chunk
        sums["latent"] += lz_mean.detach() * in_chunk
        self.hidden, self.latent_yaw = self.hidden.detach(), self.latent_yaw.detach()
        action_loss, yaw_err, latent_err, yaw_rows, in_chunk = zero.clone(), zero.clone(), zero.clone(), zero.clone(), 0
    self.tot_steps += steps * env.num_envs * self.world_size
    if self.world_size > 1:  # log the means over all ranks' worlds
      red = distributed.all_reduce_sum(torch.cat([torch.stack([sums["action"], sums["yaw"], sums["latent"]]), ends]))
      sums = {"action": red[0] / self.world_size, "yaw": red[1] / self.world_size, "latent": red[2] / self.world_size}
      ends = red[3:]
    stats = {"loss/action": float(sums["action"] / steps), "loss/yaw": float(sums["yaw"] / steps),
             "loss/latent": float(sums["latent"] / steps), "dagger/beta": beta}
    if lead_in is not None:  # this rank's share of world-steps driven by the avoid policy
      stats["lead_in/avoid_share"] = float(avoid_steps) / (steps * env.num_envs)
    n_end = float(ends[0])
    if n_end > 0:
      stats.update({"episode/count": n_end, "episode/waypoint_fraction": float(ends[1]) / n_end,
                    "episode/success": float(ends[2]) / n_end, "episode/fell": float(ends[3]) / n_end})
    return stats

  def _check_finite(self, iteration: int, stats: dict) -> None:
    bad = [k for k, v in stats.items() if not math.isfinite(v)]
    if bad:
      raise NonFiniteError(iteration, f"non-finite distillation statistics {bad}")
    names = nonfinite_parameters(self.actor)
    if names:
      raise NonFiniteError(iteration, f"non-finite student parameters after the update: {names}")

  # -- loop
  def learn(self, num_iterations: int, max_minutes: float | None = None) -> LearnSummary:
    if num_iterations < 0:
      raise ValueError("num_iterations must be >= 0")
    t_start = time.monotonic()
    budget = None if max_minutes is None else 60.0 * max_minutes
    start = self.current_learning_iteration
    total = start + num_iterations
    stopped = False
    if self.log_dir is not None:
      from torch.utils.tensorboard import SummaryWriter

      self._writer = SummaryWriter(self.log_dir)
    self.actor.train()
    signalled = None
    stop = StopOnSignal()  # Ctrl-C / SIGTERM: stop after this iteration, checkpoint and export below
    try:
      stop.__enter__()
      for it in range(start, total):
        t0 = time.monotonic()
        stats = self._rollout_and_update()
        iteration = it + 1
        self._check_finite(iteration, stats)
        self.current_learning_iteration = iteration
        dt = time.monotonic() - t0
        stats["perf/steps_per_s"] = self.cfg.num_steps_per_env * self.env.num_envs * self.world_size / max(dt, 1e-9)
        self._log(iteration, total, stats, t_start)
        if self.log_dir is not None and iteration % self.cfg.save_interval == 0:
          self.save(os.path.join(self.log_dir, f"model_{iteration}.pt"))
        elapsed = time.monotonic() - t_start
        if budget is not None and iteration < total and distributed.rank0_flag(
            elapsed >= budget or elapsed + dt > budget, self.device):
          stopped = True
          if self.rank == 0:
            print(f"Time limit of {max_minutes:g} min: stopping after iteration {iteration}", flush=True)
          break
        if distributed.any_rank_flag(stop.requested is not None, self.device):  # Ctrl-C / SIGTERM
          signalled = stop.name or "a signal to another rank"
          break
      signalled = signalled or stop.name
      exported = {}
      if self.log_dir is not None:
        final = Path(self.log_dir) / f"model_{self.current_learning_iteration}.pt"
        if self.last_checkpoint != final or not final.is_file():
          self.save(final)
        exported = export_student(self.actor, Path(self.log_dir) / "exported", action_clip=self.label_clip)
    finally:
      stop.__exit__()
      if self._writer is not None:
        self._writer.close()
        self._writer = None
    return LearnSummary(iterations_done=self.current_learning_iteration - start,
                        total_iterations=self.current_learning_iteration, stopped_by_time_limit=stopped,
                        elapsed_s=time.monotonic() - t_start, checkpoint=self.last_checkpoint, exported=exported,
                        stopped_by_signal=signalled)

  def _log(self, iteration: int, total: int, stats: dict, t_start: float) -> None:
    if self._writer is not None:
      for k, v in stats.items():
        self._writer.add_scalar(f"Distill/{k}", v, iteration)
    if self.cfg.print_progress and self.rank == 0:
      wf = stats.get("episode/waypoint_fraction", float("nan"))
      print(f"[{iteration}/{total}] {stats['perf/steps_per_s']:,.0f} steps/s | action error {stats['loss/action']:.4f} "
            f"| yaw error {stats['loss/yaw']:.4f} | waypoints {wf:.3f} | {time.monotonic() - t_start:.0f} s", flush=True)

  # -- checkpoints
  def checkpoint_dict(self) -> dict:
    return {
      "format": STUDENT_CHECKPOINT_FORMAT, "format_version": STUDENT_CHECKPOINT_VERSION,
      "iter": int(self.current_learning_iteration), "tot_steps": int(self.tot_steps),
      "student_cfg": to_dict(self.student_cfg), "student_state_dict": self.actor.state_dict(),
      "optimizer_state_dict": self.optimizer.state_dict(), "hidden": self.hidden.detach().clone(),
      "latent_yaw": self.latent_yaw.detach().clone(), "beta_rng_state": self._beta_gen.get_state(),
      "distill_cfg": to_dict(self.cfg), "teacher": dict(self.teacher_info), "num_envs": int(self.env.num_envs),
      "action_clip": self.label_clip,
      "env_state": self.env.state_dict(), "rng_state": capture_rng_state(),
      "lead_in_state": None if self.lead_in is None else self.lead_in.state_dict(),
      "lead_in": None if self.lead_in is None else self.lead_in.record,
      "run_config": self.run_config,  # the script's typed config: a resume is checked against it
    }

  def save(self, path) -> Path:
    self.last_checkpoint = atomic_save(self.checkpoint_dict(), path)
    return self.last_checkpoint

  def load(self, path) -> None:
    """Restores everything `save` wrote (exact resume); CheckpointError if it does not fit."""
    data = load_student_checkpoint(path, map_location=self.device)
    for k in ("optimizer_state_dict", "hidden", "latent_yaw", "env_state", "rng_state", "iter"):
      if k not in data:
        raise CheckpointError(f"checkpoint {path} is not resumable: missing '{k}'")
    if "action_clip" in data and float(data["action_clip"]) != self.label_clip:
      raise CheckpointError(f"checkpoint {path} trained under the action clip {data['action_clip']}, this env clips at "
                            f"{self.label_clip}")
    if from_dict(StudentConfig, data["student_cfg"], str(path)) != self.student_cfg:
      raise CheckpointError(f"checkpoint {path} was written with another student config: {data['student_cfg']}")
    if int(data["num_envs"]) != self.env.num_envs:
      raise CheckpointError(f"checkpoint {path} has {data['num_envs']} envs, this run {self.env.num_envs}")
    self.actor.load_state_dict(data["student_state_dict"])
    self.optimizer.load_state_dict(data["optimizer_state_dict"])
    self.current_learning_iteration = int(data["iter"])
    if self.world_size > 1:  # rank 0's env/GRU/RNG state is no other rank's: keep the fresh per-rank ones
      distributed.broadcast_module(self.actor)
      seed_everything(self.cfg.seed + 1_000_003 * self.rank + self.current_learning_iteration)
    else:
      self.hidden = data["hidden"].to(self.device).clone()
      self.latent_yaw = data["latent_yaw"].to(self.device).clone()
      if "beta_rng_state" in data:
        self._beta_gen.set_state(data["beta_rng_state"].cpu())
      self.env.load_state_dict(data["env_state"])
      restore_rng_state(data["rng_state"])
      if self.lead_in is not None:
        if data.get("lead_in_state") is None:
          raise CheckpointError(f"checkpoint {path} was written without distill.lead_in: it cannot resume this run")
        self.lead_in.load_state_dict(data["lead_in_state"])
    self.tot_steps = int(data.get("tot_steps", 0))
