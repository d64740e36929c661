"""The barriers as the task judges them: passages crossed, and wall clearance.

Both read the simulator's ground truth (SPEC.md section 5); they are kept
apart from the task so that its stage logic reads as a list of stages.
"""

import mujoco
import numpy as np

# Clearances are measured up to this; a larger one is reported as this.
WALL_CLEARANCE_HORIZON_M = 0.6
# Slack on the bounding-sphere test that skips far geom pairs (m); far above
# mj_geomDistance's solver tolerance.
_CLEARANCE_BOUND_MARGIN_M = 1e-4


class Passages:
  """An arena's openings as passages, to be passed one after another.

  A passage is a distinct x-range of openings: openings side by side in one
  barrier share one, and any of them will do. The passages are passed in
  order along +x. The payload is in a passage once it is airborne within
  its x-range, and through it once past its exit; through the last, it is
  through them all.
  """

  def __init__(self, openings):
    self._openings = tuple(openings)
    if not self._openings:
      raise ValueError('the arena has no opening to pass')
    self._ranges = sorted({(o.entrance_x_m, o.exit_x_m)
                           for o in self._openings})
    self._next = 0  # Index of the passage the payload is to pass next.
    self._inside = False  # Within that passage's x-range, airborne.

  @property
  def x_range_m(self):
    """From the first entrance to the last exit."""
    return (min(lo for lo, _ in self._ranges),
            max(hi for _, hi in self._ranges))

  @property
  def x_ranges_m(self):
    """Each passage's (entrance, exit), in order along +x."""
    return tuple(self._ranges)

  @property
  def last_exit_x_m(self):
    return self._ranges[-1][1]

  def advance(self, progress, payload_x, airborne):
    """Sets `progress.in_passage` and `through_passage` as the payload goes."""
    entrance_x, exit_x = self._ranges[self._next]
    if airborne and entrance_x <= payload_x <= exit_x:
      self._inside = progress.in_passage = True
    if self._inside and payload_x > exit_x:
      self._next += 1
      self._inside = False
      if self._next == len(self._ranges):
        progress.through_passage = True

  def outside(self, point):
    """Whether `point` is within a passage's x-range but in none of its openings.

    Sampled every control step: a crossing that skipped the whole x-range
    between two samples (faster than 20 m/s through the shortest barrier)
    would not be seen here, but then the payload is never in that passage
    either, so it cannot count as passed.
    """
    x = point[0]
    return (any(lo <= x <= hi for lo, hi in self._ranges)
            and not any(o.contains(point) for o in self._openings))


class WallClearance:
  """The least distance between the barrier walls and the moving geoms.

  Measured up to `WALL_CLEARANCE_HORIZON_M` (`min_m` is at most that once
  measured, infinite before).
  """

  def __init__(self, physics, wall_geom_ids, mover_geom_ids):
    """Binds the ids of a compiled model (walls fixed, axis-aligned boxes)."""
    self._wall_geom_ids = np.asarray(wall_geom_ids)
    self._mover_geom_ids = np.asarray(mover_geom_ids)
    self._wall_half_sizes = physics.model.geom_size[self._wall_geom_ids].copy()
    self._mover_rbound = physics.model.geom_rbound[self._mover_geom_ids].copy()
    self._fromto = np.zeros(6)
    self.min_m = np.inf

  def update(self, physics):
    """Lowers `min_m` to the clearance of this state."""
    # mj_geomDistance caps at the horizon, so the minimum is at most that.
    # It is needed only for the pairs that might beat the minimum so far:
    # a geom clear of a wall box is no nearer than its centre's distance to
    # the box less its bounding radius, and pairs whose bound is no better
    # are skipped. The bound fails only for geoms inside a box (negative
    # distances), so those pairs are always measured; the margin covers the
    # distance solver's tolerance.
    best = min(self.min_m, WALL_CLEARANCE_HORIZON_M)
    bounds = self._lower_bounds(physics)
    measure = bounds < max(best, 0.0) + _CLEARANCE_BOUND_MARGIN_M
    # Most states have no pair to measure: then skip argwhere's cost.
    if not measure.any():
      self.min_m = best
      return
    for wall, mover in np.argwhere(measure):
      distance = mujoco.mj_geomDistance(
          physics.model.ptr, physics.data.ptr,
          int(self._wall_geom_ids[wall]), int(self._mover_geom_ids[mover]),
          WALL_CLEARANCE_HORIZON_M, self._fromto)
      best = min(best, distance)
    self.min_m = best

  def _lower_bounds(self, physics):
    """(walls, movers): distance of each mover's bounding sphere to each wall.

    The walls are fixed, axis-aligned boxes (the barriers never turn), so
    a centre's distance to a box is its excess over the half sizes.
    """
    data = physics.data.ptr
    centres = data.geom_xpos[self._mover_geom_ids]
    walls = data.geom_xpos[self._wall_geom_ids]
    outside = np.maximum(
        np.abs(centres[None, :, :] - walls[:, None, :])
        - self._wall_half_sizes[:, None, :], 0.0)
    return np.sqrt((outside * outside).sum(-1)) - self._mover_rbound[None, :]
