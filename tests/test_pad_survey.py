"""The relay's look at every pad before the first leg, and the legs' order."""

import numpy as np
import pytest

from agents import pad_survey
from agents import planner as planner_lib
from agents import relay
from agents.perception_payload import PayloadEstimate
from entities.quadcopter import MorphingQuadcopter

# Pads as relay_any draws them: one either side of the hall's axis.
PADS = ((2.2, -0.7), (2.0, 0.8))


@pytest.fixture(scope='module')
def calibration():
  return MorphingQuadcopter().calibration()


def _briefs(pads=PADS):
  return tuple(planner_lib.MissionBrief(pickup_xy_m=pad, drop_xy_m=(5.0, 0.0))
               for pad in pads)


def _seen(shape, xy):
  return PayloadEstimate(position_xy_m=np.asarray(xy, float), width_m=0.2,
                         length_m=0.3 if shape == 'cylinder' else 0.2,
                         height_m=0.2, shape=shape, yaw_rad=0.0,
                         pixel_area=200.0)


def _fly_survey(calibration, shapes_on_pads, home=(0.0, -0.5, 0.3),
                pads=PADS, dt_s=0.02, frame_every=20, duration_s=40.0):
  """Steps a survey, each pad showing its shape (None: nothing) to frames
  at 2.5 Hz while the survey looks; returns it and the pads' look order."""
  survey = pad_survey.PadSurvey(calibration, planner_lib.PlannerParameters(),
                                _briefs(pads), home, 0.0, relay.HoverWind())
  looked = []
  for step in range(int(duration_s / dt_s)):
    time_s = step * dt_s
    estimate = None
    if survey.wants_down_camera() and step % frame_every == 0:
      pad = survey.payload_search_xy_m
      if pad not in looked:
        looked.append(pad)
      shape = shapes_on_pads[pads.index(pad)]
      estimate = None if shape is None else _seen(shape, pad)
    survey.step(time_s, estimate, None, np.zeros(4))
    if survey.finished(time_s):
      return survey, looked, time_s
  raise AssertionError('the survey did not finish')


def test_rolling_shapes_go_first_and_boxes_last():
  assert pad_survey.leg_order(['box', 'cylinder'], [0, 1]) == (1, 0)
  assert pad_survey.leg_order(['box', 'sphere'], [0, 1]) == (1, 0)
  assert pad_survey.leg_order(['sphere', 'cylinder', 'box'],
                              [0, 1, 2]) == (1, 0, 2)
  # Nothing seen on a pad: it has rolled away, and is searched for first.
  assert pad_survey.leg_order(['sphere', None], [0, 1]) == (1, 0)
  # Not looked at: as a sphere, after one seen; in the brief's order.
  assert pad_survey.leg_order(['box', None], [0]) == (1, 0)
  assert pad_survey.leg_order(['sphere', None, None], [0]) == (0, 1, 2)


def test_alike_the_last_looked_at_goes_first():
  assert pad_survey.leg_order(['sphere', 'sphere'], [0, 1]) == (1, 0)
  assert pad_survey.leg_order(['sphere', 'sphere'], [1, 0]) == (0, 1)


def test_the_first_leg_is_known_once_nothing_looked_at_can_change_it():
  assert pad_survey.first_leg_known(['cylinder', None], [0])
  assert pad_survey.first_leg_known([None, None], [1])  # Pad 1 empty.
  assert pad_survey.first_leg_known(['box', None], [0])
  assert not pad_survey.first_leg_known(['sphere', None], [0])
  assert not pad_survey.first_leg_known(['box', None, None], [0])


def test_a_shape_needs_agreeing_frames():
  assert pad_survey.shape_from_votes(['box', 'box'], 3) is None
  assert pad_survey.shape_from_votes(['box', 'sphere', 'box', 'box'],
                                     3) == 'box'
  assert pad_survey.shape_from_votes(['box'] * 3 + ['sphere'] * 3, 3) is None
  assert pad_survey.shape_from_votes([], 3) is None


def test_the_survey_looks_nearest_first_and_stops_at_a_cylinder(calibration):
  survey, looked, _ = _fly_survey(calibration, ['cylinder', 'box'])
  assert looked == [PADS[0]]  # Nearer the start; a cylinder goes first.
  assert survey.shapes == ['cylinder', None]
  assert survey.order() == (0, 1)
  # It hovers short of the pad, at flight height, for the first leg.
  np.testing.assert_allclose(
      survey.goal, [PADS[0][0] - pad_survey.SurveyParameters().back_off_m,
                    PADS[0][1], planner_lib.PlannerParameters().flight_height_m])


def test_the_survey_looks_at_both_pads_after_a_sphere(calibration):
  survey, looked, _ = _fly_survey(calibration, ['sphere', 'box'])
  assert looked == [PADS[0], PADS[1]]
  assert survey.shapes == ['sphere', 'box']
  assert survey.order() == (0, 1)


def test_an_empty_pad_ends_its_look_in_time_and_goes_first(calibration):
  survey, looked, end_s = _fly_survey(calibration, [None, 'sphere'])
  assert looked == [PADS[0]]
  assert survey.order() == (0, 1)
  full, _, full_end_s = _fly_survey(calibration, ['sphere', 'sphere'])
  # The empty pad's look lasted its limit; the sphere's ended on agreement.
  assert end_s < full_end_s
  assert full.order() == (1, 0)
