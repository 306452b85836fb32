"""Training throughput: env-steps/s of whole PPO iterations, and where one iteration's time goes.

For each task (avoid: PPO-Lagrangian on configs/train_avoid.yaml; teacher: ROA-PPO on
configs/train_parkour_teacher.yaml) and simulator backend, it builds the env and runner as the
training scripts do (no run folder), runs warm-up iterations (the first pays Warp's kernel loads
and CUDA-graph captures), then times `--iterations` iterations:

  env_steps_per_s   worlds x steps per iteration x iterations / wall time (no instrumentation)

and, in a second timed pass with wrappers (`--breakdown`; on a GPU each wrapper synchronises, so
these seconds add up to the iteration but run a little slower than the first pass):

  physics           BatchedSim.step (decimation x (PD + physics), health, bad-world resets)
  sensors           the env's sensor updates (scan dots, contacts, rays, depth) after physics
  env_other         the rest of env.step: observations, rewards, terminations, resets, curriculum
  policy            the actor (and critic) forward pass in alg.act
  storage           alg.process_env_step (rollout storage, bootstrapping of time-outs)
  returns           alg.compute_returns (GAE)
  update            alg.update (the PPO epochs)
  other             the remainder (logging, NaN checks, the runner's loop)

  python benchmarks/training_throughput.py --tasks avoid teacher --backends warp mujoco \
      --num-envs 96 --iterations 5 --out benchmarks/results/training_throughput_cpu.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = {"avoid": "configs/train_avoid.yaml", "teacher": "configs/train_parkour_teacher.yaml"}


def _sync(device: str) -> None:
  if device.startswith("cuda"):
    torch.cuda.synchronize()


class Timers:
  """Accumulated seconds per named part; wraps bound methods in place."""

  def __init__(self, device: str):
    self.device = device
    self.seconds: dict[str, float] = {}
    self.enabled = False

  def wrap(self, obj, name: str, part: str) -> None:
    inner = getattr(obj, name)

    def timed(*args, **kwargs):
      if not self.enabled:
        return inner(*args, **kwargs)
      _sync(self.device)
      t0 = time.perf_counter()
      out = inner(*args, **kwargs)
      _sync(self.device)
      self.seconds[part] = self.seconds.get(part, 0.0) + time.perf_counter() - t0
      return out

    setattr(obj, name, timed)


def _script(name: str):
  """A training program of the package (parkoursafe.cli.<name>: its config dataclasses live there)."""
  import importlib

  return importlib.import_module(f"parkoursafe.cli.{name}")


def build(task: str, backend: str, num_envs: int | None, device: str):
  from parkoursafe.config import load

  cfg_path = ROOT / CONFIGS[task]
  if task == "avoid":
    from parkoursafe.envs.avoid import AvoidEnv
    from parkoursafe.rl.runners.runner import PPOLagrangianRunner

    cfg = load(_script("train_avoid").TrainAvoidConfig, cfg_path)
    env_cls, runner_cls = AvoidEnv, PPOLagrangianRunner
  else:
    from parkoursafe.envs.parkour import ParkourEnv
    from parkoursafe.rl.runners.parkour_runner import ROARunner

    cfg = load(_script("train_parkour").TrainParkourTeacherConfig, cfg_path)
    env_cls, runner_cls = ParkourEnv, ROARunner
  env_cfg = cfg.env
  sim_cfg = dataclasses.replace(env_cfg.sim, backend=backend)
  env_cfg = dataclasses.replace(env_cfg, sim=sim_cfg, num_envs=num_envs or env_cfg.num_envs)
  t0 = time.perf_counter()
  env = env_cls(env_cfg, device=device)
  build_s = time.perf_counter() - t0
  train = dict(cfg.train)
  train["print_progress"] = False
  train["export_formats"] = []
  runner = runner_cls(env, train, log_dir=None, device=str(env.device))
  return env, runner, int(train["num_steps_per_env"]), build_s


def instrument(env, runner, timers: Timers) -> None:
  timers.wrap(env.sim, "step", "physics")
  timers.wrap(env, "_after_physics", "sensors")
  timers.wrap(env, "step", "env_step")
  alg = runner.alg
  timers.wrap(alg, "act", "policy")
  timers.wrap(alg, "process_env_step", "storage")
  timers.wrap(alg, "compute_returns", "returns")
  timers.wrap(alg, "update", "update")


def measure(task: str, backend: str, num_envs: int | None, device: str, iterations: int, warmup: int,
            breakdown: bool) -> dict:
  env, runner, steps, build_s = build(task, backend, num_envs, device)
  n = env.num_envs
  timers = Timers(device)
  instrument(env, runner, timers)
  t0 = time.perf_counter()
  runner.learn(warmup)
  _sync(device)
  warmup_s = time.perf_counter() - t0
  t0 = time.perf_counter()
  runner.learn(iterations)
  _sync(device)
  wall = time.perf_counter() - t0
  res = {
    "task": task, "backend": env.sim.backend, "num_envs": n, "steps_per_iteration": steps,
    "iterations": iterations, "warmup_iterations": warmup, "env_build_s": round(build_s, 2),
    "warmup_s": round(warmup_s, 2), "wall_s": round(wall, 3),
    "env_steps_per_s": round(n * steps * iterations / wall, 1),
    "physics_steps_per_s_in_training": round(n * steps * iterations * env.sim.cfg.physics.decimation / wall, 1),
  }
  if breakdown:
    timers.enabled = True
    t0 = time.perf_counter()
    runner.learn(iterations)
    _sync(device)
    wall2 = time.perf_counter() - t0
    timers.enabled = False
    s = dict(timers.seconds)
    env_step = s.pop("env_step", 0.0)
    parts = {"physics": s.get("physics", 0.0), "sensors": s.get("sensors", 0.0)}
    parts["env_other"] = env_step - parts["physics"] - parts["sensors"]
    for k in ("policy", "storage", "returns", "update"):
      parts[k] = s.get(k, 0.0)
    parts["other"] = wall2 - sum(parts.values())
    res["breakdown"] = {
      "wall_s": round(wall2, 3),
      "seconds_per_iteration": {k: round(v / iterations, 4) for k, v in parts.items()},
      "share": {k: round(v / wall2, 3) for k, v in parts.items()},
    }
  env.sim.close()
  return res


def main(argv=None) -> dict:
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--tasks", nargs="+", choices=list(CONFIGS), default=list(CONFIGS))
  ap.add_argument("--backends", nargs="+", choices=("warp", "mujoco"), default=None,
                  help="default: both on a CPU, warp on a GPU")
  ap.add_argument("--num-envs", type=int, nargs="+", default=[None], help="world counts (default: the config's)")
  ap.add_argument("--device", default="auto")
  ap.add_argument("--iterations", type=int, default=5)
  ap.add_argument("--warmup", type=int, default=1)
  ap.add_argument("--breakdown", action="store_true")
  ap.add_argument("--torch-threads", type=int, default=None)
  ap.add_argument("--out", default=None)
  args = ap.parse_args(argv)
  if args.iterations < 1 or args.warmup < 1:
    ap.error("--iterations and --warmup must be >= 1")
  if any(n is not None and n < 1 for n in args.num_envs):
    ap.error("--num-envs must be >= 1")
  from parkoursafe.sim.simulator import resolve_device

  if args.torch_threads:
    torch.set_num_threads(args.torch_threads)
  device = resolve_device(args.device)
  backends = args.backends or (["warp", "mujoco"] if device == "cpu" else ["warp"])
  out = {"command": " ".join([Path(sys.argv[0]).name, *(argv or sys.argv[1:])]), "device": device,
         "card": torch.cuda.get_device_name(0) if device.startswith("cuda") else platform.processor() or platform.machine(),
         "torch_threads": torch.get_num_threads(), "runs": []}
  for task in args.tasks:
    for backend in backends:
      for n in args.num_envs:
        r = measure(task, backend, n, device, args.iterations, args.warmup, args.breakdown)
        print(json.dumps(r), flush=True)
        out["runs"].append(r)
        if args.out:
          Path(args.out).parent.mkdir(parents=True, exist_ok=True)
          Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
  return out


if __name__ == "__main__":
  main()
