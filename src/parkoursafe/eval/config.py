"""Typed configuration of the navigation evaluation (``configs/eval/*.yaml``).

An evaluation runs every method on every suite. A suite is a terrain bank of obstacle tracks plus
a seed that fixes which bank terrain each episode slot (world w, k-th episode of that world) gets,
so every method meets exactly the same tracks. Everything else about an episode is fixed by the
env config (no domain randomisation, one commanded speed, no pushes, no timer noise), which
`check_deterministic` enforces. Checkpoint, config and suite paths are absolute, relative to the working
directory, or else name the package's own files (``assets/...``, ``configs/...``: parkoursafe.resources);
a missing checkpoint makes its methods "not available", never a silent substitute.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from parkoursafe import resources
from parkoursafe.config import bounded, choice, load
from parkoursafe.envs.parkour import ParkourEnvConfig
from parkoursafe.terrain.config import TerrainBankConfig

TABLE1_METHODS = ("selector", "parkour_only", "avoid_only")
BASELINE_METHODS = ("oracle", "reach_avoid")
GRID_MODELS = ("mlp", "lstm")
GRID_HISTORIES = (50, 20, 10)
GRID_INPUTS = ("depth_latent", "ray", "depth_image")
# the rays the avoid policy acts on (EvalConfig.avoid_rays)
AVOID_RAY_SOURCES = ("privileged", "depth2ray")


def grid_cell_name(model: str, history: int, inputs: str) -> str:
  """Method name of one Table II cell, e.g. ``selector/lstm_n50_depth_latent``."""
  return f"selector/{model}_n{history}_{inputs}"


def all_grid_cells() -> list[str]:
  return [grid_cell_name(m, n, i) for m in GRID_MODELS for n in GRID_HISTORIES for i in GRID_INPUTS]


@dataclasses.dataclass(frozen=True)
class SuiteConfig:
  """One navigation suite: a bank of tracks and the seed of its episode-slot schedule."""

  name: str = "paper_tracks"
  description: str = ""
  seed: int = bounded(0, 0, 2**31 - 1)
  terrain: TerrainBankConfig = dataclasses.field(
    default_factory=lambda: TerrainBankConfig(kinds=("obstacle_track",), num_levels=1, num_variants=256))


@dataclasses.dataclass(frozen=True)
class CheckpointsConfig:
  """Where each policy comes from. ``{model}``, ``{n}`` and ``{input}`` in `selector_grid` name a cell."""

  parkour: str = "assets/policies/parkour_student/student.pt"  # student checkpoint or teacher export
  avoid: str = "assets/policies/avoid/policy.pt"  # avoid TorchScript export
  depth2ray: str = "assets/policies/depth2ray/depth2ray.pt"
  selector: str = "assets/policies/selector/lstm_n50_depth_latent"  # Table I "ours"
  selector_grid: str = "assets/policies/selector/{model}_n{n}_{input}"


@dataclasses.dataclass(frozen=True)
class VideoConfig:
  enabled: bool = True
  format: str = choice("gif", ("gif", "apng"))  # gif: Pillow (pip install -e ".[viz]"); apng: no dependency
  worlds: int = bounded(4, 1, 64)  # the first episode of this many worlds is recorded per method
  methods: tuple[str, ...] = ("selector", "parkour_only", "avoid_only")
  suites: tuple[str, ...] = ()  # the suites whose episodes are recorded (empty: every suite)
  frame_every: int = bounded(5, 1, 1000)  # policy steps per frame (5 -> 10 fps at 50 Hz)
  width: int = bounded(240, 16, 1920)
  height: int = bounded(160, 16, 1080)
  renderer: str = choice("auto", ("auto", "mujoco", "topdown"))  # auto: MuJoCo offscreen, else top-down


@dataclasses.dataclass(frozen=True)
class EvalConfig:
  device: str = "auto"
  seed: int = bounded(0, 0, 2**31 - 1)  # recorded; every schedule comes from the suite seeds
  cpu_episodes: int = bounded(16, 1, None)  # episodes per method and suite without a GPU
  gpu_episodes: int = bounded(1024, 1, None)  # ... with one
  max_num_envs: int = bounded(1024, 1, None)  # worlds in parallel (capped by the episode count)
  max_steps_factor: float = bounded(1.5, 1.0, None)  # give up after factor * quota * episode length
  suites: tuple[str, ...] = ("configs/eval/suites/paper_tracks.yaml", "configs/eval/suites/mixed.yaml")
  methods: tuple[str, ...] = ("selector", "parkour_only", "avoid_only", "oracle", "reach_avoid")
  table2: bool = True  # also every cell of the Table II grid, on the suite named table2_suite
  table2_suite: str = "paper_tracks"
  # without a GPU and without --methods: run these methods instead of `methods` (null: `methods`), and the
  # Table II grid only with table2_on_cpu (the main job says what it skipped)
  cpu_methods: tuple[str, ...] | None = None
  table2_on_cpu: bool = True
  label: str = ""  # one line naming the system, printed above the tables
  checkpoints: CheckpointsConfig = dataclasses.field(default_factory=CheckpointsConfig)
  env: ParkourEnvConfig = dataclasses.field(default_factory=ParkourEnvConfig)
  goal_radius: float = bounded(0.5, 0.01, None)  # m: success once the base is this close to the goal
  skip_passed_waypoints: bool = True  # a detour that passes a waypoint's x still advances the target
  # ... and so does one that leaves it more than this angle off the track direction (90: only when passed)
  waypoint_skip_angle_deg: float = bounded(90.0, 1.0, 90.0)
  # the rays the avoid policy acts on (avoid-only, the selectors, oracle, reach-avoid): the privileged
  # ray fan, or Depth2Ray's from the depth camera (the paper's deployment; checkpoints.depth2ray)
  avoid_rays: str = choice("privileged", AVOID_RAY_SOURCES)
  # the rays a selector trained on the ray input (the privileged fan) reads when it switches: that fan, or
  # Depth2Ray's from the depth camera in the same encoding -- which makes it a deployable depth_image
  # selector, trained on privileged rays as the avoid policy is (checkpoints.depth2ray)
  selector_rays: str = choice("privileged", AVOID_RAY_SOURCES)
  # m/s: the switching methods hand a world from avoid back to parkour only at or below this planar base
  # speed (selector.runtime.HandoverGate); null: no gate, the paper's rule
  handover_max_speed: float | None = bounded(None, 0.0, None)
  # policy steps over which a switching method's executed action moves from one policy's to the other's
  # after a switch (selector.runtime.blended_action); 0: the instant switch of the paper
  handover_blend_steps: int = bounded(0, 0, 100)
  # Table I "ours": act on this theta instead of the one trained with the predictor (null: the trained one);
  # for sweeping theta in closed loop on validation tracks
  selector_theta: float | None = None
  # "oracle_avoid": metres past a low box's far edge at which the avoid policy takes the robot back from the
  # parkour policy that climbed it (null: never, the parkour policy keeps it to the goal)
  oracle_avoid_hand_back_m: float | None = bounded(0.6, 0.0, None)
  videos: VideoConfig = dataclasses.field(default_factory=VideoConfig)


def resolve(path: str | Path) -> Path:
  """The user's file if it exists from the working directory, else the package's (absolute either way)."""
  return resources.resolve(path).absolute()


def load_eval_config(path: str | Path) -> EvalConfig:
  return load(EvalConfig, resolve(path))


def load_suite(path: str | Path) -> SuiteConfig:
  return load(SuiteConfig, resolve(path))


def check_deterministic(env: ParkourEnvConfig, source: str = "env") -> None:
  """Raises ValueError (naming the key) unless an episode depends on its terrain alone: the
  paper's methods are compared on identical episodes, so nothing may be drawn per reset."""
  d, p, t = env.domain_rand, env.parkour, env.task
  ranges = ("added_mass", "com_offset", "friction", "kp_factor", "kd_factor")
  fixed = {f"domain_rand.{k}": getattr(d, k) for k in ranges}
  fixed["parkour.speed_range"] = p.speed_range
  noise = getattr(p, "joint_reset_noise", (0.0, 0.0))
  if noise != (0.0, 0.0):
    raise ValueError(f"{source}.parkour.joint_reset_noise: evaluation needs [0, 0] (every episode from the default pose), "
                     f"got {list(noise)}")
  depth = getattr(env, "depth", None)
  if depth is not None:
    fixed["depth.pitch_offset_deg"] = depth.pitch_offset_deg
  for key, (lo, hi) in fixed.items():
    if lo != hi:
      raise ValueError(f"{source}.{key}: evaluation needs a fixed value (lo == hi), got [{lo}, {hi}]")
  zero = {"domain_rand.push_interval_s": d.push_interval_s, "task.timer_randomization_s": t.timer_randomization_s,
          "task.heading_target_range": t.heading_target_range, "parkour.speed_resample_s": p.speed_resample_s,
          "sim.reset.xy_noise": env.sim.reset.xy_noise, "sim.reset.yaw_noise": env.sim.reset.yaw_noise,
          "sim.reset.joint_noise": env.sim.reset.joint_noise, "sim.reset.base_vel_noise": env.sim.reset.base_vel_noise}
  if depth is not None:
    zero.update({"depth.noise_std": depth.noise_std, "depth.dropout_prob": depth.dropout_prob})
  for key, v in zero.items():
    if v != 0:
      raise ValueError(f"{source}.{key}: evaluation needs 0 (identical episodes for every method), got {v}")
  if env.curriculum.enabled:
    raise ValueError(f"{source}.curriculum.enabled: must be false (the suite's schedule picks the terrains)")
