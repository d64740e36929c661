"""The phase-wise mission planner.

takeoff -> approach -> scouting -> alignment -> descent -> grasp -> lift ->
transport -> passage -> release -> settle -> exit -> done, with `landing`
(then `landed`) when the mission is infeasible and the vehicle gives up
safely.

Every phase that waits (for a detection, a settle, a force) has a limit,
past which the planner gives up with a safe landing and the reason
(`WAIT_REASONS`); the phases' own looks again come first; near the time
limit, it refuses while its landing still fits (`budget`). The payload's
handling (trial lift and carry check, set down and retry, refusal) is in
`handling.py`, its placement (marker, release, settle check) in
`placement.py`, the parameters in `planner_parameters.py`.

The planner turns the mission brief and what perception reports into a
smooth reference, planned a segment at a time from where the previous
segment ends, never from the measured position (SPEC.md section 5). It owns
the grasp controller, which sets the morph command.
"""

import dataclasses

import numpy as np

from agents import avoidance as avoidance_lib
from agents import beliefs as beliefs_lib
from agents import budget
from agents import floor_map as floor_map_lib
from agents import grasp as grasp_lib
from agents import handling
from agents import placement
from agents import route as route_lib
from agents import search
from agents import trajectory
from agents.planner_parameters import PlannerParameters

@dataclasses.dataclass(frozen=True)
class MissionBrief:
  """What the pilot is told: the nominal pickup spot and the drop zone (m).

  `drop_error_m` is how far the true zone may lie from `drop_xy_m` (the
  data sheet's `drop_zone_brief_error_m`); when it is not 0, the zone's
  marker is looked for before the release. `time_limit_s` is how long the
  mission may take: a grasp tried again, or a payload placed again, that
  would not fit in it is refused while there is time to land.
  """
  pickup_xy_m: tuple
  drop_xy_m: tuple
  drop_error_m: float = 0.0
  # Where each barrier stands (nominal entrance x), where there are several.
  barrier_entrances_x_m: tuple = ()
  time_limit_s: float = np.inf
  # Where pillars may stand on the way: how deep one may be (m); None: none.
  pillar_depth_m: float = None

  @classmethod
  def from_observation(cls, values, drop_error_m=0.0, barriers=(),
                       time_limit_s=np.inf, pillars=None):
    """From the 'mission_brief' [x_o, y_o, x_g, y_g], 'barrier_brief' and
    'pillar_brief' [depth]."""
    x_o, y_o, x_g, y_g = (float(v) for v in np.ravel(values))
    return cls(pickup_xy_m=(x_o, y_o), drop_xy_m=(x_g, y_g),
               drop_error_m=float(drop_error_m), barrier_entrances_x_m=tuple(
                   float(x) for x in np.ravel(barriers)),
               time_limit_s=float(time_limit_s),
               pillar_depth_m=None if pillars is None else float(
                   np.ravel(pillars)[0]))


PHASES = ('takeoff', 'approach', 'scouting', 'alignment', 'descent', 'grasp',
          'lift', 'transport', 'passage', 'release', 'settle', 'exit', 'done',
          'landing', 'landed')

# The refusal when a phase has waited past its limit for what it waits for.
WAIT_REASONS = {'alignment': 'payload_not_localized',
                'grasp': 'grasp_timed_out',
                'transport': 'passage_not_seen',
                'release': 'drop_zone_not_reached',
                'settle': 'payload_not_at_rest_in_zone'}


class MissionPlanner(handling.PayloadHandling, placement.Placement,
                     search.PayloadSearch, budget.TimeBudget):
  """Decides the phase, the reference, and (through the grasp) theta_m.

  The flight phases are here; grasp, lift, release, settle and the refusal
  are in `handling.PayloadHandling`.
  """

  def __init__(self, calibration, parameters=PlannerParameters(),
               grasp_parameters=grasp_lib.GraspParameters()):
    self._brief = None
    self._calibration = calibration
    self._p = parameters
    self.grasp = grasp_lib.GraspController(calibration, grasp_parameters)
    self.avoidance = avoidance_lib.Avoidance()
    self.reset()

  def reset(self):
    self.phase = None
    self.time_s = 0.0  # The mission clock at the last step.
    self._segment = None
    self._phase_start_s = 0.0
    # What the cameras have shown, combined over frames.
    self.beliefs = beliefs_lib.Beliefs(self._p)
    # What stands on the floor, for a landing clear of it (`handling`).
    self.floor_map = floor_map_lib.FloorMap()
    self._landing_theta_rad = 0.0  # The members' command to land with.
    self._landing_estimate = None  # (time, through, site) (`budget`).
    self._look_started_s = None  # When the current wait for frames began.
    self._surveys = 0
    self._payload_looks = 0
    self._passage_looks = 0
    self._marker_looks = 0
    self._looking_for_marker = False
    self.payload = None  # The accepted PayloadEstimate (fused).
    self.passage = None  # The accepted PassageEstimate (fused).
    self.drop_target_xy_m = None  # Where the payload is set down.
    self.drop_source = None  # 'marker' (seen) or 'brief' (as told).
    self.abort_reason = None
    self.grasp_attempts = 0
    # Added to the payload's seen position where the cage descends: what
    # the pads of failed grasps told (`handling`).
    self.aim_correction_xy_m = np.zeros(2)
    self.grasp_record = None  # The force check at lift-off.
    # A grasped cylinder's axis from the vehicle's x, as seen at the grasp.
    self.axis_in_body_rad = None
    self.placements = 0
    self.abort_time_s = None
    self._deadline_s = np.inf
    self._carried_mass_kg = None
    self._placing_again = False  # Picked up in the zone, to place it again.
    self._through = False  # Past the passage.
    self._settle_looks = 0
    # How far (one sigma, m) the vehicle may stray sideways from its line
    # in the passage: its tracking and the drift of its position estimate.
    self.lateral_hold_sigma_m = 0.0
    self._servo_look_s = None  # When the look at payload and marker began.
    self._placement_moves = 0

  # -- Public state ---------------------------------------------------------

  @property
  def parameters(self):
    return self._p

  @property
  def brief(self):
    """The `MissionBrief` the mission was started with."""
    return self._brief

  @property
  def done(self):
    return self.phase in ('done', 'landed')

  @property
  def deadline_s(self):
    """When this phase will have waited too long (inf: it does not wait)."""
    return self._deadline_s

  def reference(self, time_s):
    return self._segment.sample(time_s)

  def wants_down_camera(self):
    if self.phase == 'descent':  # Watching the payload stay put (`search`).
      return not (self._through or self._placing_again)
    return self.phase in ('approach', 'scouting', 'alignment', 'settle') or (
        self.phase == 'release' and (self._looking_for_marker
                                     or self.wants_placement_frames()))

  def wants_obstacle_frames(self):
    """Whether the front camera's depth is wanted for pillars on the way."""
    return self.phase == 'takeoff' and self.avoidance.looking

  def wants_front_camera(self):
    return not self._through and self.phase in (
        'approach', 'scouting', 'alignment', 'transport')

  # -- Stepping -------------------------------------------------------------

  def start(self, time_s, home_position, brief):
    """Plans the take-off from where the vehicle stands at the start.

    Args:
      time_s: the mission clock.
      home_position: where the vehicle stands (its first position reading).
      brief: a `MissionBrief` (nominal pickup_xy_m, drop_xy_m).
    """
    self._brief = brief
    self._reset_search(brief.pickup_xy_m)
    self.route = route_lib.Route(brief.barrier_entrances_x_m)
    self.avoidance.reset(brief.pillar_depth_m)
    home = np.asarray(home_position, float)
    start = trajectory.rest(home)
    goal = np.array([home[0], home[1], self._p.flight_height_m])
    self._enter('takeoff', time_s, self._vertical(start, goal, time_s))

  def step(self, time_s, payload_estimate, passage_estimate, tip_forces_n,
           marker_estimate=None, placement_error=None):
    """Advances the mission one control step; returns theta_m (rad)."""
    self.time_s = time_s
    self.beliefs.add(payload_estimate, passage_estimate, marker_estimate,
                     placement_error)
    self._note_seen(payload_estimate, time_s)
    if time_s > self._deadline_s:
      self._abort(time_s, WAIT_REASONS.get(self.phase,
                                           f'{self.phase}_timed_out'))
    elif self._out_of_time(time_s):  # While its landing fits (`budget`).
      self._refuse_for_time(time_s)
    getattr(self, f'_step_{self.phase}')(time_s, tip_forces_n)
    return self.grasp.command(time_s, tip_forces_n)

  # -- Phases ---------------------------------------------------------------

  def _step_takeoff(self, time_s, tip_forces_n):
    del tip_forces_n
    # Where pillars may stand, the front camera looks ahead first.
    if self._finished(time_s) and not self.avoidance.still_looking(time_s):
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
      self._scouting_radius_m = self._safe_scouting_radius(time_s)
      pickup = self.search_centre_xy_m
      circle_start = np.array([pickup[0], pickup[1] + self._scouting_radius_m,
                               self._p.flight_height_m])
      self._next_stage(self._move(self._end_state(), circle_start, time_s))
    elif self._stage == 1 and self._finished(time_s):
      self.beliefs.payload_track.reset()
      circle = trajectory.ScoutingCircle(
          tuple(self.search_centre_xy_m), self._scouting_radius_m,
          self._p.scouting_omega_rad_s, self._p.flight_height_m, time_s)
      self._enter('scouting', time_s, circle)

  def _safe_scouting_radius(self, time_s):
    """r_s, shrunk so that the members stay clear of a seen barrier.

    Where even the smallest circle would bring the open members too near,
    they close part way first, just enough.
    """
    passage = self.beliefs.passage_guess()
    if passage is None:
      return self._p.scouting_radius_m
    pickup_x = self.search_centre_xy_m[0]
    self._keep_clear_of_barrier(time_s,
                                pickup_x + self._p.min_scouting_radius_m)
    reach = self._calibration.reach_at(
        self.grasp.open_fraction * self._calibration.theta_max_rad)
    room = passage.entrance_x_m - self._p.barrier_clearance_m - reach - pickup_x
    return float(np.clip(room, self._p.min_scouting_radius_m,
                         self._p.scouting_radius_m))

  def _step_scouting(self, time_s, tip_forces_n):
    del tip_forces_n
    localized = self.beliefs.known_payload()
    if (localized is not None
        and time_s - self._phase_start_s >= self._p.scouting_min_time_s):
      self._align(time_s, localized, self._segment.sample(time_s))
    elif self._searching_too_long(time_s):
      self._abort(time_s, 'payload_not_found')
    elif (time_s - self._phase_start_s >= self._p.scouting_min_time_s
          and self._leave_circle_to_follow(time_s)):
      return
    elif self._segment.turns(time_s) > self._p.scouting_max_turns:
      self._survey_again_or_abort(time_s, 'payload_not_found')

  def _survey_again_or_abort(self, time_s, reason):
    """Flies the scouting circle again from its start, or gives up.

    A circle that saw nothing to localize moves on (`search`): to where the
    payload was last seen, or downwind; where the search cannot move, the
    same circle is flown again, as often as `max_surveys` allows.
    """
    if self._find_again(time_s):
      return
    centre = self.search_centre_xy_m
    if reason == 'payload_not_found' and self._search_further(time_s) and (
        self.avoidance.near_seen(self.search_centre_xy_m,
                                 self._p.scouting_radius_m)):
      # Not onto a pillar seen on the way: the same circle again instead.
      self.search_centre_xy_m = centre
    if not np.array_equal(centre, self.search_centre_xy_m):
      self._scouting_radius_m = self._safe_scouting_radius(time_s)
    else:
      self._surveys += 1
      # Beyond the passage (placing it again) the survey circle is not there.
      if self._surveys >= self._p.max_surveys or self._through:
        self._abort(time_s, reason)
        return
    self._payload_looks = 0
    pickup = self.search_centre_xy_m
    circle_start = np.array([pickup[0], pickup[1] + self._scouting_radius_m,
                             self._p.flight_height_m])
    self._enter('approach', time_s,
                self._move(self._segment.sample(time_s), circle_start, time_s,
                           yaw_rad=0.0))
    self._stage = 1

  def _align(self, time_s, estimate, start_state, height_m=None):
    height_m = self._p.alignment_height_m if height_m is None else height_m
    goal = np.array([*estimate.position_xy_m, height_m])
    # The members sit at 0, 90, 180, 270 degrees: face the payload's sides.
    yaw = 0.0 if estimate.shape == 'sphere' else _nearest_quarter_turn(
        estimate.yaw_rad)
    self._look_started_s = None
    # On the way to where the payload lies, not the brief's pickup: it may
    # be nearer the barrier.
    self._keep_clear_of_barrier(
        time_s, max(start_state.position[0], estimate.position_xy_m[0]))
    self._enter('alignment', time_s,
                self._move(start_state, goal, time_s, yaw_rad=yaw))

  def _step_alignment(self, time_s, tip_forces_n):
    del tip_forces_n
    if not self._finished(time_s, settle_s=self._p.alignment_settle_s):
      return
    if self._look_started_s is None:
      # Settled over it: judge it by frames taken from here only.
      self._look_started_s = time_s
      self.beliefs.payload_track.reset()
    if self._follow_payload(time_s):
      return
    estimate = self.beliefs.known_payload()
    if estimate is None:
      if time_s - self._look_started_s > self._p.alignment_max_wait_s:
        self._look_at_payload_again(time_s)
      return  # Keep hovering until the camera has seen it from here.
    self.payload = estimate
    self._followed_xy_m = None
    passage = None if self._through else self.beliefs.passage_guess()
    if estimate.width_m > self._p.max_payload_width_m:
      self._abort(time_s, 'payload_too_large_for_cage')
      return
    if passage is not None and not self._passage_feasible(passage):
      self._abort(time_s, 'passage_too_narrow')
      return
    if not self._open_for_descent(time_s, estimate):
      self._abort(time_s, 'payload_too_close_to_barrier')
      return
    if self._too_close_to_wall(estimate.position_xy_m):
      self._abort(time_s, 'payload_too_close_to_wall')
      return
    # A long look (a payload that rolled on) can leave too little time for
    # the grasp and the rest of the mission: refused while it can land.
    if not self._placing_again and not self._time_for_another_grasp(
        time_s, self._p.align_and_descend_s):
      self._abort(time_s, 'no_time_to_grasp_again' if self.grasp_attempts
                  else 'no_time_to_grasp')
      return
    goal = np.array([*(estimate.position_xy_m + self.aim_correction_xy_m),
                     self._grasp_height_m()])
    self._enter('descent', time_s,
                self._vertical(self._end_state(), goal, time_s))

  def _look_at_payload_again(self, time_s):
    """From lower down, where depth is less noisy; then a new survey."""
    self._payload_looks += 1
    if self._payload_looks >= self._p.alignment_looks:
      self._survey_again_or_abort(time_s, 'payload_not_localized')
      return
    fused, _ = self.beliefs.payload_track.fused()
    here = self._end_state().position
    xy = here[:2] if fused is None else fused.value[:2]
    goal = np.array([*xy, here[2] - self._p.look_lower_by_m])
    self._look_started_s = None
    self._enter('alignment', time_s,
                self._move(self._end_state(), goal, time_s))

  def _step_descent(self, time_s, tip_forces_n):
    del tip_forces_n
    if self._payload_moved_off(time_s):
      return
    if self._finished(time_s, settle_s=0.3):
      self.grasp_attempts += 1
      self.grasp.begin(time_s, self.payload.width_m)
      # A follow does not turn the vehicle: the axis may lie aslant.
      self.axis_in_body_rad = (
          float(self.payload.yaw_rad - self._end_state().yaw_rad)
          if self.payload.shape == 'cylinder' else None)
      self._enter('grasp', time_s, trajectory.Hold(self._end_state(), time_s))

  def _leave_pickup(self, time_s):
    passage = self.beliefs.passage_guess()
    if passage is None:
      # Not seen yet: back off a little, facing the barrier, to widen the
      # front camera's view of its base.
      view_x = self._end_state().position[0] - self._p.passage_search_back_off_m
      view_y = self._end_state().position[1]
    else:
      view_x = passage.entrance_x_m - self._p.passage_view_distance_m
      view_y = passage.centre_y_m
    goal = np.array([view_x, view_y, self._p.flight_height_m])
    self._view_passage_from(time_s, goal)

  def _view_passage_from(self, time_s, goal):
    """Flies to a viewpoint, to judge the passage by frames from there."""
    self.beliefs.passage_track.reset()
    self._look_started_s = None
    # Face +x again: the front camera then looks straight at the passage,
    # and the closed members stand square to its walls.
    self._enter('transport', time_s,
                self._move(self._end_state(), goal, time_s, yaw_rad=0.0,
                           carrying=True))

  def _step_transport(self, time_s, tip_forces_n):
    del tip_forces_n
    p = self._p
    if self.grasp.status == 'slipped':
      self._abort(time_s, 'payload_lost')
      return
    if not self._finished(time_s, settle_s=p.passage_settle_s):
      return
    if self._look_started_s is None:
      self._look_started_s = time_s
    passage = self.beliefs.known_passage()
    if passage is None:
      # Hover until the front camera has seen the passage well enough.
      if time_s - self._look_started_s > p.passage_max_wait_s:
        self._look_at_passage_again(time_s)
      return
    self.passage = passage
    if not self._passage_feasible(passage):
      self._abort(time_s, 'passage_too_narrow')
      return
    here = self._end_state().position
    view_x = passage.entrance_x_m - p.passage_view_distance_m + (
        self._passage_looks * p.passage_look_closer_m)
    aligned = abs(here[1] - passage.centre_y_m) < (
        p.passage_view_tolerance_m) and (
        passage.entrance_x_m - here[0] < p.passage_view_distance_m + 0.2)
    if not aligned:  # First sight from afar: move to the proper viewpoint.
      self._view_passage_from(time_s, np.array(
          [view_x, passage.centre_y_m, p.flight_height_m]))
      return
    # Straight along the centre line level with the drop zone (kept clear
    # of the exit, so the turn happens outside), or short of the next barrier.
    through = np.array([self.route.leg_end_x_m(self._brief.drop_xy_m[0]),
                        passage.centre_y_m, self._p.flight_height_m])
    self._enter('passage', time_s,
                self._move(self._end_state(), through, time_s, carrying=True))

  def _look_at_passage_again(self, time_s):
    """A little nearer (or, if nothing was seen, farther back); then refuse."""
    p = self._p
    self._passage_looks += 1
    if self._passage_looks >= p.passage_looks:
      self._abort(time_s, 'passage_not_seen')
      return
    guess = self.beliefs.passage_guess()
    here = self._end_state().position
    if guess is None:
      # Beyond a barrier, backing off goes toward it: look again from here.
      back_off = 0.0 if self.route.passed else p.passage_search_back_off_m
      goal = here - np.array([back_off, 0.0, 0.0])
    else:
      goal = np.array([guess.entrance_x_m - p.passage_view_distance_m
                       + self._passage_looks * p.passage_look_closer_m,
                       guess.centre_y_m, p.flight_height_m])
    self._view_passage_from(time_s, goal)

  def _step_passage(self, time_s, tip_forces_n):
    del tip_forces_n
    if not self._finished(time_s):
      return
    if self.route.pass_one():  # The next barrier's opening, looked for.
      self._passage_looks = 0
      self._view_passage_from(time_s, self._end_state().position)
      return
    self._through = True
    if self.grasp.status == 'slipped':  # Lost inside: refuse beyond it.
      self._abort(time_s, 'payload_lost')
      return
    # How near the barrier's far side is, the cameras do not tell: from
    # here the members open only enough to clear the payload.
    self.grasp.set_open_fraction(time_s, self._around_fraction(self.payload))
    if self._brief.drop_error_m > 0:
      self._look_for_marker(time_s)
    else:
      self._release_over(time_s, self._brief.drop_xy_m, 'brief')

  def _step_exit(self, time_s, tip_forces_n):
    """Up and away along the direction of travel (planned by the settle)."""
    del tip_forces_n
    if self._finished(time_s):
      self._enter('done', time_s, trajectory.Hold(self._end_state(), time_s))

  def _step_done(self, time_s, tip_forces_n):
    del time_s, tip_forces_n

  def _step_landed(self, time_s, tip_forces_n):
    del time_s, tip_forces_n

  # -- Helpers --------------------------------------------------------------

  def _enter(self, phase, time_s, segment):
    self.phase = phase
    self._phase_start_s = time_s
    self._segment = segment
    self._stage = 0
    self._set_deadline()

  def _next_stage(self, segment):
    self._segment = segment
    self._stage += 1
    self._set_deadline()

  def _set_deadline(self):
    """The time past which this phase has waited too long (inf: it never
    waits, or it has its own bound).

    Each wait counts from the end of the motion it follows; a phase entered
    again (a new look, a new attempt) waits anew, as often as its own count
    of attempts, looks or placements allows.
    """
    if self.phase in ('scouting', 'landing', 'done', 'landed'):
      self._deadline_s = np.inf
      return
    limit = getattr(self._p, f'{self.phase}_wait_limit_s',
                    self._p.phase_wait_limit_s)
    self._deadline_s = self._segment.end_time_s + limit

  def _finished(self, time_s, settle_s=0.0):
    return time_s >= getattr(self._segment, 'end_time_s', np.inf) + settle_s

  def _end_state(self):
    return self._segment.goal

  def _move(self, start, goal, time_s, yaw_rad=None, carrying=False):
    """A move to rest at `goal`: straight, or around a pillar seen in the
    way (`avoidance`)."""
    return self.avoidance.leg(
        start, goal, time_s,
        lambda a, b, t: self._straight(a, b, t, yaw_rad, carrying))

  def _straight(self, start, goal, time_s, yaw_rad=None, carrying=False):
    speed = self._p.carry_speed_m_s if carrying else self._p.max_speed_m_s
    accel = self._p.carry_accel_m_s2 if carrying else self._p.max_accel_m_s2
    return trajectory.straight(start, goal, time_s, speed, accel, yaw_rad)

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
    """Whether the compact frame fits the passage, as narrow as it may be."""
    open_width = 2 * self._calibration.closing_tip_radius_m[0]
    narrowest = passage.width_m - (self._p.passage_width_sigmas
                                   * passage.width_sigma_m)
    margin = max(self.grasp.parameters.delta_p_m,
                 self._p.passage_hold_sigmas * self.lateral_hold_sigma_m)
    desired = grasp_lib.desired_footprint_width(open_width, narrowest, margin)
    return self.compact_width_m() <= desired


def _nearest_quarter_turn(yaw_rad):
  """The yaw within +-45 degrees that lines the members up with the sides."""
  return float((yaw_rad + np.pi / 4) % (np.pi / 2) - np.pi / 4)
