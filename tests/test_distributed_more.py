"""Data-parallel training beyond the PPO runners, on CPU: 2 torchrun processes over gloo for the depth student
(`train_parkour.py --phase student`, then a resumed chain) and the selector (`train_selector.py`: split
collection, merged metadata, one cell trained on rank-sharded batches). The ranks must end with identical
parameters although each stepped its own worlds; rank 0 alone writes the run's files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import torch
import yaml

from test_distributed import free_port

ROOT = Path(__file__).resolve().parents[1]
DIST = Path(__file__).parent / "dist"
N = 2  # worlds per rank (student) / in all (selector: split over the ranks)


def torchrun(script: Path, *args, timeout=600) -> subprocess.CompletedProcess:
  env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]),
         "OMP_NUM_THREADS": "1"}
  cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc-per-node", "2", "--master-addr", "127.0.0.1",
         "--master-port", str(free_port()), str(script), *map(str, args)]
  proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
  assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
  return proc


def _small_parkour_env(env: dict) -> None:
  env["num_envs"] = N
  env["terrain"].update(kinds=["flat", "hurdles"], num_levels=2, num_variants=1)
  env["terrain"]["terrain"]["max_boxes"] = 6  # EP's 6 hurdles
  env["task"]["episode_length_s"] = 0.2  # episodes end inside the run: resets happen


def test_student_phase_under_torchrun_keeps_ranks_identical_and_resumes(tmp_path):
  teacher = yaml.safe_load((ROOT / "configs" / "train_parkour_teacher.yaml").read_text())
  _small_parkour_env(teacher["env"])
  tr = teacher["train"]
  tr.update(num_steps_per_env=2, save_interval=1, print_progress=False, export_formats=[])
  tr["actor"].update(hidden_dims=[16], scan_encoder_dims=[8, 8])
  tr["critic"]["hidden_dims"] = [16]
  tr["algorithm"].update(num_learning_epochs=1, num_mini_batches=1)
  tr["algorithm"]["roa_cfg"].update(adaptation_mini_batches=1)
  (tmp_path / "teacher.yaml").write_text(yaml.safe_dump(teacher))
  student = yaml.safe_load((ROOT / "configs" / "train_parkour_student.yaml").read_text())
  _small_parkour_env(student["env"])
  student["env"]["depth"].update(width=32, height=20, crop=[1, 1, 0, 1], out_width=24, out_height=16, update_every=2)
  student["distill"].update(num_steps_per_env=6, gradient_length=3, save_interval=1, print_progress=False)
  student["distill"]["student"].update(depth_height=16, depth_width=24, gru_hidden=8, mlp_dims=[16])
  (tmp_path / "student.yaml").write_text(yaml.safe_dump(student))
  script = ROOT / "scripts" / "train_parkour.py"
  runs = tmp_path / "runs"
  env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "OMP_NUM_THREADS": "1"}
  proc = subprocess.run([sys.executable, str(script), "--phase", "teacher", "--config", str(tmp_path / "teacher.yaml"),
                         "--device", "cpu", "--iterations", "1", "--run-root", str(runs), "--name", "teacher"],
                        env=env, capture_output=True, text=True, timeout=600)
  assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]

  dumps = tmp_path / "dumps"
  dumps.mkdir()
  common = ["--phase", "student", "--config", tmp_path / "student.yaml", "--device", "cpu", "--run-root", runs]
  proc = torchrun(DIST / "student_worker.py", dumps, *common, "--teacher", runs / "teacher", "--name", "ddp",
                  "--iterations", 2)
  run = runs / "ddp"
  r0, r1 = (torch.load(dumps / f"rank{r}_it2.pt", weights_only=True) for r in (0, 1))
  assert not torch.equal(r0["__hidden_sum"], r1["__hidden_sum"]), "the ranks should have stepped different worlds"
  ckpt = torch.load(run / "model_2.pt", weights_only=True)
  for key, value in ckpt["student_state_dict"].items():
    assert torch.equal(r0[key], r1[key]), f"student parameter {key} differs between ranks"
    assert torch.equal(value, r1[key]), f"rank 0's checkpoint differs from rank 1 in {key}"
  last = json.loads((run / "last_run.json").read_text())
  assert last["world_size"] == 2 and last["env_steps"] == 2 * 6 * N * 2  # iterations x steps x worlds x ranks
  assert (run / "exported" / "student.pt").is_file()
  assert '"world_size": 2' in proc.stdout and proc.stdout.count('"phase": "student"') == 1, "rank 0 alone reports"

  # a resumed chain under torchrun: every rank loads model_2.pt and the ranks stay one student
  torchrun(DIST / "student_worker.py", dumps, *common, "--resume", run, "--iterations", 3)
  r0, r1 = (torch.load(dumps / f"rank{r}_it3.pt", weights_only=True) for r in (0, 1))
  ckpt = torch.load(run / "model_3.pt", weights_only=True)
  assert ckpt["iter"] == 3 and json.loads((run / "last_run.json").read_text())["iterations_done"] == 1
  for key, value in ckpt["student_state_dict"].items():
    assert torch.equal(r0[key], r1[key]) and torch.equal(value, r1[key]), f"{key} differs after the resume"
  assert any(not torch.equal(value, r0[key]) for key, value in
             torch.load(run / "model_2.pt", weights_only=True)["student_state_dict"].items()), "the resume trained"


def test_selector_collects_split_and_trains_a_cell_under_torchrun(tmp_path):
  from parkoursafe.config import to_dict
  from parkoursafe.rl.models.depth2ray import Depth2Ray, Depth2RayConfig, save_depth2ray
  from parkoursafe.rl.models.student import STUDENT_CHECKPOINT_FORMAT, STUDENT_CHECKPOINT_VERSION, StudentActor, StudentConfig
  from parkoursafe.selector.collector import load_dataset

  torch.manual_seed(0)
  scfg = StudentConfig(conv_channels=(4, 8, 8), latent_dim=8, gru_hidden=16, mlp_dims=(32,))
  student = tmp_path / "student.pt"
  torch.save({"format": STUDENT_CHECKPOINT_FORMAT, "format_version": STUDENT_CHECKPOINT_VERSION,
              "student_cfg": to_dict(scfg), "student_state_dict": StudentActor(scfg).state_dict()}, student)
  d2r = tmp_path / "depth2ray.pt"
  save_depth2ray(Depth2Ray(Depth2RayConfig(widths=(4, 4, 8, 8))).eval(), d2r)
  cfg = yaml.safe_load((ROOT / "configs" / "train_selector.yaml").read_text())
  c = cfg["collect"]
  c.update(parkour_policy=str(student), depth2ray=str(d2r), steps=80, chunk_steps=32, val_fraction=0.5,
           inputs=["depth_latent", "ray"])
  e = c["env"]
  e["num_envs"] = 2 * N  # N worlds per rank
  e["terrain"].update(num_levels=2, num_variants=2)
  e["terrain"]["terrain"]["max_boxes"] = 2
  e["task"]["episode_length_s"] = 0.5  # 25 steps: several episodes per world
  cfg["samples"]["horizon"] = 5
  cfg["train"].update(epochs=2, batch_size=8, max_samples_per_epoch=0)
  path = tmp_path / "selector_small.yaml"
  path.write_text(yaml.safe_dump(cfg))

  dumps = tmp_path / "dumps"
  dumps.mkdir()
  proc = torchrun(DIST / "selector_worker.py", dumps, "--config", path, "--device", "cpu", "--run-root",
                  tmp_path / "runs", "--name", "ddp", "--collect", "--cell", "model=mlp,n=3,input=ray")
  run = tmp_path / "runs" / "ddp"
  meta = json.loads((run / "dataset" / "metadata.json").read_text())
  assert meta["world_size"] == 2 and meta["counts"]["worlds"] == 2 * N and meta["counts"]["steps"] == 2 * N * 80
  assert {s.split("_")[1] for s in meta["shards"]} == {"r0", "r1"}
  assert [r["env_seed"] for r in meta["ranks"]] == [e["seed"], e["seed"] + 1000]
  assert sum(r["counts"]["episodes"] for r in meta["ranks"]) == meta["counts"]["episodes"]
  data = load_dataset(run / "dataset")
  assert len(data.ep_length) == meta["counts"]["episodes"] and data.ep_length.sum() == 2 * N * 80
  # the pooled normalisation equals the stats of all training frames together
  train = ~data.ep_val[data.frame_ep]
  ray = data.features["ray"][train].astype("float64")
  assert torch.allclose(torch.tensor(meta["normalization"]["ray"]["mean"]), torch.tensor(ray.mean(0)).float(),
                        atol=1e-5)
  assert torch.allclose(torch.tensor(meta["normalization"]["ray"]["std"]),
                        torch.tensor(ray.std(0)).float().clamp_min(1e-6), atol=1e-5)

  result = json.loads((run / "cells" / "mlp_n3_ray" / "result.json").read_text())
  assert result["status"] == "done" and result["epochs"] == 2
  assert (run / "results.md").is_file() and (run / "cells" / "mlp_n3_ray" / "predictor.pt").is_file()
  last_epoch = torch.load(run / "cells" / "mlp_n3_ray" / "checkpoint.pt", weights_only=True)["model"]
  r1 = torch.load(dumps / "rank1.pt", weights_only=True)
  for key, value in last_epoch.items():
    assert torch.equal(value, r1[key]), f"predictor parameter {key} differs between the ranks"
  assert proc.stdout.count("cells done") == 1, "rank 0 alone reports"


def test_depth2ray_phase_under_torchrun_shares_one_model(tmp_path):
  cfg = yaml.safe_load((ROOT / "configs" / "train_depth2ray.yaml").read_text())
  cfg["env"]["num_envs"] = 4
  cfg["env"]["terrain"]["num_variants"] = 4
  cfg["env"]["depth"].update(width=32, height=20, crop=[1, 1, 0, 1], out_width=24, out_height=16, update_every=2)
  cfg["model"].update(depth_height=16, depth_width=24, widths=[4, 8, 8, 16])
  cfg["data"].update(num_samples=48, val_fraction=0.25)  # 24 per rank
  cfg["train"].update(epochs=2, batch_size=8)
  path = tmp_path / "d2r.yaml"
  path.write_text(yaml.safe_dump(cfg))
  dumps = tmp_path / "dumps"
  dumps.mkdir()
  proc = torchrun(DIST / "depth2ray_worker.py", dumps, "--phase", "depth2ray", "--config", path, "--device", "cpu",
                  "--run-root", tmp_path / "runs", "--name", "ddp")
  run = tmp_path / "runs" / "ddp"
  d0, d1 = (torch.load(run / f"dataset_rank{r}of2.pt", weights_only=True) for r in (0, 1))
  assert len(d0["rays"]) == len(d1["rays"]) == 24 and not torch.equal(d0["rays"], d1["rays"]), "one share per rank"
  r0, r1 = (torch.load(dumps / f"rank{r}.pt", weights_only=True) for r in (0, 1))
  saved = torch.load(run / "depth2ray.pt", weights_only=True)["state_dict"]
  for key, value in saved.items():  # parameters and the averaged BatchNorm statistics
    assert torch.equal(r0[key], r1[key]) and torch.equal(value, r1[key]), f"{key} differs between the ranks"
  res = json.loads((run / "depth2ray_eval.json").read_text())
  assert res["world_size"] == 2 and res["train_samples"] == 36 and res["val_samples"] == 12
  assert res["val_ray_error"]["samples"] == 12 and len(res["history"]) == 2
  assert proc.stdout.count('"phase": "depth2ray"') == 1, "rank 0 alone reports"
