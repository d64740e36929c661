"""The planner's payload handling: grasp, lift, refusal.

A mixin of `planner.MissionPlanner` (it shares the planner's state and
helpers), kept apart so that the flight phases and the handling of the
payload each read on their own; the release and the settle check are in
`placement.py`.

The grasp holds or the planner knows it failed: the lift starts with a
trial lift of 2 cm, held while the tip forces and the thrust confirm the
load; a grip that slips, then or on the way up, is set down and tried again,
a bounded number of times, then refused. A refusal sets a held payload
down, rises clear of it, and lands on the open members away from it and
from whatever the down camera saw standing on the floor (`floor_map`).

Near the barrier the members never open fully: the open fraction of the
grasp keeps their reach (from the vehicle's closing curve) clear of it.
"""

import numpy as np

from agents import grasp as grasp_lib
from agents import trajectory
from entities.vehicle_geometry import MEMBER_AZIMUTHS_DEG


class PayloadHandling:
  """The handling phases of the mission planner."""

  @property
  def payload_search_xy_m(self):
    """Where the payload is looked for: the object nearest this is it.

    The search centre (`search`: the brief's nominal pickup, or where the
    payload is looked for since) until the payload has been seen well enough
    to descend on; then where it was seen, so that a payload a failed grasp
    (or the wind) moved stays the one followed, not a distractor nearer
    the nominal spot; while it is followed or surveyed for, where it was
    last seen (`search`). Released, it is looked for where it was set down.
    """
    if self.phase == 'settle' and self.drop_target_xy_m is not None:
      return tuple(self.drop_target_xy_m)
    followed = self._followed_search_xy()
    if followed is not None:
      return tuple(followed)
    if self.payload is not None:
      return tuple(self.payload.position_xy_m)
    return tuple(self.search_centre_xy_m)

  def observe_load(self, carried_mass_kg):
    """What the thrust says is carried beyond the bare vehicle (kg)."""
    self._carried_mass_kg = float(carried_mass_kg)

  def _step_grasp(self, time_s, tip_forces_n):
    if self.grasp.status == 'holding':
      self.grasp_record = self.grasp.last_check
      goal = self._end_state().position.copy()
      goal[2] += self._p.trial_lift_m
      self._enter('lift', time_s,
                  self._vertical(self._end_state(), goal, time_s, slow=True))
    elif self.grasp.status == 'failed':
      self._correct_aim(tip_forces_n, self._segment.sample(time_s).yaw_rad)
      self.grasp.release(time_s)
      if self.grasp_attempts >= self._p.max_grasp_attempts:
        self._abort(time_s, 'grasp_force_check_failed')
        return
      if not self._time_for_another_grasp(time_s):
        self._abort(time_s, 'no_time_to_grasp_again')
        return
      # Re-align from above with fresh detections, then try again.
      self._align(time_s, self._payload_as_last_seen(), self._end_state())

  def _step_lift(self, time_s, tip_forces_n):
    """Trial lift and carry check (0), up (1); or set down (2), open (3).

    Tips that slide on a payload too heavy or slippery to hold keep touching
    it through the trial lift; they slide off its top on the way up, the
    payload still on the floor, and it is set down and tried again too.
    """
    del tip_forces_n
    if self._stage in (0, 1) and self.grasp.status == 'slipped':
      self._set_down(time_s)
    elif self._stage == 0 and self._finished(time_s,
                                             settle_s=self._p.carry_check_s):
      if not self._load_confirmed():
        self._set_down(time_s)
        return
      if self._placing_again:  # Beside the zone: carried low, over it.
        over = self._end_state().position.copy()
        over[:2] = self.drop_target_xy_m
        self._enter('release', time_s, self._move(self._end_state(), over,
                                                  time_s, carrying=True))
        return
      goal = self._end_state().position.copy()
      goal[2] = self._p.flight_height_m
      self._next_stage(self._vertical(self._end_state(), goal, time_s))
    elif self._stage == 1 and self._finished(time_s, settle_s=0.3):
      self._leave_pickup(time_s)
    elif self._stage == 2 and self._finished(time_s, settle_s=0.3):
      self.grasp.release(time_s)
      self._next_stage(trajectory.Hold(self._end_state(), time_s))
    elif self._stage == 3 and self._finished(time_s,
                                             settle_s=self._p.release_open_s):
      self._align(time_s, self.payload, self._end_state())

  def _correct_aim(self, tip_forces_n, yaw_rad):
    """Moves the next descent's aim away from the pads that felt nothing.

    The shared tendon stops closing when the touching members hold its
    tension: a member on the side the payload lies away from stays short of
    it. The payload's face is then farther on that side, and the cage's
    centre should lie away from it. Untouched pads on opposite sides, or
    none, or all, name no direction.
    """
    p = self._p
    touching = np.asarray(tip_forces_n, float) > (
        self.grasp.parameters.contact_threshold_n)
    if touching.all() or not touching.any():
      return
    azimuths = yaw_rad + np.deg2rad(np.asarray(MEMBER_AZIMUTHS_DEG))
    untouched = np.stack([np.cos(azimuths), np.sin(azimuths)], axis=1)[
        ~touching].sum(axis=0)
    if np.linalg.norm(untouched) < 0.5:
      return
    correction = self.aim_correction_xy_m - (
        p.aim_correction_step_m * untouched / np.linalg.norm(untouched))
    size = np.linalg.norm(correction)
    if size > p.max_aim_correction_m:
      correction *= p.max_aim_correction_m / size
    self.aim_correction_xy_m = correction

  def _time_for_another_grasp(self, time_s, grasp_s=None):
    """Whether another grasp (`grasp_s`; default a set-down or a look from
    above first) and the rest of the mission fit in the brief's time limit."""
    p = self._p
    grasp_s = p.grasp_again_s if grasp_s is None else grasp_s
    rest_s = p.grasp_to_exit_s + (p.marker_placement_s
                                  if self._brief.drop_error_m > 0 else 0.0)
    return self._time_allows(time_s, grasp_s + rest_s)

  def _load_confirmed(self):
    """The tips hold, and the thrust carries more than the bare vehicle."""
    held = self.grasp.status == 'holding'
    if self._carried_mass_kg is None:  # No thrust reading: the tips alone.
      return held
    return held and self._carried_mass_kg >= self._p.min_carried_mass_kg

  def _set_down(self, time_s):
    """Back down to the grasp height, then open and try again (bounded)."""
    if self.grasp_attempts >= self._p.max_grasp_attempts:
      self._abort(time_s, 'payload_slipped')
      return
    if not self._time_for_another_grasp(time_s):
      self._abort(time_s, 'no_time_to_grasp_again')
      return
    start = self._segment.sample(time_s)
    down = start.position.copy()
    down[2] = self._grasp_height_m()
    self._next_stage(self._vertical(start, down, time_s))
    self._stage = 2

  def _step_landing(self, time_s, tip_forces_n):
    """Set a held payload down (0) and open (1); up (2), clear of the
    payload (3), then slowly down onto the open members (4)."""
    if self._stage == 0 and self._finished(time_s, settle_s=0.3):
      self.grasp.release(time_s)
      self._next_stage(trajectory.Hold(self._end_state(), time_s))
    elif self._stage == 1 and self._finished(time_s,
                                             settle_s=self._p.release_open_s):
      self._rise_to_leave(time_s, self._end_state())
    elif self._stage == 2 and self._finished(time_s):
      site, self._landing_theta_rad = self._landing_site()
      self._next_stage(self._move(self._end_state(), site, time_s))
    elif self._stage == 3 and self._finished(time_s):
      # Clear: legs out to land (or in, as far as the room there asks).
      theta = self._landing_theta_rad
      self.grasp.set_open_fraction(time_s,
                                   theta / self._calibration.theta_max_rad)
      goal = self._end_state().position.copy()
      goal[2] = self._standing_height_m(theta) - self._p.landed_height_margin_m
      self._next_stage(self._vertical(self._end_state(), goal, time_s,
                                      slow=True))
    elif self._stage == 4:
      weight_n = self._calibration.mass_kg * grasp_lib.GRAVITY_M_S2
      if self._finished(time_s) or np.sum(tip_forces_n) > 0.8 * weight_n:
        self._enter('landed', time_s, self._segment)

  def _abort(self, time_s, reason):
    """Gives up safely: sets a held payload down, moves clear of it, lands."""
    self.abort_reason = reason
    self.abort_time_s = time_s
    start = self._segment.sample(time_s)
    if self.grasp.status == 'holding':
      down = start.position.copy()
      down[2] = self._grasp_height_m() + self._p.release_clearance_m
      self._enter('landing', time_s, self._vertical(start, down, time_s))
      return
    self.grasp.release(time_s)
    self._enter('landing', time_s, None)
    self._rise_to_leave(time_s, start)

  def _rise_to_leave(self, time_s, start):
    """Landing stage 2: up to the alignment height, clear of the payload."""
    up = start.position.copy()
    up[2] = max(up[2], self._p.alignment_height_m)
    self._segment = self._vertical(start, up, time_s)
    self._stage = 2

  def _landing_site(self):
    """Where to land, and the morph command (rad) to land with.

    Short of the pickup, or beyond the zone once through the passage; moved
    back (or on) to where the open members clear what the down camera saw
    on the floor and the pillars seen, if anything is near (`floor_map`).
    Where no spot is known to leave the open members room, the members
    close as far as the room of the best one asks, while the tips still
    stand wide enough to hold the vehicle up; wider than that they stay
    open (`floor_map.FloorMapParameters.min_stance_radius_m`).
    """
    if self._through:
      x, y = (self._brief.drop_xy_m if self.drop_target_xy_m is None
              else self.drop_target_xy_m)
      x += self._p.landing_offset_m
    else:
      x, y = self._brief.pickup_xy_m
      x -= self._p.landing_offset_m
    calibration, floor_p = self._calibration, self.floor_map.parameters
    (x, y), room_m = self.floor_map.landing_site(
        (x, y), 1 if self._through else -1, calibration.open_reach_m,
        blocked=lambda xy: self.avoidance.near_seen(xy, 0.0))
    theta = 0.0
    if room_m < calibration.open_reach_m + floor_p.margin_m:
      closed = calibration.theta_for_reach(room_m - floor_p.margin_m)
      if closed is not None and calibration.tip_radius_at(closed) >= (
          floor_p.min_stance_radius_m):
        theta = closed
    return np.array([x, y, self._p.alignment_height_m]), theta

  def _standing_height_m(self, theta_rad):
    """Hub height at which the members at `theta_rad` just touch the floor."""
    if theta_rad == 0.0:
      return self._calibration.standing_height_m
    return (self._calibration.tip_depth_at(theta_rad)
            + self._calibration.tip_radius_m)

  def _around_fraction(self, estimate):
    """The open fraction whose tips clear a payload's longest side by the
    grasp's envelope margin."""
    return self.grasp.preshape_fraction(max(estimate.width_m,
                                            estimate.length_m))

  def _open_for_descent(self, time_s, estimate):
    """Opens the members to go down around the payload: as far as the
    barrier allows before the passage, just around the payload beyond it.
    Returns False when the barrier leaves no room to go down around it."""
    if self._through:
      self.grasp.set_open_fraction(time_s, self._around_fraction(estimate))
      return True
    return (self._keep_clear_of_barrier(time_s, estimate.position_xy_m[0])
            and self.grasp.open_fraction <= self._around_fraction(estimate))

  def _keep_clear_of_barrier(self, time_s, x_m):
    """Before the passage, closes the open members as far as a barrier near
    x (m) asks: the least-closed fraction whose reach keeps clear of it, or
    fully closed if none does. Returns whether one did."""
    passage = None if self._through else self.beliefs.passage_guess()
    if passage is None:
      return True
    theta = self._calibration.theta_for_reach(
        passage.entrance_x_m - self._p.barrier_clearance_m - x_m)
    self.grasp.set_open_fraction(
        time_s, 1.0 if theta is None else theta / self._calibration.theta_max_rad)
    return theta is not None
