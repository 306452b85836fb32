"""A small URDF reader: links (inertials, collision shapes) and joints.

Only what the A1 needs is read: box / cylinder / sphere collisions, revolute and fixed
joints, full inertia tensors. Visual elements and meshes are ignored on purpose (the
simulator never renders the robot's meshes, and collision uses the URDF's primitives).
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np


@dataclasses.dataclass
class Origin:
  xyz: np.ndarray
  rpy: np.ndarray


@dataclasses.dataclass
class Collision:
  shape: str  # "box" | "cylinder" | "sphere"
  origin: Origin
  size: np.ndarray  # box: full extents; cylinder: (radius, length); sphere: (radius,)


@dataclasses.dataclass
class Inertial:
  mass: float
  origin: Origin
  inertia: np.ndarray  # (ixx, iyy, izz, ixy, ixz, iyz) as MuJoCo's fullinertia


@dataclasses.dataclass
class Link:
  name: str
  inertial: Inertial | None
  collisions: list[Collision]


@dataclasses.dataclass
class Joint:
  name: str
  type: str
  parent: str
  child: str
  origin: Origin
  axis: np.ndarray
  lower: float = 0.0
  upper: float = 0.0
  effort: float = 0.0
  velocity: float = 0.0


@dataclasses.dataclass
class URDFRobot:
  name: str
  links: dict[str, Link]
  joints: list[Joint]

  def root(self) -> str:
    children = {j.child for j in self.joints}
    roots = [n for n in self.links if n not in children]
    if len(roots) != 1:
      raise ValueError(f"URDF must have exactly one root link, found {roots}")
    return roots[0]

  def child_joints(self, link: str) -> list[Joint]:
    return [j for j in self.joints if j.parent == link]


def _floats(text: str | None, n: int, default: float = 0.0) -> np.ndarray:
  if text is None:
    return np.full(n, default)
  vals = np.array([float(v) for v in text.split()])
  if vals.shape != (n,):
    raise ValueError(f"expected {n} numbers, got '{text}'")
  return vals


def _origin(el: ET.Element | None) -> Origin:
  if el is None:
    return Origin(np.zeros(3), np.zeros(3))
  return Origin(_floats(el.get("xyz"), 3), _floats(el.get("rpy"), 3))


def _collision(el: ET.Element) -> Collision | None:
  geom = el.find("geometry")
  if geom is None or len(geom) == 0:
    raise ValueError("collision without geometry")
  shape = geom[0]
  if shape.tag == "box":
    size = _floats(shape.get("size"), 3)
  elif shape.tag == "cylinder":
    size = np.array([float(shape.get("radius")), float(shape.get("length"))])
  elif shape.tag == "sphere":
    size = np.array([float(shape.get("radius"))])
  else:
    raise ValueError(f"unsupported collision shape '{shape.tag}'")
  return Collision(shape.tag, _origin(el.find("origin")), size)


def parse_urdf(path: str | Path) -> URDFRobot:
  path = Path(path)
  if not path.is_file():
    raise FileNotFoundError(f"URDF not found: {path}")
  root = ET.parse(path).getroot()
  links: dict[str, Link] = {}
  for el in root.findall("link"):
    inertial = None
    iel = el.find("inertial")
    if iel is not None:
      i = iel.find("inertia")
      inertia = np.array([float(i.get(k, 0.0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")])
      inertial = Inertial(float(iel.find("mass").get("value")), _origin(iel.find("origin")), inertia)
    cols = [_collision(c) for c in el.findall("collision")]
    links[el.get("name")] = Link(el.get("name"), inertial, cols)
  joints = []
  for el in root.findall("joint"):
    lim = el.find("limit")
    axis = el.find("axis")
    j = Joint(
      name=el.get("name"),
      type=el.get("type"),
      parent=el.find("parent").get("link"),
      child=el.find("child").get("link"),
      origin=_origin(el.find("origin")),
      axis=_floats(axis.get("xyz") if axis is not None else None, 3) if axis is not None else np.array([1.0, 0, 0]),
    )
    if lim is not None:
      j.lower, j.upper = float(lim.get("lower", 0)), float(lim.get("upper", 0))
      j.effort, j.velocity = float(lim.get("effort", 0)), float(lim.get("velocity", 0))
    joints.append(j)
  return URDFRobot(root.get("name"), links, joints)


def rpy_to_quat(rpy: np.ndarray) -> np.ndarray:
  """URDF fixed-axis roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r)) as a MuJoCo (w, x, y, z) quaternion."""
  r, p, y = (0.5 * float(a) for a in rpy)
  cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
  return np.array([
    cr * cp * cy + sr * sp * sy,
    sr * cp * cy - cr * sp * sy,
    cr * sp * cy + sr * cp * sy,
    cr * cp * sy - sr * sp * cy,
  ])
