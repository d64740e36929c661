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

  def test_preshape_reaches_the_envelope(self, calibration):
    controller = grasp.GraspController(calibration)
    controller.begin(0.0, object_width_m=0.2)
    for t in np.arange(0.0, controller.parameters.preshape_time_s + 0.01, 0.02):
      theta = controller.command(t, np.zeros(4))
    envelope_radius = calibration.tip_radius_at(theta)
    assert envelope_radius == pytest.approx(
        0.13 + calibration.tip_radius_m, abs=0.01)
