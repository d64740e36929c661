"""The passage ahead, from the front camera's depth and image together.

The barrier stands across the hall, its front face the plane x = entrance,
with one gap: the corridor. Depth finds it whatever its colour: wall is what
stands well above the floor plane (`perception.see_floor`), its front face
the nearest of it. Row by row, the gap is the widest run of pixels between
front-face pixels that all lie beyond the face (the corridor's floor, its
side walls, the far hall); a row where something nearer than the face
(a member, the payload) meets the gap is not used.

Depth samples each pixel at its centre, so it places an edge to within a
pixel (2.5 cm at 1.7 m). The image places it within the pixel: the two
pixels astride the edge mix the face's colour (from the pixels just inside)
and the colour beyond (from just outside); how much of each is the share of
the pixel the face covers, whatever the two colours are. Where they are too
alike (a texture, a dim light), the edge is put half way.

Each row's two edges are cast onto the front face's plane; a frame's edge is
the median of its rows, with a spread that says how far to trust it. One
frame's estimate carries that uncertainty; `perception_fusion` combines
frames.
"""

import dataclasses

import numpy as np

from agents import perception

# Wall: this high above the floor (or this many depth sigmas) at least.
MIN_WALL_HEIGHT_M = 0.1
WALL_SIGMAS = 4.0
# The front face: wall points within this of its plane (plus depth sigmas).
FACE_TOLERANCE_M = 0.04
# Points nearer than this to the camera are the vehicle's own members.
MIN_RANGE_M = 0.4
# Evidence needed: rows showing each edge, face pixels in a frame.
MIN_EDGE_ROWS = 5
MIN_FACE_PX = 60
# Colours closer than this (8-bit levels, three channels) do not place an
# edge within its pixel.
MIN_CONTRAST_LEVELS = 30.0
# A wall's inner side face: wall points this far beyond the front face at
# most (the hall's end wall is metres away), within this of the edge the
# front face shows, and this many of them.
MAX_SIDE_FACE_DEPTH_M = 2.0
SIDE_FACE_SEARCH_M = 0.1
MIN_SIDE_FACE_PX = 20
# Rows of one edge disagreeing by more than this (median absolute
# deviation) saw something else: no estimate.
EDGE_MAX_SPREAD_M = 0.04


@dataclasses.dataclass(frozen=True)
class PassageEstimate:
  """The corridor ahead as one front-camera frame sees it (world frame).

  The sigmas are one-sigma errors; `rows` the image rows that agreed on
  each edge (the fewer of the two) in the latest frame.
  """
  width_m: float  # W_p, between the walls' inner faces.
  centre_y_m: float  # World y of the corridor's centre line.
  entrance_x_m: float  # World x of the barrier's front face.
  width_sigma_m: float = 0.0
  centre_sigma_m: float = 0.0
  entrance_sigma_m: float = 0.0
  rows: int = 0
  frames: int = 1  # Frames combined into this estimate (`beliefs`).


def detect_passage(image, depth_m, camera, body_position, body_quaternion,
                   depth_noise_m_per_m2=0.0, pose_sigma_m=0.0):
  """The corridor seen by the front camera, or None if no gap is seen.

  None when the floor, the front face, either edge, or agreement between
  an edge's rows is missing (an edge out of view or hidden). The pose
  estimate's error (`pose_sigma_m`) moves the whole view: it adds to the
  sigmas of the centre line and the entrance, not of the width.
  """
  frame = perception.see_floor(depth_m, camera, body_position,
                               body_quaternion, depth_noise_m_per_m2)
  if frame is None:
    return None
  points, sigma = frame.points_m, frame.sigma_m
  distance = np.linalg.norm(points - frame.centre_m, axis=-1)
  wall = ((frame.height_m > np.maximum(MIN_WALL_HEIGHT_M, WALL_SIGMAS * sigma))
          & (distance > MIN_RANGE_M))
  if wall.sum() < MIN_FACE_PX:
    return None
  x = points[..., 0]
  # The front face is the largest plane of wall across the view: the most
  # common x of wall points (the members' and the side faces' are spread).
  counts, bin_edges = np.histogram(
      x[wall], bins=np.arange(x[wall].min(), x[wall].max() + 0.1, 0.05))
  mode = int(np.argmax(counts))
  tolerance = FACE_TOLERANCE_M + 3 * sigma
  near_face = wall & (np.abs(x - bin_edges[mode] - 0.025) < tolerance)
  if near_face.sum() < MIN_FACE_PX:
    return None
  entrance_x_m = perception.median(x[near_face])
  face = wall & (np.abs(x - entrance_x_m) < tolerance)
  beyond = (x > entrance_x_m + tolerance) | (
      ~wall & (distance > MIN_RANGE_M) & (x > entrance_x_m - tolerance))
  # Pixels nearer than the face that are not floor before it: occluders.
  floor_before = frame.floor & (x < entrance_x_m)
  nearer = ~face & ~beyond & ~floor_before

  rgb = np.asarray(image, dtype=np.float32)
  gap_rows, last_left, last_right = _row_gaps(face, beyond, nearer)
  if len(gap_rows) < MIN_EDGE_ROWS:
    return None
  # Each edge's five pixels outward from the face, then placed within.
  outward = np.arange(-2, 3)
  lefts = (gap_rows, last_left + _edge_offsets(
      rgb[gap_rows[:, None], last_left[:, None] + outward]))
  rights = (gap_rows, last_right - _edge_offsets(
      rgb[gap_rows[:, None], last_right[:, None] - outward]))
  edge_y, edge_sigma, rows = [], [], []
  inner = wall & (x > entrance_x_m + tolerance) & (
      x < entrance_x_m + MAX_SIDE_FACE_DEPTH_M)
  for rows_px, cols_px in (lefts, rights):
    rays = perception.pixel_rays(camera, frame.camera_to_world, cols_px,
                                 rows_px)
    t = (entrance_x_m - frame.centre_m[0]) / rays[:, 0]
    y = frame.centre_m[1] + t * rays[:, 1]
    median_y = perception.median(y)
    spread = perception.median(np.abs(y - median_y))
    if spread > EDGE_MAX_SPREAD_M:
      return None
    pixel_m = perception.median(t) / camera.fx_px
    # The wall's inner side face, where seen, is the plane y = edge itself:
    # its many points place it better than the crease between it and the
    # front face, which depth blurs.
    side_y = _side_face_y(points, inner, median_y)
    if side_y is not None:
      median_y, spread, count = side_y
      sigma_y = np.hypot(1.4826 * spread / np.sqrt(count), 0.002)
    else:
      # Rows of one frame share its pose error; the spread over sqrt(rows)
      # is their own part. Depth noise at the edge moves it by whole pixels
      # alike in every row (measured: a third of its sigma), and in ideal
      # frames the sub-pixel unmixing is good to half a pixel.
      edge_noise_m = 0.3 * perception.median(sigma[face])
      sigma_y = np.hypot(1.4826 * spread / np.sqrt(len(y)),
                         np.hypot(0.5 * pixel_m, edge_noise_m))
    edge_y.append(median_y)
    edge_sigma.append(sigma_y)
    rows.append(len(y))
  left_y, right_y = edge_y
  if left_y <= right_y:
    return None
  face_sigma = float(np.sqrt(np.mean(np.square(sigma[face]))))
  return PassageEstimate(
      width_m=left_y - right_y, centre_y_m=(left_y + right_y) / 2,
      entrance_x_m=entrance_x_m,
      width_sigma_m=float(np.hypot(*edge_sigma)),
      centre_sigma_m=float(np.hypot(np.hypot(*edge_sigma) / 2,
                                    pose_sigma_m)),
      entrance_sigma_m=float(np.hypot(face_sigma / np.sqrt(face.sum()),
                                      np.hypot(0.005, pose_sigma_m))),
      rows=int(min(rows)))


def _side_face_y(points, inner, edge_y):
  """The y of a wall's inner side face near `edge_y`, or None if not seen.

  Returns the median y, the median absolute deviation and the number of
  points.
  """
  y = points[..., 1][inner]
  near = np.abs(y - edge_y) < SIDE_FACE_SEARCH_M
  if near.sum() < MIN_SIDE_FACE_PX:
    return None
  y = y[near]
  median_y = perception.median(y)
  return median_y, perception.median(np.abs(y - median_y)), int(y.size)


def _row_gaps(face, beyond, nearer):
  """Each row's last face pixels (columns) either side of its gap.

  Returns the rows that have one, their left and their right columns
  (int arrays, rows ascending). A row's gap is the widest run of non-face
  pixels with face on both sides (the first of the widest), every pixel of
  it beyond the face and none nearer; the three face pixels on each side
  and the two gap pixels by each edge are needed to unmix its colours. A
  row needs four face pixels, a run of at least 5 columns between the two
  and two pixels of the frame beyond either. All rows at once, the same
  integers as a loop over them.
  """
  rows, cols = np.nonzero(face)  # Row by row, columns ascending.
  # Each pair of consecutive face pixels of one row, and its run.
  pair = np.flatnonzero(rows[1:] == rows[:-1])
  if pair.size == 0:
    return pair, pair, pair
  runs = cols[pair + 1] - cols[pair]
  pair_rows = rows[pair]
  starts = np.flatnonzero(np.concatenate(
      [[True], pair_rows[1:] != pair_rows[:-1]]))
  sizes = np.diff(np.append(starts, pair.size))
  # The first pair of each row with its widest run.
  widest = np.maximum.reduceat(runs, starts)
  first = np.minimum.reduceat(
      np.where(runs == np.repeat(widest, sizes), np.arange(pair.size),
               pair.size), starts)
  row, left = pair_rows[starts], cols[pair[first]]
  right = cols[pair[first] + 1]
  width = face.shape[1]
  keep = (sizes >= 3) & (widest >= 5) & (left >= 2) & (right + 2 < width)
  row, left, right = row[keep], left[keep], right[keep]
  # Pixels of a row's gap that are not beyond the face, or are nearer.
  blocked = np.cumsum(~beyond | nearer, axis=1)
  clear = blocked[row, right - 1] == blocked[row, left]
  flanked = (face[row, left - 2] & face[row, left - 1] & face[row, right + 1]
             & face[row, right + 2])
  keep = clear & flanked
  return row[keep], left[keep], right[keep]


def _edge_offsets(colours):
  """How far (0-1 pixel) each face's edge lies past its last face pixel.

  `colours` (N, 5, 3) are five pixels along a row, outward: two of face,
  the last face pixel, the first pixel beyond, one more beyond. The face
  covers the last face pixel by c1 and the next by c2 (each the pixel's
  place between the face's colour and the colour beyond); its edge is then
  c1 + c2 - 0.5 pixels past the last face pixel's centre (0 to 1, as depth
  saw the one centre on the face and the other off it). Where the two
  colours are too alike, half way.
  """
  face_colour = colours[:, :2].mean(axis=1)
  beyond_colour = colours[:, 4]
  step = face_colour - beyond_colour
  contrast2 = np.sum(step * step, axis=-1)
  share = np.clip(np.einsum('nkc,nc->nk', colours[:, 2:4]
                            - beyond_colour[:, None], step)
                  / np.maximum(contrast2, 1.0)[:, None], 0.0, 1.0)
  offset = np.clip(share.sum(axis=1) - 0.5, 0.0, 1.0)
  return np.where(contrast2 < MIN_CONTRAST_LEVELS ** 2, 0.5, offset)
