"""The planner's search for a payload the wind has moved off its pad."""

import dataclasses

import numpy as np
import pytest

from agents import planner as planner_lib
from agents import trajectory
from agents.perception_passage import PassageEstimate
from agents.perception_payload import PayloadEstimate
from entities.quadcopter import MorphingQuadcopter

DT_S = 0.02
BRIEF = planner_lib.MissionBrief(pickup_xy_m=(2.0, 0.0), drop_xy_m=(5.0, 0.0),
                                 time_limit_s=90.0)
PASSAGE = PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.4)
# The down camera's view from the flight height: about 1 m to each side.
VIEW_M = 1.0


@pytest.fixture(scope='module')
def calibration():
  return MorphingQuadcopter().calibration()


def _fly_in_wind(calibration, payload_xy_m, wind_accel_m_s2, brief=BRIEF,
                 until_phase='descent'):
  """Steps the planner in a steady wind; the payload lies at `payload_xy_m`
  (None: nowhere) and is seen when within `VIEW_M` of the vehicle."""
  planner = planner_lib.MissionPlanner(calibration)
  planner.start(0.0, np.array([0.0, 0.0, 0.565]), brief)
  phases, centres = [planner.phase], []
  for step in range(int(brief.time_limit_s / DT_S)):
    t = step * DT_S
    here = planner.reference(t).position
    payload = None
    if (payload_xy_m is not None and step % 10 == 0
        and planner.wants_down_camera()
        and np.linalg.norm(here[:2] - payload_xy_m) < VIEW_M):
      payload = PayloadEstimate(
          position_xy_m=np.array(payload_xy_m, float), width_m=0.15,
          length_m=0.15, height_m=0.15, shape='sphere', yaw_rad=0.0,
          pixel_area=300.0)
    passage = PASSAGE if planner.wants_front_camera() else None
    planner.observe_disturbance(wind_accel_m_s2, DT_S)
    planner.step(t, payload, passage, np.zeros(4))
    if planner.phase != phases[-1]:
      phases.append(planner.phase)
      centres.append(planner.search_centre_xy_m.copy())
    if planner.phase == until_phase or planner.done:
      break
  return planner, phases, np.array(centres)


def test_a_payload_rolled_downwind_is_found_and_gone_down_to(calibration):
  rolled = (2.0, 1.3)
  planner, phases, _ = _fly_in_wind(calibration, rolled, (0.0, 0.6, 0.0))
  assert planner.search_steps >= 1
  assert phases[-1] == 'descent'
  np.testing.assert_allclose(planner.payload.position_xy_m, rolled)


def test_without_wind_the_pickup_is_surveyed_again_not_left(calibration):
  planner, phases, centres = _fly_in_wind(calibration, (2.0, 1.3), (0, 0, 0))
  assert planner.search_steps == 0
  np.testing.assert_allclose(centres, np.tile(BRIEF.pickup_xy_m,
                                              (len(centres), 1)))
  assert planner.abort_reason == 'payload_not_found'
  assert phases[-2:] == ['landing', 'landed']


@pytest.mark.parametrize('wind', [(0.0, 0.6, 0.0), (-0.6, -0.3, 0.0)])
def test_the_search_is_bounded_by_the_hall_and_ends_in_a_safe_landing(
    calibration, wind):
  planner, phases, centres = _fly_in_wind(calibration, None, wind)
  p = planner.parameters
  assert 1 <= planner.search_steps <= p.max_search_steps
  # The open members, on the circle, stay clear of the walls.
  reach = max(calibration.reach_at(0.0),
              calibration.reach_at(calibration.theta_max_rad))
  clear_m = p.scouting_radius_m + reach
  assert np.all(np.abs(centres[:, 1]) + clear_m < p.hall_half_width_m)
  assert np.all(centres[:, 0] - clear_m > p.hall_west_x_m)
  assert planner.abort_reason == 'payload_not_found'
  assert phases[-2:] == ['landing', 'landed']


def test_a_search_stops_when_the_mission_would_no_longer_fit(calibration):
  """A survey or a step is taken while it fits in the time limit; the
  search ends as soon as the grasp and the rest of the mission would not."""
  p = planner_lib.PlannerParameters()
  brief = dataclasses.replace(BRIEF, time_limit_s=55.0)
  planner, phases, _ = _fly_in_wind(calibration, None, (0.0, 0.6, 0.0),
                                    brief=brief)
  rest_s = p.align_and_descend_s + p.grasp_to_exit_s
  assert planner.payload_surveys == 1
  assert planner.search_steps < p.max_search_steps
  assert planner.abort_reason == 'payload_not_found'
  assert planner.abort_time_s <= brief.time_limit_s - rest_s + DT_S
  assert phases[-2:] == ['landing', 'landed']


def _fly_over_moving(calibration, payload_at, view_per_height=0.7,
                     until_phase='descent', references=None):
  """Steps the planner (no wind) over a payload at `payload_at(t, phase)`
  (x, y), seen every 0.4 s when within `view_per_height` times the
  vehicle's height of it, until `until_phase` or the end; the reference
  positions go to `references` (a list)."""
  references = [] if references is None else references
  planner = planner_lib.MissionPlanner(calibration)
  planner.start(0.0, np.array([0.0, 0.0, 0.565]), BRIEF)
  for step in range(int(BRIEF.time_limit_s / DT_S)):
    t = step * DT_S
    here = planner.reference(t).position
    xy = np.asarray(payload_at(t, planner.phase), float)
    payload = None
    if (step % 20 == 0 and planner.wants_down_camera()
        and np.linalg.norm(here[:2] - xy) < view_per_height * here[2]):
      payload = PayloadEstimate(
          position_xy_m=xy, width_m=0.18, length_m=0.27, height_m=0.18,
          shape='cylinder', yaw_rad=0.0, pixel_area=300.0,
          position_sigma_m=0.003, width_sigma_m=0.003)
    passage = PASSAGE if planner.wants_front_camera() else None
    planner.step(t, payload, passage, np.zeros(4))
    references.append(planner.reference(t).position)
    if planner.phase == until_phase or planner.done:
      break
  return planner, t


def test_a_rolling_payload_is_followed_and_gone_down_to_once_it_stops(
    calibration):
  """Rolling at 0.15 m/s from 11 s to 17 s (0.9 m), it is not descended on
  while it rolls; the descent goes to where it stopped."""
  stop_xy = np.array([2.0, 0.9])
  def payload_at(t, phase):
    del phase
    return np.array([2.0, 0.15 * float(np.clip(t - 11.0, 0.0, 6.0))])
  planner, descent_s = _fly_over_moving(calibration, payload_at)
  assert planner.phase == 'descent'
  assert descent_s > 17.0
  np.testing.assert_allclose(planner.payload.position_xy_m, stop_xy,
                             atol=1e-6)
  goal = planner.reference(descent_s + 10.0).position
  np.testing.assert_allclose(goal[:2], stop_xy, atol=1e-6)


def test_a_payload_lost_from_view_is_found_by_a_survey_from_higher(
    calibration):
  """Pushed 1.5 m aside as the alignment starts, out of the view from the
  alignment height but within the survey's."""
  moved = {'at': None}
  def payload_at(t, phase):
    if moved['at'] is None and phase == 'alignment':
      moved['at'] = t
    return np.array([2.0, 0.0 if moved['at'] is None else 1.5])
  planner, _ = _fly_over_moving(calibration, payload_at)
  assert planner.payload_surveys == 1
  assert planner.phase == 'descent'
  np.testing.assert_allclose(planner.payload.position_xy_m, (2.0, 1.5),
                             atol=1e-6)


def test_a_payload_never_seen_again_ends_in_a_refusal_with_a_landing(
    calibration):
  """Gone for good (beyond every view): the surveys and circles are bounded
  and the planner refuses with a safe landing in time."""
  def payload_at(t, phase):
    return np.array([2.0, 0.0]) if phase in ('approach', 'scouting') and (
        t < 10.0) else np.array([2.0, 9.0])
  planner, _ = _fly_over_moving(calibration, payload_at)
  p = planner.parameters
  assert planner.payload_surveys <= p.max_payload_surveys
  assert planner.abort_reason in ('payload_not_found', 'payload_not_localized')
  assert planner.phase == 'landed'


def test_from_the_survey_only_an_object_like_the_payload_is_taken():
  from agents import perception_payload
  def thing(x, width, shape):
    return PayloadEstimate(position_xy_m=np.array([x, 0.0]), width_m=width,
                           length_m=width, height_m=width, shape=shape,
                           yaw_rad=0.0, pixel_area=50.0)
  payload = thing(1.0, 0.18, 'cylinder')
  objects = [thing(0.1, 0.14, 'sphere'), thing(0.2, 0.08, 'cylinder'),
             payload]
  cut = np.array([[0.05, 0.0]])
  assert perception_payload.nearest_object(objects, cut, (0.0, 0.0)) is None
  assert perception_payload.nearest_object(
      objects, cut, (0.0, 0.0), like=(0.2, 'cylinder', 0.35)) is payload
  assert perception_payload.nearest_object(
      objects, cut, (0.0, 0.0), like=(0.4, 'cylinder', 0.35)) is None


def test_a_followed_payload_is_known_by_the_median_width_of_its_frames(
    calibration):
  """One frame far off and aslant (7.6 cm for a 17 cm cylinder) must not
  decide what the follow takes for the payload."""
  planner = planner_lib.MissionPlanner(calibration)
  planner.start(0.0, np.array([0.0, 0.0, 0.565]), BRIEF)
  planner.phase = 'scouting'
  for i, width_m in enumerate((0.076, 0.17, 0.168, 0.172)):
    planner._note_seen(PayloadEstimate(
        position_xy_m=np.array([2.0, 0.0]), width_m=width_m,
        length_m=0.3, height_m=width_m, shape='cylinder', yaw_rad=0.0,
        pixel_area=300.0), 10.0 + 0.4 * i)
  assert planner.payload_like is None  # Not followed: any object will do.
  planner._followed_xy_m = np.array([2.0, 0.0])
  width_m, shape, _ = planner.payload_like
  assert width_m == pytest.approx(0.169)
  assert shape is None


def _rolling_once_descending(speed_m_s, duration_s):
  """A payload at (2, 0) that rolls along +y at `speed_m_s` for
  `duration_s` from the moment the first descent begins; and the dict
  whose 'at' records that moment."""
  rolled = {'at': None}
  def payload_at(t, phase):
    if rolled['at'] is None and phase == 'descent':
      rolled['at'] = t
    start = np.inf if rolled['at'] is None else rolled['at']
    return np.array(
        [2.0, speed_m_s * float(np.clip(t - start, 0.0, duration_s))])
  return payload_at, rolled


def test_a_descent_is_broken_off_when_the_payload_rolls_away_under_it(
    calibration):
  """Still until the first descent begins, then rolling 0.45 m: the cage
  does not close on the old spot; it goes down again where it stopped."""
  payload_at, rolled = _rolling_once_descending(0.15, 3.0)
  planner, grasp_s = _fly_over_moving(calibration, payload_at,
                                      until_phase='grasp')
  assert planner.phase == 'grasp'
  assert grasp_s > rolled['at'] + 3.0
  np.testing.assert_allclose(planner.payload.position_xy_m, (2.0, 0.45),
                             atol=1e-6)
  np.testing.assert_allclose(planner.reference(grasp_s).position[:2],
                             (2.0, 0.45), atol=1e-6)


def test_a_payload_followed_to_a_side_wall_keeps_the_members_off_it(
    calibration):
  """Rolling at 0.3 m/s into the wall at y = -3 m (a realistic cylinder
  did): the vehicle follows no nearer than its open reach allows, and the
  mission ends in a refusal, landed, within the time limit."""
  def payload_at(t, phase):
    del phase
    return np.array([2.0, -0.3 * float(np.clip(t - 11.0, 0.0, 9.2))])
  references = []
  planner, end_s = _fly_over_moving(calibration, payload_at,
                                    until_phase='landed',
                                    references=references)
  p = planner.parameters
  reach = calibration.reach_at(0.0)
  assert np.max(np.abs(np.array(references)[:, 1])) <= (
      p.hall_half_width_m - reach - p.search_wall_margin_m + 1e-6)
  assert planner.phase == 'landed'
  assert end_s < BRIEF.time_limit_s


def test_a_payload_rolling_slowly_under_a_descent_is_caught(calibration):
  """Rolling 0.06 m/s for 2 s once the descent begins (a gust on a
  cylinder): the descent goes on, with no climb, and the cage closes over
  where the payload stopped, not where it lay."""
  payload_at, rolled = _rolling_once_descending(0.06, 2.0)
  references = []
  planner, grasp_s = _fly_over_moving(calibration, payload_at,
                                      until_phase='grasp',
                                      references=references)
  assert planner.phase == 'grasp'
  assert planner._follows == 0
  heights = np.array(references)[-int((grasp_s - rolled['at']) / DT_S):, 2]
  # Down all the way: no climb back to the alignment height (a re-aim's
  # quintic, begun while descending, may dip a few mm below its goal).
  assert np.max(heights[np.argmin(heights):]) - np.min(heights) < 0.005
  goal = planner.reference(grasp_s).position[:2]
  assert goal[1] > 0.06  # Moved after it; it stopped at 0.12.
  assert abs(goal[1] - 0.12) < planner.parameters.catch_reaim_m + 0.02


def test_a_failed_grasp_looks_again_where_the_payload_was_last_seen(
    calibration):
  """Caught rolling 12 cm under the descent and missed: the re-alignment
  goes over its newest frame, not where it lay when it was accepted; a
  frame within a few cm leaves the accepted payload as it is."""
  planner = planner_lib.MissionPlanner(calibration)
  planner.start(0.0, np.array([0.0, 0.0, 0.565]), BRIEF)
  planner.payload = PayloadEstimate(
      position_xy_m=np.array([2.0, 0.0]), width_m=0.18, length_m=0.27,
      height_m=0.18, shape='cylinder', yaw_rad=0.1, pixel_area=300.0)
  planner._last_sighting = (17.9, np.array([2.0, -0.12]))
  moved = planner._payload_as_last_seen()
  np.testing.assert_allclose(moved.position_xy_m, (2.0, -0.12))
  assert (moved.width_m, moved.yaw_rad) == (0.18, 0.1)
  planner._last_sighting = (17.9, np.array([2.0, -0.02]))
  assert planner._payload_as_last_seen() is planner.payload


@pytest.mark.parametrize('direction', [-1.0, 1.0])
def test_a_payload_the_follow_overshot_is_gone_down_to_on_a_slant(
    calibration, direction):
  """Rolling 0.6 m along x at 0.15 m/s, then at rest: the follow, leading
  it, overshoots. Rolled away from the barrier, the descent goes down onto
  it from where the vehicle hovers, with no move back first; rolled toward
  it, the members open for where it lies only once over it."""
  stop_xy = np.array([2.0 + direction * 0.6, 0.0])
  def payload_at(t, phase):
    del phase
    return np.array([2.0 + direction * 0.15 * float(np.clip(t - 11.0, 0.0,
                                                             4.0)), 0.0])
  references = []
  planner, descent_s = _fly_over_moving(calibration, payload_at,
                                        references=references)
  p = planner.parameters
  assert planner.phase == 'descent'
  goal = planner.reference(descent_s + 10.0).position
  np.testing.assert_allclose(goal[:2], stop_xy, atol=1e-6)
  aside_m = np.linalg.norm(references[-1][:2] - stop_xy)
  if direction < 0:
    assert p.follow_distance_m <= aside_m <= p.descend_aside_m
  else:
    assert aside_m < 1e-6


def _grasped_in_wind(calibration, circle_accel, hover_accel, payload_yaw_rad):
  """A planner that saw `circle_accel` (m/s^2) over 2 s of its scouting
  circle, moving, and `hover_accel` over 3 s of hovering, then began a
  grasp at yaw 0 on a cylinder seen at `payload_yaw_rad` (as after a
  follow, which does not turn the vehicle)."""
  planner = planner_lib.MissionPlanner(calibration)
  planner.start(0.0, np.array([0.0, 0.0, 0.565]), BRIEF)
  planner.phase, planner.time_s = 'scouting', 1.0  # Climbing: not a hover.
  for _ in range(100):
    planner.observe_disturbance(circle_accel, DT_S)
  planner.phase = 'descent'
  planner._segment = trajectory.Hold(trajectory.rest((2.0, 0.0, 0.8)), 20.0)
  planner.time_s = 20.0
  for _ in range(150):
    planner.observe_disturbance(hover_accel, DT_S)
  planner.payload = PayloadEstimate(
      position_xy_m=np.array([2.0, 0.0]), width_m=0.18, length_m=0.27,
      height_m=0.18, shape='cylinder', yaw_rad=payload_yaw_rad,
      pixel_area=300.0)
  planner._step_descent(21.0, np.zeros(4))
  assert planner.phase == 'grasp'
  return planner


def test_a_cylinder_is_released_along_the_wind_of_the_hovers(calibration):
  """The circle's two seconds may point far off the wind (random_any
  2912056582 realistic: 35 degrees, and the cylinder rolled out of the
  zone); the hovers' mean names it. The axis is taken as the grasp saw it,
  aslant of the members (0.4 rad): the yaw lays it along the wind (+x)."""
  planner = _grasped_in_wind(calibration, (0.07, -0.12, 0.0),
                             (0.4, 0.0, 0.0), 0.4)
  assert planner.release_wind_rad() == pytest.approx(0.0, abs=1e-9)
  assert planner._release_yaw_rad() == pytest.approx(-0.4)


def test_on_a_calm_day_a_cylinder_is_released_as_it_is_carried(calibration):
  """What a calm day's hovers and circle read (model errors) names no
  wind: the carry's yaw is kept."""
  planner = _grasped_in_wind(calibration, (0.05, 0.03, 0.0),
                             (0.08, -0.05, 0.0), 0.4)
  assert planner.release_wind_rad() is None
  assert planner._release_yaw_rad() is None
