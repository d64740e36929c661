"""The relay agent: several payloads delivered one after another.

First a look at every pad from above (`pad_survey`) decides the order: the
payloads that may roll off their pads while they wait go first, boxes
last. Each payload is then a leg flown by the single-payload
`MissionPlanner` (take-off in place, approach, scouting, grasp, passage,
release, exit; before a flight back the exit is straight up), with the
brief of that payload's pickup. The payloads are set down side by side in
the zone: leg k releases at the zone's centre plus its slot's offset, the
slots along y, or along the wind where the first leg lays a cylinder down
(`slot_line_rad`: then it has room to roll either way). Between
legs the vehicle flies back with its members closed through every opening
it came by, last first, each along the centre line it came by, to the
viewpoint before the first entrance, where the next leg takes off in
place. The zone's centre the first leg found (its marker, under conditions
that give the zone only roughly) is the next legs' brief.

A payload waits in the zone while the next is fetched. A cylinder rolls
freely across its axis in the wind (and not along it): the planner sets it
down with its axis along the wind (`placement`), here the wind as the
hovers of every leg have measured it; the error of that estimate (some
degrees) still rolls it, slowly.

It sees what the scripted agent sees (SPEC.md section 5); the brief's
observation lists each payload's nominal pickup (x, y), then the zone's
centre (x, y).
"""

import dataclasses

import numpy as np

from agents import pad_survey
from agents import placement
from agents import planner as planner_lib
from agents import trajectory
from agents.scripted import ScriptedAgent


@dataclasses.dataclass(frozen=True)
class RelayParameters:
  """How the payloads share the zone and how the vehicle flies back."""
  # The payloads lie side by side across the zone (along y, or turned
  # towards the wind: `slot_line_rad`), this far apart (as the relay
  # tasks' zones are sized, `registry.RELAY_PAYLOAD_SPACING_M`): two 0.3 m
  # either side of its centre, clear of the tips that release the other.
  slot_spacing_m: float = 0.6
  # Back through the passage: the speed and acceleration of the flight
  # (members closed and nothing carried, the planner's free flight), and a
  # settle at its end before the next leg.
  return_speed_m_s: float = 1.0
  return_accel_m_s2: float = 0.8
  return_settle_s: float = 0.5
  # A cylinder rolls freely across its axis, not along it: one set down
  # with its axis along the wind stays. The wind's direction is the mean
  # external acceleration over the hovers (no motion of the vehicle's own
  # to drag it), taken once they add up to this long and it is this
  # strong: as strong as the planner's `release_wind_accel_m_s2`. A
  # light wind reads little (drag goes as the speed squared) while its
  # gusts still roll a cylinder laid across it: in relay_any 532367487
  # the hovers read 0.003 m/s^2 under ideal, and under realistic (a
  # 0.6 m/s wind) 0.125 m/s^2, 6 degrees off its direction.
  wind_hover_s: float = 2.0
  min_wind_accel_m_s2: float = 0.1
  # A hover: the reference this slow.
  hover_speed_m_s: float = 0.05
  # The slots' line turns from y towards the wind (`slot_line_rad`) until
  # its outer slot lies this far nearer the barrier than the zone's
  # centre: the task keeps the zone 0.58 m or more beyond the exit, and
  # beyond it the vehicle is some 0.25 m wide (the rotors, the members
  # round the payload).
  max_slot_shift_x_m: float = 0.15


def slot_offsets_m(count, spacing_m, line_rad=None):
  """The (x, y) offsets from the zone's centre of `count` payloads' slots,
  along a line at `line_rad` from +x (None: along y)."""
  along = [(k - (count - 1) / 2) * spacing_m for k in range(count)]
  if line_rad is None:
    return tuple((0.0, a) for a in along)
  return tuple((a * np.cos(line_rad), a * np.sin(line_rad)) for a in along)


def slot_line_rad(axis_rad, count, spacing_m, max_shift_x_m):
  """The slots' line (from +x, in [0, pi)) for a cylinder laid along
  `axis_rad`: along its axis, or as near it as keeps the outer slot within
  `max_shift_x_m` of the zone's centre along x.

  A cylinder rolls across its axis. Along the line, its slot has room to
  roll both ways, sqrt(R^2 - s^2) of a zone of radius R for a slot s off
  its centre (0.46 m in relay_any's zone of 0.55 m); across it, from the
  outer slot, only R - s outwards (0.25 m), less its radius.
  """
  # The line's angle from y, in [-pi/2, pi/2).
  from_y = axis_rad % np.pi - np.pi / 2
  outer_m = (count - 1) / 2 * spacing_m
  limit = np.arcsin(min(1.0, max_shift_x_m / outer_m)) if outer_m else 0.0
  return float(np.pi / 2 + np.clip(from_y, -limit, limit))


def briefs_from_observation(values, drop_error_m, barriers=(),
                            time_limit_s=np.inf):
  """One `MissionBrief` per payload from the observation
  [x_1, y_1, ..., x_n, y_n, x_g, y_g] (and the 'barrier_brief', if any).

  Each carries the whole mission's time limit: a later leg's search or
  grasp again must fit in what the legs before it have left.
  """
  values = [float(v) for v in np.ravel(values)]
  if len(values) < 4 or len(values) % 2:
    raise ValueError(f'mission_brief: {len(values)} values; expected a pair '
                     'per payload and one for the zone')
  drop = tuple(values[-2:])
  return tuple(planner_lib.MissionBrief(
      pickup_xy_m=(values[i], values[i + 1]), drop_xy_m=drop,
      drop_error_m=float(drop_error_m),
      barrier_entrances_x_m=tuple(float(x) for x in np.ravel(barriers)),
      time_limit_s=float(time_limit_s))
                for i in range(0, len(values) - 2, 2))


# The entrances of one barrier as two legs place them differ by
# centimetres; two barriers in a row stand a metre or more apart.
ENTRANCE_MATCH_M = 0.3


@dataclasses.dataclass(frozen=True)
class OpeningFlown:
  """One opening as a leg flew through it, for the flight back and the
  next legs' judgement of it (m)."""
  centre_y_m: float  # Its centre line, as the front camera placed it.
  before_x_m: float  # The viewpoint before its entrance.
  beyond_x_m: float  # Where the straight leg through it ended.
  entrance_x_m: float  # Its front face, as placed.
  width_m: float  # Its width, as measured from the viewpoint.
  width_sigma_m: float


def opening_flown_at(openings, passage):
  """Of `openings` (`OpeningFlown`), the one `passage` (an estimate of an
  opening: entrance, centre line) is a look at, or None: the same barrier
  (entrances within `ENTRANCE_MATCH_M`) and its centre line within the
  one flown."""
  for opening in openings:
    if (abs(opening.entrance_x_m - passage.entrance_x_m) <= ENTRANCE_MATCH_M
        and abs(opening.centre_y_m - passage.centre_y_m)
        < opening.width_m / 2):
      return opening
  return None


def return_waypoints_m(openings, height_m):
  """The points the flight back passes, in order, after the last release.

  Through every opening in reverse, each along its centre line from where
  the leg through it ended to the viewpoint before it: the way the leg
  came, its straight lines flown backwards, so that between two barriers
  the vehicle crosses only the room the leg crossed.

  Raises:
    ValueError: no openings (a leg is done only beyond one).
  """
  if not openings:
    raise ValueError(f'openings={tuple(openings)!r}: the flight back needs '
                     'at least one opening')
  return [np.array([x_m, opening.centre_y_m, height_m])
          for opening in reversed(openings)
          for x_m in (opening.beyond_x_m, opening.before_x_m)]


class HoverWind:
  """The mean external acceleration (m/s^2, x-y) over the hovers so far.

  Hovering, the vehicle's own drag is nil and what pushes it is the wind
  on it (and on a payload it carries, the same way); the mean over seconds
  of hovers averages the gusts out. Kept over every leg.
  """

  def __init__(self):
    self._sum_m_s = np.zeros(2)
    self.hover_s = 0.0

  def add(self, external_accel_m_s2, dt_s):
    self._sum_m_s += np.asarray(external_accel_m_s2, float)[:2] * dt_s
    self.hover_s += dt_s

  def direction_rad(self, min_hover_s, min_accel_m_s2):
    """The direction the wind blows to, or None while not yet known."""
    if self.hover_s < min_hover_s:
      return None
    mean = self._sum_m_s / self.hover_s
    if np.linalg.norm(mean) < min_accel_m_s2:
      return None
    return float(np.arctan2(mean[1], mean[0]))


class RelayLeg(planner_lib.MissionPlanner):
  """The mission planner for one payload, releasing it in its slot.

  It notes each opening as it enters it (`openings_flown`), for the flight
  back; it follows the wind over its hovers (`HoverWind`, shared by the
  legs), and releases a cylinder with its axis along the wind.
  """

  def __init__(self, calibration, parameters, slots, slot=0,
               relay_parameters=RelayParameters(), wind=None, last=True,
               openings_before=()):
    self._slots = slots  # The `ZoneSlots` the legs share.
    self._slot = slot  # Which of them is this payload's.
    self._drop_offset_m = None  # Its offset, once its line is fixed.
    self._last = last  # Whether the flight back follows (False) or not.
    self._relay = relay_parameters
    self.wind = HoverWind() if wind is None else wind
    self.openings_flown = []
    # The openings the legs before flew through (`_passage_feasible`).
    self._openings_before = tuple(openings_before)
    self._time_s = 0.0
    super().__init__(calibration, parameters)

  def step(self, time_s, *args, **kwargs):
    self._time_s = time_s
    return super().step(time_s, *args, **kwargs)

  def observe_disturbance(self, external_accel_m_s2, dt_s):
    super().observe_disturbance(external_accel_m_s2, dt_s)
    speed = np.linalg.norm(self.reference(self._time_s).velocity)
    if speed < self._relay.hover_speed_m_s:
      self.wind.add(external_accel_m_s2, dt_s)

  def _enter(self, phase, time_s, segment):
    super()._enter(phase, time_s, segment)
    if phase == 'passage':
      self.openings_flown.append(OpeningFlown(
          centre_y_m=float(self.passage.centre_y_m),
          before_x_m=float(self.passage.entrance_x_m
                           - self._p.passage_view_distance_m),
          beyond_x_m=float(segment.goal.position[0]),
          entrance_x_m=float(self.passage.entrance_x_m),
          width_m=float(self.passage.width_m),
          width_sigma_m=float(self.passage.width_sigma_m)))

  def _last_leg(self):
    """The mission ends with this leg's exit only if it is the last."""
    return self._last

  def _passage_feasible(self, passage):
    """An opening a leg before flew through is judged by the width it was
    flown with: measured from its viewpoint, proven by the flight. A look
    from farther off, from the pickup, can miss an edge (relay_any
    662953893 realistic: 0.50 m seen, 0.66 m flown and true, and this
    leg refused its box)."""
    flown = opening_flown_at(self._openings_before, passage)
    if flown is not None:
      passage = dataclasses.replace(passage, width_m=flown.width_m,
                                    width_sigma_m=flown.width_sigma_m)
    return super()._passage_feasible(passage)

  def _release_over(self, time_s, target_xy_m, source):
    """Over the zone's centre (as seen or told) plus this payload's slot;
    the first release fixes the slots' line (`_slot_line_rad`)."""
    if not self._slots.fixed:
      self._slots.fix(self._slot_line_rad())
    self._drop_offset_m = np.asarray(self._slots.offsets_m[self._slot], float)
    super()._release_over(
        time_s, np.asarray(target_xy_m, float) + self._drop_offset_m, source)

  def _slot_line_rad(self):
    """Along the wind (as `slot_line_rad` allows) for a cylinder released
    in a known wind, its axis along it; else None, along y (a cylinder's
    axis, `_release_yaw_rad`)."""
    wind_rad = self.wind.direction_rad(self._relay.wind_hover_s,
                                       self._relay.min_wind_accel_m_s2)
    scouted = self._wind_accel_xy_m_s2
    if wind_rad is None and np.linalg.norm(scouted) >= (
        self._p.release_wind_accel_m_s2):
      wind_rad = float(np.arctan2(scouted[1], scouted[0]))
    if self.axis_in_body_rad is None or wind_rad is None:
      return None
    return slot_line_rad(wind_rad, len(self._slots.offsets_m),
                         self._slots.spacing_m,
                         self._relay.max_slot_shift_x_m)

  def _release_yaw_rad(self):
    """The one-payload planner's yaw for a cylinder's release, with the wind
    as the hovers of every leg so far measured it: its scouting circles
    are a few seconds only (the later legs' fresh), the hovers tens."""
    wind_rad = self.wind.direction_rad(self._relay.wind_hover_s,
                                       self._relay.min_wind_accel_m_s2)
    if self.axis_in_body_rad is None:
      return super()._release_yaw_rad()
    if wind_rad is None:
      wind_yaw = super()._release_yaw_rad()
      if wind_yaw is not None:
        return wind_yaw
      # No wind to lay it along: along the slots' line (y). Released, a
      # cylinder may creep on across its axis (in an ideal world, 0.3 m in
      # 50 s); so it creeps along x, where the zone reaches 0.46 m from an
      # outer slot, not 0.25 m.
      wind_rad = np.pi / 2
    return placement.yaw_for_axis_along_rad(
        wind_rad, self.axis_in_body_rad, self._end_state().yaw_rad)

  def _exit_move(self, time_s):
    """The last leg's exit; before a flight back, straight up to flight
    height (the tips rise clear of the payload): the flight back sets off
    from over the zone, not from beyond it."""
    if self._last:
      return super()._exit_move(time_s)
    up = self._end_state().position.copy()
    up[2] = self._p.flight_height_m
    return self._vertical(self._end_state(), up, time_s)

  @property
  def zone_centre_xy_m(self):
    """Where this leg put the zone's centre (None before its release)."""
    if self.drop_target_xy_m is None:
      return None
    return tuple(self.drop_target_xy_m - self._drop_offset_m)


class ZoneSlots:
  """The payloads' slots in the zone, shared by the legs: along y until
  the first release fixes their line (`RelayLeg._slot_line_rad`)."""

  def __init__(self, count, spacing_m):
    self.spacing_m = float(spacing_m)
    self.offsets_m = slot_offsets_m(count, spacing_m)
    self.fixed = False

  def fix(self, line_rad):
    """Lays the slots along `line_rad` from +x (None: along y)."""
    self.offsets_m = slot_offsets_m(len(self.offsets_m), self.spacing_m,
                                    line_rad)
    self.fixed = True


class ReturnFlight:
  """Back through every opening, members closed, after a delivered payload.

  One segment to each of `return_waypoints_m`, planned from where the
  leg's reference ended: to where the leg's carry through the last opening
  ended (on its centre line, level with the zone), back along that line
  through it to the viewpoint the leg judged it from, and so on through
  the openings before it, to the viewpoint before the first. It looks for
  nothing and grasps nothing; it has the planner's interface that the
  scripted agent uses.
  """

  phase = 'return'
  done = False
  abort_reason = None
  payload = None

  def __init__(self, leg, time_s, parameters):
    self.grasp = leg.grasp
    self.passage = leg.passage
    self.brief = leg.brief
    self._p = parameters
    waypoints = return_waypoints_m(leg.openings_flown,
                                   leg.parameters.flight_height_m)
    self.goal = waypoints[-1]
    # Closed, the members are narrower than any passage the payload passed.
    self.grasp.set_open_fraction(time_s, 1.0)
    self._segments = []
    start, start_s = leg.reference(time_s), time_s
    for waypoint in waypoints:
      segment = self._move(start, waypoint, start_s)
      self._segments.append(segment)
      start, start_s = segment.goal, segment.end_time_s

  def _move(self, start, goal, time_s):
    return trajectory.straight(start, goal, time_s, self._p.return_speed_m_s,
                               self._p.return_accel_m_s2, yaw_rad=0.0)

  @property
  def payload_search_xy_m(self):
    return None

  def duration_s(self, time_s):
    """How long from `time_s` until it has arrived and settled (s)."""
    return self._segments[-1].end_time_s + self._p.return_settle_s - time_s

  def finished(self, time_s):
    """Whether it has arrived and settled at `goal`."""
    return self.duration_s(time_s) <= 0.0

  def reference(self, time_s):
    segment = next((s for s in self._segments if time_s <= s.end_time_s),
                   self._segments[-1])
    return segment.sample(time_s)

  def wants_down_camera(self):
    return False

  def wants_front_camera(self):
    return False

  def wants_obstacle_frames(self):
    return False

  def observe_load(self, carried_mass_kg):
    del carried_mass_kg

  def observe_disturbance(self, external_accel_m_s2, dt_s):
    del external_accel_m_s2, dt_s

  def step(self, time_s, payload_estimate, passage_estimate, tip_forces_n,
           *more_estimates):
    """The members' command; what the cameras saw does not matter here."""
    del payload_estimate, passage_estimate, more_estimates
    return self.grasp.command(time_s, tip_forces_n)


class RelayAgent(ScriptedAgent):
  """The scripted agent, one leg per payload, flying back between legs."""

  def __init__(self, calibration, data_sheet, control_timestep_s,
               relay_parameters=RelayParameters(), **kwargs):
    self._relay = relay_parameters
    self._wind = HoverWind()
    self._slots = None
    self._legs = []
    self._briefs = ()
    self._order = ()  # The payloads' indices, in the order of the legs.
    super().__init__(calibration, data_sheet, control_timestep_s, **kwargs)
    # A planner to reset until the next start replaces it.
    self._idle_planner = self.planner

  def reset(self):
    self.planner = getattr(self, '_idle_planner', self.planner)
    self._legs = []
    self._briefs = ()
    self._order = ()
    self._wind = HoverWind()
    self._slots = None
    super().reset()

  @property
  def payload_index(self):
    """The payload being delivered (during a return flight, the last one;
    during the survey, the first)."""
    return self._order[len(self._legs) - 1] if self._legs else 0

  @property
  def leg_estimates(self):
    """The beliefs so far of the leg of each payload, as `ScriptedAgent.
    estimates`, per payload in the brief's order (empty: no leg yet)."""
    by_payload = [{} for _ in self._briefs]
    for k, leg in zip(self._order, self._legs):
      by_payload[k] = self._estimates_of(leg)
    return by_payload

  @property
  def done(self):
    if self.abort_reason:
      return self.planner.done
    return self.planner.done and len(self._legs) == len(self._briefs)

  def _start(self, time_s, position, obs):
    self._briefs = briefs_from_observation(
        obs['mission_brief'], self._data_sheet.drop_zone_brief_error_m,
        barriers=obs.get('barrier_brief', ()), time_limit_s=self._time_limit_s)
    if len(self._briefs) == 1:
      self._order = (0,)
      self._start_leg(time_s, position, self._briefs[0])
      return
    # Which payloads may roll off their pads decides the legs' order.
    self.planner = pad_survey.PadSurvey(
        self._calibration, self._planner_parameters, self._briefs, position,
        time_s, self._wind)

  def _start_leg(self, time_s, position, brief):
    if not self._legs:
      self._slots = ZoneSlots(len(self._briefs), self._relay.slot_spacing_m)
    self.planner = RelayLeg(self._calibration, self._planner_parameters,
                            self._slots, len(self._legs), self._relay,
                            self._wind,
                            last=len(self._legs) + 1 == len(self._briefs),
                            openings_before=[o for leg in self._legs
                                             for o in leg.openings_flown])
    self._legs.append(self.planner)
    self.planner.start(time_s, position, brief)

  def step(self, timestep):
    action = super().step(timestep)
    time_s = float(np.asarray(
        timestep.observation['mission_time']).ravel()[0])
    planner = self.planner
    if isinstance(planner, pad_survey.PadSurvey) and planner.finished(time_s):
      self._order = planner.order()
      self._start_leg(time_s, planner.goal, self._briefs[self._order[0]])
    elif isinstance(planner, RelayLeg) and planner.phase == 'done' and len(
        self._legs) < len(self._briefs):
      flight = ReturnFlight(planner, time_s, self._relay)
      # The next leg only if it and a landing fit (`budget`); else the
      # vehicle lands beyond the zone.
      if planner.time_for_a_leg(time_s, flight.duration_s(time_s)):
        self.planner = flight
      else:
        planner.refuse(time_s, 'no_time_for_next_payload')
    elif isinstance(planner, ReturnFlight) and planner.finished(time_s):
      self._start_leg(time_s, planner.goal, self._next_brief())
    return action

  def _next_brief(self):
    """The next payload's brief, with the zone where the first leg found it."""
    brief = self._briefs[self._order[len(self._legs)]]
    first = self._legs[0]
    if first.drop_source != 'marker':
      return brief
    return dataclasses.replace(brief, drop_xy_m=first.zone_centre_xy_m,
                               drop_error_m=0.0)
