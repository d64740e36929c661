"""What the down camera has shown on the floor, and a landing site clear of it.

A refusal lands on the open members, whose tips reach 0.66 m from the axis;
a crate, a distractor or the payload within that reach is touched on the way
down. The down camera's frames (`perception.see_floor`) are binned into
cells of the floor: a cell is seen when floor pixels fall in it, and
occupied when enough of a frame's pixels stand above the floor there (a
crate, a distractor, a payload; a wall or a barrier's foot too). Pixels
nearer the camera than the vehicle's own members can be are left out, so the
members are never taken for an obstacle. The map is what the agent saw,
never what the simulator holds; a payload that rolled leaves its old cells
occupied too, which only makes the landing more careful.

The landing site is the planner's nominal one while nothing occupied lies
within the open reach and a margin of it. Otherwise it is the nearest spot,
on the side the vehicle came from, that is clear of everything seen by that
much and whose surroundings the camera has seen; if there is none, the one
with the most room.
"""

import dataclasses

import numpy as np

# Cell keys: x and y cell indices packed into one integer.
_KEY_SPAN = 1 << 20
_KEY_OFFSET = _KEY_SPAN // 2


@dataclasses.dataclass(frozen=True)
class FloorMapParameters:
  cell_m: float = 0.1
  # Crates stand 0.1-0.22 m, payloads and distractors 0.05 m and more; the
  # floor fit's error and the depth noise are below this (and these sigmas).
  min_height_m: float = 0.05
  height_sigmas: float = 4.0
  # A cell is occupied with this many raised pixels in one frame: a lone
  # noisy depth is not an obstacle.
  min_cell_pixels: int = 3
  # The members' tips lie at most 0.76 m from the down camera along its
  # axis (closed); nearer than this, a pixel may be the vehicle's own.
  min_depth_m: float = 0.85
  # A new frame is binned once the camera moved this far since the last one
  # binned (or climbed or sank by as much): hovering adds nothing new.
  update_every_m: float = 0.25
  # Clear of the open reach by this much: the landing's tracking and the
  # pose estimate's error, where the points were seen and where it lands.
  margin_m: float = 0.08
  # Landing spots tried: a grid of this step, this far from the nominal site
  # at most.
  step_m: float = 0.1
  max_shift_m: float = 2.0
  # Landing with the members partly closed (where no spot leaves the open
  # reach room), the tips stand at least this far from the axis.
  min_stance_radius_m: float = 0.3


class FloorMap:
  """Seen and occupied cells of the floor, from down-camera frames."""

  def __init__(self, parameters=FloorMapParameters()):
    self._p = parameters
    self.reset()

  @property
  def parameters(self):
    return self._p

  def reset(self):
    self._seen = set()
    # Occupied cells: the box (x0, y0, x1, y1) of the raised points in each.
    self._occupied = {}
    self._last_centre_m = None
    self._boxes_m = None  # The boxes as an (N, 4) array, once asked for.

  def observe(self, frame):
    """Bins a `perception.FloorView`, unless the camera barely moved."""
    p = self._p
    centre = np.asarray(frame.centre_m, float)
    if (self._last_centre_m is not None and np.linalg.norm(
        centre - self._last_centre_m) < p.update_every_m):
      return
    self._last_centre_m = centre
    far = frame.near & (frame.depth_m > p.min_depth_m)
    points = frame.points_m
    raised = far & (frame.height_m > np.maximum(
        p.min_height_m, p.height_sigmas * frame.sigma_m))
    # Each cell once: a frame's floor covers a few hundred cells with
    # thousands of points, and np.unique sorts them faster than a set
    # takes them one by one.
    self._seen.update(np.unique(self._keys(points[frame.floor & far])).tolist())
    xy = points[raised][:, :2]
    keys, cell, counts = np.unique(self._keys(xy), return_inverse=True,
                                   return_counts=True)
    lo = np.full((keys.size, 2), np.inf)
    hi = np.full((keys.size, 2), -np.inf)
    np.minimum.at(lo, cell.ravel(), xy)
    np.maximum.at(hi, cell.ravel(), xy)
    for key, box in zip(keys[counts >= p.min_cell_pixels].tolist(),
                        np.hstack([lo, hi])[counts >= p.min_cell_pixels]):
      old = self._occupied.get(key)
      self._occupied[key] = box if old is None else np.concatenate(
          [np.minimum(old[:2], box[:2]), np.maximum(old[2:], box[2:])])
    self._boxes_m = None

  def _keys(self, points_m):
    cells = np.floor(points_m[:, :2] / self._p.cell_m).astype(np.int64)
    return (cells[:, 0] + _KEY_OFFSET) * _KEY_SPAN + cells[:, 1] + _KEY_OFFSET

  def _cell_boxes(self, keys):
    """The whole cells' boxes (N, 4) of `keys`."""
    keys = np.asarray(keys, np.int64)
    cells = np.stack([keys // _KEY_SPAN, keys % _KEY_SPAN], -1) - _KEY_OFFSET
    return np.hstack([cells, cells + 1]).reshape(-1, 4) * self._p.cell_m

  @property
  def occupied_boxes_m(self):
    """Boxes (N, 4: x0, y0, x1, y1) of what stands above the floor, one for
    each occupied cell."""
    if self._boxes_m is None:
      self._boxes_m = np.array([self._occupied[k] for k in sorted(
          self._occupied)]).reshape(-1, 4)
    return self._boxes_m

  def room_m(self, xy_m, unseen_within_m=None):
    """How far (m) from `xy_m` (..., 2) the nearest point seen standing
    on the floor lies (inf when none is); with `unseen_within_m`, the
    nearest cell not seen either, if one lies that near (room beyond is not
    needed)."""
    xy = np.asarray(xy_m, float)
    boxes = self.occupied_boxes_m
    if unseen_within_m is not None:
      boxes = np.concatenate([boxes, self._cell_boxes(
          self._unseen_keys(xy.reshape(-1, 2), unseen_within_m))])
    if not boxes.size:
      return np.full(xy.shape[:-1], np.inf)
    point = xy[..., None, :]
    outside = np.maximum(np.maximum(boxes[:, :2] - point, 0.0),
                         point - boxes[:, 2:])
    return np.linalg.norm(outside, axis=-1).min(axis=-1)

  def _unseen_keys(self, xy_m, span_m):
    """The cells neither seen nor occupied within the box of the points
    `xy_m` (M, 2) and `span_m` about it."""
    c = self._p.cell_m
    span = span_m + c
    lo = np.floor((xy_m.min(axis=0) - span) / c).astype(int)
    hi = np.floor((xy_m.max(axis=0) + span) / c).astype(int)
    i, j = np.meshgrid(np.arange(lo[0], hi[0] + 1),
                       np.arange(lo[1], hi[1] + 1), indexing='ij')
    keys = ((i.ravel() + _KEY_OFFSET) * _KEY_SPAN + j.ravel() + _KEY_OFFSET)
    unseen = np.array([k not in self._seen and k not in self._occupied
                       for k in keys.tolist()], bool)
    return keys[unseen]

  def landing_site(self, nominal_xy_m, away_sign, reach_m, blocked=None):
    """Where to land on members that reach `reach_m` from the axis, and the
    room (m) known to be free about it.

    `nominal_xy_m` is kept while nothing seen is within the reach and the
    margin of it; otherwise the nearest spot known to be free that far
    (clear of everything seen, and its surroundings seen), no nearer the
    pickup or the passage than the nominal one (x moves only by
    `away_sign`: -1 back toward the start, +1 on beyond the zone); without
    one, the spot with the most room known to be free. `blocked(xy_m)`, if
    given, says whether a spot is near something else seen (pillars, by
    the front camera).
    """
    if away_sign not in (-1, 1):
      raise ValueError(f'away_sign={away_sign!r} must be -1 or +1')
    p = self._p
    nominal = np.asarray(nominal_xy_m, float)
    needed_m = reach_m + p.margin_m
    blocked = blocked or (lambda xy: False)
    room = float(self.room_m(nominal))
    if room >= needed_m and not blocked(nominal):
      return nominal, room
    n = int(round(p.max_shift_m / p.step_m))
    dx, dy = np.meshgrid(np.arange(0, n + 1) * away_sign, np.arange(-n, n + 1),
                         indexing='ij')
    offsets = np.stack([dx.ravel(), dy.ravel()], -1) * p.step_m
    offsets = offsets[np.linalg.norm(offsets, axis=1) <= p.max_shift_m + 1e-9]
    # Nearest first; among equals, the smaller sideways shift, then +y.
    order = np.lexsort((-offsets[:, 1], np.abs(offsets[:, 1]),
                        np.linalg.norm(offsets, axis=1).round(6)))
    candidates = nominal + offsets[order]
    # Clear of what was seen first (cheap), then seen all around (dearer).
    for xy in candidates[self.room_m(candidates) >= needed_m]:
      known_m = float(self.room_m(xy, unseen_within_m=needed_m))
      if known_m >= needed_m and not blocked(xy):
        return xy, known_m
    known_room = self.room_m(candidates, unseen_within_m=needed_m)
    known_room[[bool(blocked(xy)) for xy in candidates]] = -np.inf
    best = int(np.argmax(known_room))
    return candidates[best], float(known_room[best])
