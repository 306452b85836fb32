#!/usr/bin/env python
"""Fault injection: what a careless or hostile user does to the CLIs, and what happens (issue 32).

  python tests/fault_injection.py [--out DIR] [--keep]

Runs every case on the CPU through the real scripts (as subprocesses: exit codes and stderr as a user
sees them) on a 4-world avoid config, and writes a table of case -> expected -> outcome to stdout and
DIR/fault_injection.md (default: a temporary folder). Exits 1 if any case did not behave as expected,
so the next audit is one command. Each case pays the scripts' import time (5-25 s): about ten minutes on
2 busy CPU cores.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
ENV = {**os.environ, "OMP_NUM_THREADS": "1"}


def script(name: str, *args, timeout: float = 300) -> subprocess.CompletedProcess:
  return subprocess.run([PY, str(ROOT / "scripts" / name), *map(str, args)], capture_output=True, text=True,
                        cwd=ROOT, env=ENV, timeout=timeout)


def last_line(p: subprocess.CompletedProcess) -> str:
  lines = [ln for ln in (p.stderr or p.stdout).strip().splitlines() if ln.strip()]
  return lines[-1][:200] if lines else ""


def small_config(work: Path, **algorithm) -> Path:
  cfg = yaml.safe_load((ROOT / "configs" / "train_avoid.yaml").read_text())
  cfg["env"]["num_envs"] = 4
  cfg["env"]["terrain"]["num_variants"] = 4
  cfg["train"].update(num_steps_per_env=8, save_interval=1000, print_progress=True)
  for net in ("actor", "critic", "cost_critic"):
    cfg["train"][net]["hidden_dims"] = [32, 32]
  cfg["train"]["algorithm"].update(algorithm)
  path = work / f"avoid_{len(list(work.glob('avoid_*.yaml')))}.yaml"
  path.write_text(yaml.safe_dump(cfg))
  return path


def with_value(base: Path, work: Path, name: str, keys: tuple[str, ...], value) -> Path:
  cfg = yaml.safe_load(base.read_text())
  node = cfg
  for k in keys[:-1]:
    node = node.setdefault(k, {})
  node[keys[-1]] = value
  path = work / name
  path.write_text(yaml.safe_dump(cfg))
  return path


def folder_state(d: Path) -> dict:
  return {p.name: p.read_bytes() for p in sorted(d.iterdir()) if p.is_file()} if d.exists() else {}


# ------------------------------------------------------------------------------------------ cases
def cases(work: Path):
  cfg = small_config(work)
  runs = work / "runs"
  common = ["--device", "cpu", "--run-root", runs]

  def refused(p, *words, rc=1):
    text = p.stderr + p.stdout
    ok = p.returncode == rc and all(w in text for w in words) and "Traceback" not in p.stderr
    return ok, f"exit {p.returncode}: {last_line(p)}"

  yield "config `max_roll: .nan`", "ConfigError naming file and key", lambda: refused(
    script("train_avoid.py", "--config", with_value(cfg, work, "nan.yaml", ("env", "task", "max_roll"), float("nan")),
           *common, "--name", "nan"), "nan.yaml", "'env.task.max_roll'", "not a finite number")
  yield "config `health.max_qvel: .inf`", "ConfigError naming file and key", lambda: refused(
    script("train_avoid.py", "--config", with_value(cfg, work, "inf.yaml", ("env", "sim", "health", "max_qvel"),
                                                      float("inf")), *common, "--name", "inf"),
    "inf.yaml", "'env.sim.health.max_qvel'")
  yield "train typo `learning_rte`", "ConfigError naming file and key", lambda: refused(
    script("train_avoid.py", "--config", with_value(cfg, work, "typo.yaml", ("train", "algorithm", "learning_rte"), 1e-3),
           *common, "--name", "typo"), "typo.yaml", "'train.algorithm.learning_rte'", "unknown key")
  yield "train `num_steps_per_env: 0`", "ConfigError naming file and key", lambda: refused(
    script("train_avoid.py", "--config", with_value(cfg, work, "zero.yaml", ("train", "num_steps_per_env"), 0),
           *common, "--name", "zero"), "zero.yaml", "'train.num_steps_per_env'")
  for flag, value in (("--num-envs", -4), ("--num-envs", 0), ("--iterations", 0), ("--iterations", -5),
                      ("--max-minutes", "nan")):
    yield f"`{flag} {value}`", "usage error (exit 2), no run folder", lambda flag=flag, value=value: (
      lambda p: (p.returncode == 2 and flag in p.stderr and not (runs / "cli").exists(),
                 f"exit {p.returncode}: {last_line(p)}"))(
      script("train_avoid.py", "--config", cfg, *common, "--name", "cli", flag, value))

  def absurd():
    t0 = time.monotonic()
    p = script("train_avoid.py", "--config", cfg, *common, "--name", "huge", "--num-envs", 10**9)
    ok, what = refused(p, "worlds need at least")
    t1 = time.monotonic()
    script("train_avoid.py", "--config", cfg, *common, "--name", "huge", "--num-envs", -1)  # the imports alone
    extra = (t1 - t0) - (time.monotonic() - t1)
    return ok and not (runs / "huge").exists() and extra < 10, f"{what} ({extra:+.1f} s beyond a usage error)"

  yield "`--num-envs 1000000000`", "refused at once by the memory estimate", absurd
  yield "evaluate `--episodes 0`", "usage error (exit 2)", lambda: (
    lambda p: (p.returncode == 2 and "--episodes" in p.stderr, f"exit {p.returncode}: {last_line(p)}"))(
    script("evaluate.py", "--device", "cpu", "--episodes", 0))

  def unwritable_out():
    blocker = work / "a_file"
    blocker.write_text("")
    return refused(script("evaluate.py", "--device", "cpu", "--episodes", 1, "--out", blocker / "out", "--no-videos"),
                   "is not writable")

  yield "evaluate `--out` under a file", "refused before any rollout", unwritable_out
  yield "`--init-from` a missing export", "FileNotFoundError, no run folder", lambda: (
    lambda p: (refused(p)[0] and not (runs / "init").exists(), f"exit {p.returncode}: {last_line(p)}"))(
    script("train_avoid.py", "--config", cfg, *common, "--name", "init", "--init-from", work / "nope"))
  yield "`--teacher` a missing path", "'not found', no run folder", lambda: refused(
    script("train_parkour.py", "--phase", "student", *common, "--name", "stud", "--teacher", work / "nope"), "not found")

  # a real run for the stateful cases
  def first_run():
    p = script("train_avoid.py", "--config", cfg, *common, "--name", "x", "--iterations", 2)
    x = runs / "x"
    made = [n for n in ("model_2.pt", "exported/policy.pt", "phase.txt", "config.yaml") if (x / n).is_file()]
    return p.returncode == 0 and len(made) == 4, f"exit {p.returncode}: wrote {', '.join(made)}"

  yield "train 2 iterations", "checkpoint, export, phase.txt", first_run

  def restart_other_config():
    x = runs / "x"
    for c in x.glob("model_*.pt"):
      c.rename(work / c.name)  # as if it had died before its first checkpoint
    before = folder_state(x)
    other = small_config(work, learning_rate=1e-4)
    p = script("train_avoid.py", "--config", other, *common, "--name", "x", "--iterations", 2)
    ok, what = refused(p, "train.algorithm.learning_rate: run 0.001, now 0.0001")
    untouched = folder_state(x) == before
    for c in work.glob("model_*.pt"):
      c.rename(x / c.name)
    return ok and untouched, what + ("" if untouched else " (the folder changed)")

  yield "restart `--name X` with another config", "refused naming the keys, folder untouched", restart_other_config

  def resume_swapped_config():
    x = runs / "x"
    text = (x / "config.yaml").read_text()
    (x / "config.yaml").write_text(small_config(work, learning_rate=1e-4).read_text())
    p = script("train_avoid.py", "--device", "cpu", "--resume", x, "--iterations", 3)
    (x / "config.yaml").write_text(text)
    return refused(p, "as checkpoint", "model_2.pt records it", "train.algorithm.learning_rate")

  yield "`--resume` with config.yaml swapped", "refused by the checkpoint's own config", resume_swapped_config

  def other_phase():
    x = runs / "x"
    before = folder_state(x)
    p = script("train_parkour.py", "--phase", "teacher", "--device", "cpu", "--resume", x)
    ok, what = refused(p, "holds a run of phase 'avoid', this run is phase 'teacher'")
    return ok and folder_state(x) == before, what

  yield "`--resume` an avoid run as a teacher", "refused, folder untouched", other_phase

  def corrupt(kind):
    d = runs / f"bad_{kind}"
    d.mkdir(parents=True, exist_ok=True)
    good = (runs / "x" / "model_2.pt").read_bytes()
    (d / "model_2.pt").write_bytes(good[: len(good) // 2] if kind == "truncated" else os.urandom(4096))
    (d / "config.yaml").write_text(cfg.read_text())
    return refused(script("train_avoid.py", "--device", "cpu", "--resume", d, "--iterations", 3), str(d / "model_2.pt"))

  yield "truncated checkpoint", "CheckpointError naming the file", lambda: corrupt("truncated")
  yield "random-bytes checkpoint", "CheckpointError naming the file", lambda: corrupt("random")

  def sigterm():
    proc = subprocess.Popen([PY, str(ROOT / "scripts" / "train_avoid.py"), "--config", str(cfg), *map(str, common),
                             "--name", "killed", "--iterations", "400"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, cwd=ROOT, env=ENV)
    for line in proc.stdout:
      if line.startswith("[2/"):
        break
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=300)
    d = runs / "killed"
    ckpts = sorted(d.glob("model_*.pt"))
    if proc.returncode != 128 + signal.SIGTERM or len(ckpts) != 1 or not (d / "exported" / "policy.pt").is_file():
      return False, f"exit {proc.returncode}, checkpoints {[c.name for c in ckpts]}"
    k = int(ckpts[0].stem.split("_")[1])
    p1 = script("train_avoid.py", "--device", "cpu", "--resume", d, "--iterations", k + 1)
    p2 = script("train_avoid.py", "--config", cfg, *common, "--name", "straight", "--iterations", k + 1)
    import torch

    a = torch.load(d / f"model_{k + 1}.pt", weights_only=True)["actor_state_dict"]
    b = torch.load(runs / "straight" / f"model_{k + 1}.pt", weights_only=True)["actor_state_dict"]
    same = p1.returncode == p2.returncode == 0 and all(torch.equal(a[n], b[n]) for n in a)
    return same, f"exit 143 after iteration {k}: model_{k}.pt + export; resume to {k + 1} " + (
      "bit-exact with a straight run" if same else "DIFFERS from a straight run")

  yield "SIGTERM mid-run", "checkpoint + export, exit 143, exact resume", sigterm

  def wrong_size_policy():
    import torch
    from tensordict import TensorDict

    from parkoursafe.rl.models.policies import AvoidPolicy

    policy = AvoidPolicy(ROOT / "assets" / "policies" / "avoid" / "policy.pt")
    try:
      policy.check_fits(TensorDict({"avoid": torch.zeros(2, 7)}, batch_size=[2]), 12)
    except ValueError as e:
      return "policy.pt" in str(e), str(e)[:200]
    return False, "accepted"

  yield "avoid policy on a 7-value observation", "refused at load naming the file", wrong_size_policy


def main(argv=None) -> int:
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--out", default=None, help="folder for fault_injection.md (default: the temporary work folder)")
  ap.add_argument("--keep", action="store_true", help="keep the temporary work folder")
  ap.add_argument("--only", default=None, help="run the cases whose name contains one of these comma-separated "
                  "words (a resume case needs 'train 2 iterations' too)")
  args = ap.parse_args(argv)
  work = Path(tempfile.mkdtemp(prefix="fault_injection_"))
  rows, failed = [], 0
  for case, expected, run in cases(work):
    if args.only and not any(w in case for w in args.only.split(",")):
      continue
    t0 = time.monotonic()
    try:
      ok, outcome = run()
    except Exception as e:  # noqa: BLE001 -- a case that crashes the harness is a failed case
      ok, outcome = False, f"harness error {type(e).__name__}: {e}"
    failed += not ok
    rows.append((case, expected, outcome.replace("|", "\\|"), "ok" if ok else "**FAILED**", time.monotonic() - t0))
    print(f"[{'ok' if ok else 'FAILED'}] {case}: {outcome}", flush=True)
  table = ["# Fault injection (tests/fault_injection.py)", "",
           "| case | expected | outcome | verdict | s |", "|---|---|---|---|---|"]
  table += [f"| {c} | {e} | {o} | {v} | {s:.1f} |" for c, e, o, v, s in rows]
  table += ["", f"{len(rows) - failed}/{len(rows)} cases as expected"]
  out = Path(args.out) if args.out else work
  out.mkdir(parents=True, exist_ok=True)
  (out / "fault_injection.md").write_text("\n".join(table) + "\n")
  (out / "fault_injection.json").write_text(json.dumps([dict(zip(("case", "expected", "outcome", "verdict", "s"), r))
                                                         for r in rows], indent=1))
  print("\n".join(table))
  print(f"wrote {out / 'fault_injection.md'}")
  if not args.keep and args.out:
    import shutil

    shutil.rmtree(work, ignore_errors=True)
  return 1 if failed else 0


if __name__ == "__main__":
  sys.exit(main())
