"""Warp kernels of the sensors: analytic ray casts against the terrain, depth processing, contacts.

Terrain = the world body's geoms 0..K of the simulator's scene: the ground plane (geom 0) and
the K box slots (geoms 1..K), with per-world poses in ``d.geom_xpos / d.geom_xmat`` and per-world
half sizes in the batched ``m.geom_size``. The robot's geoms are never tested, so no sensor sees
the robot itself. Ray semantics follow ``mujoco.mj_ray`` exactly: the distance is the smallest
t >= 0 with ``o + t d`` on a geom's surface (a ray starting inside a box hits its exit face); the
plane is one-sided (only rays going against its normal, from above, hit it).

No kernel allocates; every launch can be recorded into a CUDA graph. Kernels that advance a
frame counter read it from device memory, never from a Python argument.
"""

from __future__ import annotations

import warp as wp

from mujoco_warp._src.support import contact_force_fn  # the solver's own force decoding (pyramidal/elliptic)
from mujoco_warp._src.types import vec5

MINVAL = 1.0e-15  # MuJoCo's mjMINVAL: direction components below it count as parallel
BIG = 1.0e30


# ----------------------------------------------------------------------------- geometry


@wp.func
def quat_to_mat(q: wp.vec4) -> wp.mat33:
  """(w, x, y, z) -> rotation matrix; normalises first (qpos quaternions drift slightly)."""
  n = wp.length(q)
  w = q[0] / n
  x = q[1] / n
  y = q[2] / n
  z = q[3] / n
  return wp.mat33(
    1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
    2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
    2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y),
  )


@wp.func
def base_yaw(qpos: wp.array2d[float], w: int) -> float:
  """Heading of the free joint's quaternion (qpos[3:7], w x y z): yaw of its x axis."""
  qw = qpos[w, 3]
  qx = qpos[w, 4]
  qy = qpos[w, 5]
  qz = qpos[w, 6]
  return wp.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


@wp.func
def ray_box_local(o: wp.vec3, d: wp.vec3, h: wp.vec3) -> float:
  """Slab test in the box frame (centre 0, half sizes h): first t >= 0 on the surface, or -1."""
  t_near = float(-BIG)
  t_far = float(BIG)
  for i in range(3):
    if wp.abs(d[i]) > MINVAL:
      inv = 1.0 / d[i]
      t1 = (-h[i] - o[i]) * inv
      t2 = (h[i] - o[i]) * inv
      t_near = wp.max(t_near, wp.min(t1, t2))
      t_far = wp.min(t_far, wp.max(t1, t2))
    elif wp.abs(o[i]) > h[i]:
      return -1.0
  if t_far < t_near or t_far < 0.0:
    return -1.0
  if t_near >= 0.0:
    return t_near
  return t_far  # origin inside the box: its exit face, as mj_ray


@wp.func
def ray_plane_local(o: wp.vec3, d: wp.vec3) -> float:
  """Infinite plane z = 0 of its own frame, hit from its front (+z) side only, as mj_ray."""
  if d[2] > -MINVAL:
    return -1.0
  t = -o[2] / d[2]
  if t < 0.0:
    return -1.0
  return t


@wp.func
def terrain_ray(
  geom_xpos: wp.array2d[wp.vec3],
  geom_xmat: wp.array2d[wp.mat33],
  geom_size: wp.array2d[wp.vec3],
  w: int,
  num_boxes: int,
  o: wp.vec3,
  d: wp.vec3,
  max_t: float,
) -> float:
  """Nearest terrain hit of the ray o + t d (d unit) in world w, or max_t if none closer.

  Geom 0 is the ground plane, geoms 1..num_boxes the box slots. Boxes whose bounding sphere
  lies wholly beyond the best distance so far are skipped (exact).
  """
  best = max_t
  pm = geom_xmat[w, 0]
  pt = wp.transpose(pm)
  t = ray_plane_local(pt @ (o - geom_xpos[w, 0]), pt @ d)
  if t >= 0.0 and t < best:
    best = t
  sw = w % geom_size.shape[0]
  for k in range(num_boxes):
    g = k + 1
    c = geom_xpos[w, g]
    h = geom_size[sw, g]
    if wp.length(c - o) - wp.length(h) > best:
      continue
    rt = wp.transpose(geom_xmat[w, g])
    t = ray_box_local(rt @ (o - c), rt @ d, h)
    if t >= 0.0 and t < best:
      best = t
  return best


# ----------------------------------------------------------------------------- depth camera


@wp.kernel
def camera_pose(
  qpos: wp.array2d[float],
  cam_id: int,
  cam_local_pos: wp.vec3,
  cam_local_mat: wp.mat33,
  pitch: wp.array[float],
  cam_xpos: wp.array2d[wp.vec3],
  cam_xmat: wp.array2d[wp.mat33],
):
  """World pose of the trunk camera from the free joint (the trunk's pose is qpos[0:7]).

  R_cam = R_trunk Ry(pitch[w]) R_mount: the per-world pitch offset turns the camera about the
  trunk's y axis at the mount point (positive looks down, like RobotConfig.camera_pitch_deg).
  """
  w = wp.tid()
  r = quat_to_mat(wp.vec4(qpos[w, 3], qpos[w, 4], qpos[w, 5], qpos[w, 6]))
  p = wp.vec3(qpos[w, 0], qpos[w, 1], qpos[w, 2])
  c = wp.cos(pitch[w])
  s = wp.sin(pitch[w])
  ry = wp.mat33(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
  cam_xpos[w, cam_id] = p + r @ cam_local_pos
  cam_xmat[w, cam_id] = r @ ry @ cam_local_mat


@wp.kernel
def depth_prepare(
  geom_xpos: wp.array2d[wp.vec3],
  geom_xmat: wp.array2d[wp.mat33],
  geom_size: wp.array2d[wp.vec3],
  num_boxes: int,
  cam_xpos: wp.array2d[wp.vec3],
  cam_xmat: wp.array2d[wp.mat33],
  cam_id: int,
  max_t: float,
  mask: wp.array[bool],
  use_mask: bool,
  # out: per world, the boxes that can matter, in camera-local form
  geo_o: wp.array2d[wp.vec3],
  geo_m: wp.array2d[wp.mat33],
  geo_h: wp.array2d[wp.vec3],
  geo_count: wp.array[int],
):
  """Per world: the camera origin in each geom's frame and R_geom^T R_cam, for the geoms within
  reach (slot 0: the plane, always; then the boxes whose bounding sphere comes within max_t of
  the camera, compacted). A pixel ray (camera-local unit d) then maps into geom j's frame as
  geo_m[w, j] @ d from geo_o[w, j]: 9 multiply-adds per geom instead of a full transform."""
  w = wp.tid()
  if use_mask and not mask[w]:
    return
  o = cam_xpos[w, cam_id]
  rc = cam_xmat[w, cam_id]
  pt = wp.transpose(geom_xmat[w, 0])
  geo_o[w, 0] = pt @ (o - geom_xpos[w, 0])
  geo_m[w, 0] = pt @ rc
  geo_h[w, 0] = wp.vec3(0.0)
  n = int(1)
  sw = w % geom_size.shape[0]
  for k in range(num_boxes):
    g = k + 1
    c = geom_xpos[w, g]
    h = geom_size[sw, g]
    if wp.length(c - o) - wp.length(h) > max_t:
      continue
    rt = wp.transpose(geom_xmat[w, g])
    geo_o[w, n] = rt @ (o - c)
    geo_m[w, n] = rt @ rc
    geo_h[w, n] = h
    n += 1
  geo_count[w] = n


@wp.kernel
def depth_cast(
  dirs: wp.array[wp.vec3],
  geo_o: wp.array2d[wp.vec3],
  geo_m: wp.array2d[wp.mat33],
  geo_h: wp.array2d[wp.vec3],
  geo_count: wp.array[int],
  max_t: float,
  near: float,
  far: float,
  mask: wp.array[bool],
  use_mask: bool,
  raw: wp.array2d[float],
):
  """One thread per (world, pixel): planar depth (t * cos) clipped to [near, far]; misses -> far."""
  w, p = wp.tid()
  if use_mask and not mask[w]:
    return
  d = dirs[p]
  best = max_t
  t = ray_plane_local(geo_o[w, 0], geo_m[w, 0] @ d)
  if t >= 0.0 and t < best:
    best = t
  for j in range(1, geo_count[w]):
    t = ray_box_local(geo_o[w, j], geo_m[w, j] @ d, geo_h[w, j])
    if t >= 0.0 and t < best:
      best = t
  depth = far
  if best < max_t:
    depth = wp.clamp(best * (-d[2]), near, far)
  raw[w, p] = depth


@wp.kernel
def depth_ray_setup(
  dirs: wp.array[wp.vec3],
  cam_xpos: wp.array2d[wp.vec3],
  cam_xmat: wp.array2d[wp.mat33],
  cam_id: int,
  pnt: wp.array2d[wp.vec3],
  vec: wp.array2d[wp.vec3],
):
  """World-frame pixel rays for mujoco_warp.rays."""
  w, p = wp.tid()
  pnt[w, p] = cam_xpos[w, cam_id]
  vec[w, p] = cam_xmat[w, cam_id] @ dirs[p]


@wp.kernel
def depth_from_distance(
  dirs: wp.array[wp.vec3],
  dist: wp.array2d[float],
  near: float,
  far: float,
  raw: wp.array2d[float],
):
  """mujoco_warp.rays output (Euclidean, -1 = miss) -> planar depth clipped to [near, far]."""
  w, p = wp.tid()
  t = dist[w, p]
  depth = far
  if t >= 0.0:
    depth = wp.clamp(t * (-dirs[p][2]), near, far)
  raw[w, p] = depth


@wp.kernel
def depth_from_render(
  depth_data: wp.array2d[float],
  near: float,
  far: float,
  raw: wp.array2d[float],
):
  """mujoco_warp.render depth (planar, 0 = miss) -> planar depth clipped to [near, far]."""
  w, p = wp.tid()
  v = depth_data[w, p]
  depth = far
  if v > 0.0:
    depth = wp.clamp(v, near, far)
  raw[w, p] = depth


@wp.func
def _sample_bilinear(raw: wp.array2d[float], w: int, width: int, x0c: int, y0c: int, cw: int, ch: int,
                     sx: float, sy: float, hi: float) -> float:
  # torch.nn.functional.interpolate(mode="bilinear", align_corners=False) on the crop
  fx = wp.max(sx, 0.0)
  fy = wp.max(sy, 0.0)
  ix = int(fx)
  iy = int(fy)
  ix1 = wp.min(ix + 1, cw - 1)
  iy1 = wp.min(iy + 1, ch - 1)
  ix = wp.min(ix, cw - 1)
  iy = wp.min(iy, ch - 1)
  lx = fx - float(ix)
  ly = fy - float(iy)
  r0 = (y0c + iy) * width + x0c
  r1 = (y0c + iy1) * width + x0c
  # each sample clipped at `hi` first: the image of a render that reaches farther equals the nearer render's
  a = wp.min(raw[w, r0 + ix], hi) * (1.0 - lx) + wp.min(raw[w, r0 + ix1], hi) * lx
  b = wp.min(raw[w, r1 + ix], hi) * (1.0 - lx) + wp.min(raw[w, r1 + ix1], hi) * lx
  return a * (1.0 - ly) + b * ly


@wp.kernel
def depth_process(
  raw: wp.array2d[float],
  width: int,
  crop_left: int,
  crop_top: int,
  crop_w: int,
  crop_h: int,
  out_w: int,
  out_h: int,
  bilinear: bool,
  near: float,
  far: float,
  noise_std: float,
  dropout: float,
  seed: int,
  frame_count: wp.array[int],
  latency: int,
  fill: bool,
  mask: wp.array[bool],
  reset_count: wp.array[int],
  ring: wp.array3d[float],
  image: wp.array2d[float],
):
  """Crop + resize + augment + clip + normalise one frame per world, into the latency ring.

  fill = False (a refresh): the frame goes to slot count % S and `image` gets slot
  (count - latency) % S, the frame of `latency` refreshes ago (the frame itself if latency = 0).
  fill = True (a reset): masked worlds get the frame in every slot and in `image`.
  Each thread owns one (world, pixel) in every slot, so reading and writing the ring is race-free.
  """
  w, p = wp.tid()
  if fill and not mask[w]:
    return
  ox = p % out_w
  oy = p // out_w
  sx = (float(ox) + 0.5) * (float(crop_w) / float(out_w)) - 0.5
  sy = (float(oy) + 0.5) * (float(crop_h) / float(out_h)) - 0.5
  if bilinear:
    v = _sample_bilinear(raw, w, width, crop_left, crop_top, crop_w, crop_h, sx, sy, far)
  else:
    ix = wp.min(int(float(ox) * float(crop_w) / float(out_w)), crop_w - 1)
    iy = wp.min(int(float(oy) * float(crop_h) / float(out_h)), crop_h - 1)
    v = wp.min(raw[w, (crop_top + iy) * width + crop_left + ix], far)
  count = frame_count[0]
  if noise_std > 0.0 or dropout > 0.0:
    salt = count
    if fill:
      salt = -1 - reset_count[w]
    rng = wp.rand_init(seed + 7919 * (salt % 262139), w * out_w * out_h + p)  # (no int32 overflow)
    if noise_std > 0.0:
      v = v + noise_std * wp.randn(rng)
    if dropout > 0.0:
      if wp.randf(rng) < dropout:
        v = near
  v = wp.clamp(v, near, far)
  v = (v - near) / (far - near) - 0.5
  s = ring.shape[0]
  if fill:
    for i in range(s):
      ring[i, w, p] = v
    image[w, p] = v
  else:
    ring[count % s, w, p] = v
    image[w, p] = ring[((count - latency) % s + s) % s, w, p]


@wp.kernel
def advance_counter(counter: wp.array[int]):
  counter[0] = counter[0] + 1


@wp.kernel
def resample_uniform(
  mask: wp.array[bool],
  seed: int,
  lo: float,
  hi: float,
  reset_count: wp.array[int],
  out: wp.array[float],
):
  """Masked worlds draw out[w] ~ U[lo, hi] (a fresh stream per world and reset)."""
  w = wp.tid()
  if not mask[w]:
    return
  n = reset_count[w]
  reset_count[w] = n + 1
  rng = wp.rand_init(seed + 7919 * n, w)
  out[w] = lo + (hi - lo) * wp.randf(rng)


# ----------------------------------------------------------------------------- ray fan


@wp.func
def ray_encoding(d: float) -> float:
  """THE log encoding of ray distances for the avoid policy (ABS: ``log2``), applied once, to the
  distance already clipped to [min_range, max_range]: enc = log2(d); 1 m -> 0, 2 m -> 1,
  0.5 m -> -1, 6 m -> 2.585, 0.1 m -> -3.322."""
  return wp.log2(d)


@wp.kernel
def encode_rays(d: wp.array2d[float], out: wp.array2d[float]):
  w, r = wp.tid()
  out[w, r] = ray_encoding(d[w, r])


@wp.kernel
def ray_fan(
  qpos: wp.array2d[float],
  geom_xpos: wp.array2d[wp.vec3],
  geom_xmat: wp.array2d[wp.mat33],
  geom_size: wp.array2d[wp.vec3],
  num_boxes: int,
  angles: wp.array[float],
  offset: wp.vec3,
  min_range: float,
  max_range: float,
  dist: wp.array2d[float],
  encoded: wp.array2d[float],
):
  """Horizontal rays at yaw + angle[r] from base + Rz(yaw) offset; clipped to the range."""
  w, r = wp.tid()
  yaw = base_yaw(qpos, w)
  cy = wp.cos(yaw)
  sy = wp.sin(yaw)
  o = wp.vec3(qpos[w, 0] + cy * offset[0] - sy * offset[1], qpos[w, 1] + sy * offset[0] + cy * offset[1],
              qpos[w, 2] + offset[2])
  a = yaw + angles[r]
  d = wp.vec3(wp.cos(a), wp.sin(a), 0.0)
  t = terrain_ray(geom_xpos, geom_xmat, geom_size, w, num_boxes, o, d, max_range)
  t = wp.clamp(t, min_range, max_range)
  dist[w, r] = t
  encoded[w, r] = ray_encoding(t)


# ----------------------------------------------------------------------------- scan dots


@wp.kernel
def scan_dots(
  qpos: wp.array2d[float],
  geom_xpos: wp.array2d[wp.vec3],
  geom_xmat: wp.array2d[wp.mat33],
  geom_size: wp.array2d[wp.vec3],
  num_boxes: int,
  points: wp.array[wp.vec2],
  cast_height: float,
  max_drop: float,
  heights: wp.array2d[float],
):
  """Vertical rays from cast_height above the base at grid points in the yaw frame: hit_z - base_z."""
  w, i = wp.tid()
  yaw = base_yaw(qpos, w)
  cy = wp.cos(yaw)
  sy = wp.sin(yaw)
  q = points[i]
  bz = qpos[w, 2]
  o = wp.vec3(qpos[w, 0] + cy * q[0] - sy * q[1], qpos[w, 1] + sy * q[0] + cy * q[1], bz + cast_height)
  t = terrain_ray(geom_xpos, geom_xmat, geom_size, w, num_boxes, o, wp.vec3(0.0, 0.0, -1.0),
                  cast_height + max_drop)
  heights[w, i] = cast_height - t  # t = max length (a miss) reads -max_drop


# ----------------------------------------------------------------------------- contacts


@wp.kernel
def contact_accumulate(
  opt_cone: int,
  nacon: wp.array[int],
  contact_geom: wp.array[wp.vec2i],
  contact_worldid: wp.array[int],
  contact_frame: wp.array[wp.mat33],
  contact_friction: wp.array[vec5],
  contact_dim: wp.array[int],
  contact_efc_address: wp.array2d[int],
  contact_adhesion: wp.array[float],
  efc_force: wp.array2d[float],
  njmax: int,
  geom_bodyid: wp.array[int],
  body_slot: wp.array[int],
  foot_of_slot: wp.array[int],
  num_terrain_geoms: int,
  side_normal_max_z: float,
  foot_force_threshold: float,
  body_force: wp.array2d[wp.vec3],
  foot_normal_force: wp.array2d[float],
  foot_side: wp.array2d[bool],
):
  """One thread per contact: the terrain's force on the robot body, summed per body (world frame),
  the normal force summed per foot, and side contacts of feet against boxes."""
  c = wp.tid()
  if c >= nacon[0]:
    return
  g = contact_geom[c]
  # the terrain geoms (plane, boxes) are the world body's, numbered 0..K
  if g[0] < num_terrain_geoms and g[1] >= num_terrain_geoms:
    terrain = g[0]
    robot = g[1]
    sign = 1.0  # the normal points from geom[0] to geom[1]: +force acts on geom[1]
  elif g[1] < num_terrain_geoms and g[0] >= num_terrain_geoms:
    terrain = g[1]
    robot = g[0]
    sign = -1.0
  else:
    return
  slot = body_slot[geom_bodyid[robot]]
  if slot < 0:
    return
  w = contact_worldid[c]
  f = contact_force_fn(opt_cone, contact_frame, contact_friction, contact_dim, contact_efc_address,
                       contact_adhesion, efc_force, njmax, nacon, w, c, False)
  frame = contact_frame[c]
  fc = wp.vec3(f[0], f[1], f[2])
  wp.atomic_add(body_force, w, slot, sign * (wp.transpose(frame) @ fc))
  foot = foot_of_slot[slot]
  if foot >= 0:
    wp.atomic_add(foot_normal_force, w, foot, f[0])
    if terrain > 0 and wp.abs(frame[0, 2]) < side_normal_max_z and f[0] > foot_force_threshold:
      foot_side[w, foot] = True


@wp.kernel
def contact_flags(
  body_force: wp.array2d[wp.vec3],
  foot_normal_force: wp.array2d[float],
  foot_slots: wp.array[int],
  group_of_slot: wp.array[int],
  foot_force_threshold: float,
  collision_force_threshold: float,
  foot_force: wp.array2d[wp.vec3],
  foot_contact: wp.array2d[bool],
  collision: wp.array2d[bool],
):
  w = wp.tid()
  for f in range(foot_slots.shape[0]):
    foot_force[w, f] = body_force[w, foot_slots[f]]
    foot_contact[w, f] = foot_normal_force[w, f] > foot_force_threshold
  for g in range(collision.shape[1]):
    collision[w, g] = False
  for s in range(body_force.shape[1]):
    grp = group_of_slot[s]
    if grp >= 0:
      if wp.length(body_force[w, s]) > collision_force_threshold:
        collision[w, grp] = True
