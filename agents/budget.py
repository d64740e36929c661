"""The planner's time budget: a refusal that still lands in time.

A mixin of `planner.MissionPlanner` (it shares the planner's state and
helpers), as `handling.PayloadHandling` is.

The pilot is told the mission's time limit with the brief
(`MissionBrief.time_limit_s`). A refusal is safe only if its landing ends
before that limit: set a held payload down, open, rise clear, fly to the
landing site, go down slowly (`handling._step_landing`), some 8-11 s. So,
at every step, once the time left falls to what the landing from here
would take (`landing_time_s`, from the same moves, plus a margin), the
planner refuses there and then, whatever the phase is waiting for, unless
the rest of the mission is expected to end in the exit before the limit
(`finish_time_s`: the moves as planned, the waits as long as they take
when they succeed; only the transport and the release are that near the
end).

Not refused for time: the exit, and the passage, a move through an
opening that a landing must not turn back in (before it, the transport
keeps the passage's time in hand as well). Low over the zone, or in the
settle look, a refusal is the release without its last checks: it sets
the payload down there (or it lies there already) and flies off beyond
the zone to land, away from the payload as the exit would. The settle
look is never waited on past that point: if it then failed, its refusal
would have no time left to land.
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
                'release': 'no_time_to_release',
                'settle': 'no_time_to_confirm_at_rest'}

# Phases not refused for time (see above); the rest of them are over.
_NOT_REFUSED = ('passage', 'exit', 'done', 'landing', 'landed')


class TimeBudget:
  """The time-limit rule of the mission planner."""

  def _time_allows(self, time_s, needed_s):
    """Whether `needed_s` more still fits in the brief's time limit."""
    return time_s + needed_s <= self._brief.time_limit_s

  def _out_of_time(self, time_s):
    """Whether to refuse now: soon the landing would no longer fit, and
    the mission will not have ended by then."""
    if self.phase in _NOT_REFUSED:
      return False
    p = self._p
    left_s = self._brief.time_limit_s - time_s
    # Far from the limit, no landing takes that long: nothing to estimate.
    if left_s > p.max_landing_s + p.release_to_exit_s:
      return False
    # From the transport on, the next chance to refuse is past the passage.
    passage_s = self._passage_s() if self.phase == 'transport' else 0.0
    if left_s > (self.landing_time_s(time_s) + p.landing_margin_s
                 + passage_s):
      return False
    return self.finish_time_s(time_s, passage_s) > left_s

  def _passage_s(self):
    """The carry from the transport's viewpoint beyond the barrier (s)."""
    here = self._end_state().position
    beyond_x_m = self.route.leg_end_x_m(self._brief.drop_xy_m[0])
    return trajectory.duration_for(
        abs(beyond_x_m - here[0]), self._p.carry_speed_m_s,
        self._p.carry_accel_m_s2, minimum_s=1.5)

  def finish_time_s(self, time_s, passage_s=0.0):
    """How long the rest of the mission will take, nominally, to the exit
    (s; inf: longer than any landing, or not to be counted on)."""
    p = self._p
    if not self._last_leg() or self._placing_again or (
        self.phase not in ('transport', 'release')):
      return np.inf
    moving_s = max(0.0, self._segment.end_time_s - time_s)
    if self.phase == 'transport' or self._looking_for_marker:
      marker_s = p.marker_placement_s if self._brief.drop_error_m > 0 else 0.0
      return moving_s + passage_s + p.release_to_exit_s + marker_s
    up_s = self._vertical_s(p.alignment_height_m - self._grasp_height_m())
    rest_s = p.release_open_s + up_s + p.settle_seen_s + p.exit_s
    if self._stage >= 2:
      return moving_s + rest_s
    servo_s = p.placement_servo_s if self._brief.drop_error_m > 0 else 0.0
    if self._stage == 1:
      return moving_s + rest_s + p.placement_settle_s + self._servo_left_s(
          time_s, servo_s)
    rest_s += p.placement_settle_s + servo_s
    return moving_s + 0.3 + self._vertical_s(
        p.flight_height_m - self._grasp_height_m()) + rest_s

  def _servo_left_s(self, time_s, servo_s):
    """What is left of the marker servo (`_servo_over_marker`), nominally
    `servo_s` in all: its look, a move and a settle."""
    p = self._p
    if servo_s == 0.0 or self._placement_moves >= p.max_placement_moves:
      return 0.0  # None, or moved: the move and the settle are left.
    if self._servo_look_s is None:
      return servo_s
    return servo_s - min(time_s - self._servo_look_s, p.placement_max_wait_s)

  def _last_leg(self):
    """Whether the mission ends with this payload's exit (a relay's leg
    with more payloads after it says no)."""
    return True

  def refuse(self, time_s, reason):
    """Gives up with a safe landing (`handling._abort`): for the relay
    agent, when the next leg would not fit."""
    self._abort(time_s, reason)

  def _refuse_for_time(self, time_s):
    reason = TIME_REASONS.get(self.phase, f'no_time_to_{self.phase}')
    if reason == 'no_time_to_grasp' and self.grasp_attempts:
      reason = 'no_time_to_grasp_again'
    self._abort(time_s, reason)

  def landing_time_s(self, time_s):
    """How long a refusal begun now would take to land (s): the moves of
    `handling._step_landing`, from the reference now, to its site."""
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
    site = self._landing_xy_m(time_s)
    total_s += trajectory.duration_for(
        float(np.hypot(*(site - here.position[:2]))), p.max_speed_m_s,
        p.max_accel_m_s2, minimum_s=1.5)
    # Down onto the open members (the floor map may ask them part way in,
    # a little less far down).
    down_m = self._calibration.standing_height_m - p.landed_height_margin_m
    return total_s + self._vertical_s(
        max(height_m, p.alignment_height_m) - down_m, slow=True)

  def time_for_a_leg(self, time_s, before_s):
    """Whether another payload's leg, begun `before_s` from now (a flight
    back), fits: its search up to the first grasp's time check
    (`leg_search_s`), and what that check asks from there. A landing need
    not be added: within the leg, the refusal comes while it fits."""
    p = self._p
    return self._time_allows(time_s, before_s + p.leg_search_s
                             + p.align_and_descend_s + p.grasp_to_exit_s)

  def _vertical_s(self, distance_m, slow=False):
    """The duration of the planner's vertical move (`_vertical`)."""
    scale = 0.5 if slow else 1.0
    return trajectory.duration_for(distance_m,
                                   scale * self._p.max_vertical_speed_m_s,
                                   scale * self._p.max_vertical_accel_m_s2,
                                   minimum_s=1.5)

  def _landing_xy_m(self, time_s):
    """Where a refusal now would land (`handling._landing_site`: moved by
    what the floor map holds), worked out again every
    `landing_site_every_s` at most, and when the passage is behind."""
    cached = self._landing_estimate
    if cached is None or cached[1] != self._through or (
        time_s - cached[0] >= self._p.landing_site_every_s):
      site, _ = self._landing_site()
      self._landing_estimate = (time_s, self._through, site[:2])
    return self._landing_estimate[2]
