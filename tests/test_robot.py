"""The A1 model against its URDF, the shipped MJCF, and CPU MuJoCo."""

import mujoco
import numpy as np
import pytest

from parkoursafe.robot.a1 import (ASSET_PATH, FOOT_BODIES, JOINT_NAMES, RobotConfig, a1_limits, a1_urdf_path,
                                  build_a1_spec, default_joint_pos)
from parkoursafe.robot.urdf import parse_urdf, rpy_to_quat


@pytest.fixture(scope="module")
def urdf():
  return parse_urdf(a1_urdf_path())


@pytest.fixture(scope="module")
def model():
  return build_a1_spec().compile()


def test_model_compiles_with_free_base_and_12_motors(model):
  assert model.nq == 7 + 12 and model.nv == 6 + 12 and model.nu == 12
  assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
  assert all(model.jnt_type[1:] == mujoco.mjtJoint.mjJNT_HINGE)
  assert all(model.actuator_gainprm[:, 0] == 1.0) and all(model.actuator_biastype == 0)  # ctrl is torque


def test_total_mass_matches_urdf(model, urdf):
  urdf_mass = sum(l.inertial.mass for l in urdf.links.values() if l.inertial is not None)
  assert np.isclose(model.body_mass.sum(), urdf_mass, atol=1e-12)


def test_joint_limits_match_urdf(model, urdf):
  by_name = {j.name: j for j in urdf.joints}
  lim = a1_limits(urdf)
  for i, name in enumerate(JOINT_NAMES):
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    j = by_name[name]
    assert model.jnt_limited[jid]
    assert np.allclose(model.jnt_range[jid], [j.lower, j.upper])
    act = [a for a in range(model.nu) if model.actuator_trnid[a, 0] == jid]
    assert len(act) == 1
    assert np.allclose(model.actuator_ctrlrange[act[0]], [-j.effort, j.effort])
    assert np.allclose(model.actuator_forcerange[act[0]], [-j.effort, j.effort])
    assert lim.qd_max[i] == j.velocity and lim.tau_max[i] == j.effort
  assert np.all(lim.q_lower < default_joint_pos(RobotConfig())) and np.all(default_joint_pos(RobotConfig()) < lim.q_upper)


def test_collision_geoms_are_the_urdf_primitives(model, urdf):
  expected = sorted((name, c.shape) for name, l in urdf.links.items() if name != "imu_link" for c in l.collisions)
  types = {int(mujoco.mjtGeom.mjGEOM_BOX): "box", int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder", int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere"}
  got = sorted((mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]), types[int(model.geom_type[g])])
               for g in range(model.ngeom))
  assert got == expected
  # sizes: the trunk box is the URDF's 0.267 x 0.194 x 0.114
  trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "trunk_collision")
  assert np.allclose(2 * model.geom_size[trunk], [0.267, 0.194, 0.114])
  # no self collision: robot geoms collide with terrain (conaffinity 1) only
  assert np.all(model.geom_contype == 1) and np.all(model.geom_conaffinity == 0)


def test_spheres_for_cylinders_replaces_only_the_cylinders():
  m = build_a1_spec(RobotConfig(collision_geoms="spheres_for_cylinders")).compile()
  assert not np.any(m.geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER)
  assert np.sum(m.geom_type == mujoco.mjtGeom.mjGEOM_SPHERE) == 4 + 8


def test_feet_camera_and_sites(model):
  for name in FOOT_BODIES:
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    assert b > 0 and model.body_mass[b] == pytest.approx(0.06)
  site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "camera_mount")
  assert np.allclose(model.site_pos[site], [0.27, 0, 0.03])
  # the camera looks along the trunk's +x: its -z axis is body +x
  d = mujoco.MjData(model)
  mujoco.mj_forward(model, d)
  cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "depth")
  assert np.allclose(-d.cam_xmat[cam].reshape(3, 3)[:, 2], [1, 0, 0], atol=1e-9)
  pitched = build_a1_spec(RobotConfig(camera_pitch_deg=30.0)).compile()
  d2 = mujoco.MjData(pitched)
  mujoco.mj_forward(pitched, d2)
  look = -d2.cam_xmat[cam].reshape(3, 3)[:, 2]
  assert np.allclose(look, [np.cos(np.pi / 6), 0, -np.sin(np.pi / 6)], atol=1e-9)  # positive pitch looks down


def test_kinematics_follow_the_urdf(model, urdf):
  """Foot positions at the zero pose: chain of URDF joint origins (all rpy zero on the A1)."""
  d = mujoco.MjData(model)
  d.qpos[:] = 0
  d.qpos[3] = 1.0
  mujoco.mj_kinematics(model, d)
  by_child = {j.child: j for j in urdf.joints}
  for name in FOOT_BODIES:
    p, link = np.zeros(3), name
    while link in by_child and by_child[link].parent != "base":
      p += by_child[link].origin.xyz
      link = by_child[link].parent
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    assert np.allclose(d.xpos[b], p, atol=1e-12)


def test_regenerated_mjcf_equals_the_shipped_asset():
  spec = build_a1_spec()
  spec.compile()
  assert spec.to_xml() == ASSET_PATH.read_text(), "assets/a1.xml is stale: run python -m parkoursafe.robot.a1"
  shipped = mujoco.MjModel.from_xml_path(str(ASSET_PATH))
  fresh = build_a1_spec().compile()
  for field in ("body_mass", "jnt_range", "geom_size", "geom_pos", "body_pos", "actuator_ctrlrange"):
    assert np.allclose(getattr(shipped, field), getattr(fresh, field), atol=1e-6), field


def test_rpy_to_quat_matches_mujoco():
  rpy = np.array([0.3, -0.7, 1.9])
  q = rpy_to_quat(rpy)
  expected = np.zeros(4)
  mujoco.mju_euler2Quat(expected, rpy, "XYZ")  # extrinsic x, then y, then z
  assert np.allclose(q, expected, atol=1e-12)


def test_foot_contact_time_constant_sets_the_pair_and_stiffens_the_stance():
  """foot_solref_timeconst reaches every foot-ground contact (solmix weights the pair towards the foot),
  and a stiffer foot sinks less under the standing robot (CPU MuJoCo); the default is 0.01."""
  import dataclasses

  from parkoursafe.robot.a1 import default_joint_pos
  from parkoursafe.sim.config import SimConfig
  from parkoursafe.sim.scene import build_scene

  def stand(timeconst):
    cfg = SimConfig(robot=dataclasses.replace(RobotConfig(), foot_solref_timeconst=timeconst))
    m, _ = build_scene(cfg, 0)
    d = mujoco.MjData(m)
    q0 = default_joint_pos(cfg.robot)
    d.qpos[2], d.qpos[3], d.qpos[7:] = 0.35, 1.0, q0
    for _ in range(600):  # PD on the default pose: the robot drops and settles on its feet
      d.ctrl[:] = 40.0 * (q0 - d.qpos[7:]) - 1.0 * d.qvel[6:]
      mujoco.mj_step(m, d)
    feet = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{b}_collision") for b in FOOT_BODIES}
    contacts = [c for c in d.contact[:d.ncon] if c.geom1 in feet or c.geom2 in feet]
    assert len(contacts) == 4
    return [c.solref[0] for c in contacts], -min(c.dist for c in contacts)

  assert RobotConfig().foot_solref_timeconst == 0.01
  refs, sink_soft = stand(0.02)  # MuJoCo's default
  assert refs == pytest.approx([0.02] * 4)
  refs, sink_stiff = stand(0.01)
  assert refs == pytest.approx([0.01] * 4, rel=1e-2)
  assert sink_stiff < 0.5 * sink_soft and sink_soft > 0.002
