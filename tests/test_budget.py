"""The planner's time budget: a refusal begun while its landing still fits.

Driven with made-up perception, as `test_planner` drives the planner.
"""

import dataclasses

import pytest

from agents import planner as planner_lib
from agents.perception_passage import PassageEstimate
from entities.quadcopter import MorphingQuadcopter
from tests.test_planner import BRIEF
from tests.test_planner import _fly
from tests.test_planner import _payload

PASSAGE = PassageEstimate(width_m=0.6, centre_y_m=0.0, entrance_x_m=3.2)
# Every phase but the settle sees the payload: the look after the release
# waits out its limits, as a payload hidden from the down camera makes it.
NOT_IN_SETTLE = set(planner_lib.PHASES) - {'settle'}


@pytest.fixture(scope='module')
def calibration():
  return MorphingQuadcopter().calibration()


@pytest.mark.parametrize('limit_s', [45.8, 46.6])
def test_near_the_limit_the_settle_look_gives_way_to_the_landing(
    calibration, limit_s):
  # The payload is set down in the zone; the look that would confirm it at
  # rest would leave no time to land if it failed: refused, landed in time.
  planner, phases, _, _ = _fly(
      calibration, _payload(), PASSAGE,
      brief=dataclasses.replace(BRIEF, time_limit_s=limit_s))
  assert phases[-3:] == ['settle', 'landing', 'landed']
  assert planner.abort_reason == 'no_time_to_confirm_at_rest'
  assert planner.placements == 1
  assert planner.entered_s['landed'] < limit_s


def test_far_from_the_limit_the_same_mission_exits(calibration):
  planner, phases, _, _ = _fly(
      calibration, _payload(), PASSAGE,
      brief=dataclasses.replace(BRIEF, time_limit_s=48.2))
  assert phases[-2:] == ['exit', 'done']
  assert planner.abort_reason is None


@pytest.mark.parametrize('limit_s', [48.0, 49.0])
def test_a_look_that_waits_on_is_refused_while_the_landing_fits(
    calibration, limit_s):
  # The settle look waits on past the time one that sees the payload
  # takes: refused then, before its own limit, and its landing ends before
  # the mission's limit.
  planner, phases, _, _ = _fly(
      calibration, _payload(), PASSAGE, seen_in=NOT_IN_SETTLE,
      brief=dataclasses.replace(BRIEF, time_limit_s=limit_s))
  assert phases[-3:] == ['settle', 'landing', 'landed']
  assert planner.abort_reason == 'no_time_to_confirm_at_rest'
  look_limit_s = (planner.entered_s['settle'] + 1.5
                  + planner.parameters.settle_look_s)
  assert planner.abort_time_s < look_limit_s
  assert planner.entered_s['landed'] < limit_s


def test_without_a_limit_the_look_ends_in_its_own_refusal(calibration):
  planner, phases, _, _ = _fly(calibration, _payload(), PASSAGE,
                               seen_in=NOT_IN_SETTLE)
  assert phases[-3:] == ['settle', 'landing', 'landed']
  assert planner.abort_reason == 'payload_not_at_rest_in_zone'
  assert planner.abort_time_s > (planner.entered_s['settle']
                                 + planner.parameters.settle_look_s)


def test_the_landing_time_is_the_landing_flown(calibration):
  # A refusal far from any limit (a passage too narrow, seen at the
  # pickup): its landing takes what the estimate at the refusal said.
  estimates = []

  class Watched(planner_lib.MissionPlanner):

    def _abort(self, time_s, reason):
      estimates.append(self.landing_time_s(time_s))
      super()._abort(time_s, reason)

  unwatched = planner_lib.MissionPlanner
  planner_lib.MissionPlanner = Watched
  try:
    planner, phases, _, _ = _fly(
        calibration, _payload(),
        PassageEstimate(width_m=0.45, centre_y_m=0.0, entrance_x_m=3.2))
  finally:
    planner_lib.MissionPlanner = unwatched
  assert phases[-2:] == ['landing', 'landed']
  flown_s = planner.entered_s['landed'] - planner.abort_time_s
  assert estimates[0] == pytest.approx(flown_s, abs=0.1)


def test_a_leg_needs_its_search_grasp_and_flight(calibration):
  planner = planner_lib.MissionPlanner(calibration)
  planner.start(0.0, (0.0, 0.0, 0.565),
                dataclasses.replace(BRIEF, time_limit_s=120.0))
  p = planner.parameters
  needed_s = p.leg_search_s + p.align_and_descend_s + p.grasp_to_exit_s
  assert planner.time_for_a_leg(60.0, 120.0 - 60.0 - needed_s)
  assert not planner.time_for_a_leg(60.0, 120.0 - 60.0 - needed_s + 0.1)
