"""Looking for a payload that is not where the brief says, or that moves.

Round payloads roll in the wind, before the vehicle reaches them or under
it. The payload's own frames of the last seconds (`payload_motion`) fit
its velocity, and:
  - a payload seen rolling is not descended on (`_follow_payload`): the
    vehicle moves over where it will be, or waits over it, until it
    stops; a descent already begun goes on if it rolls slowly, aimed
    where its frames put it (`_catch_rolling`), and is broken off
    otherwise (`_payload_moved_off`); a grasp missed on it looks again
    over its newest frame (`_payload_as_last_seen`);
  - one lost from view, or one a scouting circle did not find, is looked
    for by a survey from higher up (`survey_for_payload`, which the relay
    may call too), over where it was going: from 2.5 m the down camera
    sees the pickup side of the hall, distractors too, and only an object
    of the payload's size (and shape, once accepted) is taken for it;
  - where the survey finds nothing, the next circle is centred a step
    further downwind (the estimator's external force, averaged over the
    circles, names the wind's direction), within the hall and short of
    the barrier.
Every move is bounded in number and must fit in the brief's time limit;
past them the planner refuses (`payload_not_found`) with a safe landing.

Where it stays short: payloads the wind rolled against a side wall or the
barrier (in the realistic sweep at c8ba0a0, replayed against the
simulator's truth in a scratch script, five cylinders stopped at |y|
2.78-2.92 m and one against the barrier) are cut by the wall's depth in
the view and not taken; there the open members, reaching 0.66 m, could not
get round them anyway, and the refusal is right. Its reason is
`payload_not_found`, not `payload_too_close_to_wall`: the hub keeps the
open reach and a margin (0.96 m) from a side wall, from where at the
alignment height only the wall's foot is in view, at the image's border,
and its face's depth joins the payload's into one region cut by the border
(random_any 3191017431: such regions along y -2.97 m, the payload's at
(2.56, -2.82), seen from (1.83, -1.83) at 1.2 m). A survey from higher up
might see it whole, but a roll to the wall takes 6-12 s, and after about
19 s of a 60 s mission no survey fits (`_search_time_allows`: 5 s and the
36 s the rest needs). Replayed at f83f90a against the truth: random_any 3191017431,
476126942, 2553526187 and 2178687036 realistic within 5 mm of a side wall,
71173957 against the corridor wall's face, 254224337 0.12 m from a side
wall (too near for the members that must close round it). A cylinder that rolls for
many seconds, faster than a descent can catch (random_any 3314071947 and
1421912839 realistic: 0.14-0.22 m/s), is followed until the grasp and the
rest of the mission no longer fit (`no_time_to_grasp`).

Until a payload has moved, it is the object nearest the search centre, as
it was the one nearest the nominal pickup: a distractor lying nearer the
centre than the payload would be taken for it.
"""

import dataclasses

import numpy as np

from agents import trajectory

class PayloadSearch:
  """The search phases' state and steps, mixed into the mission planner."""

  def _reset_search(self, centre_xy_m):
    self.search_centre_xy_m = np.asarray(centre_xy_m, float)
    self.search_steps = 0
    self._wind_accel_xy_m_s2 = np.zeros(2)
    # The external acceleration summed over the hovers (m/s), and their time.
    self._hover_accel_sum_m_s = np.zeros(2)
    self._hover_s = 0.0
    self._last_seen_xy_m = None
    self._sightings = []  # (time_s, x_m, y_m) of the payload's own frames.
    self._last_sighting = None  # The newest of them, however old.
    self._last_velocity_xy_m_s = np.zeros(2)
    self._seen_widths_m = []  # The width of each of its frames.
    self._followed_xy_m = None  # Where a follow or survey looks for it.
    self._follows = 0
    self._catch_aims = 0
    self.payload_surveys = 0
    self._survey_s = None  # When the last survey began.
    self.surveying = False
    self._waiting_over_s = None

  def observe_disturbance(self, external_accel_m_s2, dt_s):
    """The estimator's external acceleration, free of contact (m/s^2).

    Averaged over the scouting circles, where the vehicle's own drag
    cancels over each turn and what stays is the wind's: that names where
    to search. Summed too over the hovers (the reference of the last step
    at rest: no drag of the vehicle's own), for the wind's mean direction
    at the release (`release_wind_rad`).
    """
    accel_xy = np.asarray(external_accel_m_s2, float)[:2]
    if np.linalg.norm(self.reference(self.time_s).velocity) < (
        self._p.hover_speed_m_s):
      self._hover_accel_sum_m_s += accel_xy * dt_s
      self._hover_s += dt_s
    if self.phase != 'scouting':
      return
    weight = min(1.0, dt_s / self._p.wind_mean_time_s)
    self._wind_accel_xy_m_s2 += weight * (accel_xy - self._wind_accel_xy_m_s2)

  def release_wind_rad(self):
    """The direction the wind blows to, for laying a cylinder along it
    (None: no wind known to lay it along).

    The mean over the hovers once they add up to `wind_hover_s`: the
    scouting circles are two seconds, often less than one turn (random_any
    2912056582 realistic: their mean pointed 35 degrees off the wind, the
    hovers' within 3, and the cylinder released across it rolled 2 m out
    of the zone). Short of that, or on a calm day (the estimator's model
    errors read under 0.1 m/s^2), the circles' mean where it is strong.
    """
    p = self._p
    if self._hover_s >= p.wind_hover_s:
      mean = self._hover_accel_sum_m_s / self._hover_s
      if np.linalg.norm(mean) >= p.min_hover_wind_accel_m_s2:
        return float(np.arctan2(mean[1], mean[0]))
    scouted = self._wind_accel_xy_m_s2
    if np.linalg.norm(scouted) >= p.release_wind_accel_m_s2:
      return float(np.arctan2(scouted[1], scouted[0]))
    return None

  def _note_seen(self, payload_estimate, time_s):
    """Remembers where the payload was seen on the approach, scouting,
    aligning and going down to it (the approach's frames are often the
    first: where a payload rolling from the start was going)."""
    if payload_estimate is None or self.phase not in (
        'approach', 'scouting', 'alignment', 'descent'):
      return
    xy = np.asarray(payload_estimate.position_xy_m, float)
    if self.phase == 'scouting':
      self._last_seen_xy_m = xy
    self._last_sighting = (time_s, xy)
    self._sightings.append((time_s, *xy))
    self._sightings = [s for s in self._sightings
                       if time_s - s[0] <= self._p.motion_window_s]
    # One frame's shape may be wrong, and one frame's width too (the
    # approach's first frames see it far off and aslant: 7.6 cm for a 17 cm
    # cylinder in random_any 3129278607); the median of them all is near.
    self._seen_widths_m.append(payload_estimate.width_m)

  def _followed_search_xy(self):
    """Where a follow or a survey looks for the payload (None: neither):
    its newest frame, or where the follow went."""
    if self._followed_xy_m is None:
      return None
    if self._sightings:
      return np.array(self._sightings[-1][1:])
    return self._followed_xy_m

  @property
  def payload_like(self):
    """(width_m, shape) that an object must match to be the payload, and
    the width's tolerance (a fraction); None: any object will do.

    Only while a payload that moved is followed or surveyed for: away from
    the pickup distractors come into view, nearer than the payload. It is
    the payload as last accepted, or else the median width of its frames
    so far (of any shape).
    """
    like = (None if self.payload is None
            else (self.payload.width_m, self.payload.shape))
    if like is None and self._seen_widths_m:
      like = (float(np.median(self._seen_widths_m)), None)
    if self._followed_xy_m is None or like is None:
      return None
    return (*like, self._p.survey_width_tolerance_frac)

  def payload_motion(self, time_s):
    """Where the payload is (x, y; m) and its velocity (m/s), from its own
    frames of the last `motion_window_s`.

    (None, None) without such a frame; the velocity is None from too few
    frames or too short a span to fit it.
    """
    p = self._p
    recent = np.array([s for s in self._sightings
                       if time_s - s[0] <= p.motion_window_s]).reshape(-1, 3)
    if not len(recent):
      return None, None
    times = recent[:, 0] - recent[-1, 0]
    if (len(recent) < p.motion_min_frames
        or -times[0] < p.motion_min_span_s):
      return recent[-1, 1:], None
    slope, intercept = np.polyfit(times, recent[:, 1:], 1)
    self._last_velocity_xy_m_s = slope
    return intercept, slope

  def _follow_payload(self, time_s):
    """Settled in the alignment: follows a payload that moves or lies away.

    Rolling, it is not descended on: the vehicle moves over where it will
    be, or waits over it until it stops; at rest away from below, it moves
    over it. Lost from view, a survey; from the survey, down over what it
    found. Returns whether it took the step over (no descent, no look).
    """
    p = self._p
    xy, velocity = self.payload_motion(time_s)
    if xy is None:
      return self._find_again(time_s)
    ahead, moving = self._ahead(xy, velocity)
    here = self._end_state().position
    if not self.surveying and not moving and self._descend_aside(xy, here):
      self._waiting_over_s = None
      return False
    if not self.surveying and np.linalg.norm(ahead - here[:2]) < (
        p.follow_distance_m):
      if not moving:
        self._waiting_over_s = None
        return False
      if self._waiting_over_s is None:
        self._waiting_over_s = time_s
      if time_s - self._waiting_over_s < p.follow_wait_s:
        return True
    return self._move_over(time_s, ahead, p.alignment_height_m)

  def _descend_aside(self, xy_m, here):
    """Whether the descent may go down from `here` onto a payload at rest
    at `xy_m`, off to one side, rather than after a move over it.

    The follow leads a roller by its velocity, and one that slows and stops
    is overshot (random_any 3314071947 and 1421912839 realistic: by 0.17 and
    0.20 m, both refused for lack of time once the move back, the settle
    and a new look over it were done). The camera places it from the side
    as well as from above (its shadow is inverted for the view's slant),
    and the cage, open far wider than the payload, goes down onto it on a
    slant. Only away from a barrier or toward the payload's side of it:
    the members open for where the payload lies, not for the start.
    """
    offset_m = float(np.linalg.norm(np.asarray(xy_m) - here[:2]))
    if not self._p.follow_distance_m <= offset_m <= (
        self._p.descend_aside_m):
      return False
    return (self._through or self.beliefs.passage_guess() is None
            or xy_m[0] >= here[0])

  def _ahead(self, xy, velocity):
    """Where a payload at `xy` moving at `velocity` will be when the
    vehicle is over it, and whether it moves at all."""
    p = self._p
    if velocity is None or np.linalg.norm(velocity) <= (
        p.payload_moving_speed_m_s):
      return xy, False
    lead = velocity * p.follow_lead_s
    return xy + lead * min(1.0, p.max_follow_lead_m
                           / np.linalg.norm(lead)), True

  def _move_over(self, time_s, xy_m, height_m):
    """Into the alignment again, over `xy_m` at `height_m`, if a move is
    left and fits in the time limit; returns whether it went."""
    p = self._p
    if (self._follows >= p.max_follows
        or not self._search_time_allows(time_s, 0.0)):
      return False
    self._follows += 1
    self._waiting_over_s = None
    self.surveying = height_m > p.alignment_height_m
    xy = self._clamp_to_hall(xy_m, circle=self.surveying)
    self._followed_xy_m = xy
    start = (self._segment.sample(time_s)
             if self.phase in ('scouting', 'descent') else self._end_state())
    self._keep_clear_of_barrier(time_s, max(start.position[0], xy[0]))
    self._look_started_s = None
    self._enter('alignment', time_s, self._move(
        start, np.array([*xy, height_m]), time_s))
    return True

  def survey_for_payload(self, time_s, around_xy_m):
    """Looks for the payload from the survey height over `around_xy_m`.

    The alignment takes it from there: down over an object of the
    payload's size and shape (as seen before) found within the view, then
    the descent; nothing found, a circle or the refusal. Returns whether
    the survey was begun (one is left and fits in the time limit).
    """
    p = self._p
    if (self.payload_surveys >= p.max_payload_surveys or self._through
        or not self._search_time_allows(time_s, p.search_step_s)):
      return False
    self.payload_surveys += 1
    self._survey_s = time_s
    self._sightings = []
    return self._move_over(time_s, around_xy_m, p.survey_height_m)

  def _find_again(self, time_s):
    """A payload not seen lately: down over where a survey found it, or a
    survey over where it was going (or the search centre, if it was never
    seen). Returns whether it did either."""
    p = self._p
    if self.surveying:
      if time_s - self._look_started_s < p.survey_look_s:
        return True  # Still looking from up there.
      self.surveying = False  # Nothing like it in view: circle, or refuse.
      self._survey_again_or_abort(time_s, (
          'payload_not_found' if self._last_sighting is None
          else 'payload_not_localized'))
      return True
    if self.payload_motion(time_s)[0] is not None:
      return False  # In view, only not pinned down: no survey for that.
    if (self.phase == 'alignment'
        and time_s - self._look_started_s < p.lost_after_s):
      return False  # Frames may yet come from here.
    if self.payload_surveys and (self._last_sighting is None or
                                  self._last_sighting[0] < self._survey_s):
      return False  # Not seen since the last survey: no better guess.
    if self._last_sighting is None:
      around = self.search_centre_xy_m
    else:
      seen_s, seen_xy = self._last_sighting
      drift = self._last_velocity_xy_m_s * min(time_s - seen_s,
                                               p.motion_window_s)
      around = seen_xy + drift
    return self.survey_for_payload(time_s, around)

  def _payload_moved_off(self, time_s):
    """Breaks off a descent on a payload seen rolling, or seen lying away
    from below by more than `follow_distance_m`: back up to the alignment
    height over where it will be. Returns whether it did (bounded as every
    follow is; not when placing again, where the camera is not watching).
    """
    p = self._p
    if self._through or self._placing_again:
      return False
    xy, velocity = self.payload_motion(time_s)
    if xy is None:
      return False
    goal = self._end_state().position[:2] - self.aim_correction_xy_m
    ahead, moving = self._ahead(xy, velocity)
    if not moving and np.linalg.norm(xy - goal) < p.follow_distance_m:
      return False
    if moving and self._catch_rolling(time_s, xy, velocity, goal):
      return False
    return self._move_over(time_s, ahead, p.alignment_height_m)

  def _catch_rolling(self, time_s, xy_m, velocity_m_s, goal_xy_m):
    """Goes on down on a payload rolling slowly, aimed where it will be
    when the members have closed; returns whether the descent goes on.

    Broken off instead, a descent on a cylinder a gust set rolling costs
    the climb, the follow and the wait until it stops, and it often rolls
    again as the next descent begins: in the realistic sweep eight
    cylinders were refused for lack of time that way. The open cage is far
    wider than the payload, so a slow roll, led by its velocity, ends
    inside it; the descent's end time is kept, the goal moved
    (at most `max_catch_aims` times in a mission).
    """
    p = self._p
    if np.linalg.norm(velocity_m_s) > p.catch_speed_m_s:
      return False
    left_s = max(0.0, self._segment.end_time_s - time_s)
    caught = xy_m + velocity_m_s * p.catch_lead_s
    if np.linalg.norm(caught - goal_xy_m) > p.catch_distance_m:
      return False
    if (np.linalg.norm(caught - goal_xy_m) < p.catch_reaim_m
        or self._catch_aims >= p.max_catch_aims):
      return True  # The goal as planned will do, or must.
    self._catch_aims += 1
    target = np.array([*(caught + self.aim_correction_xy_m),
                       self._end_state().position[2]])
    start = self._segment.sample(time_s)
    duration_s = trajectory.duration_for(
        float(np.linalg.norm(target - start.position)), p.max_speed_m_s,
        p.max_accel_m_s2, minimum_s=p.catch_reaim_s)
    self._segment = trajectory.Quintic(start, target, time_s,
                                       max(left_s, duration_s),
                                       self._end_state().yaw_rad)
    self._set_deadline()
    return True

  def _payload_as_last_seen(self):
    """The accepted payload, moved to its newest frame if that lies more
    than `catch_reaim_m` from it: a payload caught rolling (random_any
    1129109883 realistic: 12 cm under the descent) is not looked for again
    where it lay before the descent."""
    if self._last_sighting is None:
      return self.payload
    seen_xy = self._last_sighting[1]
    if np.linalg.norm(seen_xy - self.payload.position_xy_m) <= (
        self._p.catch_reaim_m):
      return self.payload
    return dataclasses.replace(self.payload, position_xy_m=seen_xy)

  def _leave_circle_to_follow(self, time_s):
    """Leaves the scouting circle for a payload seen rolling (whose frames
    will not agree), or seen off the circle (at the view's edge) but not
    localized when it ends; returns whether it did."""
    p = self._p
    xy, velocity = self.payload_motion(time_s)
    if xy is None:
      return False
    if not self._ahead(xy, velocity)[1]:
      off_circle = np.linalg.norm(xy - self.search_centre_xy_m) > (
          self._scouting_radius_m + p.follow_distance_m)
      if self._segment.turns(time_s) <= p.scouting_max_turns or not (
          off_circle):
        return False
    return self._move_over(time_s, xy, p.alignment_height_m)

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

  def _too_close_to_wall(self, xy_m):
    """Whether the open members over `xy_m` would come nearer a side or the
    west wall than the margin: a payload rolled there is refused, as no
    cage closes round it against the wall."""
    clamped = self._clamp_to_hall(xy_m, circle=False)
    return bool(np.linalg.norm(clamped - np.asarray(xy_m, float)) > 1e-9)

  def _clamp_to_hall(self, xy_m, circle=True):
    """Keeps the circle (or, `circle` False, the hub) inside the hall, the
    open members clear of its walls; a circle also short of the barrier
    (near it the alignment closes the members part way instead)."""
    p = self._p
    reach = self._calibration.reach_at(
        self.grasp.open_fraction * self._calibration.theta_max_rad)
    clear_of_walls = reach + p.search_wall_margin_m + (
        p.scouting_radius_m if circle else 0.0)
    x_hi = np.inf
    passage = self.beliefs.passage_guess()
    entrances = ([passage.entrance_x_m] if passage is not None
                 else list(self._brief.barrier_entrances_x_m))
    if entrances and circle:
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
    """A search circle (after a step, a survey, a follow or another
    circle) past the time that the rest of the mission needs."""
    again = (self.search_steps or self.payload_surveys or self._follows
             or self._surveys)
    return bool(again) and not self._search_time_allows(time_s, 0.0)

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
