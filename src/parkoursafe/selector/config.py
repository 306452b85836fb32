"""Typed config of selector collection and training (``configs/train_selector.yaml``)."""

from __future__ import annotations

import dataclasses

from parkoursafe.config import bounded, choice
from parkoursafe.envs.curriculum import CurriculumConfig
from parkoursafe.envs.parkour import ParkourEnvConfig, ParkourObsConfig, ParkourTaskConfig
from parkoursafe.envs.parkour_rewards import ParkourRewardConfig
from parkoursafe.selector.features import INPUTS
from parkoursafe.selector.predictors import MODELS, PredictorConfig
from parkoursafe.terrain.config import ObstacleTrackConfig, TerrainBankConfig, TerrainConfig


def _mixed_obstacle_env() -> ParkourEnvConfig:
  """Obstacle tracks from climbable (0.2 m) to far beyond the A1 (1.0 m), uniform over the bank, depth + rays on."""
  terrain = TerrainBankConfig(kinds=("obstacle_track",), num_levels=9, num_variants=32, seed=1,
                              terrain=TerrainConfig(max_boxes=4, obstacle_track=ObstacleTrackConfig(
                                num_obstacles=1, height=(0.2, 1.0), height_mode="difficulty")))
  # the collection recipe of the shipped selectors, from before issue 28 moved the teacher's defaults to EP's
  parkour = ParkourTaskConfig(speed_range=(0.4, 1.2), speed_resample_s=0.0, joint_reset_noise=(0.0, 0.0),
                              random_initial_episode_length=False)
  reward = ParkourRewardConfig(feet_edge_source="scan", lin_vel_z_off_flat=1.0, orientation_off_flat=1.0)
  task = dataclasses.replace(ParkourEnvConfig().task, min_base_height=0.12)
  return ParkourEnvConfig(num_envs=4096, terrain=terrain, curriculum=CurriculumConfig(enabled=False),
                          obs=ParkourObsConfig(use_depth=True, use_rays=True), parkour=parkour, reward=reward, task=task)


@dataclasses.dataclass(frozen=True)
class CollectConfig:
  env: ParkourEnvConfig = dataclasses.field(default_factory=_mixed_obstacle_env)
  parkour_policy: str = ""  # student run folder / checkpoint (or a teacher TorchScript export: no depth latent)
  # the policy that drives the rollouts, whose future the predictor learns: "parkour" (the paper's Eq. 19), or
  # "avoid" for the avoid-first switch (the parkour policy still acts alongside for its depth latent)
  driver: str = choice("parkour", ("parkour", "avoid"))
  avoid_policy: str = "assets/policies/avoid/policy.pt"  # with driver avoid: acts on the simulator's ray fan
  teacher_groups: tuple[str, ...] = ("proprio", "scan", "priv", "history")  # input of a teacher export
  depth2ray: str = ""  # Depth2Ray checkpoint, needed for the depth_image input
  inputs: tuple[str, ...] = INPUTS  # features recorded at every new frame
  steps: int = bounded(1500, 1, None)  # policy steps per world
  chunk_steps: int = bounded(100, 1, None)  # device buffer rows between host copies
  refresh_every: int = bounded(5, 1, 10000)  # frame rate without a depth camera (with one: its update_every)
  val_fraction: float = bounded(0.2, 0.0, 0.99)
  shard_episodes: int = bounded(4096, 1, None)
  # a box whose top is at most this high (m above the start surface) is "low" in the recorded low_gap stream
  # (samples.target low_box): under the avoid policy's ray fan, as the oracle's low_height
  low_box_height: float = bounded(0.25, 0.0, 2.0)

  def __post_init__(self):
    bad = [k for k in self.inputs if k not in INPUTS]
    if bad or not self.inputs:
      raise ValueError(f"inputs: {bad or 'empty'}; use a non-empty subset of {list(INPUTS)}")


@dataclasses.dataclass(frozen=True)
class SamplesConfig:
  horizon: int = bounded(100, 1, 100000)  # m: the target is the mean of the next m rewards (paper: 100)
  failure_reward: float = 0.0  # reward of the steps missing after a failure (the parkour reward's floor)
  pad_start: bool = True  # early-episode windows padded with the first frame (what the runtime sees)
  # "reward": the mean of the next m rewards (Eq. 19); "survival": of a reward of 1 per step the episode
  # still runs (failure_reward after a failure), i.e. the share of the next m steps the driver survives;
  # "low_box": of 1 per step with no low box (collect.low_box_height) within low_box_distance m ahead, a label
  # the collector computes from the terrain (privileged at training only): the avoid-first oracle's rule
  # (selector.runtime.OracleSelector, prefer avoid) learnt from what the robot sees
  target: str = choice("reward", ("reward", "survival", "low_box"))
  low_box_distance: float = bounded(1.5, 0.0, 20.0)  # m, with target low_box


@dataclasses.dataclass(frozen=True)
class TrainConfig:
  lr: float = bounded(1e-3, 0.0, 10.0)  # paper Sec. IV-C
  weight_decay: float = bounded(1e-4, 0.0, 10.0)  # paper Sec. IV-C
  batch_size: int = bounded(512, 1, None)
  epochs: int = bounded(30, 1, None)
  max_samples_per_epoch: int = bounded(0, 0, None)  # 0: every training sample each epoch
  threshold_criterion: str = choice("balanced_accuracy", ("balanced_accuracy", "accuracy"))


@dataclasses.dataclass(frozen=True)
class GridConfig:
  models: tuple[str, ...] = MODELS
  histories: tuple[int, ...] = bounded((10, 20, 50), 1, 10000)  # n (paper: 10, 20, 50)
  inputs: tuple[str, ...] = INPUTS

  def __post_init__(self):
    if any(m not in MODELS for m in self.models) or any(i not in INPUTS for i in self.inputs):
      raise ValueError(f"models must be in {list(MODELS)} and inputs in {list(INPUTS)}")


@dataclasses.dataclass(frozen=True)
class ClosedLoopThetaConfig:
  """theta chosen in closed loop (eval/closed_loop.py): after a cell is trained, "ours" runs with each
  candidate theta on validation tracks, and the theta with the most successes (then the shortest mean
  completion time, then the lowest theta) replaces the one chosen offline on the validation samples.
  The offline rule scores each step's label alone; in closed loop a late switch strands the avoid
  policy in front of the box (results/archive/cpu_teacher_gate/README.md)."""
  enabled: bool = False
  # the Table I evaluation config whose parkour and avoid policies, env and hand-over gate the selector
  # drives (its selector checkpoint is replaced by the cell's)
  eval_config: str = "configs/eval/paper_deployable.yaml"
  suite: str = "configs/eval/suites/mixed_val.yaml"  # validation tracks: never a suite of the tables
  episodes: int = bounded(64, 1, None)
  # candidate thetas; empty: the offline theta and the quantiles below of the validation predictions
  thetas: tuple[float, ...] = ()
  # theta at quantile q sends a share q of the validation steps to the avoid policy
  quantiles: tuple[float, ...] = bounded((0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9), 0.0, 1.0)

  def __post_init__(self):
    if self.enabled and not (self.thetas or self.quantiles):
      raise ValueError("closed_loop: give thetas or quantiles to try")


@dataclasses.dataclass(frozen=True)
class TrainSelectorConfig:
  seed: int = bounded(0, 0, None)
  dataset: str = ""  # dataset folder used when --dataset is not given (and --collect writes here)
  cell: str = "model=lstm,n=50,input=depth_latent"  # the single cell trained without --grid
  collect: CollectConfig = dataclasses.field(default_factory=CollectConfig)
  samples: SamplesConfig = dataclasses.field(default_factory=SamplesConfig)
  predictor: PredictorConfig = dataclasses.field(default_factory=PredictorConfig)
  train: TrainConfig = dataclasses.field(default_factory=TrainConfig)
  grid: GridConfig = dataclasses.field(default_factory=GridConfig)
  closed_loop: ClosedLoopThetaConfig = dataclasses.field(default_factory=ClosedLoopThetaConfig)


@dataclasses.dataclass(frozen=True)
class Cell:
  model: str
  n: int
  input: str

  @property
  def name(self) -> str:
    return f"{self.model}_n{self.n}_{self.input}"


def parse_cell(text: str) -> Cell:
  """'model=mlp,n=20,input=depth_latent' -> Cell (every key required, nothing else allowed)."""
  parts = dict(p.split("=", 1) for p in text.replace(" ", "").split(",") if "=" in p)
  if set(parts) != {"model", "n", "input"} or len(text.split(",")) != 3:
    raise ValueError(f"--cell {text!r}: expected model=<mlp|lstm>,n=<int>,input=<{'|'.join(INPUTS)}>")
  if parts["model"] not in MODELS or parts["input"] not in INPUTS or not parts["n"].isdigit() or int(parts["n"]) < 1:
    raise ValueError(f"--cell {text!r}: model in {list(MODELS)}, n a positive int, input in {list(INPUTS)}")
  return Cell(parts["model"], int(parts["n"]), parts["input"])


def grid_cells(grid: GridConfig) -> list[Cell]:
  return [Cell(m, n, i) for m in grid.models for n in sorted(grid.histories, reverse=True) for i in grid.inputs]
