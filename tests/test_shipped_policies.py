"""The checkpoints the README's main job (scripts/evaluate.py with no arguments: configs/eval/default.yaml,
the best system) and the paper's deployable system (configs/eval/paper_deployable.yaml) use: every path
exists and loads through the same loader the evaluation uses, with the input and output sizes the
environments give and expect."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from parkoursafe.eval.report import read_record
from parkoursafe.rl.models.depth2ray import load_depth2ray
from parkoursafe.rl.models.student import ParkourPolicy
from parkoursafe.selector.train import load_predictor, predictor_weights

ROOT = Path(__file__).resolve().parents[1]


def _checkpoints(name: str) -> dict:
  from parkoursafe.config import to_dict
  from parkoursafe.eval.config import load_eval_config

  return to_dict(load_eval_config(ROOT / "configs" / "eval" / name).checkpoints)


CKPT = _checkpoints("paper_deployable.yaml")
BEST = _checkpoints("default.yaml")
# The student's own selectors in assets/policies/selector/ were collected and their thetas closed with the previous
# depth student (iteration 552); results/archive/deployable_student_it552/ holds its tables and says how to restore
# it (and the paper's-rule grid made with it, kept in git only) from git. The shipped
# student (assets/policies/parkour_student/) is its successor, distilled on the avoid-first hand-over.
PREVIOUS_STUDENT_SHA256 = "3ee71bdab775fe96e73d15b7cf2d629d7f6a0fa35bff768a4130c1e371036254"


def test_the_previous_student_is_named_wherever_its_records_are_kept():
  """The constant above is the student the archive names, not the shipped one, and each model card of the
  stack it built says so."""
  from parkoursafe.rl.checkpoint import file_sha256

  assert file_sha256(ROOT / CKPT["parkour"]) != PREVIOUS_STUDENT_SHA256
  short = PREVIOUS_STUDENT_SHA256[:12]
  for readme in ("results/archive/deployable_student_it552/README.md", "assets/policies/selector/README.md"):
    assert short in (ROOT / readme).read_text(), f"{readme} does not name the student its records were made with"


def test_main_job_runs_the_best_system_and_says_which_inputs_are_privileged():
  """The default config: the clip-4.8 teacher, its 200-step LSTM ray selector on the theta of its own
  Depth2Ray sweep, the avoid policy on Depth2Ray's rays, the 1.2 m/s gate; its label names the privileged
  parts, and the fully deployable config is the same but for the student in the teacher's place, with the
  same selector switching on Depth2Ray's rays instead of the ray fan."""
  from parkoursafe.eval.config import load_eval_config

  best = load_eval_config(ROOT / "configs" / "eval" / "default.yaml")
  d2r = load_eval_config(ROOT / "configs" / "eval" / "teacher_clip48_selector_h200_d2r.yaml")
  assert best.checkpoints == d2r.checkpoints and best.avoid_rays == d2r.avoid_rays == "depth2ray"
  grid = load_eval_config(ROOT / "configs" / "eval" / "teacher_clip48_grid_h200.yaml").checkpoints.selector_grid
  assert best.checkpoints.selector_grid == grid  # Table II: that selector's grid
  assert best.selector_theta == d2r.selector_theta and best.handover_max_speed == d2r.handover_max_speed == 1.2
  assert best.env == d2r.env and "privileged" in best.label
  teacher = ParkourPolicy.load(ROOT / BEST["parkour"])
  assert not teacher.is_student and teacher.clip_actions == 4.8
  _, theta, rec = load_predictor(ROOT / BEST["selector"])
  assert (rec["model"], rec["history"], rec["input"]) == ("lstm", 50, "ray")
  paper = load_eval_config(ROOT / "configs" / "eval" / "paper_deployable.yaml")
  assert paper.avoid_rays == paper.selector_rays == "depth2ray" and paper.handover_max_speed == 1.2
  assert paper.checkpoints.selector == best.checkpoints.selector and paper.selector_theta == best.selector_theta
  assert best.selector_rays == "privileged"  # the main job's selector reads the ray fan: privileged
  assert ParkourPolicy.load(ROOT / CKPT["parkour"]).is_student and "deployable" in paper.label
  assert paper.env == best.env and paper.checkpoints.avoid == best.checkpoints.avoid


def test_shipped_avoid_policy_maps_the_57d_observation_to_12_actions():
  policy = torch.jit.load(str(ROOT / CKPT["avoid"]), map_location="cpu")
  out = policy(torch.zeros(3, 57))
  assert out.shape == (3, 12) and torch.isfinite(out).all()


def test_shipped_student_depth2ray_and_selector_load():
  student = ParkourPolicy.load(ROOT / CKPT["parkour"])
  assert student is not None
  d2r = load_depth2ray(ROOT / CKPT["depth2ray"])
  rays = d2r(torch.zeros(2, d2r.cfg.depth_height, d2r.cfg.depth_width))
  assert rays.shape == (2, d2r.cfg.num_rays) and torch.isfinite(rays).all()
  assert not d2r.training  # the loader hands out the eval-mode (clamped) net
  # the evaluation's camera delivers frames in the range the shipped net was trained on (its 6 m far view)
  from parkoursafe.eval.config import load_eval_config
  from parkoursafe.rl.models.depth2ray import camera_view

  assert camera_view(d2r.cfg, load_eval_config(ROOT / "configs" / "eval" / "paper_deployable.yaml").env.depth) == "depth_far"
  model, theta, rec = load_predictor(ROOT / CKPT["selector"])
  # a ray-fan predictor, fed Depth2Ray's rays (selector_rays): the two fans must have the same rays
  assert rec["input"] == "ray" and rec["feature_dim"] == d2r.cfg.num_rays and theta == theta
  assert not model.training
  own = ROOT / "assets" / "policies" / "selector" / "lstm_n50_depth_latent"
  model, theta, rec = load_predictor(own / "predictor.pt")
  # the directory name is the cell (model_n<history>_<input>) the evaluation reports it as
  assert own.name == f"{rec['model']}_n{rec['history']}_{rec['input']}"
  assert rec["feature_dim"] == student.actor.cfg.latent_dim == 32 and theta == theta  # the student's latent


def test_shipped_teacher_clips_as_it_trained():
  # the clip-4.8 teacher trained under Extreme Parkour's clip, and so did the student distilled from it
  # (assets/policies/*/README.md); the teacher takes it from its config.yaml, the student from its checkpoint
  obs = {"proprio": torch.zeros(2, 53), "scan": torch.zeros(2, 132), "priv": torch.zeros(2, 29),
         "history": torch.zeros(2, 530)}
  teacher = ParkourPolicy.load(ROOT / BEST["parkour"])
  assert teacher.clip_actions == 4.8 and not teacher.is_student
  out = teacher.act(obs)
  assert out.shape == (2, 12) and torch.isfinite(out).all() and out.abs().max() <= 4.8
  student = ParkourPolicy.load(ROOT / CKPT["parkour"])
  assert student.is_student and student.clip_actions == 4.8 and student.actor.cfg.yaw_source == "goal_corrected"


def test_selector_labels_count_a_stall_as_the_evaluation_does():
  """The selectors' collection env fails a prolonged stall the way the evaluation env does, so the reward
  they predict means what the tables count."""
  from parkoursafe.config import load
  from parkoursafe.eval.config import load_eval_config
  from parkoursafe.selector.config import TrainSelectorConfig

  ev = load_eval_config(ROOT / "configs" / "eval" / "default.yaml")
  for path in (ROOT / "configs" / "train_selector.yaml", ROOT / "configs" / "train_selector_teacher_clip48_ray.yaml"):
    task = load(TrainSelectorConfig, path).collect.env.task
    assert (task.stall_terminate_s, task.stall_speed) == (ev.env.task.stall_terminate_s, ev.env.task.stall_speed) != (0, 0)
  # the depth student's collection fails a stall sooner, on purpose (configs/train_selector_student.yaml):
  # the student stops in front of a box it cannot climb, and that failure must land inside the reward horizon
  task = load(TrainSelectorConfig, ROOT / "configs" / "train_selector_student.yaml").collect.env.task
  assert 0 < task.stall_terminate_s < ev.env.task.stall_terminate_s and task.stall_speed == ev.env.task.stall_speed


@pytest.mark.parametrize("gated_name, train_name", [
    ("teacher_clip48_selector_h200_gated.yaml", "train_selector_teacher_clip48_ray_h200.yaml")])
def test_clip48_teacher_selector_cell_was_chosen_with_its_own_teacher(gated_name, train_name):
  """The "ours" cell of each clip-4.8 teacher's selector config: its theta is the best row of its own
  closed-loop sweep, run with that config's teacher (the one trained under EP's action clip) and gate, and
  it was trained on its training config's reward horizon (cells trained before results recorded it: 100)."""
  from parkoursafe.config import load
  from parkoursafe.eval.config import load_eval_config
  from parkoursafe.selector.config import TrainSelectorConfig

  gated = load_eval_config(ROOT / "configs" / "eval" / gated_name)
  assert gated.checkpoints.parkour.endswith("parkour_teacher_clip48_cpu/policy.pt") and gated.handover_max_speed == 1.2
  _, theta, rec = load_predictor(ROOT / gated.checkpoints.selector)
  assert (rec["model"], rec["history"], rec["input"]) == ("lstm", 50, "ray")
  loop = rec["metrics"]["closed_loop"]
  assert theta == loop["theta"] == max(loop["rows"], key=lambda r: r["successes"])["theta"]
  train = load(TrainSelectorConfig, ROOT / "configs" / train_name)
  assert train.collect.parkour_policy == gated.checkpoints.parkour
  assert loop["eval_config"] == train.closed_loop.eval_config and loop["suite"] == "mixed_val"
  assert rec["metrics"].get("samples", {"horizon": 100})["horizon"] == train.samples.horizon


def test_clip48_teacher_selector_grid_cells_match_their_names_and_target():
  """Table II for the clip-4.8 teacher (configs/eval/teacher_clip48_grid_h200.yaml): every shipped cell is
  the predictor its folder names, trained on the 200-step target, with the best theta of its own closed
  loop; its LSTM n=50 cell is Table I's "ours"."""
  from parkoursafe.eval.config import load_eval_config
  from parkoursafe.eval.closed_loop import best_row

  cfg = load_eval_config(ROOT / "configs" / "eval" / "teacher_clip48_grid_h200.yaml")
  cells = {f"{m}_n{n}_ray": (m, n) for m in ("mlp", "lstm") for n in (50, 20, 10)}
  for name, (model, n) in cells.items():
    path = ROOT / cfg.checkpoints.selector_grid.format(model=model, n=n, input="ray") / "predictor.pt"
    assert path.is_file(), name
    _, theta, rec = load_predictor(path)
    assert (rec["model"], rec["history"], rec["input"]) == (model, n, "ray"), name
    assert rec["metrics"]["samples"]["horizon"] == 200, name
    loop = rec["metrics"]["closed_loop"]
    assert theta == loop["theta"] == best_row(loop["rows"])["theta"], name
    assert loop["suite"] == "mixed_val" and loop["handover_max_speed"] == 1.2, name
  ours = predictor_weights(ROOT / cfg.checkpoints.selector)  # a theta-only cell: its source's file
  assert ours.read_bytes() == (ROOT / cfg.checkpoints.selector_grid.format(model="lstm", n=50, input="ray") /
                               "predictor.pt").read_bytes()


@pytest.mark.parametrize("config_name, sweep_name", [
    ("teacher_clip48_selector_h200_theta011.yaml", "theta_sweep_mixed_val192.json"),
    ("teacher_clip48_selector_h200_d2r.yaml", "theta_sweep_mixed_val192_depth2ray.json")])
def test_validation_theta_configs_act_on_the_best_row_of_their_sweep(config_name, sweep_name):
  """The gated h200 config with "ours" on the theta that won its committed closed-loop sweep over all 192
  mixed_val tracks, run with that very predictor file, teacher, gate and avoid rays (validation tracks only:
  not a suite of the tables)."""
  import json

  from parkoursafe.eval.config import load_eval_config
  from parkoursafe.rl.checkpoint import file_sha256
  from parkoursafe.eval.closed_loop import best_row

  cfg = load_eval_config(ROOT / "configs" / "eval" / config_name)
  base = load_eval_config(ROOT / "configs" / "eval" / "teacher_clip48_selector_h200_gated.yaml")
  sweep = json.loads((ROOT / "assets" / "policies" / "selector_teacher_clip48" /
                      sweep_name).read_text())
  assert cfg.selector_theta == sweep["theta"] == best_row(sweep["rows"])["theta"]
  assert len(sweep["rows"]) >= 5 and all(r["episodes"] == 192 for r in sweep["rows"])
  assert sweep["suite"] == "mixed_val" and sweep["distinct_tracks"] == 192
  assert cfg.checkpoints == base.checkpoints and cfg.handover_max_speed == base.handover_max_speed == 1.2
  assert sweep["avoid_rays"] == cfg.avoid_rays
  if cfg.avoid_rays == "depth2ray":
    assert sweep["checkpoints"]["depth2ray"]["sha256"] == file_sha256(ROOT / cfg.checkpoints.depth2ray)
  used = sweep["checkpoints"]
  assert used["selector"]["sha256"]["predictor.pt"] == file_sha256(predictor_weights(ROOT / cfg.checkpoints.selector))
  assert used["parkour"]["sha256"] == file_sha256(ROOT / cfg.checkpoints.parkour)
  assert used["avoid"]["sha256"] == file_sha256(ROOT / cfg.checkpoints.avoid)


@pytest.mark.parametrize("name, kind, dim, horizon, config", [
    ("lstm_n50_depth_latent", "depth_latent", 32, 200, "train_selector_student.yaml"),
    ("lstm_n50_ray_h400", "ray", 11, 400, "train_selector_student_ray_h400.yaml")])
def test_the_students_own_selectors_were_collected_and_closed_with_the_previous_student(name, kind, dim, horizon, config):
  """assets/policies/selector/: the LSTM n = 50 predictors on the depth student's 32-D latent (200-step target)
  and on the ray fan (400-step target, its own config), trained on data the previous student collected, each
  with the best theta of its own closed loop (mixed_val, the 1.2 m/s gate), which ran that same student."""
  import json

  from parkoursafe.config import load
  from parkoursafe.eval.closed_loop import best_row
  from parkoursafe.selector.config import TrainSelectorConfig

  folder = ROOT / "assets" / "policies" / "selector" / name
  _, theta, rec = load_predictor(folder / "predictor.pt")
  assert (rec["model"], rec["history"], rec["input"], rec["feature_dim"]) == ("lstm", 50, kind, dim)
  train = load(TrainSelectorConfig, ROOT / "configs" / config)
  assert rec["metrics"]["samples"]["horizon"] == horizon == train.samples.horizon
  assert train.cell == f"model=lstm,n=50,input={kind}" and train.collect.parkour_policy == CKPT["parkour"]
  loop = rec["metrics"]["closed_loop"]
  assert theta == loop["theta"] == best_row(loop["rows"])["theta"]
  assert loop["suite"] == "mixed_val" and loop["handover_max_speed"] == 1.2
  meta = json.loads((folder / "dataset_metadata.json").read_text())
  sha = PREVIOUS_STUDENT_SHA256
  assert meta["policies"]["parkour_policy"]["sha256"] == sha, "collected with the previous student"
  assert loop["checkpoints"]["parkour"]["sha256"] == sha, "its closed loop ran the previous student"


def test_avoid_first_selector_was_collected_by_the_avoid_policy_and_closed_in_its_own_system():
  """assets/policies/selector_avoid_first (paper_deployable_avoid_first.yaml): a predictor of the avoid policy's
  survival, trained on data the shipped avoid policy drove while the shipped student acted beside it, with the
  best theta of a closed loop run in the avoid-first system itself (no gate) on mixed_val; the runtime reads
  its record as the avoid-first rule."""
  import json

  from parkoursafe.config import load
  from parkoursafe.eval.closed_loop import best_row
  from parkoursafe.eval.config import load_eval_config
  from parkoursafe.rl.checkpoint import file_sha256
  from parkoursafe.selector.config import TrainSelectorConfig
  from parkoursafe.selector.runtime import predictor_driver

  cfg = load_eval_config(ROOT / "configs" / "eval" / "paper_deployable_avoid_first.yaml")
  assert cfg.handover_max_speed is None and cfg.selector_theta is None
  folder = ROOT / cfg.checkpoints.selector
  _, theta, rec = load_predictor(folder)  # a theta-only cell: checks its source's sha256
  assert predictor_driver(rec) == "avoid" and rec["input"] == "depth_latent"
  train = load(TrainSelectorConfig, ROOT / "configs" / "train_selector_avoid_first.yaml")
  assert train.collect.driver == "avoid" and train.samples.target == "survival"
  assert rec["metrics"]["samples"] == {"horizon": train.samples.horizon, "failure_reward": 0.0, "pad_start": True,
                                       "target": "survival", "low_box_distance": train.samples.low_box_distance}
  loop = rec["metrics"]["closed_loop"]
  assert theta == loop["theta"] == best_row(loop["rows"])["theta"]
  assert loop["suite"] == "mixed_val" and loop["handover_max_speed"] is None
  # the loop ran this system: the same parkour, avoid and Depth2Ray files (by sha256; the loop's config named
  # the student by the path it was trained to), the avoid policy on Depth2Ray's rays, no gate
  used = loop["checkpoints"]
  for key in ("parkour", "avoid", "depth2ray"):
    assert used[key]["sha256"] == file_sha256(ROOT / getattr(cfg.checkpoints, key)), key
  assert used["avoid"]["rays"].startswith("depth2ray") and used["selector"]["driver"] == "avoid"
  meta = json.loads((folder.parent / "dataset_metadata.json").read_text())
  assert meta["config"]["driver"] == "avoid"
  assert meta["policies"]["parkour_policy"]["sha256"] == file_sha256(ROOT / cfg.checkpoints.parkour)
  assert meta["policies"]["avoid_policy"]["sha256"] == file_sha256(ROOT / cfg.checkpoints.avoid)
  assert loop["checkpoints"]["parkour"]["sha256"] == file_sha256(ROOT / cfg.checkpoints.parkour)


def test_avoid_first_grid_is_shipped_and_its_table_ii_evaluated_the_shipped_files():
  """Every cell of the avoid-first system's Table II grid (selector_grid of paper_deployable_avoid_first.yaml) is
  shipped: six depth-latent cells, each closed in this system with the shipped student and reading its latent,
  the shipped selector's cell at float32 and the others at half precision, as grid_cells.json records; and
  results/table2_deployable_avoid_first/ evaluated these very files on both suites."""
  import json

  from parkoursafe.eval.closed_loop import best_row
  from parkoursafe.eval.config import load_eval_config
  from parkoursafe.rl.checkpoint import file_sha256
  from parkoursafe.selector.runtime import latent_student_sha256, predictor_driver

  cfg = load_eval_config(ROOT / "configs" / "eval" / "paper_deployable_avoid_first.yaml")
  student = file_sha256(ROOT / cfg.checkpoints.parkour)
  pattern = cfg.checkpoints.selector_grid
  names = [f"{m}_n{n}_depth_latent" for m in ("mlp", "lstm") for n in (50, 20, 10)]
  folders = {name: ROOT / pattern.format(model=name.split("_")[0], n=int(name.split("_")[1][1:]), input="depth_latent")
             for name in names}
  assert folders["lstm_n10_depth_latent"] == ROOT / cfg.checkpoints.selector, "the shipped cell is the grid's"
  manifest = json.loads((folders["lstm_n10_depth_latent"].parent / "grid_cells.json").read_text())["cells"]
  assert sorted(manifest) == sorted(names)
  for name, folder in folders.items():
    _, theta, rec = load_predictor(folder)
    assert f"{rec['model']}_n{rec['history']}_{rec['input']}" == name
    assert manifest[name]["sha256"] == file_sha256(folder / "predictor.pt") and manifest[name]["theta"] == theta
    dtype = "float32" if name == "lstm_n10_depth_latent" else "float16"
    assert manifest[name]["stored_dtype"] == rec.get("stored_dtype", "float32") == dtype, name
    loop = rec["metrics"]["closed_loop"]
    assert theta == loop["theta"] == best_row(loop["rows"])["theta"], name
    assert loop["checkpoints"]["parkour"]["sha256"] == student == latent_student_sha256(rec), name
    assert predictor_driver(rec) == "avoid", name
  table = ROOT / "results" / "table2_deployable_avoid_first"
  for suite in ("paper_tracks", "mixed"):
    rec = read_record(table / suite / "evaluation.json.gz")["suites"][suite]
    assert rec["checkpoints"]["parkour"]["sha256"] == student, suite
    for name, folder in folders.items():
      used = rec["checkpoints"][f"selector/{name}"]
      assert used["sha256"] == {"predictor.pt": file_sha256(folder / "predictor.pt")}, (suite, name)
      assert used["theta"] == load_predictor(folder)[1], (suite, name)
      assert rec["methods"][f"selector/{name}"]["summary"]["episodes"] == 64, (suite, name)


def test_shipped_student_card_is_its_record_and_it_was_distilled_on_the_hand_over():
  """assets/policies/parkour_student/: eval_by_level.md is the comparison of its eval.json (both policies on the
  same worlds, at least 1000 of them), the model card's counts are that comparison's, and the deployable file is
  the record's checkpoint at half precision, distilled with the lead-in of the shipped avoid policy by the
  config.yaml beside it."""
  import dataclasses
  import json

  from parkoursafe.eval.student_compare import comparison_markdown, kind_rows, level_rows
  from parkoursafe.rl.checkpoint import file_sha256
  from parkoursafe.rl.models.student import load_student_checkpoint

  folder = ROOT / "assets" / "policies" / "parkour_student"
  res = read_record(folder / "eval.json.gz")
  assert res["student"]["episodes"] == res["teacher"]["episodes"] >= 1000
  assert (folder / "eval_by_level.md").read_text() == comparison_markdown(res)
  levels, kinds = level_rows(res), kind_rows(res)
  met = sum(r["meets"] for r in levels)
  card = (folder / "README.md").read_text()
  assert f"**{met} of {len(levels)}**" in card and all(k["meets"] for k in kinds)
  assert res["student_checkpoint_sha256"] == file_sha256(folder / "student.pt"), "eval.json is not this file's"
  data = load_student_checkpoint(folder / "student.pt", map_location="cpu")
  assert data["stored_dtype"] == "float16" and data["iter"] == int(res["student_checkpoint"].split("_")[-1][:-3])
  lead_in = data["distill_cfg"]["lead_in"]
  assert lead_in["fraction"] > 0 and lead_in["kinds"] == ["obstacle_track"]
  assert data["teacher"]["sha256"] == res["teacher_checkpoint"]["sha256"] == file_sha256(
    ROOT / "assets" / "policies" / "parkour_teacher_clip48_cpu" / "policy.pt")
  # config.yaml is the run's: its distill block is the file's, and it drew every kind and level alike (the card's
  # reason for the lowest steps)
  from parkoursafe.cli.train_parkour import TrainParkourStudentConfig
  from parkoursafe.config import load

  cfg = load(TrainParkourStudentConfig, folder / "config.yaml")
  assert json.loads(json.dumps(dataclasses.asdict(cfg.distill))) == json.loads(json.dumps(data["distill_cfg"]))
  assert not cfg.env.curriculum.enabled and "every level alike" in card.lower()


def test_student_card_noise_floor_is_the_teachers_own_evaluations_against_each_other():
  """The model card's table of how many cells the teacher meets against its own other evaluations of the same
  8192 worlds is teacher_self_agreement over the five records it names."""
  import collections
  import json

  from parkoursafe.eval.student_compare import teacher_self_agreement

  files = ["assets/policies/parkour_student/eval.json.gz",
           "results/archive/student_uniform_continued/leg1_it90/eval.json.gz",
           "results/archive/student_uniform_continued/leg2_it210/eval.json.gz",
           "results/archive/student_handover146/eval_8192_h100/eval.json.gz",
           "results/archive/student_handover146/continued_260/eval.json.gz"]
  records = [read_record(ROOT / f) for f in files]
  assert all(r["teacher"]["episodes"] == 8192 for r in records)
  rows = teacher_self_agreement(records)
  counts = sorted(collections.Counter(r["meets"] for r in rows).items(), reverse=True)
  card = (ROOT / "assets" / "policies" / "parkour_student" / "README.md").read_text()
  assert ("| cells the teacher meets against its own other evaluation | "
          + " | ".join(str(c) for c, _ in counts) + " |") in card
  assert f"| ordered pairs of evaluations (of {len(rows)}) | " + " | ".join(str(n) for _, n in counts) + " |" in card
  assert f"{sum(r['meets'] for r in rows) / len(rows):.2f} of the 30 cells" in card


def test_student_card_evaluation_recipe_runs_on_the_shipped_files(tmp_path):
  """The model card's evaluation recipe: a folder of the card's config.yaml, phase.txt and student.pt as the
  checkpoint its eval.json names, evaluated beside the teacher (2 episodes here) into a record of this file."""
  import json
  import shutil

  from parkoursafe.cli.train_parkour import main
  from parkoursafe.rl.checkpoint import file_sha256

  folder = ROOT / "assets" / "policies" / "parkour_student"
  card = (folder / "README.md").read_text()
  record = read_record(folder / "eval.json.gz")
  name = Path(record["student_checkpoint"]).name
  assert f"cp assets/policies/parkour_student/student.pt runs/eval/student/{name}" in card
  run = tmp_path / "student"
  run.mkdir()
  (run / "phase.txt").write_text("student\n")
  shutil.copy(folder / "config.yaml", run / "config.yaml")
  shutil.copy(folder / "student.pt", run / name)
  res = main(["--phase", "student", "--resume", str(run), "--eval-only", "--eval-episodes", "2", "--device", "cpu"])
  assert res["student"]["episodes"] == res["teacher"]["episodes"] == 2
  assert res["student_checkpoint_sha256"] == file_sha256(folder / "student.pt")
  assert res["teacher_checkpoint"]["sha256"] == record["teacher_checkpoint"]["sha256"]


def test_student_card_pooled_count_is_its_three_evaluations_pooled():
  """eval_by_level_pooled.md is pooled_comparison of the card's three evaluations of this very file on three
  seeds' worlds, and the card states its count."""
  import json

  from parkoursafe.eval.student_compare import comparison_markdown, level_rows, pooled_comparison
  from parkoursafe.rl.checkpoint import file_sha256

  folder = ROOT / "assets" / "policies" / "parkour_student"
  records = [read_record(folder / "eval.json.gz")]
  records += [read_record(folder / f"eval_seed{s}.json.gz") for s in (54321, 54322)]
  assert [r["seed"] for r in records] == [12345, 54321, 54322]
  assert {r["student_checkpoint_sha256"] for r in records} == {file_sha256(folder / "student.pt")}
  pooled = pooled_comparison(records)
  assert pooled["student"]["episodes"] == pooled["teacher"]["episodes"] == 10240
  assert (folder / "eval_by_level_pooled.md").read_text() == comparison_markdown(pooled)
  for r, name in zip(records[1:], ("eval_by_level_seed54321.md", "eval_by_level_seed54322.md")):
    assert (folder / name).read_text() == comparison_markdown(r)
  met = sum(c["meets"] for c in level_rows(pooled))
  assert f"**{met} of 30** over 10240 episodes" in (folder / "README.md").read_text()
