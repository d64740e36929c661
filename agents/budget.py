"""The planner's time budget: a refusal that still lands in time.

A mixin of `planner.MissionPlanner` (it shares the planner's state and
helpers), as `handling.PayloadHandling` is.

The pilot is told the mission's time limit with the brief
(`MissionBrief.time_limit_s`). A refusal is safe only if its landing ends
before that limit: set a held payload down, open, rise clear, fly to the
landing site, go down slowly (`handling._step_landing`), some 8-12 s. So,
at every step, once the time left falls to what the landing from here
would take (`landing_time_s`, from the same moves, plus a margin), the
planner refuses there and then, unless the rest of the mission is expected
to end in the exit within what is left (`finish_time_s`): the phases that
can (the release and the settle look, low over the zone) go on; every
other phase is more than a landing's time from the end.

The rest of the mission is its nominal course (the moves as planned, the
waits as long as they take when they succeed). A settle look that has
already waited longer than a successful one takes is not counted on: its
refusal, later, would no longer fit.
"""

import numpy as np

from agents import trajectory

# The refusal of a phase that the time left no longer allows to finish.
TIME_REASONS = {'takeoff': 'no_time_to_grasp', 'approach': 'no_time_to_grasp',
                'scouting': 'no_time_to_grasp',
                'alignment': 'no_time_to_grasp',
                'descent': 'no_time_to_grasp', 'grasp': 'no_time_to_grasp',
                'lift': 'no_time_to_deliver',
                'transport': 'no_time_to_deliver',
                'passage': 'no_time_to_deliver',
                'release': 'no_time_to_release',
                'settle': 'payload_not_at_rest_in_zone'}

# Phases past which nothing is refused for time: the exit flies away from
# the payload (the task counts it done within metres), the rest is over.
_NOT_REFUSED = ('exit', 'done', 'landing', 'landed')


class TimeBudget:
  """The time-limit rule of the mission planner."""

  def _time_allows(self, time_s, needed_s):
    """Whether `needed_s` more still fits in the brief's time limit."""
    return time_s + needed_s <= self._brief.time_limit_s

  def _out_of_time(self, time_s):
    """Whether to refuse now: the landing would soon no longer fit, and the
    mission will not have ended by then."""
    if self.phase in _NOT_REFUSED:
      return False
    left_s = self._brief.time_limit_s - time_s
    # Far from the limit, no landing takes that long: nothing to estimate.
    if left_s > self._p.max_landing_s:
      return False
    if left_s > self.landing_time_s(time_s) + self._p.landing_margin_s:
      return False
    return self.finish_time_s(time_s) > left_s

  def _refuse_for_time(self, time_s):
    reason = TIME_REASONS.get(self.phase, f'no_time_to_{self.phase}')
    if reason == 'no_time_to_grasp' and self.grasp_attempts:
      reason = 'no_time_to_grasp_again'
    self._abort(time_s, reason)

  def landing_time_s(self, time_s):
    """How long a refusal begun now would take to land (s): the moves of
    `handling._step_landing`, from the reference now, to the nominal site
    (the floor map may move it; the margin covers a short way more)."""
    p = self._p
    here = self._segment.sample(time_s)
    height_m = float(here.position[2])
    total_s = 0.0
    if self.grasp.status == 'holding':
      down_m = self._grasp_height_m() + p.release_clearance_m
      total_s += self._vertical_s(abs(height_m - down_m)) + 0.3 + (
          p.release_open_s)
      height_m = down_m
    total_s += self._vertical_s(max(0.0, p.alignment_height_m - height_m))
    site = np.asarray(self._nominal_landing_xy_m(), float)
    total_s += trajectory.duration_for(
        float(np.hypot(*(site - here.position[:2]))), p.max_speed_m_s,
        p.max_accel_m_s2, minimum_s=1.5)
    standing_m = self._calibration.standing_height_m
    return total_s + self._vertical_s(
        max(0.0, p.alignment_height_m - standing_m), slow=True)

  def _vertical_s(self, distance_m, slow=False):
    """The duration of the planner's vertical move (`_vertical`)."""
    scale = 0.5 if slow else 1.0
    return trajectory.duration_for(distance_m,
                                   scale * self._p.max_vertical_speed_m_s,
                                   scale * self._p.max_vertical_accel_m_s2,
                                   minimum_s=1.5)

  def _nominal_landing_xy_m(self):
    """Where the refusal lands before the floor map has its say
    (`handling._landing_site`)."""
    if self._through:
      x, y = (self._brief.drop_xy_m if self.drop_target_xy_m is None
              else self.drop_target_xy_m)
      return x + self._p.landing_offset_m, y
    x, y = self._brief.pickup_xy_m
    return x - self._p.landing_offset_m, y

  def finish_time_s(self, time_s):
    """How long the rest of the mission will take, to the exit (s; inf:
    more than any landing, or not to be counted on)."""
    p = self._p
    if self.phase not in ('release', 'settle') or not self._last_leg():
      return np.inf
    moving_s = max(0.0, self._segment.end_time_s - time_s)
    look_s = p.settle_seen_s + p.exit_s
    if self.phase == 'settle':
      if self._look_started_s is None:
        return moving_s + look_s
      waited_s = time_s - self._look_started_s
      return np.inf if waited_s > p.settle_seen_s else (
          p.settle_seen_s - waited_s + p.exit_s)
    if self._looking_for_marker or self._placing_again:
      return np.inf
    up_s = self._vertical_s(p.alignment_height_m - self._grasp_height_m())
    after_open_s = p.release_open_s + up_s + look_s
    if self._stage == 2:
      return moving_s + after_open_s
    servo_s = p.placement_servo_s if self._brief.drop_error_m > 0 else 0.0
    low_s = p.placement_settle_s + servo_s + after_open_s
    if self._stage == 1:
      return moving_s + low_s
    return moving_s + 0.3 + self._vertical_s(
        p.flight_height_m - self._grasp_height_m()) + low_s

  def _last_leg(self):
    """Whether the mission ends with this payload's exit (a relay's leg
    with more payloads after it says no)."""
    return True
