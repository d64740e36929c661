"""Perception: the payload from the down camera, the passage from the front one.

Pure functions of one RGB image, the camera's calibration and the vehicle's
own pose estimate (the `quadcopter/position` and `quadcopter/orientation`
observations), as SPEC.md section 5 allows: nothing here reads the simulator.

Geometry. A pixel (u, v) (column, row; integers at pixel centres) looks along
    R_wb @ R_bc @ [(u - cx) / fx, (v - cy) / fy, 1]
from the camera centre p_b + R_wb @ position_in_body. The floor is z = 0.

Payload (paper: colour segmentation, contour, bounding box). The red blob is
segmented in HSV and its largest contour kept. Its pixels are cast
along their rays onto the floor: the payload's "shadow" under a lamp at the
camera. The shadow of each shape follows from its geometry in closed form,
which this module inverts for the size and position:
  - a box's top face (height W) casts a square scaled by Hc / (Hc - W) about
    the camera's foot (Hc: camera height);
  - a sphere's shadow is an ellipse whose radial extent gives the two rays
    tangent to it, hence its radius and centre;
  - a lying cylinder casts a strip whose width gives its cross-section (a
    circle, as for the sphere) and whose length its top line (height W).
Sizes come from coverage-weighted moments rather than from the bounding box:
at 1.6 m a 0.15 m payload spans 7 pixels, where a bounding box is off by a
pixel (15 %), while moments of anti-aliased pixels are good to a tenth.

Passage (paper: the gap between obstacle boundaries). The front camera looks
ahead (+x) and down at the barrier, which stands across the hall, its front
face the plane x = entrance. That face's base line (where blue meets the
floor nearest the camera) gives its distance; the front face's two inner
vertical edges, cast onto the face's plane, give the corridor's edges. Edges
are located to a fraction of a pixel by unmixing the colours of the pixels
they cross.
"""

import dataclasses

import cv2
import numpy as np

# -- Payload --------------------------------------------------------------

# Red in OpenCV's HSV (hue 0-180): the payload's hue is 0; the members'
# orange is about 16-21 and stays out.
RED_HUE_MAX = 6
RED_HUE_MIN_WRAPPED = 174
# Low enough to keep the payload's shaded sides (saturation about 225).
# Pixels it shares with the floor are weighed by `_payload_coverage`, out to
# one pixel beyond the mask.
PAYLOAD_MIN_SATURATION = 60
PAYLOAD_MIN_VALUE = 40
MIN_PAYLOAD_AREA_PX = 6  # Smaller red blobs are not a payload in view.
# The payload's green over its redness R - G: 0.13 for its rgba
# (0.85, 0.1, 0.1), up to 0.28 where the lit top saturates in red. Used to
# unmix its rim pixels from the floor, where an error of 0.1 costs 2 %.
PAYLOAD_GREEN_PER_REDNESS = 0.2
# A box's top face is lit by the camera's headlight and saturates in red; its
# sides, facing sideways, get the ambient light only (red about 90-130).
TOP_FACE_MIN_RED = 175
# Shape tests (see `_classify`). A lying cylinder is 1.2-1.8 diameters long;
# its shadow's aspect is at least 1.19 in the viewing conditions tested,
# a box's and a sphere's at most 1.08. The fourfold moment is 0.6 for a
# square and 0 for a disc: at least 0.42 for boxes, at most 0.13 for spheres.
CYLINDER_MIN_ASPECT = 1.13
BOX_MIN_SQUARENESS = 0.27


@dataclasses.dataclass(frozen=True)
class PayloadEstimate:
  """What the down camera makes of the payload, in the world frame.

  `width_m` is W_o: the box's edge or the cylinder's or sphere's diameter.
  `length_m` is the extent along the long axis (= width for box and sphere),
  `height_m` the top's height above the floor (= width for all three, as they
  lie). `yaw_rad` is the long axis' direction in (-pi/2, pi/2]: for a box
  the direction of an edge, within pi/4 of the x axis; 0 for a sphere.
  `pixel_area` is the blob's area in pixels (fractional at its rim).
  """
  position_xy_m: np.ndarray
  width_m: float
  length_m: float
  height_m: float
  shape: str
  yaw_rad: float
  pixel_area: float


# -- Passage --------------------------------------------------------------

# Blueness B - max(R, G): the walls' (0.15, 0.3, 0.85) under any shading is
# well above zero, grey floor and walls are zero, and the green zone, the red
# payload and the orange members are negative. A specular highlight adds the
# same white to all channels and leaves it unchanged.
MIN_WALL_BLUENESS = 25
# The front face's pixels are within this fraction of its blueness. The
# faces along the corridor, which the headlight grazes, are about half as
# blue (three quarters with the vehicle yawed by 0.5 rad); the default
# serves where they are not seen.
FRONT_FACE_TOLERANCE = 0.1
SIDE_FACE_MAX_FRACTION = 0.8
SIDE_FACE_DEFAULT_FRACTION = 0.47
# Pixels of the floor or the far walls: low saturation (HSV, 0-255).
FLOOR_MAX_SATURATION = 40
# Evidence needed: image columns showing the barrier's base, rows showing
# each inner edge.
MIN_BASE_COLUMNS = 4
MIN_EDGE_ROWS = 5
# Where walls meet the floor farther than this beyond the nearest, it is not
# the front face's base (see `_barrier_base`).
BASE_LINE_TOLERANCE_M = 0.1
# Rows of one edge, cast onto the front face, agree to about 0.01 m.
EDGE_MAX_SPREAD_M = 0.03


@dataclasses.dataclass(frozen=True)
class PassageEstimate:
  """The corridor ahead as the front camera sees it, in the world frame."""
  width_m: float  # W_p, between the walls' inner faces.
  centre_y_m: float  # World y of the corridor's centre line.
  entrance_x_m: float  # World x of the barrier's front face.


# -- Camera geometry ------------------------------------------------------


def rotation_from_quaternion(quaternion):
  """The rotation matrix of a unit quaternion (w, x, y, z)."""
  w, x, y, z = np.asarray(quaternion, dtype=float) / np.linalg.norm(quaternion)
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
  """World directions (N, 3), not normalised, of pixels (u, v)."""
  u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
  in_camera = np.stack([(u - camera.cx_px) / camera.fx_px,
                        (v - camera.cy_px) / camera.fy_px,
                        np.ones_like(u)], axis=-1)
  return in_camera @ camera_to_world.T


def _quantile(values, q):
  """A value of `values` at quantile q; np.median's overhead is 30 us."""
  k = int(round(q * (values.size - 1)))
  return float(np.partition(values, k)[k])


# -- Payload --------------------------------------------------------------


def segment_payload(image):
  """Mask (uint8, 0 or 255) of the payload's red, shaded sides included."""
  hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
  low = cv2.inRange(hsv, (0, PAYLOAD_MIN_SATURATION, PAYLOAD_MIN_VALUE),
                    (RED_HUE_MAX, 255, 255))
  high = cv2.inRange(hsv, (RED_HUE_MIN_WRAPPED, PAYLOAD_MIN_SATURATION,
                           PAYLOAD_MIN_VALUE), (180, 255, 255))
  return cv2.bitwise_or(low, high)


def detect_payload(image, camera, body_position, body_quaternion):
  """The payload seen by the down camera, or None if no whole blob is seen."""
  mask = segment_payload(image)
  contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL,
                                 cv2.CHAIN_APPROX_SIMPLE)
  if not contours:
    return None
  contour = max(contours, key=cv2.contourArea)
  x0, y0, w, h = cv2.boundingRect(contour)
  height_px, width_px = mask.shape
  if x0 == 0 or y0 == 0 or x0 + w == width_px or y0 + h == height_px:
    return None
  # The blob in a window one pixel wider, which holds its mixed edge pixels.
  blob = np.zeros((h + 2, w + 2), np.uint8)
  cv2.drawContours(blob, [contour], 0, 1, thickness=cv2.FILLED,
                   offset=(1 - x0, 1 - y0))
  if np.count_nonzero(blob) < MIN_PAYLOAD_AREA_PX:
    return None
  r0, c0 = y0 - 1, x0 - 1
  rgb = image[r0:r0 + h + 2, c0:c0 + w + 2].astype(np.float32)
  coverage, top = _payload_coverage(rgb, blob)

  centre, camera_to_world = camera_pose(camera, body_position,
                                        body_quaternion)
  camera_height_m = centre[2]
  rows, cols = np.nonzero(coverage > 0)
  rays = pixel_rays(camera, camera_to_world, cols + c0, rows + r0)
  down = -rays[:, 2]
  if camera_height_m <= 0 or np.any(down <= 0):
    return None
  # Where each pixel's ray meets the floor, and the floor area it covers
  # (height^2 / (fx fy |d_z|^3) for a ray d with unit depth).
  shadow = centre[:2] + rays[:, :2] * (camera_height_m / down)[:, None]
  area_weight = camera_height_m ** 2 / (
      camera.fx_px * camera.fy_px * down ** 3)
  silhouette = coverage[rows, cols] * area_weight
  top_face = top[rows, cols] * silhouette
  if top_face.sum() < 0.5 * silhouette.sum():
    # Too dim for a lit top (not seen in this arena's light): use it all.
    top_face = silhouette

  shape = _classify(shadow, silhouette, top_face)
  foot = centre[:2]
  if shape == 'box':
    position, width, yaw = _invert_box(shadow, top_face, foot,
                                       camera_height_m)
    length = width
  elif shape == 'sphere':
    position, width = _invert_sphere(shadow, silhouette, foot,
                                     camera_height_m)
    length, yaw = width, 0.0
  else:
    position, width, length, yaw = _invert_cylinder(shadow, silhouette, foot,
                                                    camera_height_m)
  if not 0 < width < camera_height_m:
    return None
  return PayloadEstimate(position_xy_m=position, width_m=float(width),
                         length_m=float(length), height_m=float(width),
                         shape=shape, yaw_rad=float(yaw),
                         pixel_area=float(coverage.sum()))


def _payload_coverage(rgb, blob):
  """Fraction of each pixel the payload covers, and whether it is top face.

  Inside the blob the payload covers the whole pixel. On its rim a pixel
  mixes payload and grey floor; the payload has almost no green, so the
  green missing against the nearby floor measures the mix, whatever the
  payload's shading.
  """
  red, green = rgb[..., 0], 0.5 * (rgb[..., 1] + rgb[..., 2])
  kernel = np.ones((3, 3), np.uint8)
  inner = cv2.erode(blob, kernel, borderType=cv2.BORDER_CONSTANT,
                    borderValue=0)
  rim = cv2.dilate(blob, kernel) - inner
  # The floor's brightness beside each pixel: the brightest green around it.
  floor = cv2.dilate(green, np.ones((5, 5), np.uint8))
  unmixed = green - PAYLOAD_GREEN_PER_REDNESS * np.maximum(red - green, 0.0)
  mix = np.clip(1.0 - unmixed / np.maximum(floor, 1.0), 0.0, 1.0)
  coverage = np.where(inner > 0, 1.0, mix * (rim > 0)).astype(np.float32)
  top = (red >= TOP_FACE_MIN_RED).astype(np.float32)
  return coverage, top


def _moments(points, weights):
  total = weights.sum()
  mean = weights @ points / total
  centred = points - mean
  covariance = (centred * weights[:, None]).T @ centred / total
  return total, mean, centred, covariance


def _aspect(covariance):
  low, high = np.linalg.eigvalsh(covariance)
  return np.sqrt(high / max(low, 1e-30))


def _classify(shadow, silhouette, top_face):
  """'box', 'cylinder' or 'sphere' from the shadow and its top-lit part.

  Only a cylinder is long both in outline and in its top-lit part: a box's
  sides, seen from off its top, stretch its outline but not its top face,
  and a sphere's top-lit part is lopsided when seen from off its top while
  its outline stays round. A box's outline is square-cornered, a sphere's
  round, which the fourfold moment |sum w (z - mean)^4| tells apart.
  """
  _, _, centred, covariance = _moments(shadow, silhouette)
  aspect = min(_aspect(covariance), _aspect(_moments(shadow, top_face)[3]))
  if aspect >= CYLINDER_MIN_ASPECT:
    return 'cylinder'
  z = centred[:, 0] + 1j * centred[:, 1]
  squareness = (np.abs(silhouette @ z ** 4) * silhouette.sum()
                / (silhouette @ np.abs(z) ** 2) ** 2)
  return 'box' if squareness >= BOX_MIN_SQUARENESS else 'sphere'


def _invert_box(shadow, top_face, foot, camera_height_m):
  """Edge, centre and yaw of a box from the shadow of its top face."""
  total, mean, centred, _ = _moments(shadow, top_face)
  scaled_edge = np.sqrt(total)  # The shadow's edge: W Hc / (Hc - W).
  edge = scaled_edge * camera_height_m / (camera_height_m + scaled_edge)
  scale = camera_height_m / (camera_height_m - edge)
  position = foot + (mean - foot) / scale
  # A square's fourth moment sum((z - mean)^4) points at 4 yaw + pi.
  z = centred[:, 0] + 1j * centred[:, 1]
  yaw = (np.angle(top_face @ z ** 4) - np.pi) / 4
  yaw = (yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4
  return position, edge, yaw


def _tangent_circle(lo_m, hi_m, camera_height_m):
  """Radius and centre offset of a floor-resting circle from its shadow.

  In a vertical plane through the camera (at offset 0, height Hc), a circle
  of radius r resting on the floor casts the shadow [lo, hi]; the two rays
  through lo and hi are tangent to it.
  """
  a_lo = np.arctan2(lo_m, camera_height_m)
  a_hi = np.arctan2(hi_m, camera_height_m)
  half, mid = (a_hi - a_lo) / 2, (a_hi + a_lo) / 2
  radius = camera_height_m * np.sin(half) / (np.sin(half) + np.cos(mid))
  return radius, radius / np.sin(half) * np.sin(mid)


def _invert_sphere(shadow, silhouette, foot, camera_height_m):
  """Diameter and centre of a sphere from its elliptic shadow."""
  _, mean, _, covariance = _moments(shadow, silhouette)
  offset = mean - foot
  distance = np.linalg.norm(offset)
  radial = offset / distance if distance > 1e-9 else np.array([1.0, 0.0])
  # An ellipse's variance along a principal axis is a^2 / 4.
  semi_axis = 2 * np.sqrt(radial @ covariance @ radial)
  radius, centre = _tangent_circle(distance - semi_axis, distance + semi_axis,
                                   camera_height_m)
  return foot + radial * centre, 2 * radius


def _invert_cylinder(shadow, silhouette, foot, camera_height_m):
  """Diameter, length, centre and yaw of a lying cylinder from its shadow."""
  _, mean, centred, covariance = _moments(shadow, silhouette)
  values, vectors = np.linalg.eigh(covariance)
  axis = vectors[:, 1]
  if axis[0] < 0:
    axis = -axis
  side = np.array([-axis[1], axis[0]])
  along, across = centred @ axis, centred @ side
  # A uniform strip's variance is extent^2 / 12; measure the width on the
  # middle half, clear of the rounded ends.
  length_shadow = np.sqrt(12 * values[1])
  middle = np.abs(along) < length_shadow / 4
  band = silhouette[middle]
  across_mean = band @ across[middle] / band.sum()
  width_shadow = np.sqrt(12 * band @ (across[middle] - across_mean) ** 2
                         / band.sum())
  foot_along = (foot - mean) @ axis
  foot_across = (foot - mean) @ side
  radius, centre_across = _tangent_circle(
      across_mean - width_shadow / 2 - foot_across,
      across_mean + width_shadow / 2 - foot_across, camera_height_m)
  diameter = 2 * radius
  # Along the axis the far end is the top line's (height W), the near end,
  # if the camera is past it, the end's bottom on the floor.
  scale = camera_height_m / (camera_height_m - diameter)
  ends = []
  for end in (-length_shadow / 2, length_shadow / 2):
    faces_away = (end - foot_along) * np.sign(end) > 0
    ends.append(foot_along + (end - foot_along) / scale if faces_away
                else end)
  centre_along = (ends[0] + ends[1]) / 2
  position = (mean + axis * centre_along
              + side * (foot_across + centre_across))
  yaw = np.arctan2(axis[1], axis[0])  # In [-pi/2, pi/2], as axis x >= 0.
  if yaw <= -np.pi / 2:
    yaw += np.pi
  return position, diameter, ends[1] - ends[0], yaw


# -- Passage --------------------------------------------------------------


def detect_passage(image, camera, body_position, body_quaternion):
  """The corridor seen by the front camera, or None if no gap is seen.

  The barrier's base line, where its blue meets the floor nearest the
  camera, gives the front face's distance once cast on the floor. Each flat
  face has one colour here (directional light, no shadows), so the front
  face is told from the faces along the corridor by its colour just above
  that line. The end of the front face's run from each image border, row by
  row, is a wall's inner edge, which is cast onto the front face's plane.
  None when the base, either edge, or agreement between an edge's rows is
  missing (an edge out of view or hidden).
  """
  rgb = image.astype(np.float32)
  green = rgb[..., 1]
  blueness = rgb[..., 2] - np.maximum(rgb[..., 0], green)
  wall = blueness > MIN_WALL_BLUENESS
  hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
  # What may lie beyond a wall's edge or below its base: floor and far walls
  # (grey) or other wall faces. A member, the payload or the green zone
  # there may hide the edge, so those lines are dropped.
  clear = (hsv[..., 1] <= FLOOR_MAX_SATURATION) | wall
  centre, camera_to_world = camera_pose(camera, body_position,
                                        body_quaternion)

  base = _barrier_base(blueness, green, wall, clear, camera, centre,
                       camera_to_world)
  if base is None:
    return None
  entrance_x_m, base_line, colours = base
  front = np.abs(blueness - colours.front) < (
      FRONT_FACE_TOLERANCE * colours.front)
  edges_y = []
  for flip in (False, True):  # The left wall (+y) first, then the right.
    cols = slice(None, None, -1) if flip else slice(None)
    edge = _front_edge(blueness[:, cols], green[:, cols], front[:, cols],
                       clear[:, cols], colours)
    if edge is None:
      return None
    edge_rows, edge_cols = edge
    if flip:
      edge_cols = front.shape[1] - 1 - edge_cols
    # Above the base line, where the edge is the front face's and not the
    # floor's.
    above = edge_rows < base_line(edge_cols) - 1.5
    if above.sum() < MIN_EDGE_ROWS:
      return None
    rays = pixel_rays(camera, camera_to_world, edge_cols[above],
                      edge_rows[above])
    # Cast onto the front face's plane, x = entrance.
    t = (entrance_x_m - centre[0]) / rays[:, 0]
    edge_y = centre[1] + t * rays[:, 1]
    median_y = _quantile(edge_y, 0.5)
    # The rows of one straight edge agree; rows that do not saw something
    # else (the run cut short by an occluder, or no edge in view).
    if _quantile(np.abs(edge_y - median_y), 0.5) > EDGE_MAX_SPREAD_M:
      return None
    edges_y.append(median_y)
  left_y, right_y = edges_y
  if left_y <= right_y:
    return None
  return PassageEstimate(width_m=left_y - right_y,
                         centre_y_m=(left_y + right_y) / 2,
                         entrance_x_m=entrance_x_m)


@dataclasses.dataclass(frozen=True)
class _WallColours:
  front: float  # Blueness of the front face.
  green_per_blueness: float  # The walls' green over blueness, any shading.


def _floor_x(camera, centre, camera_to_world, cols, rows):
  """World x where pixels' rays meet the floor; None if one misses it."""
  rays = pixel_rays(camera, camera_to_world, cols, rows)
  if np.any(rays[:, 2] >= 0):
    return None
  return centre[0] - centre[2] * rays[:, 0] / rays[:, 2]


def _barrier_base(blueness, green, wall, clear, camera, centre,
                  camera_to_world):
  """The barrier's front face: its world x, base line and colour.

  The base line is returned as a function image column -> row.
  """
  height_px = wall.shape[0]
  lowest = height_px - 1 - np.argmax(wall[::-1], axis=0)
  cols = np.nonzero(wall.any(axis=0) & (lowest > 2)
                    & (lowest + 3 < height_px))[0]
  low = lowest[cols]
  # The wall must stand on visible floor: not where a member or the payload
  # hides its base.
  seen = clear[low + 2, cols] & clear[low + 3, cols]
  cols, low = cols[seen], low[seen]
  if cols.size < MIN_BASE_COLUMNS:
    return None
  x = _floor_x(camera, centre, camera_to_world, cols, low + 0.5)
  if x is None:
    return None
  # The front face is the wall nearest the camera: the faces along the
  # corridor, and the front face's edges where they slant across the gap,
  # meet the floor (or end) farther away.
  nearest = np.partition(x, MIN_BASE_COLUMNS - 1)[MIN_BASE_COLUMNS - 1]
  on_base = x < nearest + BASE_LINE_TOLERANCE_M
  cols, low = cols[on_base], low[on_base]
  if cols.size < MIN_BASE_COLUMNS:
    return None
  # Its colour, two pixels above its base.
  face = blueness[low - 2, cols]
  colours = _WallColours(front=_quantile(face, 0.5),
                         green_per_blueness=_quantile(
                             green[low - 2, cols] / np.maximum(face, 1.0),
                             0.5))
  base_rows = _front_edge_positions(blueness[:, cols].T, green[:, cols].T,
                                    low, colours)
  x = _floor_x(camera, centre, camera_to_world, cols, base_rows)
  if x is None:
    return None
  # The base is a straight line in the image (a tilted one if the vehicle
  # rolls or yaws): fit row = mean + slope (column - mean).
  du = cols - cols.mean()
  slope = du @ (base_rows - base_rows.mean()) / max(du @ du, 1e-9)
  return (_quantile(x, 0.5),
          lambda col: base_rows.mean() + slope * (col - cols.mean()),
          colours)


def _front_edge_positions(blueness, green, last, colours):
  """Sub-pixel end, along each line, of a run of front face ending at `last`.

  A pixel at the end mixes front face, a face along the corridor and grey
  (floor or far wall). Grey is the only one with more green than the walls'
  own ratio to blueness, which gives its share; the rest of the blueness
  splits between front and side face. The front's shares over a window add
  up to the run's length.
  """
  lines = np.arange(blueness.shape[0])[:, None]
  window = last[:, None] + np.arange(-1, 4)
  b, g = blueness[lines, window], green[lines, window]
  grey_level = np.maximum(g[:, 2:].max(axis=1, keepdims=True), 1.0)
  wall = np.clip(1.0 - (g - colours.green_per_blueness * b) / grey_level,
                 0.0, 1.0)
  # The side face's own blueness (the light falls on the two walls' inner
  # faces differently): the least blue of the wall pixels past the edge, as
  # its mixes with the front face are bluer. Seen edge-on, it shows no pure
  # pixel, only mixes, which the bound keeps out.
  beyond, beyond_wall = b[:, 2:], wall[:, 2:]
  side_face = ((beyond_wall > 0.95) & (beyond > MIN_WALL_BLUENESS)
               & (beyond < SIDE_FACE_MAX_FRACTION * colours.front))
  side = (float(beyond[side_face].min()) if side_face.any()
          else SIDE_FACE_DEFAULT_FRACTION * colours.front)
  share = np.clip((b - wall * side) / (colours.front - side), 0.0, wall)
  return last - 1.5 + share.sum(axis=1)


def _front_edge(blueness, green, front, clear, colours):
  """Rows and sub-pixel columns where the left-hand wall's front face ends.

  The run of front face starts at the image's left border.
  """
  width_px = front.shape[1]
  stop = np.argmax(~front, axis=1)  # The first pixel past the run.
  valid = front[:, 0] & (stop > 1) & (stop + 2 < width_px)
  valid[valid] &= (clear[valid, stop[valid] + 1]
                   & clear[valid, stop[valid] + 2])
  rows = np.nonzero(valid)[0]
  if rows.size < MIN_EDGE_ROWS:
    return None
  return rows, _front_edge_positions(blueness[rows], green[rows],
                                     stop[rows] - 1, colours)
