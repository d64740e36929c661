"""The mission planner on its own: phases in order, smooth references, refusals.

The planner is driven with made-up perception and tip forces, as a test
bench would, so these tests need no simulator.
"""

import numpy as np
import pytest

from agents import planner as planner_lib
from agents.perception_marker import MarkerEstimate
from agents.perception_passage import PassageEstimate
from agents.perception_payload import PayloadEstimate
from entities.quadcopter import MorphingQuadcopter

DT_S = 0.02
BRIEF = planner_lib.MissionBrief(pickup_xy_m=(2.0, 0.0), drop_xy_m=(5.0, 0.0))
PAPER_ORDER = ('takeoff', 'approach', 'scouting', 'alignment', 'descent',
               'grasp', 'lift', 'transport', 'passage', 'release', 'exit',
               'done')


@pytest.fixture(scope='module')
def calibration():
  return MorphingQuadcopter().calibration()


def _payload(width_m=0.2, xy=(2.05, -0.04)):
  return PayloadEstimate(position_xy_m=np.array(xy), width_m=width_m,
                         length_m=width_m, height_m=width_m, shape='box',
                         yaw_rad=0.1, pixel_area=300.0)


def _fly(calibration, payload, passage, grip_force_n=4.0, duration_s=60.0,
         brief=BRIEF, marker=None):
  """Steps the planner; returns the phases entered and the references.

  `payload`, `passage` and `marker` are what each camera frame shows: an
  estimate, None, or a function of the frame's count giving either.
  """
  planner = planner_lib.MissionPlanner(calibration)
  planner.start(0.0, np.array([0.0, 0.0, 0.565]), brief)
  phases, references, commands = [planner.phase], [], []
  grasp_started_s = None
  for step in range(int(duration_s / DT_S)):
    t = step * DT_S
    camera_frame = step % 10 == 0  # Cameras refresh at 5 Hz.
    if planner.phase == 'grasp' and grasp_started_s is None:
      grasp_started_s = t
    # The tips touch the payload a second into the grasp, while it is held.
    touching = (grasp_started_s is not None
                and t - grasp_started_s > 1.0
                and planner.grasp.status != 'open')
    forces = np.full(4, grip_force_n if touching else 0.0)
    seen = lambda thing, wanted: (
        (thing(step // 10) if callable(thing) else thing)
        if camera_frame and wanted else None)
    down = planner.wants_down_camera()
    releasing = planner.phase == 'release'
    commands.append(planner.step(
        t, seen(payload, down and not releasing),
        seen(passage, planner.wants_front_camera()), forces,
        seen(marker, down and releasing)))
    references.append(planner.reference(t))
    if planner.phase != phases[-1]:
      phases.append(planner.phase)
    if planner.done:
      break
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
