"""The phase-wise mission planner.

takeoff -> approach -> scouting -> alignment -> descent -> grasp -> lift ->
transport -> passage -> release -> exit -> done, with `landing` (then
`landed`) when the mission is infeasible and the vehicle gives up safely.

The planner turns the mission brief and what perception reports into a
smooth reference, planned a segment at a time from where the previous
segment ends, never from the measured position (SPEC.md section 5). It owns
the grasp controller, which sets the morph command.
"""

import dataclasses

import numpy as np

from agents import grasp as grasp_lib
from agents import trajectory

@dataclasses.dataclass(frozen=True)
class MissionBrief:
  """What the pilot is told: the nominal pickup spot and the drop zone (m)."""
  pickup_xy_m: tuple
  drop_xy_m: tuple

  @classmethod
  def from_observation(cls, values):
    """From the task's 'mission_brief' observation [x_o, y_o, x_g, y_g]."""
    x_o, y_o, x_g, y_g = (float(v) for v in np.ravel(values))
    return cls(pickup_xy_m=(x_o, y_o), drop_xy_m=(x_g, y_g))


PHASES = ('takeoff', 'approach', 'scouting', 'alignment', 'descent', 'grasp',
          'lift', 'transport', 'passage', 'release', 'exit', 'done',
          'landing', 'landed')


@dataclasses.dataclass(frozen=True)
class PlannerParameters:
  """Heights, speeds and timings of the mission, in one place."""
  # Paper, Table I: nominal flight height.
  flight_height_m: float = 1.5
  alignment_height_m: float = 1.2
  max_speed_m_s: float = 1.0
  max_accel_m_s2: float = 1.0
  max_vertical_speed_m_s: float = 0.6
  max_vertical_accel_m_s2: float = 0.8
  carry_speed_m_s: float = 0.8
  carry_accel_m_s2: float = 0.6
  # The scouting circle of the paper, r_s and w_s.
  scouting_radius_m: float = 0.3
  min_scouting_radius_m: float = 0.05
  # Keep the open members this far from the barrier while scouting.
  barrier_clearance_m: float = 0.1
  survey_back_off_m: float = 0.6
  scouting_omega_rad_s: float = 2 * np.pi / 5.0
  scouting_min_time_s: float = 2.0
  scouting_max_turns: float = 1.5
  localized_detections: int = 4
  localized_spread_m: float = 0.02
  alignment_settle_s: float = 0.8
  passage_view_distance_m: float = 1.2
  passage_search_back_off_m: float = 0.5
  passage_settle_s: float = 0.8
  passage_detections: int = 3
  # The tips meet the payload this fraction of its height above the floor:
  # below the middle, so the members cage it from underneath.
  contact_height_fraction: float = 0.35
  release_clearance_m: float = 0.02
  release_open_s: float = 0.8
  exit_distance_m: float = 1.0
  max_grasp_attempts: int = 3
  max_payload_width_m: float = 0.30  # Wider than this: too big for the cage.
  landing_offset_m: float = 0.9  # Land this far short of the payload.
  landed_height_margin_m: float = 0.03


class MissionPlanner:
  """Decides the phase, the reference, and (through the grasp) theta_m."""

  def __init__(self, calibration, parameters=PlannerParameters(),
               grasp_parameters=grasp_lib.GraspParameters()):
    self._brief = None
    self._calibration = calibration
    self._p = parameters
    self.grasp = grasp_lib.GraspController(calibration, grasp_parameters)
    self.reset()

  def reset(self):
    self.phase = None
    self._segment = None
    self._phase_start_s = 0.0
    self._payload_detections = []
    self._passage_detections = []
    self.payload = None  # The accepted PayloadEstimate.
    self.passage = None  # The accepted PassageEstimate.
    self.abort_reason = None
    self.grasp_attempts = 0
    self.grasp_record = None  # The force check at lift-off.

  # -- Public state ---------------------------------------------------------

  @property
  def parameters(self):
    return self._p

  @property
  def done(self):
    return self.phase in ('done', 'landed')

  def reference(self, time_s):
    return self._segment.sample(time_s)

  def wants_down_camera(self):
    return self.phase in ('approach', 'scouting', 'alignment')

  def wants_front_camera(self):
    return self.phase in ('approach', 'scouting', 'alignment', 'transport')

  # -- Stepping -------------------------------------------------------------

  def start(self, time_s, home_position, brief):
    """Plans the take-off from where the vehicle stands at the start.

    Args:
      time_s: the mission clock.
      home_position: where the vehicle stands (its first position reading).
      brief: a `MissionBrief` (nominal pickup_xy_m, drop_xy_m).
    """
    self._brief = brief
    home = np.asarray(home_position, float)
    start = trajectory.rest(home)
    goal = np.array([home[0], home[1], self._p.flight_height_m])
    self._enter('takeoff', time_s, self._vertical(start, goal, time_s))

  def step(self, time_s, payload_estimate, passage_estimate, tip_forces_n):
    """Advances the mission one control step; returns theta_m (rad)."""
    if payload_estimate is not None:
      self._payload_detections.append(payload_estimate)
    if passage_estimate is not None:
      self._passage_detections.append(passage_estimate)
    getattr(self, f'_step_{self.phase}')(time_s, tip_forces_n)
    return self.grasp.command(time_s, tip_forces_n)

  # -- Phases ---------------------------------------------------------------

  def _step_takeoff(self, time_s, tip_forces_n):
    del tip_forces_n
    if self._finished(time_s):
      # First to a point short of the pickup, from where the front camera
      # can measure the barrier before the open members go near it.
      pickup = np.asarray(self._brief.pickup_xy_m, float)
      survey = np.array([pickup[0] - self._p.survey_back_off_m, pickup[1],
                         self._p.flight_height_m])
      self._enter('approach', time_s,
                  self._move(self._end_state(), survey, time_s))

  def _step_approach(self, time_s, tip_forces_n):
    del tip_forces_n
    if self._stage == 0 and self._finished(time_s,
                                           settle_s=self._p.passage_settle_s):
      self._scouting_radius_m = self._safe_scouting_radius()
      pickup = np.asarray(self._brief.pickup_xy_m, float)
      circle_start = np.array([pickup[0], pickup[1] + self._scouting_radius_m,
                               self._p.flight_height_m])
      self._next_stage(self._move(self._end_state(), circle_start, time_s))
    elif self._stage == 1 and self._finished(time_s):
      self._payload_detections = []
      circle = trajectory.ScoutingCircle(
          self._brief.pickup_xy_m, self._scouting_radius_m,
          self._p.scouting_omega_rad_s, self._p.flight_height_m, time_s)
      self._enter('scouting', time_s, circle)

  def _safe_scouting_radius(self):
    """r_s, shrunk so that the open members stay clear of a seen barrier."""
    passage = self._passage_estimate()
    if passage is None:
      return self._p.scouting_radius_m
    room = (passage.entrance_x_m - self._p.barrier_clearance_m
            - self._calibration.open_reach_m - self._brief.pickup_xy_m[0])
    return float(np.clip(room, self._p.min_scouting_radius_m,
                         self._p.scouting_radius_m))

  def _step_scouting(self, time_s, tip_forces_n):
    del tip_forces_n
    localized = self._localized_payload()
    if (localized is not None
        and time_s - self._phase_start_s >= self._p.scouting_min_time_s):
      self._align(time_s, localized, self._segment.sample(time_s))
    elif self._segment.turns(time_s) > self._p.scouting_max_turns:
      self._abort(time_s, 'payload_not_found')

  def _align(self, time_s, estimate, start_state):
    goal = np.array([*estimate.position_xy_m, self._p.alignment_height_m])
    # The members sit at 0, 90, 180, 270 degrees: face the payload's sides.
    yaw = 0.0 if estimate.shape == 'sphere' else _nearest_quarter_turn(
        estimate.yaw_rad)
    self._payload_detections = []
    self._enter('alignment', time_s,
                self._move(start_state, goal, time_s, yaw_rad=yaw))

  def _step_alignment(self, time_s, tip_forces_n):
    del tip_forces_n
    if not self._finished(time_s, settle_s=self._p.alignment_settle_s):
      return
    estimate = self._localized_payload(require_spread=False)
    if estimate is None:
      return  # Keep hovering until the camera has seen it from here.
    self.payload = estimate
    passage = self._passage_estimate()
    if estimate.width_m > self._p.max_payload_width_m:
      self._abort(time_s, 'payload_too_large_for_cage')
      return
    if passage is not None and not self._passage_feasible(passage):
      self._abort(time_s, 'passage_too_narrow')
      return
    goal = np.array([*estimate.position_xy_m, self._grasp_height_m()])
    self._enter('descent', time_s,
                self._vertical(self._end_state(), goal, time_s))

  def _step_descent(self, time_s, tip_forces_n):
    del tip_forces_n
    if self._finished(time_s, settle_s=0.3):
      self.grasp_attempts += 1
      self.grasp.begin(time_s, self.payload.width_m)
      self._enter('grasp', time_s, trajectory.Hold(self._end_state(), time_s))

  def _step_grasp(self, time_s, tip_forces_n):
    del tip_forces_n
    if self.grasp.status == 'holding':
      self.grasp_record = self.grasp.last_check
      goal = self._end_state().position.copy()
      goal[2] = self._p.flight_height_m
      self._enter('lift', time_s,
                  self._vertical(self._end_state(), goal, time_s))
    elif self.grasp.status == 'failed':
      self.grasp.release()
      if self.grasp_attempts >= self._p.max_grasp_attempts:
        self._abort(time_s, 'grasp_force_check_failed')
        return
      # Re-align from above with fresh detections, then try again.
      self._align(time_s, self.payload, self._end_state())

  def _step_lift(self, time_s, tip_forces_n):
    del tip_forces_n
    if not self._finished(time_s, settle_s=0.3):
      return
    passage = self._passage_estimate()
    if passage is None:
      # Not seen yet: back off a little, facing the barrier, to widen the
      # front camera's view of its base.
      view_x = self._end_state().position[0] - self._p.passage_search_back_off_m
      view_y = self._end_state().position[1]
    else:
      view_x = passage.entrance_x_m - self._p.passage_view_distance_m
      view_y = passage.centre_y_m
    goal = np.array([view_x, view_y, self._p.flight_height_m])
    self._passage_detections = []
    # Face +x again: the front camera then looks straight at the passage,
    # and the closed members stand square to its walls.
    self._enter('transport', time_s,
                self._move(self._end_state(), goal, time_s, yaw_rad=0.0,
                           carrying=True))

  def _step_transport(self, time_s, tip_forces_n):
    del tip_forces_n
    if not self._finished(time_s, settle_s=self._p.passage_settle_s):
      return
    if len(self._passage_detections) < self._p.passage_detections:
      return  # Hover until the front camera has seen the passage.
    passage = self._passage_estimate()
    self.passage = passage
    if not self._passage_feasible(passage):
      self._abort(time_s, 'passage_too_narrow')
      return
    here = self._end_state().position
    aligned = abs(here[1] - passage.centre_y_m) < 0.02 and (
        passage.entrance_x_m - here[0] < self._p.passage_view_distance_m + 0.2)
    if not aligned:  # First sight from afar: move to the proper viewpoint.
      goal = np.array([passage.entrance_x_m - self._p.passage_view_distance_m,
                       passage.centre_y_m, self._p.flight_height_m])
      self._passage_detections = []
      self._enter('transport', time_s,
                  self._move(self._end_state(), goal, time_s, yaw_rad=0.0,
                             carrying=True))
      return
    # Straight along the centre line until level with the drop zone: the
    # task keeps the zone clear of the exit, so the turn happens outside.
    through = np.array([self._brief.drop_xy_m[0], passage.centre_y_m,
                        self._p.flight_height_m])
    self._enter('passage', time_s,
                self._move(self._end_state(), through, time_s, carrying=True))

  def _step_passage(self, time_s, tip_forces_n):
    del tip_forces_n
    if self._finished(time_s):
      over = np.array([*self._brief.drop_xy_m, self._p.flight_height_m])
      self._enter('release', time_s,
                  self._move(self._end_state(), over, time_s, carrying=True))

  def _step_release(self, time_s, tip_forces_n):
    """Over the zone, down until the payload nearly touches, then open."""
    del tip_forces_n
    if self._stage == 0 and self._finished(time_s, settle_s=0.3):
      down = np.array([*self._brief.drop_xy_m, self._grasp_height_m()
                       + self._p.release_clearance_m])
      self._next_stage(self._vertical(self._end_state(), down, time_s))
    elif self._stage == 1 and self._finished(time_s, settle_s=0.4):
      self.grasp.release()
      self._next_stage(trajectory.Hold(self._end_state(), time_s))
    elif self._stage == 2 and self._finished(time_s,
                                             settle_s=self._p.release_open_s):
      up = self._end_state().position.copy()
      up[2] = self._p.flight_height_m
      self._enter('exit', time_s, self._vertical(self._end_state(), up, time_s))

  def _step_exit(self, time_s, tip_forces_n):
    """Straight up, then away along the direction of travel."""
    del tip_forces_n
    if self._stage == 0 and self._finished(time_s):
      away = self._end_state().position + np.array(
          [self._p.exit_distance_m, 0.0, 0.0])
      self._next_stage(self._move(self._end_state(), away, time_s))
    elif self._stage == 1 and self._finished(time_s):
      self._enter('done', time_s, trajectory.Hold(self._end_state(), time_s))

  def _step_done(self, time_s, tip_forces_n):
    del time_s, tip_forces_n

  def _step_landing(self, time_s, tip_forces_n):
    """Clear of the payload, then slowly down onto the open members."""
    if self._stage == 0 and self._finished(time_s):
      goal = self._end_state().position.copy()
      goal[2] = self._calibration.standing_height_m - self._p.landed_height_margin_m
      self._next_stage(self._vertical(self._end_state(), goal, time_s,
                                      slow=True))
    elif self._stage == 1:
      weight_n = self._calibration.mass_kg * grasp_lib.GRAVITY_M_S2
      if self._finished(time_s) or np.sum(tip_forces_n) > 0.8 * weight_n:
        self._enter('landed', time_s, self._segment)

  def _step_landed(self, time_s, tip_forces_n):
    del time_s, tip_forces_n

  # -- Helpers --------------------------------------------------------------

  def _abort(self, time_s, reason):
    """Gives up safely: open, move clear of the payload, land."""
    self.abort_reason = reason
    self.grasp.release()
    start = self._segment.sample(time_s)
    pickup = np.asarray(self._brief.pickup_xy_m, float)
    clear = np.array([pickup[0] - self._p.landing_offset_m, pickup[1],
                      self._calibration.standing_height_m + 0.3])
    self._enter('landing', time_s, self._move(start, clear, time_s))

  def _enter(self, phase, time_s, segment):
    self.phase = phase
    self._phase_start_s = time_s
    self._segment = segment
    self._stage = 0

  def _next_stage(self, segment):
    self._segment = segment
    self._stage += 1

  def _finished(self, time_s, settle_s=0.0):
    return time_s >= getattr(self._segment, 'end_time_s', np.inf) + settle_s

  def _end_state(self):
    return self._segment.goal

  def _move(self, start, goal, time_s, yaw_rad=None, carrying=False):
    distance = float(np.linalg.norm(np.asarray(goal) - start.position))
    speed = self._p.carry_speed_m_s if carrying else self._p.max_speed_m_s
    accel = self._p.carry_accel_m_s2 if carrying else self._p.max_accel_m_s2
    return trajectory.Quintic(
        start, goal, time_s,
        trajectory.duration_for(distance, speed, accel, minimum_s=1.5),
        goal_yaw_rad=yaw_rad)

  def _vertical(self, start, goal, time_s, slow=False):
    distance = float(np.linalg.norm(np.asarray(goal) - start.position))
    scale = 0.5 if slow else 1.0
    return trajectory.Quintic(
        start, goal, time_s,
        trajectory.duration_for(distance,
                                scale * self._p.max_vertical_speed_m_s,
                                scale * self._p.max_vertical_accel_m_s2,
                                minimum_s=1.5))

  def _grasp_height_m(self):
    """Hub height at which the closing tips meet the payload low on its sides."""
    c = self._calibration
    contact_radius = self.payload.width_m / 2 + c.tip_radius_m
    tip_depth = c.tip_depth_at(c.theta_for_tip_radius(contact_radius))
    return tip_depth + self._p.contact_height_fraction * self.payload.height_m

  def _localized_payload(self, require_spread=True):
    detections = self._payload_detections[-self._p.localized_detections:]
    if len(detections) < self._p.localized_detections:
      return None
    xy = np.array([d.position_xy_m for d in detections])
    if require_spread and np.max(np.std(xy, axis=0)) > self._p.localized_spread_m:
      return None
    return _combine_payload(detections)

  def _passage_estimate(self):
    detections = self._passage_detections[-8:]
    if not detections:
      return None
    return dataclasses.replace(
        detections[-1],
        width_m=float(np.median([d.width_m for d in detections])),
        centre_y_m=float(np.median([d.centre_y_m for d in detections])),
        entrance_x_m=float(np.median([d.entrance_x_m for d in detections])))

  def compact_width_m(self):
    """Width across the vehicle in the passage, closed on the payload.

    The widest of: the rotor frame, the knees (from the bench closing curve,
    at the command whose tips just meet the payload), the tips around it.
    """
    c = self._calibration
    if self.payload is None:
      return 2 * c.frame_half_width_m
    tip_radius = self.payload.width_m / 2 + c.tip_radius_m
    knee_radius = c.knee_radius_at(c.theta_for_tip_radius(tip_radius))
    return 2 * max(c.frame_half_width_m, knee_radius,
                   tip_radius + c.tip_radius_m)

  def _passage_feasible(self, passage):
    open_width = 2 * self._calibration.closing_tip_radius_m[0]
    desired = grasp_lib.desired_footprint_width(
        open_width, passage.width_m, self.grasp.parameters.delta_p_m)
    return self.compact_width_m() <= desired


def _combine_payload(detections):
  """Median of recent detections; the shape by majority."""
  shapes = [d.shape for d in detections]
  shape = max(set(shapes), key=shapes.count)
  return dataclasses.replace(
      detections[-1],
      position_xy_m=np.median([d.position_xy_m for d in detections], axis=0),
      width_m=float(np.median([d.width_m for d in detections])),
      length_m=float(np.median([d.length_m for d in detections])),
      height_m=float(np.median([d.height_m for d in detections])),
      yaw_rad=float(np.median([d.yaw_rad for d in detections])),
      shape=shape)


def _nearest_quarter_turn(yaw_rad):
  """The yaw within +-45 degrees that lines the members up with the sides."""
  return float((yaw_rad + np.pi / 4) % (np.pi / 2) - np.pi / 4)
