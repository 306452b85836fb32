"""The avoid policy's reward (paper Eq. 10-15) and cost (Eq. 16), one function per term.

Every function is batched over worlds (leading dimension N) and pure: inputs are tensors
and plain numbers, the output is a (N,) tensor of the term *before* its weight. The weights
live in `AvoidRewardConfig` (defaults = the paper's coefficients). Interpretations where the
paper is terse are stated next to each term.
"""

from __future__ import annotations

import dataclasses

import torch

from parkoursafe.config import bounded


# ----------------------------------------------------------------------------- Eq. 12
def tracking_reward(error: torch.Tensor, sigma: float, time_left: torch.Tensor, window: float) -> torch.Tensor:
  """Eq. 12: 1 / (1 + ||error / sigma||^2) * 1(t > T - T_r) / T_r.

  `error` is a distance (N,) or an error vector (N, D); `time_left` = T - t. The reward is only
  paid in the last `window` (= T_r) seconds, so reaching the goal any time before T - T_r is
  optimal: no target velocity constrains the motion.
  """
  sq = (error / sigma) ** 2
  if sq.dim() > 1:
    sq = sq.sum(dim=1)
  return (time_left <= window).float() / window / (1.0 + sq)


def pos_soft_reward(d_goal, time_left, sigma_soft: float, window: float):
  """r_possoft (Eq. 12 with sigma_soft)."""
  return tracking_reward(d_goal, sigma_soft, time_left, window)


def pos_tight_reward(d_goal, time_left, sigma_tight: float, window: float):
  """r_postight (Eq. 12 with sigma_tight)."""
  return tracking_reward(d_goal, sigma_tight, time_left, window)


def heading_reward(heading_error, d_goal, time_left, sigma_heading: float, window: float, near_goal: float | None):
  """r_heading (Eq. 12 on the wrapped yaw error to the goal heading).

  With `near_goal` set (ABS's choice, our default sigma_soft), it is paid only within that
  distance of the goal, so the robot is not drawn to face the goal heading while far away.
  """
  r = tracking_reward(heading_error.abs(), sigma_heading, time_left, window)
  return r if near_goal is None else r * (d_goal < near_goal).float()


# ----------------------------------------------------------------------------- Eq. 13, 14
def stand_reward(joint_pos, nominal_pos, d_goal, time_left, sigma_tight: float, window: float):
  """Eq. 13: |q - q_bar|_1 * 1(t > T - T_r,stand) / T_r,stand * 1(d_goal < sigma_tight) (a penalty: weight -10)."""
  dev = (joint_pos - nominal_pos).abs().sum(dim=1)
  return dev * (time_left <= window).float() / window * (d_goal < sigma_tight).float()


def correct_direction(heading_to_goal_error: torch.Tensor, max_angle_rad: float) -> torch.Tensor:
  """Eq. 14's "correct direction": the angle between the robot heading and the robot-goal line < 150 deg."""
  return heading_to_goal_error.abs() < max_angle_rad


def agile_reward(v_x, correct_dir, d_goal, v_max: float, sigma_tight: float, cap: bool = True):
  """Eq. 14: max{ReLU(v_x / v_max) * 1(correct direction), 1(d_goal < sigma_tight)}.

  `cap` clips v_x / v_max at 1. The paper takes v_max as a speed the robot cannot reach, so the
  clip changes nothing where that holds. Our A1 in MuJoCo bounds at 4-6 m/s, though, and then
  running past the goal pays more than the 1 for standing on it: a GPU-trained policy learned to do
  exactly that (assets/policies/avoid/README.md)."""
  speed = torch.relu(v_x / v_max)
  speed = speed.clamp_max(1.0) if cap else speed
  return torch.maximum(speed * correct_dir.float(), (d_goal < sigma_tight).float())


def stall_reward(lin_speed_xy, yaw_rate, correct_dir, d_goal, sigma_soft: float, lin_eps: float, ang_eps: float):
  """r_stall: 1 if the robot is static while d_goal > sigma_soft and it is not in the correct
  direction (a penalty: weight -20). "Static" = planar speed < lin_eps and |yaw rate| < ang_eps."""
  static = (lin_speed_xy < lin_eps) & (yaw_rate.abs() < ang_eps)
  return (static & (d_goal > sigma_soft) & ~correct_dir).float()


# ----------------------------------------------------------------------------- Eq. 15 terms
def lin_vel_z_sq(v_z):
  """v_z^2 (weight -2)."""
  return v_z**2


def ang_vel_xy_sq(ang_vel_body):
  """omega_x^2 + omega_y^2 (weight -0.05)."""
  return ang_vel_body[:, 0] ** 2 + ang_vel_body[:, 1] ** 2


def gravity_xy_sq(projected_gravity):
  """g_x^2 + g_y^2 of the gravity direction in the base frame (weight -20): penalises tilt."""
  return projected_gravity[:, 0] ** 2 + projected_gravity[:, 1] ** 2


def torque_sq(tau):
  """|tau|_2^2 (weight -0.0005)."""
  return (tau**2).sum(dim=1)


def torque_limit_excess(tau, tau_lim, soft: float = 0.85):
  """sum_i ReLU(|tau_i| - 0.85 tau_i,lim) (weight -20)."""
  return torch.relu(tau.abs() - soft * tau_lim).sum(dim=1)


def joint_vel_sq(qd):
  """|q_dot|_2^2 (weight -0.0005)."""
  return (qd**2).sum(dim=1)


def joint_vel_limit_excess(qd, qd_lim, soft: float = 0.9):
  """sum_i ReLU(|q_dot_i| - 0.9 q_dot_i,lim) (weight -20)."""
  return torch.relu(qd.abs() - soft * qd_lim).sum(dim=1)


def joint_pos_limit_excess(q, q_lower, q_upper, soft: float = 0.95):
  """sum_i ReLU(|q_i| - 0.95 q_i,lim) (weight -20).

  The A1's ranges are not symmetric about zero (thigh: -1.05..4.19 rad), so "|q| beyond 95 %
  of the limit" is read as: beyond the range shrunk to 95 % about its middle, on either side
  (legged_gym's soft_dof_pos_limit)."""
  mid, half = 0.5 * (q_upper + q_lower), 0.5 * (q_upper - q_lower) * soft
  return (torch.relu(q - (mid + half)) + torch.relu((mid - half) - q)).sum(dim=1)


def joint_acc_sq(qd, qd_prev, dt: float):
  """|q_ddot|_2^2 with q_ddot = (q_dot_t - q_dot_{t-1}) / dt (weight -2e-7)."""
  return (((qd - qd_prev) / dt) ** 2).sum(dim=1)


def action_acc_sq(a, a_prev, dt: float):
  r"""|a_dot|^2 with a_dot = (a_t - a_{t-1}) / dt (weight -4e-6).

  The paper writes |\ddot a|^2, but its weight is ABS's action-rate penalty in disguise:
  4e-6 / dt^2 = 0.01 at dt = 0.02 s, exactly ABS's `action_rate = -0.01 * |a_t - a_{t-1}|^2`
  (just as 2e-7 |q_ddot|^2 is ABS's `dof_acc`). Read as a true second difference over dt^2,
  the term is ~10^3 times larger and dominates every other term: a policy then learns to end
  its episodes at once (seen in a CPU training run), so the first difference is used."""
  return (((a - a_prev) / dt) ** 2).sum(dim=1)


def fly(foot_contact, episode_time, grace_s: float):
  """I(fly): no foot touches the ground (weight -20); not counted in the first `grace_s` seconds
  after a (re)spawn, when the robot is dropped onto the terrain."""
  return ((foot_contact.sum(dim=1) == 0) & (episode_time > grace_s)).float()


# ----------------------------------------------------------------------------- shaping (not in the paper)
def goal_progress(d_goal_prev, d_goal):
  """Metres gained towards the goal this step, d_{t-1} - d_t (negative when moving away).

  Not in the paper. It is a potential-based shaping with the potential -d_goal (Ng et al. 1999,
  with gamma = 1), so an episode's sum telescopes to (start distance - end distance): it pays
  nothing for speed, only for where the robot ends, and running past the goal and on pays back
  what it gained. It gives the sparse Eq. 12 goal terms (paid in the last T_r seconds only) a
  signal at every step; weight `w_goal_progress` per metre, not multiplied by dt."""
  return d_goal_prev - d_goal


# ----------------------------------------------------------------------------- Eq. 16
def collision_cost(body_contact):
  """c_collision: 1 if the trunk, a hip, a thigh or a calf touches the terrain. `body_contact` (N, B) bool."""
  return body_contact.any(dim=1).float()


def feet_collision_cost(foot_side_contact):
  """c_feet_collision: 1 if a foot hits the side of an obstacle (a contact with a mostly horizontal normal)."""
  return foot_side_contact.any(dim=1).float()


def termination_cost(terminated, time_out):
  """c_termination: 1 on a failure termination (fall, trunk collision, stall), 0 on a time-out."""
  return (terminated & ~time_out).float()


def total_cost(c_collision, c_feet, c_termination):
  """Eq. 16: c = c_collision + c_feet_collision + c_termination."""
  return c_collision + c_feet + c_termination


# ----------------------------------------------------------------------------- weights
@dataclasses.dataclass(frozen=True)
class AvoidRewardConfig:
  # Eq. 11 (task)
  w_pos_soft: float = 60.0
  w_pos_tight: float = 60.0
  w_heading: float = 30.0
  w_stand: float = -10.0
  w_agile: float = 10.0
  w_stall: float = -20.0
  # Eq. 15 (regularisation)
  w_lin_vel_z: float = -2.0
  w_ang_vel_xy: float = -0.05
  w_gravity_xy: float = -20.0
  w_torque: float = -0.0005
  w_torque_limit: float = -20.0
  w_joint_vel: float = -0.0005
  w_joint_vel_limit: float = -20.0
  w_joint_pos_limit: float = -20.0
  w_joint_acc: float = -2e-7
  w_action_acc: float = -4e-6
  w_fly: float = -20.0
  # shapes
  sigma_soft: float = bounded(2.0, 1e-3, None)
  sigma_tight: float = bounded(0.5, 1e-3, None)
  sigma_heading: float = bounded(1.0, 1e-3, None)
  window_soft: float = bounded(2.0, 1e-3, None)  # T_r of r_possoft and r_heading (s)
  window_tight: float = bounded(1.0, 1e-3, None)  # T_r of r_postight (ABS: T_r / 2)
  window_stand: float = bounded(1.0, 1e-3, None)  # T_r,stand (paper: 1 s)
  heading_only_near_goal: bool = True
  v_max: float = bounded(4.5, 1e-3, None)  # m/s, unreachable upper bound of v_x
  agile_cap: bool = True  # clip v_x / v_max at 1 in Eq. 14 (see agile_reward); false = Eq. 14 as printed
  correct_direction_deg: float = bounded(150.0, 0.0, 180.0)
  static_lin_vel: float = bounded(0.1, 0.0, None)
  static_yaw_rate: float = bounded(0.1, 0.0, None)
  torque_soft: float = bounded(0.85, 0.0, 1.0)
  joint_vel_soft: float = bounded(0.9, 0.0, 1.0)
  joint_pos_soft: float = bounded(0.95, 0.0, 1.0)
  fly_grace_s: float = bounded(0.5, 0.0, None)
  # legged_gym convention: per-step reward = r * dt, so the Eq. 12 terms integrate to their weight
  scale_by_dt: bool = True
  # legged_gym's only_positive_rewards: clip the per-step total at 0. Off is Eq. 10 as written; on, an
  # untrained policy can no longer escape the early negative regularisation by ending its episodes
  # (the cost's c_termination only bites once lambda has grown).
  only_positive_rewards: bool = False
  # not in the paper: a one-off reward penalty on a failure termination (fall, trunk contact), added
  # after the clip. 0 keeps Eq. 10; > 0 makes ending an episode early never pay, whatever lambda is.
  termination_penalty: float = bounded(0.0, 0.0, None)
  # not in the paper: reward per metre of goal_progress (see there). 0 keeps Eq. 10.
  w_goal_progress: float = bounded(0.0, 0.0, None)


TASK_TERMS = ("pos_soft", "pos_tight", "heading", "stand", "agile", "stall")
REG_TERMS = ("lin_vel_z", "ang_vel_xy", "gravity_xy", "torque", "torque_limit", "joint_vel", "joint_vel_limit",
             "joint_pos_limit", "joint_acc", "action_acc", "fly")


def weighted_sum(terms: dict[str, torch.Tensor], cfg: AvoidRewardConfig, names) -> torch.Tensor:
  return sum(getattr(cfg, f"w_{n}") * terms[n] for n in names)


def task_reward(terms, cfg: AvoidRewardConfig):
  """Eq. 11: 60 r_possoft + 60 r_postight + 30 r_heading - 10 r_stand + 10 r_agile - 20 r_stall."""
  return weighted_sum(terms, cfg, TASK_TERMS)


def regularization_reward(terms, cfg: AvoidRewardConfig):
  """Eq. 15: the weighted sum of the regularisation terms."""
  return weighted_sum(terms, cfg, REG_TERMS)


def total_reward(terms, cfg: AvoidRewardConfig):
  """Eq. 10: r = r_task + r_regularization."""
  return task_reward(terms, cfg) + regularization_reward(terms, cfg)


def step_reward(terms, cfg: AvoidRewardConfig, dt: float, terminated=None, progress=None):
  """The reward PPO sees per policy step: Eq. 10, times dt (`scale_by_dt`), clipped at 0 if
  `only_positive_rewards`, plus `w_goal_progress` * `progress` (metres, see goal_progress; after the
  clip, so moving away always costs), minus `termination_penalty` where `terminated` (a failure, not
  a time-out)."""
  r = total_reward(terms, cfg) * (dt if cfg.scale_by_dt else 1.0)
  r = r.clamp_min(0.0) if cfg.only_positive_rewards else r
  if cfg.w_goal_progress > 0.0:
    if progress is None:
      raise ValueError("w_goal_progress > 0 needs the step's goal progress")
    r = r + cfg.w_goal_progress * progress
  if cfg.termination_penalty > 0.0 and terminated is not None:
    r = r - cfg.termination_penalty * terminated.float()
  return r
