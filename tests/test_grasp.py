"""The force-checked grasp: no lift-off without force, lift-off with it."""

import numpy as np
import pytest

from agents import grasp
from entities.quadcopter import MorphingQuadcopter


@pytest.fixture(scope='module')
def calibration():
  return MorphingQuadcopter().calibration()


class TestPaperRelations:

  def test_desired_footprint_width(self):
    assert grasp.desired_footprint_width(1.3, 0.6, 0.05) == pytest.approx(0.5)
    assert grasp.desired_footprint_width(1.3, 2.0, 0.05) == pytest.approx(1.3)

  def test_desired_grasp_envelope(self):
    assert grasp.desired_grasp_envelope(0.2, 0.03) == pytest.approx(0.26)

  def test_minimum_contact_force(self):
    assert grasp.minimum_contact_force(0.4, 0.5, 4) == pytest.approx(
        0.4 * 9.81 / 2.0)


class TestForceCheck:

  def test_refuses_without_force(self):
    check = grasp.check_grasp([0.0, 0.0, 0.0, 0.0])
    assert not check.passed
    assert check.margin_n < 0

  def test_refuses_with_too_few_contacts(self):
    assert not grasp.check_grasp([6.0, 6.0, 6.0, 0.0]).passed

  def test_refuses_a_crushing_grip(self):
    assert not grasp.check_grasp([20.0, 20.0, 20.0, 20.0]).passed

  def test_accepts_a_firm_grip(self):
    check = grasp.check_grasp([4.0, 4.0, 4.0, 4.0])
    assert check.passed
    assert check.total_force_n == pytest.approx(16.0)
    assert check.margin_n == pytest.approx(16.0 - check.min_force_n)


class TestGraspController:

  def _run(self, calibration, forces_for, duration_s=8.0, dt_s=0.02):
    controller = grasp.GraspController(calibration)
    controller.begin(0.0, object_width_m=0.2)
    commands = []
    for step in range(int(duration_s / dt_s)):
      t = step * dt_s
      commands.append(controller.command(t, forces_for(t)))
      if controller.status != 'closing':
        break
    return controller, np.array(commands)

  def test_without_contact_it_closes_fully_and_fails(self, calibration):
    controller, commands = self._run(calibration, lambda t: np.zeros(4))
    assert controller.status == 'failed'
    assert commands[-1] == pytest.approx(calibration.theta_max_rad)
    assert np.all(np.diff(commands) >= -1e-12)

  def test_with_force_it_holds_before_full_close(self, calibration):
    controller, commands = self._run(
        calibration, lambda t: np.full(4, 4.0 if t > 1.5 else 0.0))
    assert controller.status == 'holding'
    assert commands[-1] < calibration.theta_max_rad
    assert controller.last_check.passed

  def test_pads_that_stop_short_of_the_fourth_fail_before_full_close(
      self, calibration):
    # Three pads hold the tendon's tension and the fourth never joins:
    # failed once the members have closed `stall_closing_rad` further.
    controller, commands = self._run(
        calibration, lambda t: np.array([4.0, 4.0, 4.0, 0.0]) * (t > 1.5))
    assert controller.status == 'failed'
    touched = commands[int(1.5 / 0.02)]
    assert commands[-1] == pytest.approx(
        touched + controller.parameters.stall_closing_rad, abs=0.02)
    assert commands[-1] < calibration.theta_max_rad - 0.1

  def test_a_fourth_pad_joining_late_still_holds(self, calibration):
    controller, _ = self._run(
        calibration, lambda t: np.array(
            [4.0, 4.0, 4.0, 4.0 if t > 1.8 else 0.0]) * (t > 1.5))
    assert controller.status == 'holding'

  def test_preshape_reaches_the_envelope(self, calibration):
    controller = grasp.GraspController(calibration)
    controller.begin(0.0, object_width_m=0.2)
    for t in np.arange(0.0, controller.parameters.preshape_time_s + 0.01, 0.02):
      theta = controller.command(t, np.zeros(4))
    envelope_radius = calibration.tip_radius_at(theta)
    assert envelope_radius == pytest.approx(
        0.13 + calibration.tip_radius_m, abs=0.01)


class TestHeldGrasp:
  """Once held: the grip is regulated, and a lost grip is reported."""

  def _hold(self, calibration, force_n=4.0, dt_s=0.02):
    controller = grasp.GraspController(calibration)
    controller.begin(0.0, object_width_m=0.2)
    t = 0.0
    while controller.status == 'closing':
      controller.command(t, np.full(4, force_n if t > 1.5 else 0.0))
      t += dt_s
    assert controller.status == 'holding'
    return controller, t

  def test_a_fading_grip_closes_further(self, calibration):
    controller, t = self._hold(calibration)
    held_s = controller.s
    for _ in range(50):  # Still in contact on every pad, but weak.
      controller.command(t, np.full(4, 2.0))
      t += 0.02
    assert controller.status == 'holding'
    assert controller.s > held_s

  def test_a_crushing_grip_opens_but_not_past_the_envelope(self, calibration):
    controller, t = self._hold(calibration)
    held_s = controller.s
    for _ in range(500):
      controller.command(t, np.full(4, 10.0))
      t += 0.02
    assert controller.s < held_s
    assert controller.s == pytest.approx(controller.preshape_fraction(0.2))

  def test_a_grip_in_the_band_stays(self, calibration):
    controller, t = self._hold(calibration)
    held_s = controller.s
    for _ in range(50):
      controller.command(t, np.full(4, 4.0))
      t += 0.02
    assert controller.s == held_s

  def test_losing_the_payload_is_a_slip(self, calibration):
    controller, t = self._hold(calibration)
    p = controller.parameters
    lost_s = t
    while controller.status == 'holding':
      controller.command(t, np.zeros(4))
      t += 0.02
      assert t - lost_s < p.slip_confirm_s + 0.05
    assert controller.status == 'slipped'

  def test_a_bounce_is_not_a_slip(self, calibration):
    controller, t = self._hold(calibration)
    controller.command(t, np.zeros(4))  # One step without contact.
    controller.command(t + 0.02, np.full(4, 4.0))
    assert controller.status == 'holding'


class TestGraspLimits:

  def test_a_grasp_that_never_holds_fails_within_its_time_limit(
      self, calibration):
    # Force that flickers: the check never holds for hold_time_s.
    controller = grasp.GraspController(calibration)
    controller.begin(0.0, object_width_m=0.2)
    t = 0.0
    while controller.status == 'closing':
      flicker = np.full(4, 4.0 if int(t / 0.2) % 2 else 0.0)
      controller.command(t, flicker if t > 1.5 else np.zeros(4))
      t += 0.02
    assert controller.status == 'failed'
    assert t <= controller.parameters.time_limit_s + 0.05

  def test_release_opens_smoothly_to_the_open_fraction(self, calibration):
    controller = grasp.GraspController(calibration)
    controller.set_open_fraction(0.0, 0.4)  # Near a wall: part way closed.
    t = 0.0
    while t < controller.parameters.release_time_s + 0.02:
      partly = controller.command(t, np.zeros(4))
      t += 0.02
    assert partly == pytest.approx(0.4 * calibration.theta_max_rad)
    controller.begin(t, object_width_m=0.2)
    # The grasp starts from there, not from fully open.
    assert controller.command(t, np.zeros(4)) == pytest.approx(partly)
    start_s = t
    while controller.status == 'closing':
      controller.command(t, np.full(4, 4.0 if t - start_s > 1.5 else 0.0))
      t += 0.02
    held = controller.command(t, np.full(4, 4.0))
    controller.release(t)
    commands = [controller.command(t + k * 0.02, np.zeros(4))
                for k in range(40)]
    steps = np.diff([held] + commands)
    assert np.all(steps <= 1e-12)  # Opening, never closing again.
    # Spread over the release time, not in one step.
    assert -steps.min() < (held - commands[-1]) / 4
    assert commands[-1] == pytest.approx(0.4 * calibration.theta_max_rad)

  def test_open_fraction_out_of_range_is_refused(self, calibration):
    controller = grasp.GraspController(calibration)
    with pytest.raises(ValueError, match='open fraction'):
      controller.set_open_fraction(0.0, 1.5)
