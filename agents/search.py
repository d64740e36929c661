"""Looking for a payload that is not where the brief says.

Round payloads roll in the wind before the vehicle reaches them. When a
scouting circle ends without the payload known, the next circle is centred
where it was last seen moving, or else a step further downwind (the
estimator's external force, averaged over the circles, names the wind's
direction), within the hall and short of the barrier. The steps are
bounded in number and each must fit in the brief's time limit; past them
the planner refuses (`payload_not_found`) with a safe landing.

Where it stays short: in the realistic sweep's seven `payload_not_found`
trials (at 877e8e3, replayed against the simulator's truth in a scratch
script) the cylinders rolled across their axis, not down the wind, at
0.1 to 0.45 m/s, from before the vehicle came or from a gust during the
descent; five stopped against a side wall (|y| 2.78-2.92 m), one against
the barrier, one 1.7 m aside of where it had been seen. The circle's centre is kept within |y| <= 1.74 m
(the wall less the circle's radius, the open reach and the margin), and
over a payload at the wall the open members, reaching 0.66 m, would meet
the wall: such payloads end in the refusal.

The payload is then the object nearest the search centre, as it was the
one nearest the nominal pickup. A distractor lying nearer the new centre
than the payload would be taken for it: neither the object's size nor its
motion is used yet to tell them apart.
"""

import numpy as np

class PayloadSearch:
  """The search phases' state and steps, mixed into the mission planner."""

  def _reset_search(self, centre_xy_m):
    self.search_centre_xy_m = np.asarray(centre_xy_m, float)
    self.search_steps = 0
    self._wind_accel_xy_m_s2 = np.zeros(2)
    self._last_seen_xy_m = None

  def observe_disturbance(self, external_accel_m_s2, dt_s):
    """The estimator's external acceleration, free of contact (m/s^2).

    Averaged only over the scouting circles, where the vehicle's own drag
    cancels over each turn and what stays is the wind's.
    """
    if self.phase != 'scouting':
      return
    weight = min(1.0, dt_s / self._p.wind_mean_time_s)
    self._wind_accel_xy_m_s2 += weight * (
        np.asarray(external_accel_m_s2, float)[:2] - self._wind_accel_xy_m_s2)

  def _note_seen(self, payload_estimate):
    """Remembers where an object was last wholly seen while scouting."""
    if payload_estimate is not None and self.phase == 'scouting':
      self._last_seen_xy_m = np.asarray(payload_estimate.position_xy_m, float)

  def _next_search_centre(self):
    """Where the next circle goes, or None if there is nowhere to look.

    A step downwind of the last centre, or further, to where an object was
    last seen if that lies downwind beyond the circle (the payload rolling
    on); not without a wind that names a direction.
    """
    p = self._p
    centre = self.search_centre_xy_m
    seen = self._last_seen_xy_m
    self._last_seen_xy_m = None
    wind = self._wind_accel_xy_m_s2
    if np.linalg.norm(wind) < p.min_wind_accel_m_s2:
      return None
    downwind = wind / np.linalg.norm(wind)
    goal = centre + p.search_step_m * downwind
    if seen is not None and np.dot(seen - centre, downwind) > p.search_step_m:
      goal = seen
    goal = self._clamp_to_hall(goal)
    if np.linalg.norm(goal - centre) < p.scouting_radius_m:
      return None  # Against a wall or the barrier: nowhere new to look.
    return goal

  def _clamp_to_hall(self, xy_m):
    """Keeps the circle inside the hall and short of the barrier, the open
    members clear of both."""
    p = self._p
    reach = self._calibration.reach_at(
        self.grasp.open_fraction * self._calibration.theta_max_rad)
    clear_of_walls = p.scouting_radius_m + reach + p.search_wall_margin_m
    x_hi = np.inf
    passage = self.beliefs.passage_guess()
    entrances = ([passage.entrance_x_m] if passage is not None
                 else list(self._brief.barrier_entrances_x_m))
    if entrances:
      x_hi = (min(entrances) - p.barrier_clearance_m - reach
              - p.min_scouting_radius_m)
    x = float(np.clip(xy_m[0], p.hall_west_x_m + clear_of_walls, x_hi))
    y_max = p.hall_half_width_m - clear_of_walls
    return np.array([x, float(np.clip(xy_m[1], -y_max, y_max))])

  def _search_time_allows(self, time_s, needed_s):
    """Whether `needed_s` of searching, then the grasp and the rest of the
    mission, fit in the brief's time limit."""
    p = self._p
    rest_s = p.align_and_descend_s + p.grasp_to_exit_s + (
        p.marker_placement_s if self._brief.drop_error_m > 0 else 0.0)
    return self._time_allows(time_s, needed_s + rest_s)

  def _searching_too_long(self, time_s):
    """A search circle past the time that the rest of the mission needs."""
    return self.search_steps > 0 and not self._search_time_allows(time_s, 0.0)

  def _search_further(self, time_s):
    """Moves the search a step, if one is left and fits in the time limit.

    Returns whether it did; the caller then flies to the new circle.
    """
    p = self._p
    if (self.search_steps >= p.max_search_steps or self._through
        or not self._search_time_allows(time_s, p.search_step_s)):
      return False
    centre = self._next_search_centre()
    if centre is None:
      return False
    self.search_steps += 1
    self.search_centre_xy_m = centre
    return True
