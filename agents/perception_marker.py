"""The drop zone's marker, found in the down camera's image by its pattern.

The marker lies flat on the floor: a black disc of radius 0.22 m inside a
white ring out to 0.30 m (the drop zone). It is found by contrast and shape,
never by hue: the image, made grey, is resampled onto a grid on the floor
plane around where the brief puts the zone (a top view, in which the marker
is a true circle of known size wherever the camera is), and the ring's
pattern is matched there by normalised correlation, which no floor colour,
light or exposure changes. What stands above the floor in depth (the
carried payload, the members) is masked out, not matched.
"""

import dataclasses

import cv2
import numpy as np

from agents import perception
from agents import perception_payload

# The agreed marker: black within INNER, white out to OUTER (m).
MARKER_INNER_RADIUS_M = 0.22
MARKER_OUTER_RADIUS_M = 0.30
GRID_M = 0.01  # The top view's cell, about half a camera pixel at 1.5 m.
# Search this far beyond the brief's error around its centre.
SEARCH_MARGIN_M = 0.1
# Floor cells under something standing higher than this are hidden.
HIDDEN_ABOVE_M = 0.03
# A match needs this correlation and this share of the marker in view.
MIN_SCORE = 0.7
MIN_VISIBLE_FRACTION = 0.5
# Low over a marker already seen, with the carried payload over its centre:
# a light floor beside the white ring and the payload over the black disc
# leave a correlation of about 0.5 (seen 0.51-0.54).
PLACEMENT_MIN_SCORE = 0.4


@dataclasses.dataclass(frozen=True)
class MarkerEstimate:
  """The drop zone's centre as one frame sees it (world x, y)."""
  centre_xy_m: np.ndarray
  sigma_m: float
  score: float  # The pattern's correlation, 1 for a perfect match.
  visible_fraction: float


def _template():
  radius_cells = int(round(MARKER_OUTER_RADIUS_M / GRID_M))
  offsets = (np.arange(-radius_cells, radius_cells + 1)) * GRID_M
  r = np.hypot(*np.meshgrid(offsets, offsets))
  # The inner edge ramps over one cell, as the camera's pixels blur it.
  template = np.clip((r - MARKER_INNER_RADIUS_M) / GRID_M + 0.5, 0, 1)
  inside = r <= MARKER_OUTER_RADIUS_M
  return template.astype(np.float32), inside.astype(np.float32)


TEMPLATE, TEMPLATE_MASK = _template()


def detect_marker(image, depth_m, camera, body_position, body_quaternion,
                  brief_centre_xy_m, brief_error_m, depth_noise_m_per_m2=0.0,
                  pose_sigma_m=0.0):
  """The marker's centre near the brief's, or None if it is not seen.

  The pose estimate's error (`pose_sigma_m`) adds to the centre's sigma.
  """
  frame = perception.see_floor(depth_m, camera, body_position,
                               body_quaternion, depth_noise_m_per_m2)
  if frame is None:
    return None
  return marker_in_frame(image, frame, camera, brief_centre_xy_m,
                         brief_error_m, pose_sigma_m)


def marker_in_frame(image, frame, camera, brief_centre_xy_m, brief_error_m,
                    pose_sigma_m=0.0, min_score=MIN_SCORE):
  """`detect_marker` on a `FloorView` already made of the frame's depth.

  `min_score` is the correlation a match needs: less where the marker is
  known to lie within a few centimetres, in a window too small for a
  false match.
  """
  half = brief_error_m + MARKER_OUTER_RADIUS_M + SEARCH_MARGIN_M
  cells = int(np.ceil(half / GRID_M))
  offsets = np.arange(-cells, cells + 1) * GRID_M
  gx, gy = np.meshgrid(brief_centre_xy_m[0] + offsets,
                       brief_centre_xy_m[1] + offsets)
  floor_points = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], -1)
  uv = frame.project(camera, floor_points).reshape(gx.shape + (2,))
  map_u, map_v = uv[..., 0].astype(np.float32), uv[..., 1].astype(np.float32)
  grey = np.asarray(image, np.float32).mean(axis=-1)
  top = cv2.remap(grey, map_u, map_v, cv2.INTER_LINEAR,
                  borderMode=cv2.BORDER_CONSTANT, borderValue=-1.0)
  raised = cv2.remap(frame.height_m.astype(np.float32), map_u, map_v,
                     cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT,
                     borderValue=np.inf)
  seen = (top >= 0) & (raised < HIDDEN_ABOVE_M + 3 * perception.median(
      frame.sigma_m))
  if not seen.any():
    return None
  # Hidden cells take the seen cells' mean: they then neither match nor
  # oppose the pattern.
  filled = np.where(seen, top, top[seen].mean()).astype(np.float32)
  scores = cv2.matchTemplate(filled, TEMPLATE, cv2.TM_CCOEFF_NORMED,
                             mask=TEMPLATE_MASK)
  scores = np.nan_to_num(scores, nan=-1.0, posinf=-1.0, neginf=-1.0)
  visible = cv2.matchTemplate(seen.astype(np.float32), TEMPLATE_MASK,
                              cv2.TM_CCORR) / TEMPLATE_MASK.sum()
  scores = np.where(visible >= MIN_VISIBLE_FRACTION, scores, -1.0)
  row, col = np.unravel_index(int(np.argmax(scores)), scores.shape)
  score = float(scores[row, col])
  if score < min_score:
    return None
  d_row, d_col = _parabola_peak(scores, row, col)
  # The template's centre sits `cells_t` cells into its window.
  cells_t = TEMPLATE.shape[0] // 2
  centre = np.array([gx[0, 0] + (col + d_col + cells_t) * GRID_M,
                     gy[0, 0] + (row + d_row + cells_t) * GRID_M])
  # The peak's width is about the ring's (8 cm); noise and a poor match
  # move it by a share of that, a good match by a fraction of a cell.
  pixel_m = frame.centre_m[2] / camera.fx_px
  sigma = float(np.hypot(0.3 * GRID_M + 0.1 * pixel_m,
                         (1 - score) * (MARKER_OUTER_RADIUS_M
                                        - MARKER_INNER_RADIUS_M)))
  sigma = float(np.hypot(sigma, pose_sigma_m))
  return MarkerEstimate(centre_xy_m=centre, sigma_m=sigma, score=score,
                        visible_fraction=float(visible[row, col]))


@dataclasses.dataclass(frozen=True)
class PlacementError:
  """How far the carried payload is from the marker's centre (x, y; m).

  Both are seen in one down-camera frame and placed with one pose estimate,
  whose error therefore cancels: the vehicle moving by `offset_xy_m` brings
  the payload over the centre. `sigma_m` is the two's combined error.
  """
  offset_xy_m: np.ndarray
  sigma_m: float


def detect_placement_error(image, depth_m, camera, body_position,
                           body_quaternion, marker_xy_m, marker_error_m,
                           payload_width_m, depth_noise_m_per_m2=0.0):
  """The marker's centre less the carried payload's, or None if either is
  not seen in this frame (the vehicle low over the zone).

  The marker was seen from beside before: it lies within `marker_error_m`
  (centimetres) of `marker_xy_m`. Low over it, the payload and the members
  hide much of it, and in so small a window a weaker match
  (`PLACEMENT_MIN_SCORE`) is still the marker.
  """
  frame = perception.see_floor(depth_m, camera, body_position,
                               body_quaternion, depth_noise_m_per_m2)
  if frame is None:
    return None
  marker = marker_in_frame(image, frame, camera, marker_xy_m, marker_error_m,
                           min_score=PLACEMENT_MIN_SCORE)
  carried = perception_payload.locate_carried_payload(
      frame, camera, body_position, payload_width_m)
  if marker is None or carried is None:
    return None
  return PlacementError(
      offset_xy_m=marker.centre_xy_m - carried.position_xy_m,
      sigma_m=float(np.hypot(marker.sigma_m, carried.sigma_m)))


def _parabola_peak(scores, row, col):
  """Sub-cell offset of a peak from parabolas through it and its neighbours."""
  offsets = []
  for axis, index, size in ((0, row, scores.shape[0]),
                            (1, col, scores.shape[1])):
    if not 0 < index < size - 1:
      offsets.append(0.0)
      continue
    take = (lambda i: scores[i, col]) if axis == 0 else (
        lambda i: scores[row, i])
    lo, mid, hi = take(index - 1), take(index), take(index + 1)
    curvature = lo - 2 * mid + hi
    offsets.append(float(np.clip(0.5 * (lo - hi) / curvature, -0.5, 0.5))
                   if curvature < 0 else 0.0)
  return offsets
