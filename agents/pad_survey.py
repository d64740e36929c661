"""A look at every pad from above before the relay's first leg, and the legs'
order it gives.

A payload waits on its pad while the ones before it are delivered. In the
wind a lying cylinder rolls off its pad (across its axis, on a few mm of
rolling friction), and a sphere may; a box does not. Seen rolled away, to a
side wall where no cage closes, it is lost. So the payloads that can roll
go first and the boxes last: the down camera's shape estimate from a hover
near each pad tells which is which (the brief gives only where the pads
are). A pad whose payload is not seen in the look has lost it to the wind
already: that payload goes first too, to be searched for (`search`)
before it rolls farther.

The survey takes off in place and hovers near each pad in turn, nearest
first, at flight height, the members open as for the take-off. It looks
from `back_off_m` short of the pad (towards the start, away from any
barrier beyond), nearer than the scouting circle comes to the barrier.
It stops as soon as the first leg is settled (`first_leg_known`): a
cylinder or an empty pad seen, or every pad but one seen holding a box;
the first leg then takes off from where the survey hovers.
"""

import collections
import dataclasses

import numpy as np

from agents import grasp as grasp_lib
from agents import trajectory

# Which payloads go first: the ones that roll most in the wind (a cylinder
# across its axis, and one not seen on its pad: it has rolled away
# already, and goes on rolling while it waits), then the round ones and
# those not yet looked at, boxes last.
SHAPE_RANK = {'cylinder': 0, 'sphere': 1, 'box': 2}
NOT_LOOKED_AT_RANK = 1
NOT_SEEN_RANK = 0


@dataclasses.dataclass(frozen=True)
class SurveyParameters:
  """How long and from where the survey looks at each pad."""
  # From this far short of the pad (along -x) the down camera (70 degrees)
  # sees it whole, and the open members (0.66 m reach) stay 0.3 m nearer
  # the start than the scouting circle's.
  back_off_m: float = 0.3
  # After arriving, a settle; then frames until this many agree on the
  # shape (at 2.5 Hz, about a second: in realistic trials three frames
  # came in 0.7 s), or this long at most.
  settle_s: float = 0.3
  agreeing_frames: int = 3
  max_look_s: float = 2.0
  # A frame whose object lies farther than this from the pad is not the
  # pad's payload (nor one rolled a little off it).
  max_offset_m: float = 0.5


def _rank(shapes, looked, k):
  if k not in looked:
    return NOT_LOOKED_AT_RANK
  return NOT_SEEN_RANK if shapes[k] is None else SHAPE_RANK[shapes[k]]


def leg_order(shapes, looked=()):
  """The order of the legs (indices into `shapes`, the shapes seen: None
  where not seen or not looked at) by `SHAPE_RANK`.

  `looked` are the pads looked at, in turn. Of pads ranked alike, those
  looked at come first, the last looked at first (the vehicle is there);
  the others keep the brief's order.
  """
  looked = list(looked)
  def key(k):
    turn = looked.index(k) if k in looked else None
    return (_rank(shapes, looked, k), turn is None,
            -turn if turn is not None else k)
  return tuple(sorted(range(len(shapes)), key=key))


def first_leg_known(shapes, looked):
  """Whether the pads not yet looked at can no longer change the first leg:
  one looked at ranks first (a cylinder, or nothing seen), or all pads but
  one are looked at and hold boxes."""
  ranks = [_rank(shapes, looked, k) for k in looked]
  if min(ranks, default=None) == min(SHAPE_RANK.values()):
    return True
  return (len(looked) == len(shapes) - 1
          and min(ranks) >= SHAPE_RANK['box'])


def shape_from_votes(votes, agreeing_frames):
  """The shape most frames saw, if at least `agreeing_frames` saw it and no
  other shape as often; else None."""
  counts = collections.Counter(votes).most_common(2)
  if not counts or counts[0][1] < agreeing_frames:
    return None
  if len(counts) > 1 and counts[1][1] == counts[0][1]:
    return None
  return counts[0][0]


class PadSurvey:
  """The look at every pad, with the planner's interface the scripted agent
  uses (as `relay.ReturnFlight` has); `shapes` is the result, per pad in
  the brief's order, once `finished`."""

  phase = 'survey'
  done = False
  abort_reason = None
  payload = None
  passage = None
  payload_like = None  # Any object: the one nearest the pad is its payload.
  floor_map = None  # It never lands: what stands on the floor is not kept.

  def __init__(self, calibration, planner_parameters, briefs, home_position,
               time_s, wind, survey_parameters=SurveyParameters()):
    """Plans the take-off from `home_position` and the look at each pad.

    Args:
      calibration: the vehicle's calibration (for the members' command).
      planner_parameters: the legs' `PlannerParameters` (flight height,
        speeds).
      briefs: one `MissionBrief` per payload.
      home_position: where the vehicle stands.
      time_s: the mission clock.
      wind: the relay's `HoverWind`, which the survey's hovers add to.
      survey_parameters: `SurveyParameters`.
    """
    self._p = survey_parameters
    self._planner_p = planner_parameters
    self.brief = briefs[0]
    self.grasp = grasp_lib.GraspController(calibration)
    self._wind = wind
    self._time_s = time_s
    home = np.asarray(home_position, float)
    pads = [np.asarray(b.pickup_xy_m, float) for b in briefs]
    self._visits = []  # Pad indices, nearest first, then each nearest on.
    here = home[:2]
    while len(self._visits) < len(pads):
      k = min((k for k in range(len(pads)) if k not in self._visits),
              key=lambda k: np.linalg.norm(pads[k] - here))
      self._visits.append(k)
      here = pads[k]
    self._pads = pads
    self._votes = [[] for _ in pads]
    self.shapes = [None] * len(pads)
    self._visit = 0
    self._look_started_s = None
    height_m = planner_parameters.flight_height_m
    up = np.array([home[0], home[1], height_m])
    self._segment = trajectory.Quintic(
        trajectory.rest(home), up, time_s, trajectory.duration_for(
            height_m - home[2], planner_parameters.max_vertical_speed_m_s,
            planner_parameters.max_vertical_accel_m_s2, minimum_s=1.5))
    self._segment = self._move_to(self._view_point(0), self._segment)

  def _view_point(self, visit):
    pad = self._pads[self._visits[visit]]
    return np.array([pad[0] - self._p.back_off_m, pad[1],
                     self._planner_p.flight_height_m])

  def _move_to(self, goal, after):
    """The take-off (or the move before), then a straight move to `goal`."""
    self._before = after
    return trajectory.straight(after.goal, goal, after.end_time_s,
                               self._planner_p.max_speed_m_s,
                               self._planner_p.max_accel_m_s2, yaw_rad=0.0)

  @property
  def goal(self):
    """Where the survey ends: the next leg takes off in place from here."""
    return self._segment.goal.position

  @property
  def payload_search_xy_m(self):
    """The pad being looked at: its payload is the object nearest it."""
    return tuple(self._pads[self._visits[min(self._visit,
                                             len(self._visits) - 1)]])

  def finished(self, time_s):
    del time_s
    return self._visit >= len(self._visits)

  def order(self):
    """The legs' order (`leg_order` of the shapes seen)."""
    return leg_order(self.shapes, self._visits[:self._visit])

  def reference(self, time_s):
    segment = self._before if time_s <= self._before.end_time_s else (
        self._segment)
    return segment.sample(time_s)

  def _hovering(self, time_s):
    return (self._visit < len(self._visits)
            and time_s >= self._segment.end_time_s + self._p.settle_s)

  def wants_down_camera(self):
    return self._hovering(self._time_s)

  def wants_front_camera(self):
    return False

  def wants_obstacle_frames(self):
    return False

  def wants_placement_frames(self):
    return False

  def observe_load(self, carried_mass_kg):
    del carried_mass_kg

  def observe_disturbance(self, external_accel_m_s2, dt_s):
    """Hovering, what pushes the vehicle is the wind (`relay.HoverWind`)."""
    if self._hovering(self._time_s):
      self._wind.add(external_accel_m_s2, dt_s)

  def step(self, time_s, payload_estimate, passage_estimate, tip_forces_n,
           *more_estimates):
    """Notes the shape the frame saw at the pad; on to the next pad once
    frames agree or the look has lasted its longest."""
    del passage_estimate, more_estimates
    self._time_s = time_s
    if self._hovering(time_s):
      if self._look_started_s is None:
        self._look_started_s = time_s
      k = self._visits[self._visit]
      if payload_estimate is not None and np.linalg.norm(
          np.asarray(payload_estimate.position_xy_m) - self._pads[k]) <= (
              self._p.max_offset_m):
        self._votes[k].append(payload_estimate.shape)
      shape = shape_from_votes(self._votes[k], self._p.agreeing_frames)
      if shape is not None or (time_s - self._look_started_s
                               > self._p.max_look_s):
        self.shapes[k] = shape
        self._visit += 1
        self._look_started_s = None
        if first_leg_known(self.shapes, self._visits[:self._visit]):
          self._visits = self._visits[:self._visit]
        elif self._visit < len(self._visits):
          self._segment = self._move_to(self._view_point(self._visit),
                                        trajectory.Hold(self._segment.goal,
                                                        time_s))
    return self.grasp.command(time_s, tip_forces_n)
