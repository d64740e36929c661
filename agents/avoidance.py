"""Pillars on the way: seen by the front camera, flown around.

What the pilot is told (the task's 'pillar_brief') is that pillars may stand
on the way and how deep along it one may be; not where, nor how many. Before
the first leg (from over the start to the pickup's survey point), hovering at
flight height, the vehicle looks ahead: every front depth frame is cast onto
the floor it shows (`perception.see_floor`), and what stands higher than
anything under the hall's floor clutter (crates, distractors, payloads) and
lies where the leg would bring the open members is in the way. The leg then
goes around it: to the nearer free side before it, past it at that side (the
pillar's back as deep behind its front as the brief allows), and on.

Every waypoint and every straight piece between them keeps `clearance_m`
(the open members' reach and a margin) from every point seen in the way.
Nothing is read from the simulator: the points are the camera's.
"""

import dataclasses

import numpy as np

from agents import perception


@dataclasses.dataclass(frozen=True)
class AvoidanceParameters:
  # Points this high above the floor (and this many depth sigmas) stand in
  # the way of the open members at flight height; the hall's floor clutter
  # (crates, distractors, payloads) is lower.
  min_height_m: float = 0.4
  height_sigmas: float = 4.0
  # Points nearer the hub than this (horizontally) are the vehicle's own
  # open members (their reach is 0.66 m); farther than this, too far ahead
  # to matter for the leg (and noisier).
  min_range_m: float = 0.75
  max_range_m: float = 3.0
  # The open members' reach (0.66 m) and a margin for tracking and the
  # pose estimate's error.
  clearance_m: float = 0.86
  # The look: after settling this long over the start, this many frames;
  # it gives up waiting (and flies on what it saw) after `max_look_s`.
  settle_s: float = 0.5
  look_frames: int = 3
  max_look_s: float = 2.0
  # Every other pixel each way: a pillar at 1-2 m still gives hundreds.
  stride_px: int = 2
  # A point is solid with this many others within this distance, over the
  # look's frames: a pillar's face gives dozens, depth noise a lone pixel.
  min_neighbours: int = 8
  neighbour_radius_m: float = 0.1


class Avoidance:
  """The look ahead from over the start, and the leg around what it saw."""

  def __init__(self, parameters=AvoidanceParameters()):
    self._p = parameters
    self.reset(None)

  def reset(self, pillar_depth_m):
    """For a new mission: `pillar_depth_m` from the brief (None: no pillars
    are expected, and nothing is looked at)."""
    self._pillar_depth_m = (None if pillar_depth_m is None
                            else float(pillar_depth_m))
    self._look_from_s = None
    self._active = False  # Settled, and frames still wanted.
    self._frames = 0
    self._points_xy_m = []
    self._solid_xy_m = None  # Of the points, once the look is done.
    self.detours = []  # The waypoints (x, y) of each leg flown around.

  @property
  def expected(self):
    """Whether the brief says pillars may stand on the way."""
    return self._pillar_depth_m is not None

  @property
  def looking(self):
    """Whether front frames are wanted now (settled, the look not done)."""
    return self._active

  def still_looking(self, time_s):
    """Begins or goes on with the look; False once it is done (or was never
    needed), when the leg can be planned."""
    if not self.expected:
      return False
    if self._look_from_s is None:
      self._look_from_s = time_s + self._p.settle_s
    self._active = self._look_from_s <= time_s < (
        self._look_from_s + self._p.max_look_s) and (
            self._frames < self._p.look_frames)
    return time_s < self._look_from_s or self._active

  def observe(self, depth_m, camera, body_position, body_quaternion,
              depth_noise_m_per_m2):
    """Keeps the tall points a front depth frame shows (world x, y)."""
    if not self._active:
      return
    frame = perception.see_floor(depth_m, camera, body_position,
                                 body_quaternion, depth_noise_m_per_m2)
    if frame is None:
      return
    self._frames += 1
    step = slice(0, None, self._p.stride_px)
    points = frame.points_m[step, step].reshape(-1, 3)
    sigma = frame.sigma_m[step, step].ravel()
    hub_xy = np.asarray(body_position, float)[:2]
    reach = np.linalg.norm(points[:, :2] - hub_xy, axis=1)
    tall = ((points[:, 2] > np.maximum(self._p.min_height_m,
                                       self._p.height_sigmas * sigma))
            & (reach > self._p.min_range_m) & (reach < self._p.max_range_m))
    self._points_xy_m.append(points[tall, :2])
    self._solid_xy_m = None

  def near_seen(self, xy_m, radius_m):
    """Whether a circle of `radius_m` about `xy_m` would bring the open
    members nearer than `clearance_m` to anything seen in the way."""
    if not self.expected:
      return False
    points = self._all_points()
    if not points.size:
      return False
    gaps = np.linalg.norm(points - np.asarray(xy_m, float), axis=1)
    return bool(gaps.min() < radius_m + self._p.clearance_m)

  def _all_points(self):
    """Every solid point seen, and behind each as much again as the brief's
    depth along x: the hidden back of a pillar whose front face is seen."""
    if self._solid_xy_m is None:
      seen = (np.concatenate(self._points_xy_m) if self._points_xy_m
              else np.zeros((0, 2)))
      gaps = np.linalg.norm(seen[:, None] - seen[None], axis=-1)
      neighbours = np.sum(gaps < self._p.neighbour_radius_m, axis=1) - 1
      seen = seen[neighbours >= self._p.min_neighbours]
      self._solid_xy_m = np.concatenate(
          [seen, seen + (self._pillar_depth_m or 0.0, 0.0)])
    return self._solid_xy_m

  def leg(self, start, goal, time_s, move):
    """The flight from `start` (a reference state) to `goal` (a position),
    around what was seen in the way: one `move` or several in a row.

    `move(start_state, goal_position, time_s)` plans one straight piece.
    """
    height = float(goal[2])
    waypoints = self._detour(start.position[:2], np.asarray(goal, float)[:2])
    if waypoints:
      self.detours.append(tuple(tuple(float(v) for v in w)
                                for w in waypoints))
    pieces, state, t = [], start, time_s
    for xy in waypoints:
      piece = move(state, np.array([xy[0], xy[1], height]), t)
      pieces.append(piece)
      state, t = piece.goal, piece.end_time_s
    last = move(state, np.asarray(goal, float), t)
    return last if not pieces else Legs(pieces + [last])

  def _detour(self, a_xy, b_xy):
    """Waypoints (x, y) between a and b that keep clear of the points."""
    if not self.expected:  # Nothing was looked at: straight on.
      return []
    points = self._all_points()
    c = self._p.clearance_m
    length = float(np.linalg.norm(b_xy - a_xy))
    if points.size == 0 or length == 0.0:
      return []
    along = (b_xy - a_xy) / length
    across = np.array([-along[1], along[0]])
    s, d = (points - a_xy) @ along, (points - a_xy) @ across
    # Ahead of the start, up to the goal: what lies behind the start or
    # beyond the goal, no way around can help with.
    blocking = (np.abs(d) < c) & (s > 0.0) & (s < length)
    if not blocking.any():
      return []
    # What stands beside the blocking points, as far along as they reach,
    # belongs to the same obstacle unless there is room to pass between.
    s_lo, s_hi = s[blocking].min(), s[blocking].max()
    near = (s > s_lo - c) & (s < s_hi + c)
    d_near = np.sort(d[near])
    gaps = np.nonzero(np.diff(d_near) > 2 * c)[0]
    edges = np.concatenate([[0], gaps + 1, [d_near.size]])
    d_lo, d_hi = np.inf, -np.inf
    for first, end in zip(edges[:-1], edges[1:]):
      group = d_near[first:end]
      if group[0] < c and group[-1] > -c:  # Crosses the leg's lane.
        d_lo, d_hi = min(d_lo, group[0]), max(d_hi, group[-1])
    side = min((d_hi + c, d_lo - c), key=abs)
    obstacle = near & (d >= d_lo) & (d <= d_hi)
    before = max(0.0, float(s[obstacle].min()) - c)
    after = min(length, float(s[obstacle].max()) + c)
    return [a_xy + before * along + side * across,
            a_xy + after * along + side * across]


class Legs:
  """Straight pieces flown one after another, as one segment."""

  def __init__(self, pieces):
    self._pieces = tuple(pieces)

  @property
  def start_time_s(self):
    return self._pieces[0].start_time_s

  @property
  def end_time_s(self):
    return self._pieces[-1].end_time_s

  @property
  def goal(self):
    return self._pieces[-1].goal

  def sample(self, time_s):
    piece = next((p for p in self._pieces if time_s <= p.end_time_s),
                 self._pieces[-1])
    return piece.sample(time_s)
