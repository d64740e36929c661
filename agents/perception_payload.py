"""What stands on the floor, seen by the down camera's depth, and the payload.

No hue is used to find or measure an object. An object is what stands above
the floor plane (`perception.see_floor`): each connected region of raised
depth pixels is one. Depth and image then measure it together:
  - depth tells which pixels are the object and which are floor around it,
    how high its top stands, and whether that top is flat (a box);
  - the image tells where its outline falls within a pixel: a rim pixel
    mixes the object's colour and the floor's, whatever they are, and the
    mix is its coverage. At 1.6 m a 0.15 m payload spans 7 pixels, where
    an outline quantised to whole pixels is off by 15 %.
The covered pixels, cast along their rays onto the floor, are the object's
"shadow" under a lamp at the camera, which this module inverts in closed
form for each shape:
  - a box's top face (height W, flat in depth) casts a square scaled by
    Hc / (Hc - W) about the camera's foot (Hc: camera height); its edge is
    that height, measured by depth;
  - a sphere's shadow is an ellipse whose radial extent gives the two rays
    tangent to it, hence its radius and centre;
  - a lying cylinder casts a strip whose width gives its cross-section (a
    circle, as for the sphere) and whose length its top line.
Shapes: only a lying cylinder (1.2-1.8 diameters long) has a long outline;
a box's outline is square-cornered, a sphere's round, which the fourfold
moment |sum w (z - mean)^4| of the shadow tells apart.

The payload is the object nearest the brief's nominal pickup; the others are
distractors. Every payload stands as high as it is wide (a cube, a sphere, a
lying cylinder), and an object that does not is a distractor wherever it lies:
a flat box or a low upright cylinder read as a 0.12 m cylinder stands 0.08 m
(random_any 121999420 and 525698223 realistic: the payload rolled out of view
at the take-off, and the agent went down on such a box by the pickup). An object cut by the image border, or touching something near
the camera (a member), is not measured: it is reported as not seen.
"""

import dataclasses

import cv2
import numpy as np

from agents import perception

# Objects stand this high at least (or this many smoothed depth sigmas).
MIN_OBJECT_HEIGHT_M = 0.03
OBJECT_SIGMAS = 3.0
# A 5 x 5 median leaves about this share of a pixel's depth noise.
MEDIAN_NOISE_FRACTION = 0.3
# Anything taller is not a payload but the vehicle's own members, or a wall.
MAX_OBJECT_HEIGHT_M = 0.45
MIN_OBJECT_PX = 8
# The flat top of a box: pixels within this share of its height of the top.
TOP_FRACTION = 0.85
# Colours closer than this (8-bit levels, over the three channels) do not
# tell object from floor: the rim is then taken from depth alone.
MIN_CONTRAST_LEVELS = 30.0
# A lying cylinder's outline is at least 1.2 diameters long; a box's and a
# sphere's, as cast, at most 1.08. The fourfold moment is 0.6 for a square
# and 0 for a disc: at least 0.42 for boxes, at most 0.13 for spheres.
CYLINDER_MIN_ASPECT = 1.13
BOX_MIN_SQUARENESS = 0.27
# A payload's measured top stands at least this share of its width (frames
# of payloads in realistic missions: 0.86 and more, but for two of a box
# misread as a sphere from far aside, 0.67; the flat box distractor 0.59-0.67);
# a box's top face spans at most this many edges (payloads 1.07, the flat
# distractor 2.2).
MIN_TOP_OF_WIDTH = 0.75
MAX_TOP_FACE_OF_EDGE = 1.4
MIN_FACE_PX = 9


@dataclasses.dataclass(frozen=True)
class PayloadEstimate:
  """An object on the floor as one down-camera frame sees it (world frame).

  `width_m` is W_o: the box's edge or the cylinder's or sphere's diameter.
  `length_m` is the extent along the long axis (= width for box and
  sphere), `height_m` the top's height above the floor. `yaw_rad` is the
  long axis' direction in (-pi/2, pi/2]: for a box the direction of an
  edge, within pi/4 of the x axis; 0 for a sphere. `position_sigma_m` and
  `width_sigma_m` are this frame's one-sigma errors; `shape_margin` how far
  the shape tests were from their thresholds (0: on the edge, 1: far).
  `pixel_area` is the outline's area in pixels (fractional at its rim).
  """
  position_xy_m: np.ndarray
  width_m: float
  length_m: float
  height_m: float
  shape: str
  yaw_rad: float
  pixel_area: float
  position_sigma_m: float = 0.0
  width_sigma_m: float = 0.0
  shape_margin: float = 1.0
  frames: int = 1  # Frames combined into this estimate (`beliefs`).
  # Whether it stands as high as it is wide, as a payload does; False: a
  # distractor, never taken for the payload.
  payload_shaped: bool = True


def detect_payload(image, depth_m, camera, body_position, body_quaternion,
                   pickup_xy_m, depth_noise_m_per_m2=0.0,
                   image_noise_levels=0.0, pose_sigma_m=0.0, like=None,
                   floor_map=None):
  """The object nearest the nominal pickup, or None if it is not wholly seen.

  `pose_sigma_m` is the pose estimate's horizontal error from one frame to
  the next; it moves the whole view, so it adds to the position's sigma.
  `like` (width_m, shape, tolerance): only an object of that shape and a
  width within that fraction of it may be the payload (`nearest_object`).
  `floor_map` (a `floor_map.FloorMap`), if given, is shown the frame too.
  """
  frame = perception.see_floor(depth_m, camera, body_position,
                               body_quaternion, depth_noise_m_per_m2)
  if frame is None:
    return None
  if floor_map is not None:
    floor_map.observe(frame)
  objects, cut = detect_objects(image, frame, camera, image_noise_levels)
  payload = nearest_object(objects, cut, pickup_xy_m, like)
  if payload is None or not pose_sigma_m:
    return payload
  return dataclasses.replace(payload, position_sigma_m=float(
      np.hypot(payload.position_sigma_m, pose_sigma_m)))


def detect_objects(image, frame, camera, image_noise_levels=0.0):
  """Every object standing wholly in view on the floor of a `FloorView`.

  Returns (objects, cut): the measured `PayloadEstimate`s, and the rough
  floor positions (N, 2) of regions seen only in part (cut by the border or
  touching a member), which are not measured.
  """
  height = frame.height_m.astype(np.float32)
  sigma = frame.sigma_m.astype(np.float32)
  # The median of 5 x 5 pixels keeps edges and removes single noisy depths.
  smooth = cv2.medianBlur(height, 5 if sigma.max() > 0 else 3)
  threshold = np.maximum(MIN_OBJECT_HEIGHT_M,
                         OBJECT_SIGMAS * MEDIAN_NOISE_FRACTION * sigma)
  near = smooth >= MAX_OBJECT_HEIGHT_M
  raised = ((smooth > threshold) & ~near).astype(np.uint8)
  count, labels, stats, _ = cv2.connectedComponentsWithStats(raised,
                                                             connectivity=8)
  near_ring = cv2.dilate(near.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
  rgb = np.asarray(image, dtype=np.float32)
  objects, cut = [], []
  rows_px, cols_px = height.shape
  for label in range(1, count):
    x0, y0, w, h, area = stats[label]
    if area < MIN_OBJECT_PX:
      continue
    # Two pixels of margin hold the rim's mixed pixels and the floor beside.
    at_border = x0 < 2 or y0 < 2 or x0 + w > cols_px - 2 or y0 + h > rows_px - 2
    window = (slice(max(y0 - 3, 0), y0 + h + 3),
              slice(max(x0 - 3, 0), x0 + w + 3))
    region = labels[window] == label
    if at_border or np.any(near_ring[window] & region):
      cut.append(frame.points_m[window][region][:, :2].mean(axis=0))
      continue
    estimate = _measure(rgb[window], region, height[window], smooth[window],
                        sigma[window], frame, camera, window,
                        image_noise_levels)
    if estimate is not None:
      objects.append(estimate)
  return objects, np.array(cut).reshape(-1, 2)


def nearest_object(objects, cut, pickup_xy_m, like=None):
  """The payload-shaped object nearest `pickup_xy_m`; None if a cut region
  is nearer.

  With `like` (width_m, shape or None for any, tolerance as a fraction of
  the width), only objects of that shape and width are candidates: from
  high up, distractors lie in view, and the payload's size and shape as
  seen before tell it from them (a cut region may then be anything: it is
  not counted).
  """
  pickup = np.asarray(pickup_xy_m, float)
  objects = [o for o in objects if o.payload_shaped]
  if like is not None:
    width_m, shape, tolerance = like
    objects = [o for o in objects if shape in (None, o.shape)
               and abs(o.width_m - width_m) <= tolerance * width_m]
    cut = ()
  best = min(objects, default=None,
             key=lambda o: np.linalg.norm(o.position_xy_m - pickup))
  if best is None:
    return None
  best_distance = np.linalg.norm(best.position_xy_m - pickup)
  if len(cut) and np.min(np.linalg.norm(cut - pickup, axis=1)) < best_distance:
    return None  # The payload may be the one only partly seen.
  return best


# -- One object -----------------------------------------------------------


def _coverage(rgb, region):
  """Fraction of each pixel of the window the object covers.

  Inside the region (eroded) the object covers the whole pixel, outside its
  dilation none. A pixel between mixes the object's colour nearby and the
  floor's nearby; its coverage is where it lies on the line between them.
  Returns the coverage and the contrast (levels) it was measured with.
  """
  region8 = region.astype(np.uint8)
  kernel = np.ones((3, 3), np.uint8)
  inner = cv2.erode(region8, kernel, borderType=cv2.BORDER_CONSTANT,
                    borderValue=0).astype(np.float32)
  grown = cv2.dilate(region8, kernel)
  floor = (cv2.dilate(grown, kernel) == 0).astype(np.float32)
  # Colour of the object and of the floor near each pixel: averages of their
  # pixels within 2 (object) or 3 (floor) pixels.
  object_colour = _local_mean(rgb, inner, 5)
  floor_colour = _local_mean(rgb, floor, 9)
  step = object_colour - floor_colour
  contrast2 = np.sum(step * step, axis=-1)
  mix = np.sum((rgb - floor_colour) * step, axis=-1) / np.maximum(
      contrast2, 1.0)
  rim = (grown > 0) & (inner == 0)
  coverage = np.where(inner > 0, 1.0, np.where(rim, np.clip(mix, 0, 1), 0.0))
  contrast = float(np.sqrt(np.median(contrast2[rim]))) if rim.any() else 0.0
  if contrast < MIN_CONTRAST_LEVELS:
    coverage = region.astype(np.float64)
  return coverage, contrast


def _local_mean(rgb, weight, size):
  blur = lambda a: cv2.blur(a, (size, size), borderType=cv2.BORDER_REPLICATE)
  total = blur(weight)
  # Where no such pixel is near, the window's own mean of them.
  fallback = (rgb * weight[..., None]).sum(axis=(0, 1)) / max(weight.sum(), 1)
  mean = blur(rgb * weight[..., None]) / np.maximum(total, 1e-6)[..., None]
  return np.where((total > 1e-6)[..., None], mean, fallback)


def _measure(rgb, region, height, smooth, sigma, frame, camera, window,
             image_noise_levels):
  """Shape, size, position and their errors of one object in a window."""
  coverage, contrast = _coverage(rgb, region)
  rows, cols = np.nonzero(coverage > 0)
  r0, c0 = window[0].start, window[1].start
  rays = perception.pixel_rays(camera, frame.camera_to_world, cols + c0,
                               rows + r0)
  down = -rays[:, 2]
  camera_height_m = frame.centre_m[2]
  if camera_height_m <= 0 or np.any(down <= 0):
    return None
  # Where each pixel's ray meets the floor, and the floor area it covers
  # (height^2 / (fx fy |d_z|^3) for a ray d of unit optical depth).
  shadow = frame.centre_m[:2] + rays[:, :2] * (camera_height_m / down)[:, None]
  area_weight = camera_height_m ** 2 / (camera.fx_px * camera.fy_px
                                        * down ** 3)
  silhouette = coverage[rows, cols] * area_weight
  top = perception.quantile(smooth[region], 0.9)
  on_top = region & (smooth > TOP_FRACTION * top)
  pixel_m = camera_height_m / camera.fx_px
  # One rim pixel's coverage error, from image noise over the contrast;
  # without contrast, a whole pixel's quantisation.
  rim_px = max(float(np.sum((coverage > 0) & (coverage < 1))), 1.0)
  rim_error = (image_noise_levels / max(contrast, 1.0)
               if contrast >= MIN_CONTRAST_LEVELS else np.sqrt(1 / 12))
  outline_sigma_m = pixel_m * rim_error / np.sqrt(rim_px) * 4
  depth_sigma = float(np.sqrt(np.mean(np.square(sigma[on_top]))))

  shape, margin = _classify(shadow, silhouette,
                            frame.points_m[window][on_top][:, :2])
  foot = frame.centre_m[:2]
  if shape == 'box':
    edge = float(np.median(height[on_top]))
    n_top = int(on_top.sum())
    top_points = frame.points_m[window][on_top]
    # A square face's variance along its diagonal, as along an edge, is
    # edge^2 / 12 (too few points on top, from high up, tell nothing).
    face_m = (np.sqrt(12 * np.linalg.eigvalsh(np.cov(top_points[:, :2].T))[-1])
              if n_top >= MIN_FACE_PX else edge)
    payload_shaped = face_m <= MAX_TOP_FACE_OF_EDGE * edge
    position, yaw = _box_centre(shadow, silhouette, top_points)
    width, length = edge, edge
    width_sigma = np.hypot(depth_sigma / np.sqrt(n_top), 0.002)
    # The top face's centroid is of pixel-centre samples, whose rim moves it
    # by a fraction of a pixel: at most 1.1 cm with 2.3 cm pixels and 49 on
    # top (a 0.15 m box from 1.6 m), about pixel / (2 n^(1/4)).
    position_sigma = np.hypot(pixel_m / (2 * n_top ** 0.25),
                              depth_sigma / np.sqrt(n_top))
  elif shape == 'sphere':
    position, width = _invert_sphere(shadow, silhouette, foot,
                                     camera_height_m)
    length, yaw = width, 0.0
    width_sigma = np.hypot(2 * outline_sigma_m, 0.002)
    position_sigma = outline_sigma_m
    payload_shaped = top >= MIN_TOP_OF_WIDTH * width
  else:
    position, width, length, yaw = _invert_cylinder(shadow, silhouette, foot,
                                                    camera_height_m)
    width_sigma = np.hypot(2 * outline_sigma_m, 0.002)
    position_sigma = outline_sigma_m
    payload_shaped = top >= MIN_TOP_OF_WIDTH * width
  if not 0 < width < min(camera_height_m, MAX_OBJECT_HEIGHT_M):
    return None
  position_sigma = float(np.hypot(position_sigma, 0.002))
  return PayloadEstimate(
      position_xy_m=np.asarray(position, float), width_m=float(width),
      length_m=float(length), height_m=float(width), shape=shape,
      yaw_rad=float(yaw), pixel_area=float(coverage.sum()),
      position_sigma_m=position_sigma, width_sigma_m=float(width_sigma),
      shape_margin=margin, payload_shaped=bool(payload_shaped))


def _moments(points, weights):
  total = weights.sum()
  mean = weights @ points / total
  centred = points - mean
  covariance = (centred * weights[:, None]).T @ centred / total
  return total, mean, centred, covariance


def _aspect(covariance):
  low, high = np.linalg.eigvalsh(covariance)
  return float(np.sqrt(high / max(low, 1e-30)))


def _classify(shadow, silhouette, top_xy):
  """'box', 'cylinder' or 'sphere', and how clear the call was (0-1).

  Only a cylinder is long both in outline and in its top (the points near
  its full height, from depth): a box's sides, seen from off its top,
  stretch its outline but not its top face.
  """
  _, _, centred, covariance = _moments(shadow, silhouette)
  aspect = _aspect(covariance)
  if len(top_xy) >= 3:
    aspect = min(aspect, _aspect(np.cov(top_xy.T)))
  if aspect >= CYLINDER_MIN_ASPECT:
    return 'cylinder', float(min(1.0, (aspect - CYLINDER_MIN_ASPECT) / 0.07))
  z = centred[:, 0] + 1j * centred[:, 1]
  squareness = (np.abs(silhouette @ z ** 4) * silhouette.sum()
                / (silhouette @ np.abs(z) ** 2) ** 2)
  margin = float(min(1.0, abs(squareness - BOX_MIN_SQUARENESS) / 0.14,
                     (CYLINDER_MIN_ASPECT - aspect) / 0.05))
  return ('box' if squareness >= BOX_MIN_SQUARENESS else 'sphere'), margin


def _box_centre(shadow, silhouette, top_points):
  """A box's centre, from its top face's points, and its outline's yaw.

  The outline is the top face's shadow plus the sides seen beyond it, which
  would pull its centroid; the top face's own points (depth) do not.
  """
  _, _, centred, _ = _moments(shadow, silhouette)
  z = centred[:, 0] + 1j * centred[:, 1]
  # A square's fourth moment sum((z - mean)^4) points at 4 yaw + pi.
  yaw = (np.angle(silhouette @ z ** 4) - np.pi) / 4
  yaw = (yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4
  return top_points[:, :2].mean(axis=0), yaw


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


# -- The payload carried in the cage --------------------------------------

# The members cross the carried payload in the down camera's view: where
# they stand higher than any payload they cut it, and closing with this
# kernel joins it again; where lower, they are thin (a few pixels), and
# opening with it takes them away. The payload is ten or more pixels across.
CARRIED_KERNEL_PX = 5


@dataclasses.dataclass(frozen=True)
class CarriedPayload:
  """Where the carried payload's top is, as one down-camera frame sees it.

  `position_xy_m` is the centre of its top (the box's face, the sphere's or
  the lying cylinder's crown) in the world frame of the pose estimate the
  frame was placed with: against another thing seen in the same frame (the
  drop zone's marker) the pose estimate's error cancels.
  """
  position_xy_m: np.ndarray
  top_height_m: float
  sigma_m: float


def locate_carried_payload(frame, camera, body_position, width_m):
  """The carried payload's top in a `FloorView`, or None if not made out.

  The payload hangs under the hub: of what stands above the floor, once
  the thin members are opened away, it is the region nearest the hub's
  foot, within the payload's width (`width_m`, the grasp's estimate) of it.
  """
  height = frame.height_m
  raised = (height > MIN_OBJECT_HEIGHT_M) & (height < MAX_OBJECT_HEIGHT_M)
  kernel = cv2.getStructuringElement(
      cv2.MORPH_ELLIPSE, (CARRIED_KERNEL_PX, CARRIED_KERNEL_PX))
  joined = cv2.morphologyEx(raised.astype(np.uint8), cv2.MORPH_CLOSE, kernel)
  opened = cv2.morphologyEx(joined, cv2.MORPH_OPEN, kernel)
  count, labels = cv2.connectedComponents(opened, connectivity=8)
  foot_xy = np.asarray(body_position, float)[:2]
  best, best_distance = None, np.inf
  for label in range(1, count):
    region = labels == label
    distance = float(np.linalg.norm(
        frame.points_m[region][:, :2].mean(axis=0) - foot_xy))
    if distance < best_distance:
      best, best_distance = region, distance
  if best is None or best_distance > width_m:
    return None
  best &= raised  # What the closing joined across is not the payload.
  top = perception.quantile(height[best], 0.9)
  crown = best & (height > TOP_FRACTION * top)
  points = frame.points_m[crown]
  if len(points) < MIN_OBJECT_PX:
    return None
  # The crown's centroid: a pixel's quantisation and the depth noise, each
  # averaged over its pixels, and a quarter pixel for where the crown's
  # edge falls (a sphere's seen from off its top shifts).
  pixel_m = (frame.centre_m[2] - top) / camera.fx_px
  depth_sigma = float(np.sqrt(np.mean(np.square(frame.sigma_m[crown]))))
  sigma = float(np.hypot(np.hypot(pixel_m, depth_sigma) / np.sqrt(len(points)),
                         0.25 * pixel_m))
  return CarriedPayload(position_xy_m=points[:, :2].mean(axis=0),
                        top_height_m=float(top), sigma_m=sigma)
