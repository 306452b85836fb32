"""Where an avoid policy's episode cost (Eq. 16) comes from: per track kind, per body group, with the
actor's mean action or with exploration noise.

The question it answers: is the constraint judged on the policy or on its exploration noise? The
650-iteration GPU policy cost 0.03 with its mean action and 1.1-1.5 with its learned std (calves on the
ground, on flat tracks too), which drove lambda from 4 to 23; with the std clamped at 0.3 the exploring
cost fell to 0.08 (assets/policies/avoid/README.md).

  python -m parkoursafe.eval.cost_breakdown --config configs/train_avoid_progress_std03.yaml \\
      --checkpoint runs/avoid/<run>/model_<k>.pt [--noise 0.3] [--worlds 128] [--steps 480] [--seed 12345]

`--noise S`: sample actions with the checkpoint's std clamped at S (`--noise inf`: its std as learned);
without it, the mean action. One episode per world is recorded (the first to end).
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import torch

from parkoursafe.envs.avoid import COST_SOURCES as SOURCES  # contact steps per episode, by where the contact is


@torch.no_grad()
def cost_breakdown(env, act, steps: int) -> dict[str, torch.Tensor]:
  """Steps `env` with `act(obs) -> actions` and returns, for the first episode of each world to end,
  (W,) tensors: success, cost, terminated, kind (terrain kind id) and one contact-step count per SOURCES
  entry. Worlds whose first episode has not ended after `steps` steps are left out."""
  n, dev = env.num_envs, env.device
  counts = torch.zeros(n, len(SOURCES), device=dev)
  out = {k: torch.zeros(n, device=dev) for k in ("success", "cost", "terminated", "kind", *SOURCES)}
  recorded = torch.zeros(n, dtype=torch.bool, device=dev)
  kind_of_terrain = torch.tensor(env.bank.kind_id.tolist(), device=dev).float()
  obs = env.get_observations()
  for _ in range(steps):
    obs, _, dones, extras = env.step(act(obs))
    counts += env.cost_sources.float()
    take = dones & ~recorded
    if bool(take.any()):
      info = extras["episode_end"]
      for k in ("success", "cost", "terminated"):
        out[k] = torch.where(take, info[k].float(), out[k])
      out["kind"] = torch.where(take, kind_of_terrain[info["terrain"]], out["kind"])
      for i, s in enumerate(SOURCES):
        out[s] = torch.where(take, counts[:, i], out[s])
      recorded |= take
      if bool(recorded.all()):
        break
    counts.masked_fill_(dones[:, None], 0.0)
  return {k: v[recorded].cpu() for k, v in out.items()}


def format_table(ep: dict[str, torch.Tensor], kinds: tuple[str, ...], title: str) -> str:
  head = "| tracks | episodes | success | mean cost | " + " | ".join(f"{s} steps" for s in SOURCES) + " | falls |"
  lines = [f"### {title}", "", head, "|" + "---|" * (5 + len(SOURCES))]
  for k, name in [(None, "all"), *enumerate(kinds)]:
    m = torch.ones_like(ep["cost"], dtype=torch.bool) if k is None else ep["kind"] == k
    if not bool(m.any()):
      continue
    mean = lambda key: float(ep[key][m].mean())  # noqa: E731
    lines.append(f"| {name} | {int(m.sum())} | {100 * mean('success'):.1f} % | {mean('cost'):.3g} | "
                 + " | ".join(f"{mean(s):.2f}" for s in SOURCES) + f" | {100 * mean('terminated'):.1f} % |")
  top = sorted(ep["cost"].tolist())[-5:]
  lines += ["", f"Largest episode costs: {', '.join(f'{c:g}' for c in top)}"]
  return "\n".join(lines) + "\n"


def policy_from_checkpoint(runner, noise: float | None):
  """The checkpoint's actor: its mean action (noise None), or Gaussian samples with its std clamped at `noise`."""
  actor = runner.alg.actor
  if noise is None:
    return lambda obs: actor(obs)
  std = actor.distribution.std_param.detach().clamp(max=noise)
  return lambda obs: (lambda mean: mean + std * torch.randn_like(mean))(actor(obs))


def main(argv=None) -> str:
  from parkoursafe.config import from_dict, load_merged_yaml
  from parkoursafe.envs.avoid import AvoidEnv, AvoidEnvConfig
  from parkoursafe.rl import PPOLagrangianRunner

  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--config", required=True, help="avoid training config (its tracks and networks)")
  ap.add_argument("--checkpoint", required=True, help="a model_<k>.pt of scripts/train_avoid.py")
  ap.add_argument("--noise", type=float, default=None, help="std clamp of sampled actions (inf: as learned)")
  ap.add_argument("--worlds", type=int, default=128)
  ap.add_argument("--steps", type=int, default=480)
  ap.add_argument("--seed", type=int, default=12345)
  ap.add_argument("--device", default="cpu")
  args = ap.parse_args(argv)
  data = load_merged_yaml(args.config)  # a train_avoid.py config: only its env and train sections matter here
  env_cfg = from_dict(AvoidEnvConfig, data.get("env", {}), source=args.config)
  env = AvoidEnv(dataclasses.replace(env_cfg, num_envs=args.worlds, seed=args.seed), device=args.device)
  runner = PPOLagrangianRunner(env, dict(data.get("train", {})), log_dir=None, device=str(env.device))
  runner.load(args.checkpoint, load_cfg={"actor": True})
  torch.manual_seed(args.seed)
  ep = cost_breakdown(env, policy_from_checkpoint(runner, args.noise), args.steps)
  how = "mean action" if args.noise is None else f"sampled, std clamped at {args.noise:g}"
  if args.noise is not None and math.isinf(args.noise):
    how = "sampled, std as learned"
  table = format_table(ep, tuple(env.bank.kinds), f"{args.checkpoint}: {how}, seed {args.seed}")
  print(table, flush=True)
  return table


if __name__ == "__main__":
  main()
