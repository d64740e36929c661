"""The mission planner on its own: phases in order, smooth references, refusals.

The planner is driven with made-up perception and tip forces, as a test
bench would, so these tests need no simulator.
"""

import dataclasses

import numpy as np
import pytest

from agents import planner as planner_lib
from agents.perception_marker import MarkerEstimate
from agents.perception_marker import PlacementError
from agents.perception_passage import PassageEstimate
from agents.perception_payload import PayloadEstimate
from entities.quadcopter import MorphingQuadcopter

DT_S = 0.02
BRIEF = planner_lib.MissionBrief(pickup_xy_m=(2.0, 0.0), drop_xy_m=(5.0, 0.0))
PAPER_ORDER = ('takeoff', 'approach', 'scouting', 'alignment', 'descent',
               'grasp', 'lift', 'transport', 'passage', 'release', 'settle',
               'exit', 'done')


@pytest.fixture(scope='module')
def calibration():
  return MorphingQuadcopter().calibration()


def _payload(width_m=0.2, xy=(2.05, -0.04)):
  return PayloadEstimate(position_xy_m=np.array(xy), width_m=width_m,
                         length_m=width_m, height_m=width_m, shape='box',
                         yaw_rad=0.1, pixel_area=300.0)


def _fly(calibration, payload, passage, grip_force_n=4.0, duration_s=60.0,
         brief=BRIEF, marker=None, settled=None, seen_in=None, slips_in=None,
         carried_mass_kg=None, placement=None, pads=(1.0, 1.0, 1.0, 1.0),
         wind_accel_xy_m_s2=None):
  """Steps the planner; returns the phases entered and the references.

  `payload`, `passage` and `marker` are what each camera frame shows: an
  estimate, None, or a function of the frame's count giving either. The
  down camera sees `payload` in the phases `seen_in` (default: all), and
  after the release `settled` (default: the payload at rest in the zone's
  centre). The tips touch the payload a second into each grasp and while it
  is held, except in the phase `slips_in`, where they read zero.
  `carried_mass_kg`, if given, is what the thrust says is carried.
  `placement` is what the down camera shows of the carried payload against
  the marker, when the planner asks for it. `pads` scales each pad's share
  of `grip_force_n` (0: that pad never touches). `wind_accel_xy_m_s2`, if
  given, is the estimator's external acceleration at every step.
  """
  if settled is None:
    settled = dataclasses.replace(payload if not callable(payload)
                                  else payload(0),
                                  position_xy_m=np.array(brief.drop_xy_m))
  planner = planner_lib.MissionPlanner(calibration)
  planner.start(0.0, np.array([0.0, 0.0, 0.565]), brief)
  phases, references, commands = [planner.phase], [], []
  step_phases = []
  entered_s = {planner.phase: 0.0}
  deadlines = []  # (time, deadline, phase) whenever a new wait began.
  for step in range(int(duration_s / DT_S)):
    t = step * DT_S
    camera_frame = step % 10 == 0  # Cameras refresh at 5 Hz.
    # A grasp that has just failed still touches until it opens.
    touching = (planner.grasp.status in ('closing', 'holding', 'failed')
                and 'grasp' in entered_s and t - entered_s['grasp'] > 1.0
                and planner.phase != slips_in)
    forces = np.asarray(pads) * (grip_force_n if touching else 0.0)
    seen = lambda thing, wanted: (
        (thing(step // 10) if callable(thing) else thing)
        if camera_frame and wanted else None)
    down = planner.wants_down_camera()
    releasing = planner.phase == 'release'
    placing = planner.wants_placement_frames()
    on_floor = settled if 'settle' in entered_s else payload
    if seen_in is not None and planner.phase not in seen_in:
      on_floor = None
    if carried_mass_kg is not None and planner.grasp.status == 'holding':
      planner.observe_load(carried_mass_kg)
    if wind_accel_xy_m_s2 is not None:
      planner.observe_disturbance(np.array([*wind_accel_xy_m_s2, 0.0]), DT_S)
    commands.append(planner.step(
        t, seen(on_floor, down and not releasing),
        seen(passage, planner.wants_front_camera()), forces,
        seen(marker, down and releasing and not placing),
        seen(placement, placing)))
    references.append(planner.reference(t))
    step_phases.append(planner.phase)
    if planner.phase != phases[-1]:
      phases.append(planner.phase)
      entered_s[planner.phase] = t
    if not deadlines or deadlines[-1][1] != planner.deadline_s:
      deadlines.append((t, planner.deadline_s, planner.phase))
    if planner.done:
      break
  planner.entered_s = entered_s  # When each phase was last entered.
  planner.deadlines = deadlines
  planner.step_phases = step_phases
  return planner, phases, references, np.array(commands)


def test_phases_follow_the_papers_order(calibration):
  planner, phases, _, _ = _fly(
      calibration, _payload(),
      PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2))
  assert tuple(phases) == PAPER_ORDER
  assert set(phases) <= set(planner_lib.PHASES)
  assert planner.abort_reason is None
  assert planner.grasp_record.passed


def test_references_are_smooth_and_planned_ahead(calibration):
  _, _, references, _ = _fly(
      calibration, _payload(),
      PassageEstimate(width_m=0.6, centre_y_m=0.1, entrance_x_m=3.2))
  positions = np.array([r.position for r in references])
  velocities = np.array([r.velocity for r in references])
  # No jumps: every step moves less than the planner's top speed allows.
  steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
  assert steps.max() < 1.2 * DT_S
  # The velocity is the derivative of the position (a consistent plan).
  np.testing.assert_allclose(np.diff(positions, axis=0) / DT_S,
                             (velocities[1:] + velocities[:-1]) / 2, atol=0.02)
  # It flies the passage on the estimated centre line, facing along it,
  # though it turned to the payload's yaw to grasp it.
  passage_x = (positions[:, 0] > 3.2) & (positions[:, 0] < 4.0)
  np.testing.assert_allclose(positions[passage_x, 1], 0.1, atol=1e-6)
  yaws = np.array([r.yaw_rad for r in references])
  assert np.max(np.abs(yaws)) == pytest.approx(0.1)
  np.testing.assert_allclose(yaws[passage_x], 0.0, atol=1e-9)


def test_no_lift_off_without_grip_force(calibration):
  planner, phases, _, commands = _fly(
      calibration, _payload(),
      PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2),
      grip_force_n=0.0)
  assert 'lift' not in phases
  assert planner.grasp_attempts == planner.parameters.max_grasp_attempts
  assert planner.abort_reason == 'grasp_force_check_failed'
  assert phases[-2:] == ['landing', 'landed']
  assert commands.max() == pytest.approx(calibration.theta_max_rad)


def test_a_grasp_that_would_not_fit_the_time_limit_is_refused(calibration):
  # A limit too short for another grasp and the rest of the mission: the
  # first failed grasp is the last, and it lands well before the limit.
  limit_s = 45.0
  planner, phases, _, _ = _fly(
      calibration, _payload(),
      PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2),
      grip_force_n=0.0,
      brief=dataclasses.replace(BRIEF, time_limit_s=limit_s))
  assert planner.grasp_attempts == 1
  assert planner.abort_reason == 'no_time_to_grasp_again'
  assert phases[-2:] == ['landing', 'landed']
  assert planner.entered_s['landed'] < limit_s


def test_a_grasp_short_of_one_pad_aims_the_next_away_from_it(calibration):
  # Pad 3 (azimuth 270 deg, turned by the payload's yaw) never touches: each
  # new descent aims a step further from it, up to the correction's bound.
  planner, _, references, _ = _fly(
      calibration, _payload(),
      PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2),
      pads=(1.0, 1.0, 1.0, 0.0))
  assert planner.grasp_attempts == planner.parameters.max_grasp_attempts
  assert planner.abort_reason == 'grasp_force_check_failed'
  grasped_at = [r.position[:2] for r, phase in zip(references,
                                                   planner.step_phases)
                if phase == 'grasp']
  starts = np.unique(np.round(grasped_at, 6), axis=0)
  yaw = _payload().yaw_rad
  away_from_pad_3 = np.array([-np.cos(yaw + 1.5 * np.pi),
                              -np.sin(yaw + 1.5 * np.pi)])
  step_m = planner.parameters.aim_correction_step_m
  offsets = np.array(starts) - _payload().position_xy_m
  expected = [k * step_m * away_from_pad_3 for k in range(3)]
  for offset in offsets:
    assert min(np.linalg.norm(offset - e) for e in expected) < 1e-3
  assert len(offsets) == 3
  np.testing.assert_allclose(planner.aim_correction_xy_m,
                             3 * step_m * away_from_pad_3 * min(
                                 1.0, planner.parameters.max_aim_correction_m
                                 / (3 * step_m)), atol=1e-9)


@pytest.mark.parametrize('shape, wind, released_yaw', [
    ('cylinder', (0.3, 0.3), np.pi / 4),  # Its axis along the wind.
    ('cylinder', (0.0, -0.4), np.pi / 2),  # Either way along it is one.
    ('cylinder', (0.02, 0.02), 0.0),  # Too weak to name a direction.
    ('box', (0.3, 0.3), 0.0)])  # Nothing to roll: carried as it flew.
def test_a_cylinder_is_set_down_along_the_wind(calibration, shape, wind,
                                               released_yaw):
  payload = dataclasses.replace(_payload(), shape=shape, length_m=0.3)
  planner, phases, references, _ = _fly(
      calibration, payload,
      PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2),
      wind_accel_xy_m_s2=wind)
  assert phases[-1] == 'done'
  yaws = [r.yaw_rad for r, phase in zip(references, planner.step_phases)
          if phase == 'release']
  # The seen yaw (0.1 rad) is the cage's: the axis lies along the body's x.
  assert np.cos(2 * (yaws[-1] - released_yaw)) == pytest.approx(1.0)


def test_a_grasp_that_would_start_too_late_is_refused_unflown(calibration):
  # The limit leaves no time for the first descent, close and the rest of
  # the mission (as a long look at a payload rolling on can): refused
  # before the descent, landing well before the limit.
  limit_s = 40.0
  planner, phases, _, _ = _fly(
      calibration, _payload(),
      PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2),
      brief=dataclasses.replace(BRIEF, time_limit_s=limit_s))
  assert planner.grasp_attempts == 0
  assert 'descent' not in phases
  assert planner.abort_reason == 'no_time_to_grasp'
  assert phases[-2:] == ['landing', 'landed']
  assert planner.entered_s['landed'] < limit_s


def test_refuses_a_passage_too_narrow_for_the_compact_frame(calibration):
  planner, phases, _, _ = _fly(
      calibration, _payload(),
      PassageEstimate(width_m=0.45, centre_y_m=0.0, entrance_x_m=3.2))
  assert planner.abort_reason == 'passage_too_narrow'
  assert 'grasp' not in phases
  assert phases[-2:] == ['landing', 'landed']


def test_refuses_a_payload_too_big_for_the_cage(calibration):
  planner, phases, _, _ = _fly(
      calibration, _payload(width_m=0.4),
      PassageEstimate(width_m=0.9, centre_y_m=0.0, entrance_x_m=3.2))
  assert planner.abort_reason == 'payload_too_large_for_cage'
  assert 'grasp' not in phases


def test_scouting_follows_the_papers_circle(calibration):
  planner = planner_lib.MissionPlanner(calibration)
  planner.start(0.0, np.array([0.0, 0.0, 0.565]), BRIEF)
  t = 0.0
  while planner.phase != 'scouting':
    planner.step(t, None, None, np.zeros(4))
    t += DT_S
  p = planner.parameters
  start = t
  for _ in range(200):  # Never sees the payload: keeps circling.
    planner.step(t, None, None, np.zeros(4))
    position = planner.reference(t).position
    assert np.hypot(position[0] - 2.0, position[1]) == pytest.approx(
        p.scouting_radius_m)
    assert position[2] == pytest.approx(p.flight_height_m)
    t += DT_S
  assert planner.phase == 'scouting'
  assert t - start > p.scouting_min_time_s


def test_open_members_keep_clear_of_a_near_barrier(calibration):
  """Before the grasp the open members never reach within 0.1 m of it."""
  entrance_x = 2.9
  _, phases, references, _ = _fly(
      calibration, _payload(xy=(2.0, 0.0)),
      PassageEstimate(width_m=0.7, centre_y_m=0.0, entrance_x_m=entrance_x))
  assert 'scouting' in phases
  open_reach = calibration.closing_tip_radius_m[0] + calibration.tip_radius_m
  positions = np.array([r.position for r in references])
  # Until the descent (below the alignment height, after the take-off) the
  # members are open.
  airborne = np.flatnonzero(positions[:, 2] > 1.49)[0]
  first_descent = airborne + np.flatnonzero(
      positions[airborne:, 2] < 1.2 - 1e-6)[0]
  reach_x = positions[:first_descent, 0].max() + open_reach
  assert reach_x <= entrance_x - 0.1 + 1e-6


def test_a_payload_never_pinned_down_is_surveyed_again_then_refused(
    calibration):
  """Frames 8 cm apart never agree: a second circle, then a refusal."""
  wobbly = lambda frame: _payload(xy=(2.0 + 0.08 * (frame % 2), 0.0))
  planner, phases, _, _ = _fly(
      calibration, wobbly,
      PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2))
  assert phases.count('scouting') == planner.parameters.max_surveys
  assert planner.abort_reason == 'payload_not_found'
  assert 'grasp' not in phases
  assert phases[-2:] == ['landing', 'landed']


def test_a_passage_never_seen_is_refused_after_its_looks(calibration):
  """Seen once before the grasp, never again: each wait ends, then a refusal."""
  first = PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2,
                          width_sigma_m=0.005)
  once = lambda frame: first if frame < 30 else None
  planner, phases, _, _ = _fly(calibration, _payload(), once,
                               duration_s=90.0)
  assert 'lift' in phases and 'passage' not in phases
  assert planner.abort_reason == 'passage_not_seen'
  assert phases[-1] in ('landing', 'landed')


def test_a_wide_passage_known_only_roughly_is_refused(calibration):
  """Feasibility takes the passage as narrower by its uncertainty."""
  p = planner_lib.PlannerParameters()
  planner = planner_lib.MissionPlanner(calibration, p)
  planner.payload = _payload()
  sure = PassageEstimate(width_m=0.62, centre_y_m=0.0, entrance_x_m=3.2,
                         width_sigma_m=0.001)
  assert planner._passage_feasible(sure)
  unsure = PassageEstimate(width_m=0.62, centre_y_m=0.0, entrance_x_m=3.2,
                           width_sigma_m=0.2)
  assert not planner._passage_feasible(unsure)



def test_a_passage_the_vehicle_cannot_hold_its_line_through_is_refused(
    calibration):
  """Each side keeps the vehicle's lateral sigmas when more than delta_p."""
  planner = planner_lib.MissionPlanner(calibration)
  planner.payload = _payload()
  passage = PassageEstimate(width_m=0.62, centre_y_m=0.0, entrance_x_m=3.2,
                            width_sigma_m=0.001)
  # A steady vehicle (2 cm): delta_p's 5 cm decide, as before.
  planner.lateral_hold_sigma_m = 0.02
  assert planner._passage_feasible(passage)
  # Straying 5 cm (one sigma), it needs 10 cm a side there.
  planner.lateral_hold_sigma_m = 0.05
  assert not planner._passage_feasible(passage)
  wide = dataclasses.replace(passage, width_m=0.75)
  assert planner._passage_feasible(wide)

INEXACT_BRIEF = planner_lib.MissionBrief(pickup_xy_m=(2.0, 0.0),
                                         drop_xy_m=(5.0, 0.0),
                                         drop_error_m=0.3)


def test_the_drop_zone_marker_sets_where_the_payload_is_released(calibration):
  marker = MarkerEstimate(centre_xy_m=np.array([5.15, -0.1]), sigma_m=0.005,
                          score=0.9, visible_fraction=1.0)
  planner, phases, references, _ = _fly(
      calibration, _payload(),
      PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2),
      brief=INEXACT_BRIEF, marker=marker)
  assert tuple(phases) == PAPER_ORDER
  assert planner.drop_source == 'marker'
  np.testing.assert_allclose(planner.drop_target_xy_m, (5.15, -0.1))
  # It looked from beside the zone, then released right over the marker.
  positions = np.array([r.position for r in references])
  assert np.any(np.abs(positions[:, 1] - 0.6) < 1e-6)
  lowest = positions[np.argmin(np.where(positions[:, 0] > 4.5,
                                        positions[:, 2], np.inf))]
  np.testing.assert_allclose(lowest[:2], (5.15, -0.1), atol=1e-6)


def test_the_carried_payload_is_brought_over_the_marker_once(calibration):
  marker = MarkerEstimate(centre_xy_m=np.array([5.15, -0.1]), sigma_m=0.005,
                          score=0.9, visible_fraction=1.0)
  # Seen low over the zone, the payload is 4 cm short of the marker's
  # centre in x and 3 cm past it in y, and stays so: one move, then open.
  placement = PlacementError(offset_xy_m=np.array([0.04, -0.03]),
                             sigma_m=0.004)
  planner, phases, references, _ = _fly(
      calibration, _payload(),
      PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2),
      brief=INEXACT_BRIEF, marker=marker, placement=placement)
  assert tuple(phases) == PAPER_ORDER
  np.testing.assert_allclose(_released_at(planner, references), (5.19, -0.13),
                             atol=1e-6)
  # A view of it farther off than sway and drift explain is not acted on.
  far = dataclasses.replace(placement, offset_xy_m=np.array([0.3, 0.0]))
  planner, phases, references, _ = _fly(
      calibration, _payload(),
      PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2),
      brief=INEXACT_BRIEF, marker=marker, placement=far)
  assert tuple(phases) == PAPER_ORDER
  np.testing.assert_allclose(_released_at(planner, references), (5.15, -0.1),
                             atol=1e-6)


def _released_at(planner, references):
  """Where the hub was when the members opened (the settle check's start)."""
  first = planner.step_phases.index('settle')
  return references[first].position[:2]


def test_without_a_marker_the_brief_is_the_drop_zone(calibration):
  planner, phases, references, _ = _fly(
      calibration, _payload(),
      PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2),
      brief=INEXACT_BRIEF, duration_s=80.0)
  assert tuple(phases) == PAPER_ORDER
  assert planner.drop_source == 'brief'
  np.testing.assert_allclose(planner.drop_target_xy_m, (5.0, 0.0))
  # Looked from both sides first, each look with its limit.
  y = np.array([r.position[1] for r in references])
  assert np.any(np.abs(y - 0.6) < 1e-6) and np.any(np.abs(y + 0.6) < 1e-6)


def test_the_payload_is_looked_for_where_it_was_last_seen(calibration):
  """First at the brief's pickup; once localized, where it was seen."""
  fresh = planner_lib.MissionPlanner(calibration)
  fresh.start(0.0, np.array([0.0, 0.0, 0.565]), BRIEF)
  assert fresh.payload_search_xy_m == BRIEF.pickup_xy_m
  planner, _, _, _ = _fly(
      calibration, _payload(xy=(2.05, -0.04)),
      PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2))
  np.testing.assert_allclose(planner.payload_search_xy_m, (2.05, -0.04))


PASSAGE = PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2)


def _assert_safe_refusal(planner, phases, reason):
  assert planner.abort_reason == reason
  assert phases[-2:] == ['landing', 'landed']


def test_a_grip_that_slips_at_lift_off_is_set_down_and_retried(calibration):
  planner, phases, references, _ = _fly(calibration, _payload(), PASSAGE,
                                        slips_in='lift')
  _assert_safe_refusal(planner, phases, 'payload_slipped')
  assert phases.count('lift') == planner.parameters.max_grasp_attempts
  assert planner.grasp_attempts == planner.parameters.max_grasp_attempts
  # Never carried up: from the first grasp on, no higher than the
  # alignment height (re-aligning, then leaving to land).
  assert 'transport' not in phases
  first_grasp = int(planner.entered_s['grasp'] / DT_S)
  heights = np.array([r.position[2] for r in references])
  assert heights[:first_grasp].max() > 1.4  # The flight before it.
  assert heights[first_grasp:].max() <= (
      planner.parameters.alignment_height_m + 1e-6)


def test_tips_without_load_on_the_thrust_are_not_a_grasp(calibration):
  planner, phases, _, _ = _fly(calibration, _payload(), PASSAGE,
                               carried_mass_kg=0.0)
  _assert_safe_refusal(planner, phases, 'payload_slipped')
  assert 'transport' not in phases
  planner, phases, _, _ = _fly(calibration, _payload(), PASSAGE,
                               carried_mass_kg=0.4)
  assert tuple(phases) == PAPER_ORDER


@pytest.mark.parametrize('starved, reason, kwargs', [
    ('alignment', 'payload_not_localized', dict(seen_in={'scouting'})),
    ('transport', 'passage_not_seen', dict(passage=None)),
    ('settle', 'payload_not_at_rest_in_zone',
     dict(seen_in={'scouting', 'alignment'})),
])
def test_a_phase_starved_of_what_it_waits_for_refuses_in_time(
    calibration, starved, reason, kwargs):
  """Alignment and transport look again first (a bounded number of times);
  every wait, theirs and the backstop's, has its limit."""
  kwargs.setdefault('passage', PASSAGE)
  planner, phases, _, _ = _fly(calibration, _payload(), duration_s=150.0,
                               **kwargs)
  _assert_safe_refusal(planner, phases, reason)
  assert phases[-3] == starved
  p = planner.parameters
  for set_s, deadline_s, phase in planner.deadlines:
    if phase in ('scouting', 'landing', 'landed'):
      continue  # Bounded by its turns; a landing waits for nothing.
    limit_s = getattr(p, f'{phase}_wait_limit_s', p.phase_wait_limit_s)
    motion_s = 8.0  # The longest motion: through the passage, carrying.
    assert deadline_s - set_s <= limit_s + motion_s, phase
  # The refusal came within the starved phase's last wait.
  last_wait = [d for _, d, phase in planner.deadlines if phase == starved][-1]
  assert planner.abort_time_s <= last_wait + DT_S


def test_a_payload_seen_outside_the_zone_is_placed_again(calibration):
  outside = _payload(xy=(BRIEF.drop_xy_m[0] + 0.5, 0.1))
  planner, phases, _, _ = _fly(calibration, _payload(), PASSAGE,
                               settled=outside, duration_s=90.0)
  p = planner.parameters
  _assert_safe_refusal(planner, phases, 'payload_outside_zone')
  assert phases.count('release') == p.max_placements == planner.placements
  # Picked up beside the zone and put back, not carried through again.
  assert phases.count('passage') == 1
  second = phases.index('settle') + 1
  assert phases[second:second + 5] == ['alignment', 'descent', 'grasp',
                                       'lift', 'release']


@pytest.mark.parametrize('nearer_m', [0.0, 0.3])
def test_members_close_part_way_near_the_barrier(calibration, nearer_m):
  """At the registry's minimum gap they close just enough to keep clear,
  also where the payload lies nearer the barrier than the brief said."""
  payload_x = BRIEF.pickup_xy_m[0] + nearer_m
  entrance_x = payload_x + 0.40
  passage = PassageEstimate(width_m=0.7, centre_y_m=0.0,
                            entrance_x_m=entrance_x)
  planner, phases, references, commands = _fly(
      calibration, _payload(xy=(payload_x, 0.0)), passage)
  assert tuple(phases) == PAPER_ORDER
  positions = np.array([r.position for r in references])
  grasp_step = int(planner.entered_s['grasp'] / DT_S)
  reach_x = positions[:grasp_step, 0] + [calibration.reach_at(c)
                                         for c in commands[:grasp_step]]
  clearance = planner.parameters.barrier_clearance_m
  # Within 1 mm: the members close over the release time while the
  # vehicle starts toward the circle.
  assert reach_x.max() <= entrance_x - clearance + 1e-3
  scouting = int(planner.entered_s['scouting'] / DT_S)
  assert commands[scouting] > 0.0


def test_refuses_a_payload_too_close_to_the_barrier(calibration):
  passage = PassageEstimate(width_m=0.7, centre_y_m=0.0,
                            entrance_x_m=BRIEF.pickup_xy_m[0] + 0.3)
  planner, phases, _, _ = _fly(calibration, _payload(xy=(2.0, 0.0)), passage)
  _assert_safe_refusal(planner, phases, 'payload_too_close_to_barrier')
  assert 'descent' not in phases
