"""CPU MuJoCo (float64) reference of one world of the batched simulator.

Same compiled scene, same PD law, same reset pose: the ground truth the Warp simulator and
the sensors are checked against in the tests.
"""

from __future__ import annotations

import mujoco
import numpy as np

from parkoursafe.robot.a1 import a1_limits, default_joint_pos
from parkoursafe.sim.config import SimConfig
from parkoursafe.sim.scene import build_scene


def motor_torque_bounds(qd: np.ndarray, tau_max: np.ndarray, qd_no_load: np.ndarray | None):
  """(lower, upper) joint torque of a DC motor with a linear torque-speed curve: the torque in the
  direction of motion falls from tau_max at rest to 0 at the no-load speed; against the motion
  (braking) the full tau_max stays available. `qd_no_load` None: just +-tau_max."""
  if qd_no_load is None:
    return -tau_max, tau_max
  upper = tau_max * np.clip(1.0 - qd / qd_no_load, 0.0, 1.0)
  lower = -tau_max * np.clip(1.0 + qd / qd_no_load, 0.0, 1.0)
  return lower, upper


class ReferenceWorld:
  def __init__(self, cfg: SimConfig, terrain, index: int):
    """`terrain`: a TerrainArrays (or bank) holding the terrain to load; `index`: which one."""
    self.cfg = cfg
    one = dict(pos=terrain.pos[index], half=terrain.half[index], quat=terrain.quat[index],
               active=_active(terrain, index), ground_z=terrain.ground_z[index])
    self.model, self.info = build_scene(cfg, terrain.pos.shape[1], one)
    self.data = mujoco.MjData(self.model)
    self.q_default = default_joint_pos(cfg.robot)
    limits = a1_limits()
    self.tau_max = limits.tau_max
    self.qd_no_load = limits.qd_max if cfg.pd.torque_speed_limit else None
    x, y, yaw = terrain.start[index]
    q = self.data.qpos
    q[0:3] = [x, y, float(terrain.start_height[index]) + cfg.reset.base_height]
    q[3:7] = [np.cos(0.5 * yaw), 0, 0, np.sin(0.5 * yaw)]
    q[self.info.joint_qpos_adr] = self.q_default
    mujoco.mj_forward(self.model, self.data)

  def pd(self, action: np.ndarray) -> np.ndarray:
    p = self.cfg.pd
    a = np.clip(action, -p.clip_actions, p.clip_actions)
    q = self.data.qpos[self.info.joint_qpos_adr]
    qd = self.data.qvel[self.info.joint_dof_adr]
    tau = p.kp * (p.action_scale * a + self.q_default - q) - p.kd * qd
    return np.clip(tau, *motor_torque_bounds(qd, self.tau_max, self.qd_no_load))

  def step(self, action: np.ndarray | None = None) -> np.ndarray:
    """One policy step: decimation x (PD + mj_step). Returns the last substep's torques (as
    BatchedSim.torques holds them)."""
    action = np.zeros(12) if action is None else np.asarray(action, dtype=np.float64)
    for _ in range(self.cfg.physics.decimation):
      tau = self.pd(action)
      self.data.ctrl[self.info.actuator_ids] = tau
      mujoco.mj_step(self.model, self.data)
    return tau

  def touching_bodies(self) -> set[str]:
    """Names of robot bodies in contact with terrain geoms."""
    nterrain = 1 + len(self.info.box_geoms)
    out = set()
    for c in self.data.contact[: self.data.ncon]:
      g = c.geom2 if c.geom1 < nterrain else c.geom1
      if min(c.geom1, c.geom2) < nterrain <= g:
        out.add(self.info.body_names[self.model.geom_bodyid[g]])
    return out


def _active(terrain, index: int) -> np.ndarray:
  if hasattr(terrain, "active"):
    return np.asarray(terrain.active[index], dtype=bool)
  from parkoursafe.sim.scene import PARK_Z

  return terrain.pos[index, :, 2] > PARK_Z + 1.0
