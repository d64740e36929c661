"""Tests of disturbance rejection: the state estimator's external force fed
forward, and gains for slow rotors.

The tests push the vehicle (a force on its hub, or the world's wind); the
agent's pieces see only the observations, the calibration and the sensors'
data sheet.
"""

import dataclasses

import numpy as np
import pytest

import morph_tasks
from agents import ScriptedAgent
from agents import control
from agents import estimation
# The flight test bench of the controller's tests: paper_box without images
# (the `env` fixture) and a minimum-jerk reference.
from tests.test_control import _OBS
from tests.test_control import GRAVITY_M_S2
from tests.test_control import HOVER_HEIGHT_M
from tests.test_control import _minimum_jerk
from tests.test_control import env  # pylint: disable=unused-import


def _fly_estimated(env, reference, duration_s, side_force_n, force_on_s,
                   gains=control.FlightGains(), believed_mass_fraction=1.0):
  """Hovers on the state estimator's belief while the test pushes the hub.

  The push is the world's, applied by the test to the vehicle's body
  (`xfrc_applied`); the agent only sees what it does to the IMU and pose.
  `believed_mass_fraction` below 1 gives the agent a data sheet lighter
  than the vehicle, as a carried payload does. Returns times and the hub's
  true positions.
  """
  timestep = env.reset()
  physics = env.physics
  calibration = dataclasses.replace(
      env.task.calibration,
      mass_kg=env.task.calibration.mass_kg * believed_mass_fraction)
  vehicle = env.task.vehicle
  vehicle.set_pose(physics, position=reference.position,
                   quaternion=(1.0, 0.0, 0.0, 0.0))
  hover_n = np.full(4, env.task.calibration.mass_kg * GRAVITY_M_S2 / 4)
  timestep = env.step(np.append(hover_n, 0.0))
  hub = physics.bind(vehicle.body)
  dt_s = env.control_timestep()
  estimator = estimation.StateEstimator(
      calibration, env.task.sensor_data_sheet, dt_s)
  controller = control.FlightController(calibration, gains)
  forces, times, positions = hover_n, [], []
  for k in range(int(round(duration_s / dt_s))):
    state = estimator.step(timestep.observation, forces)
    forces = controller(state.position, state.velocity, state.quaternion,
                        state.body_rates, reference, dt_s,
                        external_accel_m_s2=state.external_accel_m_s2)
    push = np.asarray(side_force_n) if k * dt_s >= force_on_s else np.zeros(3)
    physics.data.xfrc_applied[hub.element_id, :3] = push
    timestep = env.step(np.append(forces, 0.0))
    times.append((k + 1) * dt_s)
    positions.append(hub.xpos.copy())
  physics.data.xfrc_applied[hub.element_id] = 0.0
  return np.array(times), np.array(positions)


class TestDisturbanceRejection:
  """The issue's case: a steady side force of 1.5 N held within a few cm."""

  SIDE_FORCE_N = (0.0, 1.5, 0.0)

  # A believed mass of 0.8 is a vehicle 25 % heavier than its data sheet,
  # as with a payload: the push moves more mass, and fed forward in full as
  # if it did not, it held the hub 2 cm on the other side.
  @pytest.mark.parametrize('feedforward, believed_mass_fraction', [
      (1.0, 1.0), (1.0, 0.8), (0.0, 1.0)])
  def test_hover_against_a_steady_side_force(self, env, feedforward,
                                             believed_mass_fraction):
    reference = control.Reference((0.0, 0.0, HOVER_HEIGHT_M))
    times, positions = _fly_estimated(
        env, reference, 8.0, self.SIDE_FORCE_N, force_on_s=1.0,
        gains=control.FlightGains(disturbance_feedforward=feedforward),
        believed_mass_fraction=believed_mass_fraction)
    errors = np.linalg.norm(positions - reference.position, axis=1)
    held = errors[times >= 4.0]
    if feedforward:
      # The first push, before the estimate (about 0.4 s) has caught up.
      assert errors.max() < 0.07
      assert held.max() < 0.01
    else:
      # kp_xy alone: about 0.84 m/s^2 / 8 /s^2 = 10 cm, and its integrator
      # takes tens of seconds.
      assert held.min() > 0.07


class TestGainsForRotorLag:

  def test_design_lag_and_faster_keep_the_gains(self):
    gains = control.FlightGains()
    assert gains.for_rotor_lag(0.0) is gains
    assert gains.for_rotor_lag(gains.design_rotor_time_constant_s) is gains

  def test_slower_rotors_get_slower_loops_with_the_same_damping(self):
    gains = control.FlightGains()
    slow = gains.for_rotor_lag(2 * gains.design_rotor_time_constant_s)
    assert slow.kd_roll == pytest.approx(gains.kd_roll / 2)
    assert slow.kp_roll == pytest.approx(gains.kp_roll / 4)
    # Damping ratio kd / (2 sqrt(kp)) unchanged.
    for kp, kd in (('kp_pitch', 'kd_pitch'), ('kp_yaw', 'kd_yaw')):
      assert getattr(slow, kd) / np.sqrt(getattr(slow, kp)) == pytest.approx(
          getattr(gains, kd) / np.sqrt(getattr(gains, kp)))
    assert slow.max_tilt_rad == gains.max_tilt_rad
    # The position loops keep theirs while the attitude loop is fast enough
    # (the harsh preset's 70 ms), and slow down to keep its lead beyond.
    harsh = gains.for_rotor_lag(0.07)
    assert (harsh.kp_xy, harsh.kp_z) == (gains.kp_xy, gains.kp_z)
    assert harsh.kp_roll < gains.kp_roll
    for lag_s in (0.15, 0.3):
      slower = gains.for_rotor_lag(lag_s)
      assert slower.kp_xy < gains.kp_xy
      assert np.sqrt(slower.kp_roll / slower.kp_xy) == pytest.approx(
          gains.min_bandwidth_ratio)

  def test_bad_lag(self):
    with pytest.raises(ValueError, match='rotor_time_constant_s'):
      control.FlightGains().for_rotor_lag(-0.1)


def _take_off_and_hover(env, height_m, duration_s, gains):
  """Takes off from the floor and hovers as the scripted agent's pieces do.

  Returns times after the take-off (3 s), the hub's true errors and its
  tilts (rad).
  """
  timestep = env.reset()
  calibration = env.task.calibration
  sheet = env.task.sensor_data_sheet
  hub = env.physics.bind(env.task.vehicle.body)
  dt_s = env.control_timestep()
  estimator = estimation.StateEstimator(calibration, sheet, dt_s)
  controller = control.FlightController(
      calibration, gains.for_rotor_lag(sheet.rotor_time_constant_s))
  start = hub.xpos.copy()
  climb = _minimum_jerk(start, (start[0], start[1], height_m), 0.0, 3.0)
  forces, times, errors, tilts = np.zeros(4), [], [], []
  for k in range(int(round((3.0 + duration_s) / dt_s))):
    state = estimator.step(timestep.observation, forces)
    reference = climb(k * dt_s)
    # The agent holds the feed-forward while the members touch the floor.
    touching = np.max(timestep.observation[_OBS + 'tip_forces']) > 0.3
    forces = controller(
        state.position, state.velocity, state.quaternion, state.body_rates,
        reference, dt_s, external_accel_m_s2=np.zeros(3) if touching
        else state.external_accel_m_s2)
    timestep = env.step(np.append(forces, 0.0))
    assert not env.task.progress.crashed
    if k * dt_s >= 3.0:
      times.append(k * dt_s - 3.0)
      errors.append(hub.xpos - reference.position)
      tilts.append(np.arccos(np.clip(hub.xmat[8], -1.0, 1.0)))
  return np.array(times), np.array(errors), np.array(tilts)


@pytest.fixture(scope='module')
def windy_env():
  """Realistic sensors, rotors and air, in a steady 3 m/s wind.

  The pose source's slow bias is set to zero here: no estimator can see it,
  and it would be all that the hub's true error showed.
  """
  env = morph_tasks.load('paper_box', seed=0, conditions=dict(
      base='realistic', wind_mean_speed_m_s=3.0, wind_gust_sigma_m_s=0.0,
      position_bias_m=0.0))
  for obs in env.task.vehicle.observables.vision:
    obs.enabled = False
  return env


class TestHoverInTheWind:

  @pytest.mark.parametrize('feedforward', [1.0, 0.0])
  def test_hover_holds_in_a_steady_wind(self, windy_env, feedforward):
    times, errors, _ = _take_off_and_hover(
        windy_env, 1.5, 10.0,
        control.FlightGains(disturbance_feedforward=feedforward))
    held = np.linalg.norm(errors[times >= 4.0], axis=1)
    if feedforward:
      assert np.sqrt(np.mean(held ** 2)) < 0.02
      assert held.max() < 0.05
    else:
      assert np.sqrt(np.mean(held ** 2)) > 0.05

  def test_hover_in_harsh_gusts(self):
    # Seed 1 of the harsh preset: a 2.9 m/s wind with gusts of 1.5 m/s,
    # rotors of 75 ms, a pose 40 ms late with 3 cm of noise and a 5 cm bias.
    # The agent before the estimator, on the raw pose, tipped over here.
    env = morph_tasks.load('paper_box', seed=1, conditions='harsh')
    for obs in env.task.vehicle.observables.vision:
      obs.enabled = False
    times, errors, tilts = _take_off_and_hover(env, 1.5, 15.0,
                                               control.FlightGains())
    assert tilts.max() < np.deg2rad(35.0)
    assert np.sqrt(np.mean(np.sum(errors ** 2, axis=1))) < 0.15


class TestGustStiffening:
  """A gusty day, measured, stiffens the lateral hold; calm air does not."""

  def test_monitor_sees_wandering_not_steady_pushes(self):
    monitor = control.GustMonitor(time_constant_s=1.0)
    assert monitor.sd_m_s2 == 0.0
    for _ in range(500):
      monitor.update((1.5, -0.7, 0.3), 0.02)
    assert monitor.sd_m_s2 == pytest.approx(0.0, abs=1e-6)
    for k in range(500):
      monitor.update((1.5 + (0.4 if k % 2 else -0.4), -0.7, 0.0), 0.02)
    # x wanders by 0.4, y not at all: pooled over the two axes.
    assert monitor.sd_m_s2 == pytest.approx(0.4 / np.sqrt(2), rel=0.02)
    with pytest.raises(ValueError, match='time_constant_s=-1'):
      control.GustMonitor(time_constant_s=-1)

  def test_stiffening_between_its_thresholds(self):
    g = control.FlightGains()
    assert g.gust_stiffening(0.0) == 1.0
    assert g.gust_stiffening(g.gust_sd_low_m_s2) == 1.0
    middle = (g.gust_sd_low_m_s2 + g.gust_sd_high_m_s2) / 2
    assert g.gust_stiffening(middle) == pytest.approx(
        (1.0 + g.max_gust_stiffening) / 2)
    assert g.gust_stiffening(10.0) == g.max_gust_stiffening

  @pytest.mark.parametrize('preset, stiffened', [
      ('ideal', False), ('harsh', True)])
  def test_the_agent_stiffens_in_harsh_gusts_only(self, preset, stiffened):
    env = morph_tasks.load('paper_box', seed=0, conditions=preset)
    agent = ScriptedAgent.for_env(env)
    timestep = env.reset()
    factors = []
    while float(timestep.observation['mission_time'][0]) < 12.0:
      timestep = env.step(agent.step(timestep))
      factors.append(agent.controller.lateral_stiffening)
    if stiffened:
      assert max(factors) > 1.1
    else:
      assert max(factors) == 1.0
