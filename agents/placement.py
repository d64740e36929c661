"""The planner's placement of the payload: marker, release, settle check.

A mixin of `planner.MissionPlanner`, as `handling.PayloadHandling` is (it
shares the planner's state and helpers).

The release looks for the drop zone's marker first when the brief gives the
zone only roughly (from beside it, from either side in turn, else the
brief's centre). Low over the zone, the carried payload is then measured
against the marker in one down-camera frame, where the pose estimate's
drift cancels, and brought over its centre. The release is low and slow,
and the down camera must see the payload at rest inside the zone before
the exit; one that rolled out is picked up and placed again (bounded).
"""

import dataclasses

import numpy as np

from agents import trajectory


def yaw_for_axis_along_rad(wind_rad, axis_in_body_rad, yaw_now_rad):
  """The vehicle's yaw that turns a carried cylinder's axis (at
  `axis_in_body_rad` from the vehicle's x) along the wind, either way round:
  of the two, the one nearer `yaw_now_rad`."""
  yaw = wind_rad - axis_in_body_rad
  return float(yaw_now_rad + (yaw - yaw_now_rad + np.pi / 2) % np.pi
               - np.pi / 2)


class Placement:
  """The release and settle phases of the mission planner."""

  def _look_for_marker(self, time_s):
    """From beside the zone: the carried payload hides the floor below."""
    side = 1.0 if self._marker_looks % 2 == 0 else -1.0
    look = np.array([self._brief.drop_xy_m[0],
                     self._brief.drop_xy_m[1]
                     + side * self._p.marker_look_offset_m,
                     self._p.flight_height_m])
    self.beliefs.marker_track.reset()
    self._looking_for_marker = True
    self._look_started_s = None
    self._enter('release', time_s,
                self._move(self._end_state(), look, time_s, carrying=True))

  def _release_over(self, time_s, target_xy_m, source):
    self.drop_target_xy_m = np.asarray(target_xy_m, float)
    self.drop_source = source
    self._looking_for_marker = False
    over = np.array([*self.drop_target_xy_m, self._p.flight_height_m])
    self._enter('release', time_s,
                self._move(self._end_state(), over, time_s,
                           yaw_rad=self._release_yaw_rad(), carrying=True))

  def _release_yaw_rad(self):
    """The yaw that lays a carried cylinder's axis along the wind (None:
    keep the yaw).

    A lying cylinder rolls across its axis: set down along the wind's mean
    direction (`search.release_wind_rad`), it is pushed along its length,
    where it does not roll (in realistic trials, cylinders released across
    a steady wind rolled out of the zone seconds after they had come to
    rest). Its angle in the body is the one seen at the grasp
    (`axis_in_body_rad`). Of the two yaws that lay it along the wind, the
    nearer to facing +x, the carry's yaw.
    """
    wind_rad = self.release_wind_rad()
    if (self.payload is None or self.payload.shape != 'cylinder'
        or self.axis_in_body_rad is None or wind_rad is None):
      return None
    return yaw_for_axis_along_rad(wind_rad, self.axis_in_body_rad, 0.0)

  def _step_marker_look(self, time_s):
    p = self._p
    if not self._finished(time_s, settle_s=0.3):
      return
    if self._look_started_s is None:
      # Frames from the way here count too: each is placed with the pose
      # it was taken from.
      self._look_started_s = time_s
    marker_xy = self.beliefs.known_marker_xy_m()
    if marker_xy is not None:
      self._release_over(time_s, marker_xy, 'marker')
    elif time_s - self._look_started_s > p.marker_max_wait_s:
      self._marker_looks += 1
      if self._marker_looks < 2:
        self._look_for_marker(time_s)  # From the other side.
      else:
        # Not seen from either side: the brief's centre is the best known.
        self._release_over(time_s, self._brief.drop_xy_m, 'brief')

  def _step_release(self, time_s, tip_forces_n):
    """Over the zone, down until the payload nearly touches, then open.

    Low (the payload a clearance above the floor) and slow: the vehicle at
    rest before the members open, over `release_time_s` of the grasp.
    Where the zone is a marker to be seen, the payload is first brought over
    its centre from there (`_servo_over_marker`).
    """
    del tip_forces_n
    if self._stage < 2 and self.grasp.status == 'slipped':
      self._abort(time_s, 'payload_lost')
    elif self._looking_for_marker:
      self._step_marker_look(time_s)
    elif self._stage == 0 and self._finished(time_s, settle_s=0.3):
      down = np.array([*self.drop_target_xy_m, self._grasp_height_m()
                       + self._p.release_clearance_m])
      self._next_stage(self._vertical(self._end_state(), down, time_s))
    elif self._stage == 1 and self._finished(
        time_s, settle_s=self._p.placement_settle_s):
      if self._brief.drop_error_m > 0 and not self._servo_over_marker(time_s):
        return
      self.grasp.release(time_s)
      self.placements += 1
      self._placement_moves = 0
      self._next_stage(trajectory.Hold(self._end_state(), time_s))
    elif self._stage == 2 and self._finished(time_s,
                                             settle_s=self._p.release_open_s):
      # Up, and back over the zone's centre if the payload was brought
      # over it: the down camera then sees it below the hub's foot, not
      # beside it where the members stand in its view.
      up = np.array([*self.drop_target_xy_m, self._p.alignment_height_m])
      self.beliefs.payload_track.reset()
      self._look_started_s = None
      self._settle_looks = 0
      self._enter('settle', time_s,
                  self._vertical(self._end_state(), up, time_s))

  def wants_placement_frames(self):
    """Whether the down camera should measure the payload against the
    marker (low over the zone, before the release)."""
    return self.phase == 'release' and self._servo_look_s is not None

  def _servo_over_marker(self, time_s):
    """Brings the carried payload over the marker's centre; True once there.

    The payload hangs where the grasp and the flight left it in the cage,
    centimetres off the hub, and the pose estimate has drifted since the
    marker was seen from beside: both cancel in the offset of the marker
    from the payload seen in one frame (`PlacementError`), combined over
    frames as it sways. A move by it when it is off by more than the
    tolerance and no more than `max_placement_move_m` (more is not the
    payload's sway or the pose's drift but a view to distrust; at most
    `max_placement_moves` of them, each followed by a
    look again unless it was the last); a look that finds no agreeing
    frames within `placement_max_wait_s` leaves the payload where it is.
    """
    p = self._p
    if self._placement_moves >= p.max_placement_moves:
      return True  # Moved as often as allowed, and settled since.
    if self._servo_look_s is None:
      self._servo_look_s = time_s
      self.beliefs.placement_track.reset()
      return False
    offset = self.beliefs.known_placement_error()
    if offset is None:
      if time_s - self._servo_look_s <= p.placement_max_wait_s:
        return False
      self._servo_look_s = None
      return True
    self._servo_look_s = None
    off_by_m = float(np.hypot(*offset))
    if not p.placement_tolerance_m < off_by_m <= p.max_placement_move_m:
      return True  # There already; or a view too far off to act on.
    self._placement_moves += 1
    goal = self._end_state().position.copy()
    goal[:2] += offset
    self._segment = self._move(self._end_state(), goal, time_s, carrying=True)
    self._set_deadline()
    return False

  def _step_settle(self, time_s, tip_forces_n):
    """From above, the payload must be seen at rest inside the zone.

    The members, part way closed, hide four narrow sectors of the floor
    below: not seen in time, it is looked for again turned by 45 degrees.
    """
    del tip_forces_n
    if not self._finished(time_s):
      return
    if self._look_started_s is None:
      # Judged by frames from this hover only: still over their span.
      self._look_started_s = time_s
      self.beliefs.payload_track.reset()
    resting = self._resting_payload()
    if resting is None:
      if time_s - self._look_started_s > self._p.settle_look_s:
        self._settle_looks += 1
        # Another look (a turn, then frames), then perhaps a refusal: it
        # must leave the time to land.
        again_s = self._p.settle_turn_s + self._p.settle_look_s
        if self._settle_looks >= 2 or not self._time_allows(
            time_s, again_s + self._p.landing_s):
          self._abort(time_s, 'payload_not_at_rest_in_zone')
          return
        here = self._end_state()
        self._look_started_s = None
        self._enter('settle', time_s, self._move(
            here, here.position, time_s, yaw_rad=here.yaw_rad + np.pi / 4))
      return
    offset_m = np.hypot(*(np.asarray(resting.position_xy_m)
                          - self.drop_target_xy_m))
    if offset_m <= self._p.drop_zone_radius_m - self._p.drop_zone_margin_m:
      self._enter('exit', time_s, self._exit_move(time_s))
    elif (self.placements >= self._p.max_placements
          or offset_m > self._p.max_replace_distance_m
          or not self._time_allows(time_s, self._p.place_again_s)):
      self._abort(time_s, 'payload_outside_zone')
    else:  # It rolled out: pick it up and place it again.
      self._placing_again = True
      self.payload = resting  # Followed from here on.
      self._align(time_s, resting, self._end_state())

  def _exit_move(self, time_s):
    """Up and away in one move: from here the tips clear the payload."""
    away = self._end_state().position + np.array(
        [self._p.exit_distance_m, 0.0, 0.0])
    away[2] = self._p.flight_height_m
    return self._move(self._end_state(), away, time_s)

  def _resting_payload(self):
    """The payload, if enough frames agree on where it lies (it lies still)
    to within half the zone's margin; None otherwise."""
    fused, agreeing = self.beliefs.payload_track.fused()
    if fused is None or fused.frames < self._p.settle_detections:
      return None
    sigma_m = float(max(fused.sigma[:2]))
    if sigma_m > self._p.drop_zone_margin_m / 2:
      return None
    return dataclasses.replace(agreeing[-1],
                               position_xy_m=np.asarray(fused.value[:2]),
                               position_sigma_m=sigma_m)
