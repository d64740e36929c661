"""Mission metrics of SPEC.md section 7, as pure functions of numbers.

The task feeds them ground truth; the reference path is the planner's
commanded path, planned ahead in time (SPEC.md section 5).
"""

import numpy as np

METRIC_KEYS = (
    'success', 'failure_reason', 'mission_time_s', 'rms_position_error_m',
    'max_x_overshoot_m', 'max_z_overshoot_m', 'final_drop_error_m',
    'open_arm_radius_m', 'compact_arm_radius_m', 'arm_radius_reduction_pct',
    'open_footprint_area_m2', 'min_footprint_area_m2',
    'footprint_reduction_pct', 'corridor_width_m', 'min_wall_clearance_m',
    'wall_contacts', 'payload_position_error_m', 'payload_size_error_pct',
    'shape_true', 'shape_estimate', 'passage_width_error_m', 'grasp_force_n',
    'grasp_force_margin_n')


def arm_radius(tips, com):
  """r_eff = mean_i |p_gi - p_com|, measured about the body's vertical axis.

  Table II's pairs of radius and footprint (0.65 m with 0.84 m^2, 0.22 m
  with 0.09 m^2) agree only for the horizontal distance, so that is the one
  taken here.

  Args:
    tips: (..., N, 3) tip positions.
    com: (..., 3) centre of mass.
  """
  tips, com = np.asarray(tips, float), np.asarray(com, float)
  offsets = tips[..., :2] - com[..., None, :2]
  return np.linalg.norm(offsets, axis=-1).mean(axis=-1)


def footprint_area(tips_xy):
  """A_g: area of the convex hull of the tips' xy (m^2); one (N, 2) set.

  Andrew's monotone chain on plain floats: for four tips, per control step,
  this is several times faster than numpy's per-call overhead allows.
  """
  points = sorted({(float(p[0]), float(p[1])) for p in tips_xy})
  if len(points) < 3:
    return 0.0

  def half_hull(sequence):
    hull = []
    for p in sequence:
      while len(hull) >= 2 and _cross(hull[-2], hull[-1], p) <= 0:
        hull.pop()
      hull.append(p)
    return hull

  hull = half_hull(points)[:-1] + half_hull(points[::-1])[:-1]
  twice_area = sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1)
                   in zip(hull, hull[1:] + hull[:1]))
  return 0.5 * abs(twice_area)


def _cross(o, a, b):
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def reduction_pct(open_value, compact_value):
  """R = (open - compact) / open x 100."""
  if open_value is None or compact_value is None or open_value <= 0:
    return None
  return float((open_value - compact_value) / open_value * 100.0)


def rms_position_error(reference, actual):
  """e_rms = sqrt(mean |p_r - p|^2) over all three axes (m).

  The paper's version sums x and z only; with y included the measure is
  stricter, and the scouting circle's lateral motion counts.
  """
  error = np.asarray(reference, float) - np.asarray(actual, float)
  if error.size == 0:
    return None
  return float(np.sqrt(np.mean(np.sum(error ** 2, axis=-1))))


def max_overshoot(reference, actual, axis):
  """How far the vehicle runs past its reference in the direction of travel.

  The travel direction at each step is that of the reference's most recent
  motion along `axis`; the overshoot is the error along it, where positive.
  Lag behind a moving reference is not overshoot; running past a reference
  that has stopped (or past one still moving) is.

  Args:
    reference: (T, 3) commanded positions.
    actual: (T, 3) true positions.
    axis: 0 for x, 2 for z.
  Returns:
    The largest overshoot (m), 0 if it never overshoots.
  """
  reference = np.asarray(reference, float)[:, axis]
  actual = np.asarray(actual, float)[:, axis]
  if reference.size < 2:
    return 0.0
  step = np.diff(reference, prepend=reference[0])
  moving = np.abs(step) > 1e-9
  direction = np.where(moving, np.sign(step), 0.0)
  # Carry the last direction of motion forward through holds.
  index = np.where(moving, np.arange(len(step)), 0)
  np.maximum.accumulate(index, out=index)
  direction = direction[index]
  overshoot = (actual - reference) * direction
  return float(max(0.0, overshoot.max()))


def drop_error(payload_position, goal_position):
  """e_drop = |p_p - p_g| (m), p_g the payload's centre at rest in the zone.

  The paper's formula uses x and z; y is included here, so a payload beside
  the zone counts as missed.
  """
  return float(np.linalg.norm(np.asarray(payload_position, float)
                              - np.asarray(goal_position, float)))


def relative_error_pct(estimate, truth):
  if estimate is None or truth is None or truth == 0:
    return None
  return float(abs(estimate - truth) / abs(truth) * 100.0)


def crossings(x_m, entrance_x_m, exit_x_m):
  """(forward, back): how often a path of x (m) went through [entrance,
  exit] along +x and along -x, each counted once it is out the other side."""
  forward = backward = 0
  side = None  # -1 before the entrance, +1 past the exit.
  for x in np.asarray(x_m, float):
    now = -1 if x < entrance_x_m else 1 if x > exit_x_m else None
    if now is None:
      continue
    if side is not None and now != side:
      forward += now > side
      backward += now < side
    side = now
  return int(forward), int(backward)
