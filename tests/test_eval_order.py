"""An evaluation's methods each meet the same episodes, whichever ran before: NavigationEvalEnv.restart
rewinds the depth camera's counters (refresh steps, noise, pitch draws), the observation counter and the
env's generators to where they stood before the first method."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from parkoursafe.config import load_merged_yaml
from parkoursafe.eval.config import load_eval_config, load_suite
from parkoursafe.eval.methods import build_method
from parkoursafe.eval.navigation import run_method, suite_worlds

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_a_depth_reading_method_meets_the_same_episodes_after_another_method(tmp_path):
  """The deployable system (the depth student, the avoid policy on Depth2Ray's rays, both reading the camera):
  the student's episodes are bit for bit the same run first and run again after the avoid policy, on
  episodes whose length is no multiple of the camera's refresh period (so a carried-over step counter
  would shift every refresh)."""
  cfg = load_merged_yaml(ROOT / "configs" / "eval" / "paper_deployable.yaml")
  cfg["env"]["task"].update(episode_length_s=0.62, stall_terminate_s=0.4)
  cfg["videos"]["enabled"] = False
  path = tmp_path / "eval.yaml"
  path.write_text(yaml.safe_dump(cfg))
  ecfg = load_eval_config(path)
  worlds = suite_worlds(ecfg, load_suite(ROOT / "configs" / "eval" / "suites" / "mixed.yaml"), 3, "cpu")
  env = worlds.env
  assert env.depth_camera is not None and env.depth_camera.cfg.update_every > 1

  def run(name):
    method = build_method(name, worlds.policies, ecfg.checkpoints, env, ecfg.handover_max_speed,
                          ecfg.selector_theta, ecfg.handover_blend_steps, ecfg.selector_rays)
    return run_method(env, method, worlds.quota, worlds.max_steps, episodes=worlds.episodes)

  first = run("parkour_only")
  assert worlds.max_steps % env.depth_camera.cfg.update_every != 0
  run("avoid_only")
  again = run("parkour_only")
  assert first.keys() == again.keys()
  for key in first:
    np.testing.assert_array_equal(first[key], again[key], err_msg=key)
  assert np.isfinite(first["progress"] if "progress" in first else first["success"]).all()


def test_a_depth_latent_selector_made_with_another_student_is_unavailable():
  """A depth-latent predictor reads the latent of the student it was trained with; another student's latent
  means something else. The shipped avoid-first cell runs with the shipped student; the student's own
  selector of an earlier student (its closed loop ran that one) is reported unavailable, naming both."""
  from parkoursafe.eval.methods import MethodUnavailable
  from parkoursafe.selector.runtime import latent_student_sha256

  ecfg = load_eval_config(ROOT / "configs" / "eval" / "paper_deployable_avoid_first.yaml")
  worlds = suite_worlds(ecfg, load_suite(ROOT / "configs" / "eval" / "suites" / "mixed.yaml"), 2, "cpu")
  build = lambda ckpts: build_method("selector", worlds.policies, ckpts, worlds.env, ecfg.handover_max_speed,  # noqa: E731
                                     ecfg.selector_theta, ecfg.handover_blend_steps, ecfg.selector_rays)
  assert build(ecfg.checkpoints).name == "selector"
  other = dataclasses.replace(ecfg.checkpoints, selector="assets/policies/selector/lstm_n50_depth_latent")
  from parkoursafe.selector.train import load_predictor

  made_with = latent_student_sha256(load_predictor(ROOT / other.selector)[2])
  assert made_with is not None and made_with != worlds.policies.records["parkour"]["sha256"]
  with pytest.raises(MethodUnavailable, match=f"student with sha256 {made_with[:12]}.*collect and train"):
    build(other)


def test_latent_student_sha256_prefers_the_dataset_record_then_the_closed_loop():
  from parkoursafe.selector.runtime import latent_student_sha256

  loop = {"closed_loop": {"checkpoints": {"parkour": {"sha256": "b" * 64}}}}
  assert latent_student_sha256({"metrics": {"latent_student_sha256": "a" * 64, **loop}}) == "a" * 64
  assert latent_student_sha256({"metrics": loop}) == "b" * 64
  assert latent_student_sha256({"metrics": {"closed_loop": {"checkpoints": {}}}}) is None
  assert latent_student_sha256({}) is None
