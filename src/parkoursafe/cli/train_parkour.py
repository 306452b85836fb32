"""Trains the parkour policy (paper Sec. III-B). Phase 1, the teacher: PPO + ROA with scan dots and
privileged physics on the terrain curriculum (Extreme Parkour). Phase 2, the depth student: DAgger
distillation of the teacher into a depth + proprioception GRU policy (`--phase student`). And
Depth2Ray (Sec. III-D): depth -> 2-D ray fan for the avoid policy (`--phase depth2ray`).

  python scripts/train_parkour.py --phase teacher --config configs/train_parkour_teacher.yaml
      [--device cuda|cpu|auto] [--max-minutes M] [--resume RUN] [--iterations N] [--num-envs N]
      [--eval-episodes N] [--eval-only]

Writes into the run folder: TensorBoard logs, atomic checkpoints model_<k>.pt, the config as
given and as resolved, and the exported actor (exported/policy.pt, TorchScript, history latent:
the deployable teacher). A long training is a chain of short runs: `--resume RUN` continues
exactly where RUN stopped, with the run's own config.yaml (a --config that differs is refused).
Under torchrun (every phase) every rank simulates its own worlds on its own device
(cuda:LOCAL_RANK, or CPU over gloo with --device cpu), gradients are averaged over ranks; rank 0
alone logs, checkpoints, exports and evaluates. `--eval-episodes N` then rolls the exported
policy out on fresh worlds without the curriculum (every kind and level equally likely) and writes
eval.json / eval.md: waypoints reached, fall and success rates per terrain kind and level, with
episode counts and 95 % CIs.

  python scripts/train_parkour.py --phase student --teacher TEACHER_RUN_OR_CKPT
      [--config configs/train_parkour_student.yaml] [same options as above]

The student (parkoursafe.rl.models.student / distill) drives, the teacher's ROA actor labels; checkpoints
model_<k>.pt (format parkoursafe.depth_student, exact resume; --resume needs no --teacher, the
checkpoint names it), exported/student.pt (TorchScript; the
selector's depth latents). `--eval-episodes N`: student and teacher on the same eval worlds ->
eval.json / eval.md (waypoint fraction and fall rate, with the difference).

  python scripts/train_parkour.py --phase depth2ray [--config configs/train_depth2ray.yaml]
      [--avoid-policy assets/policies/NAME/policy.pt] [--device] [--max-minutes] [--resume RUN]
      [--num-envs N] [--iterations EPOCHS] [--eval-episodes N]

Collects (depth frame(s), privileged ray fan) pairs on avoid tracks (actions from --avoid-policy,
else smooth random actions), saved as dataset.pt (a resumed run reuses it), trains Depth2Ray,
writes depth2ray.pt and depth2ray_eval.json (held-out worlds: ray error in metres per ray and
overall). With --avoid-policy and --eval-episodes N, the avoid policy runs from Depth2Ray's rays and
from privileged rays on the same eval worlds -> avoid_depth_eval.json / .md (success-rate difference).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

from parkoursafe.config import bounded, load, validate
from parkoursafe.envs.avoid import AvoidEnv, AvoidEnvConfig
from parkoursafe.envs.parkour import PROPRIO_SLICES, ParkourEnv, ParkourEnvConfig
from parkoursafe.eval.teacher import evaluate_teacher
from parkoursafe.rl.checkpoint import file_sha256
from parkoursafe.rl.models.depth2ray import Depth2RayConfig
from parkoursafe.rl.runners.distill import DistillConfig
from parkoursafe.rl.runners.parkour_runner import ROARunner
from parkoursafe.rl.train_config import train_field
from parkoursafe.sim.simulator import resolve_device
from parkoursafe.train_common import (add_common_args, check_world_memory, distributed_rank, eval_world_count,
                                      finite_float, minutes_left, override_num_envs, plain_config, positive_int,
                                      prepare_run_folder,
                                      rank_device, resolve_config, resume_and_learn, run_cli, warm_start_from_export,
                                      write_run_folder)

EVAL_SEED = 12345  # evaluation worlds never share the training seed


@dataclasses.dataclass(frozen=True)
class TrainParkourTeacherConfig:
  env: ParkourEnvConfig = dataclasses.field(default_factory=ParkourEnvConfig)
  iterations: int = bounded(15000, 1, None)
  # rsl-rl 5.5.1 train cfg (num_steps_per_env, obs_groups, actor, critic, algorithm with roa_cfg, ...):
  # passed to ROARunner as given, its keys checked on load (rl/train_config.py)
  train: dict[str, Any] = train_field()
  # --init-from EXPORT: PPO updates of the critic alone before the warm-started actor learns
  warm_start_critic_iterations: int = bounded(50, 0, None)


def check_action_bound(cfg: TrainParkourTeacherConfig, source) -> None:
  """The actor's action-bound loss must hold the means inside the clip the env applies."""
  import inspect

  from parkoursafe.rl.algorithms.roa import ROAActor

  actor = cfg.train.get("actor", {})
  defaults = inspect.signature(ROAActor).parameters
  bound = actor.get("action_bound", defaults["action_bound"].default)
  if actor.get("action_bound_coef", defaults["action_bound_coef"].default) > 0 and bound != cfg.env.parkour.clip_actions:
    raise ValueError(f"{source}: train.actor.action_bound = {bound} must equal "
                     f"env.parkour.clip_actions = {cfg.env.parkour.clip_actions} (the clip the env applies)")


def train_teacher(args) -> dict:
  from parkoursafe.rl.export.teacher_export import find_teacher_export

  load_cfg = lambda path: override_num_envs(load(TrainParkourTeacherConfig, path), args.num_envs)  # noqa: E731
  cfg = load_cfg(args.config)
  check_action_bound(cfg, args.config)
  rank, _, world = distributed_rank()
  device = resolve_device(rank_device(args.device))
  check_world_memory(cfg.env.num_envs, device, int(cfg.train.get("num_steps_per_env", 0)))
  if args.init_from and args.resume:
    raise ValueError("--init-from starts a new run from a teacher export; --resume continues a run: pass one")
  # every check before anything is written: a failed start leaves no folder, and an existing one untouched
  run_dir = prepare_run_folder(args, "teacher", cfg, load_cfg, allow_other=args.eval_only)
  if args.eval_only:
    return evaluate(run_dir, cfg, device, args.eval_episodes or 600, latent=args.teacher_latent,
                    start_speed=args.eval_start_speed)
  if args.init_from:
    find_teacher_export(args.init_from)  # fails here, not after the folder is written

  env = ParkourEnv(dataclasses.replace(cfg.env, seed=cfg.env.seed + 1000 * rank), device=device)
  if cfg.env.parkour.random_initial_episode_length and not args.resume:
    env.randomize_episode_timers()  # EP: resets spread over the first episode (a resume restores its own)
  runner = ROARunner(env, dict(cfg.train), log_dir=str(run_dir) if rank == 0 else None, device=str(env.device))
  runner.run_config = plain_config(cfg)  # saved in each checkpoint: a resume is checked against it
  write_run_folder(run_dir, "teacher", args.config, cfg, {"env.num_envs": args.num_envs})
  warm = warm_start(runner, args, run_dir, cfg.warm_start_critic_iterations) if args.init_from else None
  summary = resume_and_learn(runner, args, run_dir, args.iterations or cfg.iterations,
                             max_minutes=minutes_left(args.max_minutes, warm), warm=warm)
  if rank != 0:
    return {"rank": rank, "iterations_done": summary.iterations_done}
  result = {
    "phase": "teacher", "world_size": world, "run_dir": str(run_dir), "device": device,
    "iterations_done": summary.iterations_done, "total_iterations": summary.total_iterations,
    "stopped_by_time_limit": summary.stopped_by_time_limit, "elapsed_s": round(summary.elapsed_s, 1),
    "checkpoint": str(summary.checkpoint), "exported_policy": str(summary.exported_policy),
    "env_steps": summary.iterations_done * env.num_envs * int(cfg.train.get("num_steps_per_env", 0)),
    "roa_lambda_next": runner.alg.regularization_coef, "stopped_by_signal": summary.stopped_by_signal,
  }
  if warm is not None:
    result["warm_start"] = warm
  (run_dir / "last_run.json").write_text(json.dumps(result, indent=2))
  print(json.dumps(result), flush=True)
  if args.eval_episodes and not summary.stopped_by_signal:
    result["eval"] = evaluate(run_dir, cfg, device, args.eval_episodes, start_speed=args.eval_start_speed)
  return result


def warm_start(runner, args, run_dir: Path, critic_iterations: int) -> dict:
  """--init-from: the actor of a teacher export (rl/export/teacher_export.py), then `critic_iterations` PPO
  updates of the fresh critic alone. Returns what was loaded and how long it took (warm_start.json)."""
  from parkoursafe.rl.export.teacher_export import critic_only, find_teacher_export, load_actor_from_export

  if args.resume:
    raise ValueError("--init-from starts a new run from a teacher export; --resume continues a run: pass one")
  export, config = find_teacher_export(args.init_from)
  return warm_start_from_export(runner, export, lambda: load_actor_from_export(runner.alg.roa_actor, export),
                                lambda: critic_only(runner.alg), critic_iterations, run_dir, args.max_minutes,
                                config=str(config))


def eval_env_config(env: ParkourEnvConfig, episodes: int, start_speed: float = 0.0,
                    seed: int = EVAL_SEED) -> ParkourEnvConfig:
  """The evaluation worlds: `seed` (EVAL_SEED unless asked; never the training seed), no curriculum (every kind
  and level alike), every episode at rest whatever start speeds the config trains with, or all of them at
  start_speed (m/s), from the default joint pose (no joint reset noise)."""
  parkour = dataclasses.replace(env.parkour, start_speed_range=(start_speed, start_speed), start_speed_fraction=1.0,
                                joint_reset_noise=(0.0, 0.0), random_initial_episode_length=False)
  validate(parkour, "--eval-start-speed", "env.parkour.")
  if seed == env.seed:
    raise ValueError(f"--eval-seed {seed} is the training seed (env.seed): evaluation worlds must be new ones")
  return dataclasses.replace(env, seed=seed, num_envs=eval_world_count(episodes), parkour=parkour,
                             curriculum=dataclasses.replace(env.curriculum, enabled=False))


def evaluate(run_dir: Path, cfg: TrainParkourTeacherConfig, device: str, episodes: int,
             latent: str = "history", start_speed: float = 0.0) -> dict:
  """The exported teacher on fresh worlds, no curriculum -> eval.json / eval.md. latent "history" runs
  the TorchScript export as deployed; "priv" rebuilds its actor (rl/export/teacher_export.py) and acts on the
  privileged latent instead -> eval_priv.json / eval_priv.md, on the same worlds. Every episode starts
  at rest, whatever start speeds the config trains with; start_speed > 0 starts every one running
  forward at that speed instead (a take-over in motion) -> eval_start<v>.*, again on the same worlds."""
  import torch

  from parkoursafe.rl.runners.distill import load_teacher

  policy_path = run_dir / "exported" / "policy.pt"
  if not policy_path.is_file():
    raise FileNotFoundError(f"no exported policy at {policy_path}: train first")
  env_cfg = eval_env_config(cfg.env, episodes, start_speed)
  env = ParkourEnv(env_cfg, device=device)
  if latent == "history":
    policy = torch.jit.load(str(policy_path), map_location=device)
    groups = list(cfg.train.get("obs_groups", {}).get("actor", ["proprio", "scan", "priv", "history"]))
    act = lambda obs: policy(torch.cat([obs[g] for g in groups], dim=1))  # noqa: E731
  else:
    actor, _ = load_teacher(policy_path, env.get_observations(), device)
    act = lambda obs: actor.act_inference(obs, latent=latent)  # noqa: E731
  res = evaluate_teacher(env, act, episodes)
  res.update(policy=str(policy_path), policy_sha256=file_sha256(policy_path), latent=latent, start_speed=start_speed,
             seed=EVAL_SEED, device=device, num_envs=env.num_envs)
  stem = "eval" + ("" if latent == "history" else f"_{latent}") + (f"_start{start_speed:g}" if start_speed > 0 else "")
  (run_dir / f"{stem}.json").write_text(json.dumps(res, indent=2))
  start = f", every episode starting at {start_speed:g} m/s" if start_speed > 0 else ""
  md = format_markdown(res, f"parkour teacher ({latent} latent{start}), {run_dir.name}")
  (run_dir / f"{stem}.md").write_text(md)
  print(md, flush=True)
  return res


def format_markdown(res: dict, title: str) -> str:
  pct = lambda v: "n/a" if v != v else f"{100 * v:.1f}"  # noqa: E731
  ci = lambda r, k: f"{pct(r[k])} [{pct(r[k + '_ci95'][0])}, {pct(r[k + '_ci95'][1])}]" if k + "_ci95" in r else pct(r[k])  # noqa: E731
  lines = [f"# {title}", "", f"{res['episodes']} episodes ({res['episodes_per_world']} per world), seed {res.get('seed')}, "
           f"policy sha256 {res.get('policy_sha256', '')[:12]}", "",
           "| terrain | level | episodes | waypoints reached % | fall % | success % |", "|---|---|---|---|---|---|",
           f"| all | all | {res['episodes']} | {ci(res, 'waypoint_fraction')} | {ci(res, 'fall_rate')} | "
           f"{ci(res, 'success_rate')} |"]
  for kind, levels in res["by_terrain"].items():
    for level, r in sorted(levels.items()):
      lines.append(f"| {kind} | {level} | {r['episodes']} | {ci(r, 'waypoint_fraction')} | {ci(r, 'fall_rate')} | "
                   f"{ci(r, 'success_rate')} |")
  return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------ phase 2: student
@dataclasses.dataclass(frozen=True)
class TrainParkourStudentConfig:
  env: ParkourEnvConfig = dataclasses.field(default_factory=ParkourEnvConfig)  # obs.use_depth must be on
  iterations: int = bounded(2000, 1, None)
  distill: DistillConfig = dataclasses.field(default_factory=DistillConfig)


def with_teacher_clip(cfg: TrainParkourStudentConfig, config_path, teacher_path) -> TrainParkourStudentConfig:
  """The student acts, and learns its labels, through its teacher's action clip: a student config that
  leaves env.parkour.clip_actions out takes the teacher's (rl/export/teacher_export.py teacher_action_clip);
  one that sets another value fails, naming the key and the file."""
  from parkoursafe.config import ConfigError
  from parkoursafe.rl.export.teacher_export import config_clip_actions, teacher_action_clip, teacher_run_config

  clip = teacher_action_clip(teacher_run_config(teacher_path))
  given = config_clip_actions(config_path)
  if given is not None and float(given) != clip:
    raise ConfigError(str(config_path), "env.parkour.clip_actions",
                      f"{given} differs from the clip {clip} the teacher {teacher_path} trained with; leave it out "
                      "to take the teacher's")
  parkour = dataclasses.replace(cfg.env.parkour, clip_actions=clip)
  return dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, parkour=parkour))


def train_student(args) -> dict:
  from parkoursafe.rl.runners.distill import DistillRunner, load_teacher
  from parkoursafe.rl.models.student import load_student_checkpoint

  load_cfg = lambda path: override_num_envs(load(TrainParkourStudentConfig, path), args.num_envs)  # noqa: E731
  cfg = load_cfg(args.config)
  rank, _, world = distributed_rank()
  if not cfg.env.obs.use_depth:
    raise ValueError(f"{args.config}: env.obs.use_depth must be true for the depth student")
  yaw = (PROPRIO_SLICES["delta_yaw"].start, PROPRIO_SLICES["delta_next_yaw"].stop)
  if tuple(cfg.distill.student.yaw_slots) != yaw:
    raise ValueError(f"{args.config}: distill.student.yaw_slots must be {list(yaw)} (ParkourEnv's PROPRIO_LAYOUT)")
  flags = (PROPRIO_SLICES["parkour_terrain"].start, PROPRIO_SLICES["flat_terrain"].stop)
  if tuple(cfg.distill.student.terrain_class_slots) != flags:
    raise ValueError(f"{args.config}: distill.student.terrain_class_slots must be {list(flags)} (ParkourEnv's "
                     "PROPRIO_LAYOUT)")
  device = resolve_device(rank_device(args.device))
  check_world_memory(cfg.env.num_envs, device, cfg.distill.num_steps_per_env)
  run_dir = prepare_run_folder(args, "student", cfg, allow_other=True)  # its phase now, its settings below
  ckpt = _latest_checkpoint(run_dir) if args.resume else None
  teacher_path = args.teacher
  if teacher_path is None and ckpt is not None:
    teacher_path = load_student_checkpoint(ckpt, map_location="cpu")["teacher"].get("path")
  if teacher_path is None:
    raise ValueError("--phase student needs --teacher TEACHER_RUN_OR_CHECKPOINT")
  if not Path(teacher_path).exists():
    raise FileNotFoundError(f"--teacher {teacher_path}: not found")
  cfg = with_teacher_clip(cfg, args.config, teacher_path)
  init = None
  if args.init_from and not args.eval_only:
    if args.resume:
      raise ValueError("--init-from starts a new student from an earlier one's depth encoder; --resume continues a "
                       "run: pass one")
    init = load_student_checkpoint(args.init_from, map_location="cpu")  # fails here, before the folder is written
  run_dir = prepare_run_folder(args, "student", cfg, lambda p: with_teacher_clip(load_cfg(p), p, teacher_path),
                               allow_other=args.eval_only)
  if args.eval_only:
    if rank != 0:
      return {"rank": rank}
    return evaluate_student(run_dir, cfg, device, args.eval_episodes or 600, teacher_path, args.eval_seed)
  # under torchrun every rank simulates its own worlds (its own seed); rank 0 alone logs and checkpoints
  env = ParkourEnv(dataclasses.replace(cfg.env, seed=cfg.env.seed + 1000 * rank), device=device)
  teacher_actor, teacher_info = load_teacher(teacher_path, env.get_observations(), device)
  runner = DistillRunner(env, teacher_actor, cfg.distill, log_dir=str(run_dir) if rank == 0 else None,
                         device=str(env.device), teacher_info=teacher_info)
  if init is not None:  # the same weights on every rank: every rank reads the file
    runner.actor.load_depth_encoder(init, args.init_from)
  runner.run_config = plain_config(cfg)  # saved in each checkpoint: a resume is checked against it
  write_run_folder(run_dir, "student", args.config, cfg, {"env.num_envs": args.num_envs})
  if ckpt is not None:
    runner.load(ckpt)
    if rank == 0:
      print(f"resumed from {ckpt} (iteration {runner.current_learning_iteration})", flush=True)
  total = args.iterations or cfg.iterations
  summary = runner.learn(max(0, total - runner.current_learning_iteration), max_minutes=args.max_minutes)
  if rank != 0:
    return {"rank": rank, "iterations_done": summary.iterations_done}
  result = {
    "phase": "student", "world_size": world, "run_dir": str(run_dir), "device": device, "teacher": teacher_info,
    "iterations_done": summary.iterations_done, "total_iterations": summary.total_iterations,
    "stopped_by_time_limit": summary.stopped_by_time_limit, "elapsed_s": round(summary.elapsed_s, 1),
    "checkpoint": str(summary.checkpoint), "exported": {k: str(v) for k, v in summary.exported.items()},
    "env_steps": runner.tot_steps, "stopped_by_signal": summary.stopped_by_signal,
  }
  if init is not None:
    result["depth_encoder_from"] = {"path": str(args.init_from), "sha256": file_sha256(args.init_from)}
  (run_dir / "last_run.json").write_text(json.dumps(result, indent=2))
  print(json.dumps(result), flush=True)
  if args.eval_episodes and not summary.stopped_by_signal:
    result["eval"] = evaluate_student(run_dir, cfg, device, args.eval_episodes, teacher_path)
  return result


def _latest_checkpoint(run_dir: Path) -> Path:
  from parkoursafe.rl import find_latest_checkpoint

  ckpt = find_latest_checkpoint(run_dir)
  if ckpt is None:
    raise FileNotFoundError(f"--resume {run_dir}: no model_*.pt checkpoint")
  return ckpt


def evaluate_student(run_dir: Path, cfg: TrainParkourStudentConfig, device: str, episodes: int, teacher_path,
                     seed: int = EVAL_SEED) -> dict:
  """Student (latest checkpoint) and teacher (history latent) on eval worlds of the same seed and config
  (no curriculum) -> eval.json / eval.md / eval_by_level.md, with the student-minus-teacher differences. Another
  seed than EVAL_SEED (more worlds for the same comparison, `student_compare.pooled_comparison`) writes
  eval_seed<seed>.json / .md / eval_by_level_seed<seed>.md instead."""
  from parkoursafe.eval.student_compare import comparison_markdown
  from parkoursafe.rl.models.student import ParkourPolicy
  from parkoursafe.rl.runners.distill import load_teacher

  ckpt = _latest_checkpoint(run_dir)
  env_cfg = eval_env_config(cfg.env, episodes, seed=seed)
  student = ParkourPolicy.load(ckpt, device=device)
  env = ParkourEnv(env_cfg, device=device)
  first = [True]

  def student_policy(obs):  # evaluate_teacher does not pass dones: read them from the env's last step
    if first[0]:
      student.reset(None)
      first[0] = False
    else:
      student.reset(env.extras["episode_end"]["done"])
    return student.act(obs)

  res_s = evaluate_teacher(env, student_policy, episodes)
  env = ParkourEnv(env_cfg, device=device)
  teacher_actor, teacher_info = load_teacher(teacher_path, env.get_observations(), device)
  res_t = evaluate_teacher(env, lambda obs: teacher_actor.act_inference(obs, latent="history"), episodes)
  res = {"student": res_s, "teacher": res_t, "student_checkpoint": str(ckpt), "teacher_checkpoint": teacher_info,
         "difference_student_minus_teacher": {k: res_s[k] - res_t[k] for k in ("waypoint_fraction", "fall_rate",
                                                                                "success_rate")},
         "seed": seed, "device": device, "num_envs": env.num_envs,
         "note": "same eval seed and terrain bank, one episode per world (up to MAX_EVAL_WORLDS): both "
                 "policies meet the same worlds"}
  student_sha = file_sha256(ckpt)
  res["student_checkpoint_sha256"] = student_sha
  tag = "" if seed == EVAL_SEED else f"_seed{seed}"
  (run_dir / f"eval{tag}.json").write_text(json.dumps(res, indent=2))
  d = res["difference_student_minus_teacher"]
  md = (format_markdown(dict(res_s, seed=seed, policy_sha256=student_sha), f"parkour student, {run_dir.name}") + "\n"
        + format_markdown(dict(res_t, seed=seed, policy_sha256=teacher_info.get("sha256", "")),
                          f"parkour teacher (history latent), {Path(teacher_info['path']).name}")
        + f"\nstudent - teacher: waypoint fraction {100 * d['waypoint_fraction']:+.1f} pp, fall rate "
          f"{100 * d['fall_rate']:+.1f} pp, success rate {100 * d['success_rate']:+.1f} pp\n")
  (run_dir / f"eval{tag}.md").write_text(md)
  (run_dir / f"eval_by_level{tag}.md").write_text(comparison_markdown(res))
  print(md, flush=True)
  return res


# ------------------------------------------------------------------------------------------ Depth2Ray
@dataclasses.dataclass(frozen=True)
class Depth2RayDataConfig:
  num_samples: int = bounded(200000, 2, None)  # (frame, rays) pairs, one per world and refresh
  val_fraction: float = bounded(0.2, 0.0, 0.9)  # held-out worlds
  random_action_scale: float = bounded(0.3, 0.0, None)  # without --avoid-policy: smooth random actions
  policy_action_noise: float = bounded(0.0, 0.0, None)  # with it: smooth noise of this std on its actions


@dataclasses.dataclass(frozen=True)
class Depth2RayTrainConfig:
  epochs: int = bounded(30, 1, None)
  batch_size: int = bounded(512, 2, None)
  learning_rate: float = bounded(1e-3, 0.0, None)
  seed: int = bounded(0, 0, None)


@dataclasses.dataclass(frozen=True)
class TrainDepth2RayConfig:
  env: AvoidEnvConfig = dataclasses.field(default_factory=AvoidEnvConfig)  # obs.use_depth must be on
  model: Depth2RayConfig = dataclasses.field(default_factory=Depth2RayConfig)
  data: Depth2RayDataConfig = dataclasses.field(default_factory=Depth2RayDataConfig)
  train: Depth2RayTrainConfig = dataclasses.field(default_factory=Depth2RayTrainConfig)


def train_depth2ray(args) -> dict:
  import torch

  from parkoursafe.rl.checkpoint import CheckpointError
  from parkoursafe.rl.runners import distributed
  from parkoursafe.rl.models.depth2ray import (Depth2Ray, camera_view, collect_depth_rays, fit_depth2ray,
                                        mean_rays_baseline_mae, ray_errors_m, save_depth2ray, split_by_world)

  load_cfg = lambda path: override_num_envs(load(TrainDepth2RayConfig, path), args.num_envs)  # noqa: E731
  cfg = load_cfg(args.config)
  if not cfg.env.obs.use_depth or cfg.env.obs.ray_source != "privileged":
    raise ValueError(f"{args.config}: env.obs.use_depth must be true and env.obs.ray_source privileged")
  m, d, r = cfg.model, cfg.env.depth, cfg.env.rays
  if (m.depth_height, m.depth_width, m.num_rays) != (d.out_height, d.out_width, r.num_rays):
    raise ValueError(f"{args.config}: model takes {m.depth_height}x{m.depth_width} -> {m.num_rays} rays, the env gives "
                     f"{d.out_height}x{d.out_width} -> {r.num_rays}")
  view = camera_view(m, d, f"{args.config}: model.depth_near/depth_far")  # the camera's image or far view
  rank, _, world = distributed_rank()
  device = resolve_device(rank_device(args.device))
  check_world_memory(cfg.env.num_envs, device)
  run_dir = prepare_run_folder(args, "depth2ray", cfg, load_cfg, allow_other=args.eval_only)
  if args.eval_only:
    if rank != 0:
      return {"rank": rank}
    return evaluate_avoid_from_depth(run_dir, cfg, device, args.eval_episodes or 200, args.avoid_policy)
  if args.avoid_policy and not Path(args.avoid_policy).is_file():
    raise FileNotFoundError(f"--avoid-policy {args.avoid_policy}: not found")
  distributed.init(device)
  policy = torch.jit.load(args.avoid_policy, map_location=device) if args.avoid_policy else None
  write_run_folder(run_dir, "depth2ray", args.config, cfg, {"env.num_envs": args.num_envs})
  torch.manual_seed(cfg.train.seed)
  t_start = time.monotonic()
  # under torchrun every rank collects its share of the samples on its own worlds and keeps its own file
  data_path = run_dir / ("dataset.pt" if world == 1 else f"dataset_rank{rank}of{world}.pt")
  log = print if rank == 0 else (lambda *a, **k: None)
  if args.resume and data_path.is_file():
    try:
      data = torch.load(data_path, weights_only=True)
    except Exception as e:
      raise CheckpointError(f"could not read the Depth2Ray dataset {data_path} [{type(e).__name__}]") from e
    log(f"reusing {len(data['rays'])} samples of {data_path}", flush=True)
  else:
    env = AvoidEnv(dataclasses.replace(cfg.env, seed=cfg.env.seed + 1000 * rank), device=device)
    # --max-minutes bounds the whole phase: at most half of it for collection, the rest for training
    budget = None if args.max_minutes is None else 30.0 * args.max_minutes
    data = collect_depth_rays(env, -(-cfg.data.num_samples // world), m.frames, policy=policy,
                              seed=cfg.train.seed + 1000 * rank, action_scale=cfg.data.random_action_scale,
                              policy_noise=cfg.data.policy_action_noise, max_seconds=budget, log=log, view=view)
    noise = f" + smooth noise (std {cfg.data.policy_action_noise})" if cfg.data.policy_action_noise > 0 else ""
    data["actions"] = ("avoid policy " + args.avoid_policy + noise) if policy is not None else "smooth random actions"
    data["num_envs"] = env.num_envs
    torch.save(data, data_path)
    del env
  tr, va = split_by_world(data["world"], int(data["num_envs"]), cfg.data.val_fraction)
  model = Depth2Ray(m).to(device)
  if args.resume and (run_dir / "depth2ray.pt").is_file():
    from parkoursafe.rl.models.depth2ray import load_depth2ray

    model.load_state_dict(load_depth2ray(run_dir / "depth2ray.pt", map_location=device).state_dict())
  distributed.broadcast_module(model)
  fit = fit_depth2ray(model, (data["depth"][tr], data["rays"][tr]), (data["depth"][va], data["rays"][va]),
                      args.iterations or cfg.train.epochs, cfg.train.batch_size, cfg.train.learning_rate,
                      device=device, seed=cfg.train.seed, log=log,
                      max_minutes=None if args.max_minutes is None else max(args.max_minutes - (time.monotonic() - t_start) / 60, 0.0))
  errors = ray_errors_m(model, data["depth"][va], data["rays"][va], device=device)
  base = mean_rays_baseline_mae(data["rays"][tr], data["rays"][va], device=device)
  counts = distributed.all_reduce_sum(torch.tensor([int(tr.sum()), int(va.sum())], device=device)).tolist()
  if rank != 0:
    return {"rank": rank, "epochs": len(fit["history"])}
  result = {"phase": "depth2ray", "world_size": world, "run_dir": str(run_dir), "device": device,
            "data_actions": data["actions"],
            "train_samples": counts[0], "val_samples": counts[1], "split": "by world",
            "val_ray_error": errors, "mean_rays_baseline_mae_m": float(base.mean()),
            "mean_rays_baseline_mae_m_per_ray": base.tolist(), **fit}
  save_depth2ray(model, run_dir / "depth2ray.pt", {"eval": errors})
  (run_dir / "depth2ray_eval.json").write_text(json.dumps(result, indent=2))
  print(json.dumps({k: v for k, v in result.items() if k != "history"}), flush=True)
  if args.eval_episodes and not fit.get("stopped_by_signal"):
    if not args.avoid_policy:
      raise ValueError("--eval-episodes with --phase depth2ray needs --avoid-policy")
    result["avoid_eval"] = evaluate_avoid_from_depth(run_dir, cfg, device, args.eval_episodes, args.avoid_policy)
  return result


def evaluate_avoid_from_depth(run_dir: Path, cfg: TrainDepth2RayConfig, device: str, episodes: int, avoid_policy) -> dict:
  """The avoid policy with Depth2Ray's rays vs the privileged rays, same eval seed and tracks ->
  avoid_depth_eval.json / .md: success rates with Wilson CIs and their difference."""
  import torch

  from parkoursafe.eval.avoid_eval import collect_episodes, summarize
  from parkoursafe.eval.avoid_eval import format_markdown as avoid_markdown
  from parkoursafe.rl.models.depth2ray import DepthRays, load_depth2ray

  if not avoid_policy:
    raise ValueError("the avoid-from-depth evaluation needs --avoid-policy")
  policy = torch.jit.load(str(avoid_policy), map_location=device)
  model = load_depth2ray(run_dir / "depth2ray.pt", map_location=device)
  env_cfg = dataclasses.replace(cfg.env, seed=EVAL_SEED, num_envs=eval_world_count(episodes))
  out = {}
  for source in ("privileged", "depth"):
    c = dataclasses.replace(env_cfg, obs=dataclasses.replace(env_cfg.obs, ray_source=source))
    env = AvoidEnv(c, device=device, depth_to_rays=DepthRays(model) if source == "depth" else None)
    out[source] = summarize(collect_episodes(env, policy, episodes))
  diff = out["depth"]["success_rate"][0] - out["privileged"]["success_rate"][0]
  res = {"privileged_rays": out["privileged"], "depth2ray_rays": out["depth"], "success_rate_difference": diff,
         "avoid_policy": str(avoid_policy), "avoid_policy_sha256": file_sha256(avoid_policy),
         "depth2ray": str(run_dir / "depth2ray.pt"), "seed": EVAL_SEED}
  (run_dir / "avoid_depth_eval.json").write_text(json.dumps(res, indent=2))
  md = (avoid_markdown(out["privileged"], "avoid policy, privileged rays") + "\n"
        + avoid_markdown(out["depth"], "avoid policy, Depth2Ray rays from depth")
        + f"\nsuccess rate, depth - privileged: {100 * diff:+.1f} pp\n")
  (run_dir / "avoid_depth_eval.md").write_text(md)
  print(md, flush=True)
  return res


PHASE_DEFAULTS = {"teacher": ("configs/train_parkour_teacher.yaml", "runs/parkour_teacher"),
                  "student": ("configs/train_parkour_student.yaml", "runs/parkour_student"),
                  "depth2ray": ("configs/train_depth2ray.yaml", "runs/depth2ray")}


def main(argv=None) -> dict:
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--phase", choices=list(PHASE_DEFAULTS), default="teacher", help="what to train")
  add_common_args(ap, None, None)
  ap.add_argument("--eval-episodes", type=positive_int, default=None,
                  help="evaluate the exported policy on this many episodes (--eval-only: a default per phase)")
  ap.add_argument("--eval-only", action="store_true", help="with --resume: only evaluate the run's exported policy")
  ap.add_argument("--eval-seed", type=int, default=EVAL_SEED,
                  help=f"student --eval-only: the evaluation worlds' seed (default {EVAL_SEED}; another one writes "
                  "eval_seed<seed>.*, more worlds for the same comparison)")
  ap.add_argument("--teacher", default=None, help="student: the teacher run folder, checkpoint (model_*.pt) or "
                  "export (policy.pt with its config.yaml, e.g. assets/policies/parkour_teacher_clip48_cpu)")
  ap.add_argument("--init-from", default=None, help="teacher: start a new run from this teacher export's actor "
                  "(policy.pt with its config.yaml); the critic is fitted alone first. student: start the depth "
                  "encoder from this earlier student (a checkpoint or student.pt); the rest comes from --teacher")
  ap.add_argument("--teacher-latent", choices=("history", "priv"), default="history",
                  help="teacher --eval-only: the latent the actor acts on (history: the export as deployed; "
                  "priv: the privileged latent, to measure what the history encoder loses)")
  ap.add_argument("--eval-start-speed", type=finite_float, default=0.0,
                  help="teacher evaluation: every episode starts with the base running forward at this speed "
                  "(m/s), as when another policy hands the robot over in motion (default 0: at rest)")
  ap.add_argument("--avoid-policy", default=None, help="depth2ray: avoid policy TorchScript (policy.pt) for data/eval")
  args = ap.parse_args(argv)
  if args.eval_only and not args.resume:
    raise ValueError("--eval-only needs --resume RUN")
  if args.eval_seed != EVAL_SEED and not (args.eval_only and args.phase == "student"):
    raise ValueError("--eval-seed is for --phase student --eval-only (a training run evaluates on EVAL_SEED)")
  config, root = PHASE_DEFAULTS[args.phase]
  resolve_config(args, config, allow_other=args.eval_only)  # eval-only: other worlds allowed
  args.run_root = args.run_root or root
  try:
    return {"teacher": train_teacher, "student": train_student, "depth2ray": train_depth2ray}[args.phase](args)
  finally:
    if distributed_rank()[2] > 1:  # torchrun: leave the process group cleanly
      from parkoursafe.rl.runners.distributed import shutdown

      shutdown()


def cli(argv=None) -> int:
  """The exit status of `main` (parkoursafe-train teacher|student|depth2ray, scripts/train_parkour.py)."""
  return run_cli(main, argv)


if __name__ == "__main__":
  sys.exit(cli())
