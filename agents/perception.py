"""Perception's common ground: camera geometry, depth to points, the floor.

Pure functions of one camera frame (a colour image and a depth image), the
camera's calibration and the vehicle's own pose estimate, as SPEC.md
section 5 allows: nothing here reads the simulator. The modules beside this
one find what stands on the floor (`perception_payload`), the passage ahead
(`perception_passage`) and the drop zone's marker (`perception_marker`);
`perception_fusion` combines their estimates over frames.

Geometry. A pixel (u, v) (column, row; integers at pixel centres) of depth d
(the distance along the optical axis, as MuJoCo renders it) is the point
    d [(u - cx) / fx, (v - cy) / fy, 1]
in the camera's (OpenCV) frame, and p_b + R_wb (t_bc + R_bc that) in the world.

The floor. Most of what either camera sees is floor: a plane fitted to it
in the camera's own frame tells the camera's height and tilt better than
the pose estimate does (whose attitude error, and the camera mount's, would
tilt every point about the camera). `see_floor` fits that plane and turns
the world so that it is z = 0; only the estimate's x, y and yaw remain.
Heights above the floor then come from depth alone, whatever the colours.
"""

import dataclasses
import functools
import math

import numpy as np

# A depth pixel's noise grows with the square of its range (stereo and
# time-of-flight sensors alike): sigma = k d^2, k from the data sheet.
# Floor points are those within this many sigmas (plus a floor of
# `FLOOR_TOLERANCE_M` for the pose estimate's own error) of the plane.
FLOOR_SIGMAS = 3.0
FLOOR_TOLERANCE_M = 0.02
# Before the first fit the pose estimate may be this far off in height.
FLOOR_SEARCH_M = 0.15
# A fit needs this share of the frame on the floor, and may correct the
# pose estimate's tilt by this much at most: more means the plane is not
# the floor (a wall filling the frame) or the estimate is broken.
MIN_FLOOR_FRACTION = 0.15
MAX_TILT_CORRECTION_RAD = np.deg2rad(8.0)
# Farther floor is left out of the fit: there the depth buffer's own
# resolution (centimetres at 7 m) and the noise (k d^2) swamp it.
MAX_FLOOR_RANGE_M = 4.0
FIT_STRIDE = 3


def rotation_from_quaternion(quaternion):
  """The rotation matrix of a unit quaternion (w, x, y, z)."""
  # Its arithmetic on Python floats: numpy's scalars give the same values
  # at several times the cost.
  w, x, y, z = (np.asarray(quaternion, dtype=float)
                / np.linalg.norm(quaternion)).tolist()
  return np.array([
      [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def camera_pose(camera, body_position, body_quaternion):
  """The camera's centre and its (OpenCV) axes in the world frame."""
  body_to_world = rotation_from_quaternion(body_quaternion)
  centre = (np.asarray(body_position, dtype=float)
            + body_to_world @ np.asarray(camera.position_in_body_m))
  return centre, body_to_world @ camera.rotation


def pixel_rays(camera, camera_to_world, u, v):
  """World directions (N, 3) of pixels (u, v), at unit optical depth."""
  u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
  in_camera = np.stack([(u - camera.cx_px) / camera.fx_px,
                        (v - camera.cy_px) / camera.fy_px,
                        np.ones_like(u)], axis=-1)
  return in_camera @ camera_to_world.T


@functools.lru_cache(maxsize=8)
def _unit_depth_rays(camera):
  """(H, W, 3) camera-frame rays of every pixel, at unit optical depth."""
  v, u = np.mgrid[0:camera.height_px, 0:camera.width_px].astype(float)
  rays = np.stack([(u - camera.cx_px) / camera.fx_px,
                   (v - camera.cy_px) / camera.fy_px, np.ones_like(u)], -1)
  rays.setflags(write=False)
  return rays


# The fit's pixels: every FIT_STRIDE-th each way.
_FIT_SAMPLE = (slice(1, None, FIT_STRIDE), slice(1, None, FIT_STRIDE))


@functools.lru_cache(maxsize=8)
def _fit_rays(camera):
  """`_unit_depth_rays` at the fit's pixels, as a contiguous array (a
  product with it reads it at half the cost of the strided view)."""
  rays = np.ascontiguousarray(_unit_depth_rays(camera)[_FIT_SAMPLE])
  rays.setflags(write=False)
  return rays


def depth_sigma_m(depth_m, depth_noise_m_per_m2):
  """The data sheet's depth noise at each range (m)."""
  return depth_noise_m_per_m2 * np.square(depth_m)


def quantile(values, q):
  """A value of `values` at quantile q; np.median's overhead is 30 us."""
  k = int(round(q * (values.size - 1)))
  return float(np.partition(values, k)[k])


def median(values):
  """float(np.median(values)), the same float without its 20 us of
  overhead for float64 values (any shape): the middle value (or the two
  middle ones' mean) of their partition, summed from +0.0 as numpy's mean
  sums (so -0.0 medians come out +0.0), and NaN when any value is NaN.
  Other types, which np.median averages in their own precision, and no
  values at all, are np.median's."""
  values = np.asarray(values)
  if values.dtype != np.float64 or values.size == 0:
    return float(np.median(values))
  values = values.ravel()
  n = values.size
  half = n // 2
  middle = [half - 1, half] if n % 2 == 0 else [half]
  part = np.partition(values, middle + [n - 1])
  if math.isnan(part[n - 1]):
    return float(part[n - 1])
  if n % 2:
    return 0.0 + float(part[half])
  return (0.0 + float(part[half - 1]) + float(part[half])) / 2


@dataclasses.dataclass(frozen=True)
class FloorView:
  """One depth frame turned into points over a level floor at z = 0.

  `points_m` (H, W, 3) are in the world frame corrected by the floor fit;
  `height_m` (H, W) is each point's height above the floor; `sigma_m`
  (H, W) its depth noise; `floor` (H, W) marks the pixels on the fitted
  plane. `centre_m` and `camera_to_world` are the camera's corrected pose,
  which project floor points back into the image. `tilt_correction_rad` is
  how far the fit turned the pose estimate.

  `sigma_m`, `near`, `relative_m`, `points_m`, `height_m` and `floor` are
  whole-frame arrays computed when first read, from the depth, the pose
  estimate's camera axes, the plane and the levelling rotation: the
  floor-height estimate reads only the centre, every down frame, and the fit
  only every third pixel.
  """
  centre_m: np.ndarray
  camera_to_world: np.ndarray
  tilt_correction_rad: float
  depth_m: np.ndarray  # (H, W) the frame's depth.
  unit_rays: np.ndarray  # (H, W, 3) camera-frame rays at unit depth.
  estimated_camera_to_world: np.ndarray  # The pose estimate's camera axes.
  plane: np.ndarray  # z = a x + b y + c, relative to the camera.
  level: np.ndarray  # The rotation taking the plane's normal onto +z.
  depth_noise_m_per_m2: float  # The data sheet's, for `sigma_m`.

  @functools.cached_property
  def sigma_m(self):
    return depth_sigma_m(self.depth_m, self.depth_noise_m_per_m2)

  @functools.cached_property
  def near(self):
    """(H, W) bool: depth below MAX_FLOOR_RANGE_M."""
    return self.depth_m < MAX_FLOOR_RANGE_M

  @functools.cached_property
  def relative_m(self):
    """(H, W, 3) points from the camera, world axes (the pose estimate's)."""
    return _relative_points(self.depth_m, self.unit_rays,
                            self.estimated_camera_to_world)

  @functools.cached_property
  def points_m(self):
    return self.relative_m @ self.level.T + self.centre_m

  @functools.cached_property
  def height_m(self):
    return self.points_m[..., 2]

  @functools.cached_property
  def floor(self):
    relative, plane = self.relative_m, self.plane
    full_residual = (relative[..., 2] - relative[..., :2] @ plane[:2]
                     - plane[2])
    return self.near & (
        np.abs(full_residual) < FLOOR_TOLERANCE_M + FLOOR_SIGMAS * self.sigma_m)

  def project(self, camera, points_m):
    """Pixel (u, v) columns (N, 2) of world points (N, 3) in this frame."""
    local = (np.asarray(points_m, float) - self.centre_m) @ self.camera_to_world
    return np.stack([camera.cx_px + camera.fx_px * local[:, 0] / local[:, 2],
                     camera.cy_px + camera.fy_px * local[:, 1] / local[:, 2]],
                    axis=-1)


def see_floor(depth_m, camera, body_position, body_quaternion,
              depth_noise_m_per_m2):
  """The frame's points over the floor plane fitted to them, or None.

  None when too little of the frame is floor or the fit would turn the pose
  estimate by more than a broken estimate could explain.
  """
  depth = np.asarray(depth_m, dtype=float).reshape(camera.height_px,
                                                   camera.width_px)
  centre, camera_to_world = camera_pose(camera, body_position,
                                        body_quaternion)
  rays = _unit_depth_rays(camera)
  # The plane is fitted to every third pixel each way (about 1400 of
  # them, plenty for three numbers); `FloorView.floor` marks it in full.
  # Their points relative to the camera centre, in world axes, are those of
  # the whole frame's (`FloorView.relative_m`) at these pixels, and their
  # depth sigmas those of `FloorView.sigma_m` (elementwise products).
  sampled_depth = depth[_FIT_SAMPLE]
  rel = _relative_points(sampled_depth, _fit_rays(camera),
                         camera_to_world).reshape(-1, 3)
  sampled_depth = sampled_depth.ravel()
  sig = depth_sigma_m(sampled_depth, depth_noise_m_per_m2)
  in_range = sampled_depth < MAX_FLOOR_RANGE_M
  height = rel[:, 2]
  floor = in_range & (np.abs(height + centre[2])
                      < FLOOR_SEARCH_M + FLOOR_SIGMAS * sig)
  # np.column_stack's array (x, y, 1), filled without its list and copies.
  design = np.empty((len(rel), 3))
  design[:, :2] = rel[:, :2]
  design[:, 2] = 1.0
  plane = None
  for _ in range(3):
    if _fraction(floor) < MIN_FLOOR_FRACTION:
      return None
    # z = a x + b y + c over the floor points, relative to the camera, by
    # its normal equations. The rows are taken by their indices, the same
    # arrays as a boolean mask's at a fraction of its cost.
    rows = np.flatnonzero(floor)
    a = design.take(rows, axis=0)
    plane = np.linalg.solve(a.T @ a, a.T @ height.take(rows))
    residual = height - design @ plane
    fitted = floor
    floor = in_range & (
        np.abs(residual) < FLOOR_TOLERANCE_M + FLOOR_SIGMAS * sig)
    # The same points again would give the same plane and points: the
    # fit has settled.
    if np.array_equal(floor, fitted):
      break
  if _fraction(floor) < MIN_FLOOR_FRACTION:
    return None
  normal = np.array([-plane[0], -plane[1], 1.0])
  normal /= np.linalg.norm(normal)
  tilt = float(np.arccos(np.clip(normal[2], -1.0, 1.0)))
  if tilt > MAX_TILT_CORRECTION_RAD:
    return None
  level = _rotation_onto_z(normal)
  # The camera's height is its distance from the plane (c < 0 below it).
  camera_height_m = -plane[2] * normal[2]
  corrected_centre = np.array([centre[0], centre[1], camera_height_m])
  return FloorView(centre_m=corrected_centre,
                   camera_to_world=level @ camera_to_world,
                   tilt_correction_rad=tilt,
                   depth_m=depth,
                   unit_rays=rays, estimated_camera_to_world=camera_to_world,
                   plane=plane, level=level,
                   depth_noise_m_per_m2=depth_noise_m_per_m2)


def _fraction(mask):
  """mask.mean() of a boolean array: its count over its size, the same
  float (the count is summed exactly, then divided once)."""
  return np.count_nonzero(mask) / mask.size


def _relative_points(depth_m, unit_rays, camera_to_world):
  """Points (..., 3) of pixels' depths along their rays, from the camera in
  world axes. Each point is one row's product whatever the pixels around it
  (BLAS's kernel per row, checked on 300 random frames and poses of either
  camera), so the fit's sample equals the whole frame's at its pixels."""
  return (depth_m[..., None] * unit_rays) @ camera_to_world.T


def _rotation_onto_z(normal):
  """The smallest rotation taking the unit vector `normal` onto +z."""
  # np.cross(normal, e_z)'s products and differences, on floats; the norm
  # np.linalg.norm's own dot (a fused sum in BLAS) without its dispatch.
  n0, n1, n2 = normal.tolist()
  axis = np.array([n1 * 1.0 - n2 * 0.0, n2 * 0.0 - n0 * 1.0,
                   n0 * 0.0 - n1 * 0.0])
  sin = math.sqrt(float(axis.dot(axis)))
  cos = normal[2]
  if sin < 1e-12:
    return np.eye(3)
  k = axis / sin
  cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
  return np.eye(3) + sin * cross + (1 - cos) * cross @ cross
