"""Tests of the state estimator on synthetic flights.

A smooth flight is made up here (position, attitude and thrust that fit a
rigid body pushed by a known external force), and the IMU and the pose
source are made from it as the data sheet describes them: biased, noisy,
late. The filter must see through that.
"""

import dataclasses
import math

import numpy as np
import pytest

import morph_tasks
from agents import ScriptedAgent
from agents import estimation
from entities import quadcopter
from entities import sensor_models
from morph_tasks import conditions

DT_S = 0.02
_OBS = 'quadcopter/'
GRAVITY = np.array([0.0, 0.0, -estimation.GRAVITY_M_S2])


@pytest.fixture(scope='module')
def calibration():
  return quadcopter.MorphingQuadcopter().calibration()


def _sheet(preset, **changes):
  # Synthetic rotors answer at once: the flight's thrust is the command.
  return dataclasses.replace(preset.data_sheet(), rotor_time_constant_s=0.0,
                             **changes)


def _matrix_to_quaternion(m):
  w = math.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
  x = math.copysign(math.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2,
                    m[2, 1] - m[1, 2])
  y = math.copysign(math.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2,
                    m[0, 2] - m[2, 0])
  z = math.copysign(math.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2,
                    m[1, 0] - m[0, 1])
  return np.array([w, x, y, z])


class Flight:
  """A figure-of-eight-like flight around (0, 0, 1) m with a yaw wobble."""

  def __init__(self, mass_kg, force_n=(0.0, 0.0, 0.0), force_on_s=0.0):
    self.mass_kg = mass_kg
    self.force_n = np.asarray(force_n, float)
    self.force_on_s = force_on_s

  def external_accel(self, t):
    # The force comes on over 0.2 s: the attitude that holds against it
    # then turns at a finite rate.
    s = min(max((t - self.force_on_s) / 0.2, 0.0), 1.0)
    return self.force_n / self.mass_kg * s * s * (3 - 2 * s)

  def position(self, t):
    return np.array([0.5 * math.sin(1.0 * t), 0.3 * math.sin(1.3 * t + 0.4),
                     1.0 + 0.1 * math.sin(0.7 * t)])

  def velocity(self, t):
    return np.array([0.5 * math.cos(1.0 * t), 0.39 * math.cos(1.3 * t + 0.4),
                     0.07 * math.cos(0.7 * t)])

  def acceleration(self, t):
    return np.array([-0.5 * math.sin(1.0 * t),
                     -0.507 * math.sin(1.3 * t + 0.4),
                     -0.049 * math.sin(0.7 * t)])

  def thrust_and_rotation(self, t):
    """The thrust and attitude that give this acceleration under the force."""
    force = self.mass_kg * (self.acceleration(t) - GRAVITY
                            - self.external_accel(t))
    thrust = float(np.linalg.norm(force))
    z = force / thrust
    yaw = 0.3 * math.sin(0.5 * t)
    y = np.cross(z, (math.cos(yaw), math.sin(yaw), 0.0))
    y /= np.linalg.norm(y)
    return thrust, np.stack([np.cross(y, z), y, z], axis=1)

  def body_rates(self, t, h=1e-5):
    _, before = self.thrust_and_rotation(t - h)
    _, after = self.thrust_and_rotation(t + h)
    delta = before.T @ after  # exp([w] 2h)
    return np.array([delta[2, 1] - delta[1, 2], delta[0, 2] - delta[2, 0],
                     delta[1, 0] - delta[0, 1]]) / (4 * h)

  def specific_force(self, t):
    _, rotation = self.thrust_and_rotation(t)
    return rotation.T @ (self.acceleration(t) - GRAVITY)


def _fly(estimator, flight, sheet, duration_s, gyro_bias=np.zeros(3),
         accel_bias=np.zeros(3), seed=0):
  """Feeds the estimator; returns truths, raw poses and estimates per step."""
  rng = np.random.default_rng(seed)
  # A pose taken at a control step arrives `pose_latency_s` later and is read
  # at the first control step after that.
  lag_s = math.ceil(sheet.pose_latency_s / DT_S - 1e-9) * DT_S
  pos_bias = np.zeros(3)
  bias_decay = math.exp(-DT_S / sheet.position_bias_time_constant_s)
  rows = []
  for k in range(int(round(duration_s / DT_S))):
    t = k * DT_S
    seen = max(t - lag_s, 0.0)
    thrust, _ = flight.thrust_and_rotation(t)
    _, seen_rotation = flight.thrust_and_rotation(seen)
    pos_bias = bias_decay * pos_bias + math.sqrt(1 - bias_decay ** 2) * (
        sheet.position_bias_m * rng.normal(size=3))
    tilt = rng.normal(size=3) * math.radians(sheet.attitude_noise_deg)
    noisy_rotation = seen_rotation @ _rotation_vector_matrix(tilt)
    observation = {
        'mission_time': np.array([t]),
        _OBS + 'position': flight.position(seen) + pos_bias
                           + sheet.position_noise_m * rng.normal(size=3),
        _OBS + 'linear_velocity': flight.velocity(seen)
                                  + sheet.velocity_noise_m_s
                                  * rng.normal(size=3),
        _OBS + 'orientation': _matrix_to_quaternion(noisy_rotation),
        _OBS + 'gyro': flight.body_rates(t) + gyro_bias
                       + sheet.gyro_noise_density_rad_s_rthz / math.sqrt(DT_S)
                       * rng.normal(size=3),
        _OBS + 'accelerometer': flight.specific_force(t) + accel_bias
                                + sheet.accel_noise_density_m_s2_rthz
                                / math.sqrt(DT_S) * rng.normal(size=3),
    }
    state = estimator.step(observation, np.full(4, thrust / 4))
    rows.append(dict(t=t, true_position=flight.position(t),
                     true_velocity=flight.velocity(t),
                     raw_position=observation[_OBS + 'position'],
                     raw_quaternion=observation[_OBS + 'orientation'],
                     true_rotation=flight.thrust_and_rotation(t)[1],
                     true_force=flight.external_accel(t) * flight.mass_kg,
                     state=state, observation=observation))
  return rows


def _rotation_vector_matrix(v):
  angle = np.linalg.norm(v)
  if angle < 1e-12:
    return np.eye(3)
  k = v / angle
  skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
  return np.eye(3) + math.sin(angle) * skew + (1 - math.cos(angle)) * (
      skew @ skew)


def _angle_between(rotation, quaternion):
  w, x, y, z = quaternion
  estimate = np.array([
      [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
  cosine = (np.trace(rotation.T @ estimate) - 1) / 2
  return math.acos(min(1.0, max(-1.0, cosine)))


def _rms(values):
  return float(np.sqrt(np.mean(np.square(values))))


class TestExactPoseSource:

  def test_ideal_pose_passes_through(self, calibration):
    sheet = _sheet(conditions.IDEAL)
    estimator = estimation.StateEstimator(calibration, sheet, DT_S)
    assert estimator.exact_pose and estimator.lag_steps == 0
    for row in _fly(estimator, Flight(calibration.mass_kg), sheet, 2.0):
      obs, state = row['observation'], row['state']
      np.testing.assert_array_equal(state.position, obs[_OBS + 'position'])
      np.testing.assert_array_equal(state.velocity,
                                    obs[_OBS + 'linear_velocity'])
      np.testing.assert_allclose(state.quaternion, obs[_OBS + 'orientation'],
                                 rtol=0, atol=1e-15)
      np.testing.assert_array_equal(state.body_rates, obs[_OBS + 'gyro'])

  def test_bad_timestep(self, calibration):
    with pytest.raises(ValueError, match='control_timestep_s'):
      estimation.StateEstimator(calibration, conditions.IDEAL.data_sheet(),
                                0.0)


class TestNoisyDelayedPose:

  @pytest.mark.parametrize('preset, latency_s', [
      (conditions.REALISTIC, 0.02), (conditions.HARSH, 0.04),
      (conditions.HARSH, 0.03)])
  def test_filter_beats_the_raw_pose(self, calibration, preset, latency_s):
    # White noise and latency: what a filter can remove. (The pose source's
    # slow bias it cannot tell from motion; see the next test.)
    sheet = _sheet(preset, pose_latency_s=latency_s, position_bias_m=0.0)
    estimator = estimation.StateEstimator(calibration, sheet, DT_S)
    assert estimator.lag_steps == math.ceil(latency_s / DT_S - 1e-9)
    rows = _fly(estimator, Flight(calibration.mass_kg), sheet, 20.0)[250:]
    true = np.array([r['true_position'] for r in rows])
    raw = np.array([r['raw_position'] for r in rows])
    estimate = np.array([r['state'].position for r in rows])
    # The raw pose is late and noisy: compared with where the vehicle is
    # now, its error is the noise and the motion since.
    raw_error = _rms(raw - true)
    filter_error = _rms(estimate - true)
    assert raw_error > sheet.position_noise_m
    assert filter_error < 0.3 * sheet.position_noise_m
    # Attitude: well below the raw attitude noise and the raw pose's lag.
    raw_angle = _rms([_angle_between(r['true_rotation'], r['raw_quaternion'])
                      for r in rows])
    filter_angle = _rms([_angle_between(r['true_rotation'],
                                        r['state'].quaternion) for r in rows])
    assert raw_angle > math.radians(sheet.attitude_noise_deg)
    assert filter_angle < 0.2 * math.radians(sheet.attitude_noise_deg)
    # Velocity: the filter knows how it moves now.
    velocity_error = _rms(np.array([r['state'].velocity - r['true_velocity']
                                    for r in rows]))
    assert velocity_error < 0.4 * sheet.velocity_noise_m_s
    # And says how sure it is: the stated deviation is of the right size.
    stated = np.mean([r['state'].position_std_m for r in rows])
    assert 0.5 * filter_error < stated < 2 * filter_error

  def test_the_pose_sources_bias_remains(self, calibration):
    sheet = _sheet(conditions.HARSH)
    estimator = estimation.StateEstimator(calibration, sheet, DT_S)
    rows = _fly(estimator, Flight(calibration.mass_kg), sheet, 20.0)[250:]
    true = np.array([r['true_position'] for r in rows])
    raw = np.array([r['raw_position'] for r in rows])
    estimate = np.array([r['state'].position for r in rows])
    assert _rms(estimate - true) < 0.8 * _rms(raw - true)
    assert _rms(estimate - true) < 1.5 * sheet.position_bias_m

  def test_biases_converge(self, calibration):
    sheet = _sheet(conditions.HARSH)
    gyro_bias = np.array([0.01, -0.02, 0.015])
    accel_bias = np.array([0.1, -0.15, 0.2])
    estimator = estimation.StateEstimator(calibration, sheet, DT_S)
    rows = _fly(estimator, Flight(calibration.mass_kg), sheet, 30.0,
                gyro_bias=gyro_bias, accel_bias=accel_bias)
    final = rows[-1]['state']
    np.testing.assert_allclose(final.gyro_bias_rad_s, gyro_bias, atol=1.5e-3)
    np.testing.assert_allclose(final.accel_bias_m_s2, accel_bias, atol=0.03)
    np.testing.assert_allclose(final.body_rates,
                               rows[-1]['observation'][_OBS + 'gyro']
                               - final.gyro_bias_rad_s)

  def test_external_force_converges_within_seconds(self, calibration):
    sheet = _sheet(conditions.HARSH)
    force_n = (1.5, -0.5, 0.0)
    flight = Flight(calibration.mass_kg, force_n=force_n, force_on_s=10.0)
    estimator = estimation.StateEstimator(calibration, sheet, DT_S)
    rows = _fly(estimator, flight, sheet, 16.0,
                accel_bias=np.array([0.05, -0.05, 0.1]))
    before = np.array([r['state'].external_force_n for r in rows
                       if 8.0 <= r['t'] < 10.0])
    after = np.array([r['state'].external_force_n for r in rows
                      if r['t'] >= 12.0])
    assert np.abs(before).max() < 0.3
    np.testing.assert_allclose(after.mean(axis=0), force_n, atol=0.1)
    assert np.abs(after - force_n).max() < 0.35
    # Half the step is seen within half a second.
    half = next(r['t'] for r in rows
                if r['t'] >= 10.0 and r['state'].external_force_n[0] > 0.75)
    assert half - 10.0 < 0.5


class TestTheAgentsEstimator:

  @pytest.mark.parametrize('preset, exact, lag_steps', [
      ('ideal', True, 0), ('realistic', False, 1), ('harsh', False, 2)])
  def test_built_from_the_tasks_data_sheet(self, preset, exact, lag_steps):
    env = morph_tasks.load('paper_box', seed=0, conditions=preset)
    agent = ScriptedAgent.for_env(env)
    assert agent.estimator.exact_pose == exact
    assert agent.estimator.lag_steps == lag_steps
    timestep = env.reset()
    agent.step(timestep)
    # Control and perception get the estimator's belief of the standing
    # vehicle.
    np.testing.assert_allclose(agent.state.position,
                               timestep.observation[_OBS + 'position'],
                               atol=0.0 if exact else 0.2)

  def test_a_late_pose_in_the_environment(self):
    # The world's own sensors: an exact pose 40 ms late, an exact IMU. The
    # vehicle climbs on a push of 24 N, so the late pose trails it.
    env = morph_tasks.load('paper_box', seed=0, conditions=dict(
        base='ideal', pose_latency_s=0.04))
    for obs in env.task.vehicle.observables.vision:
      obs.enabled = False
    estimator = estimation.StateEstimator(
        env.task.calibration, env.task.sensor_data_sheet, DT_S)
    assert not estimator.exact_pose and estimator.lag_steps == 2
    timestep = env.reset()
    hub = env.physics.bind(env.task.vehicle.body)
    push_n = np.full(4, 6.0)
    forces, raw_errors, errors = np.zeros(4), [], []
    for _ in range(60):
      state = estimator.step(timestep.observation, forces)
      raw_errors.append(timestep.observation[_OBS + 'position'] - hub.xpos)
      errors.append(state.position - hub.xpos)
      forces = push_n
      timestep = env.step(np.append(forces, 0.0))
    raw_error = np.abs(raw_errors[30:]).max()
    assert raw_error > 0.02
    assert np.abs(errors[30:]).max() < 0.1 * raw_error


class TestFloorHeightBias:
  """The pose source's vertical bias against the down camera's floor fits."""

  def test_follows_a_wandering_bias(self):
    sheet = conditions.HARSH.data_sheet()
    random = np.random.RandomState(3)
    period_s = 1.0 / sheet.down_camera_hz
    bias = sensor_models.GaussMarkovBias(
        random, 1, sheet.position_bias_m, sheet.position_bias_time_constant_s,
        period_s)
    belief = estimation.FloorHeightBias(sheet)
    assert belief.active
    truths, errors = [], []
    for k in range(150):  # A minute of frames.
      true_bias = float(bias.steps(1)[0, 0])
      true_height = 0.8 + 0.1 * math.sin(0.3 * k)
      floor_height = true_height + 0.005 * random.standard_normal()
      estimate = belief.observe(k * period_s, true_height + true_bias,
                                floor_height)
      truths.append(true_bias)
      errors.append(estimate - true_bias)
    errors = np.array(errors[5:])
    assert _rms(np.array(truths[5:])) > 0.02  # There was a bias to see.
    assert _rms(errors) < 0.006

  def test_nothing_to_estimate_without_a_bias(self):
    belief = estimation.FloorHeightBias(conditions.IDEAL.data_sheet())
    assert not belief.active
    assert belief.observe(1.0, 0.9, 0.8) == 0.0

  def test_bad_measurement_sigma(self):
    with pytest.raises(ValueError, match='measurement_sigma_m=0.0'):
      estimation.FloorHeightBias(conditions.HARSH.data_sheet(), 0.0)

  def test_the_agent_flies_heights_above_the_floor(self):
    # Under harsh the pose source's height is off by its bias; the agent's
    # height, corrected by its down camera, is near the truth while it
    # approaches the pickup and looks for the payload.
    env = morph_tasks.load('paper_box', seed=1, conditions='harsh')
    agent = ScriptedAgent.for_env(env)
    hub = env.physics.bind(env.task.vehicle.body)
    timestep = env.reset()
    raw_errors, errors = [], []
    while float(timestep.observation['mission_time'][0]) < 12.0:
      action = agent.step(timestep)
      if float(timestep.observation['mission_time'][0]) > 8.0:
        raw_errors.append(agent.estimator.state.position[2] - hub.xpos[2])
        errors.append(agent.state.position[2] - hub.xpos[2])
      timestep = env.step(action)
    assert abs(np.mean(raw_errors)) > 0.03
    assert abs(np.mean(errors)) < 0.3 * abs(np.mean(raw_errors))

