"""Tests of the flight controller: the mixer and saturation on numbers, then
closed-loop flights in the real environment.

The closed-loop tests may place the vehicle in the simulator; the controller
itself sees only the observations of the time steps and the calibration.
"""

import dataclasses

import mujoco
import numpy as np
import pytest
from dm_control import mjcf

import morph_tasks
from agents import control

GRAVITY_M_S2 = control.GRAVITY_M_S2
HOVER_HEIGHT_M = 1.0
_OBS = 'quadcopter/'


# -- Pure tests: mixer, saturation, the controller on numbers ----------------


@pytest.fixture(scope='module')
def env():
  env = morph_tasks.load('paper_box', seed=0)
  # Flight needs no images; rendering them would dominate the run time.
  for obs in env.task.vehicle.observables.vision:
    obs.enabled = False
  return env


@pytest.fixture(scope='module')
def calibration(env):
  return env.task.calibration


class TestMixer:

  def test_shape_and_rows(self, calibration):
    mixer = control.mixer_matrix(calibration)
    assert mixer.shape == (4, 4)
    np.testing.assert_allclose(mixer[0], 1.0)
    np.testing.assert_allclose(mixer.sum(axis=1)[1:], 0.0, atol=1e-12)

  def test_inverse(self, calibration):
    mixer = control.mixer_matrix(calibration)
    allocation = np.linalg.inv(mixer)
    np.testing.assert_allclose(mixer @ allocation, np.eye(4), atol=1e-12)
    wrench = np.array([20.0, 0.3, -0.2, 0.05])
    np.testing.assert_allclose(mixer @ (allocation @ wrench), wrench,
                               atol=1e-12)

  def test_hover_thrust_splits_equally(self, calibration):
    allocation = np.linalg.inv(control.mixer_matrix(calibration))
    weight_n = calibration.mass_kg * GRAVITY_M_S2
    np.testing.assert_allclose(allocation @ [weight_n, 0, 0, 0],
                               np.full(4, weight_n / 4))

  # Rotors: front-left, back-left, back-right, front-right.
  @pytest.mark.parametrize('axis, expected_signs', [
      (1, (1, 1, -1, -1)),  # Roll right-side down: the left rotors push.
      (2, (-1, 1, 1, -1)),  # Pitch nose down: the back rotors push.
      # Yaw counter-clockwise: the clockwise rotors (spin -1) push more.
      (3, (-1, 1, -1, 1)),
  ])
  def test_pure_torque_sign_pattern(self, calibration, axis, expected_signs):
    allocation = np.linalg.inv(control.mixer_matrix(calibration))
    wrench = np.zeros(4)
    wrench[axis] = 0.1
    forces = allocation @ wrench
    np.testing.assert_array_equal(np.sign(forces), expected_signs)
    np.testing.assert_allclose(forces.sum(), 0.0, atol=1e-12)
    mixed = control.mixer_matrix(calibration) @ forces
    np.testing.assert_allclose(mixed, wrench, atol=1e-12)

  def test_matches_the_vehicle_model(self, env, calibration):
    """One newton on each rotor gives the wrench the mixer predicts."""
    env.reset()
    physics = env.physics  # A reset may recompile: bind after it.
    vehicle = env.task.vehicle
    vehicle.set_pose(physics, position=(0.0, 0.0, 2.0),
                     quaternion=(1.0, 0.0, 0.0, 0.0))
    root_joint = mjcf.get_frame_freejoint(vehicle.mjcf_model)
    dof = int(physics.bind(root_joint).dofadr)
    mixer = control.mixer_matrix(calibration)
    actuators = physics.bind(vehicle.thrust_actuators)
    for i in range(4):
      ctrl = np.zeros(4)
      ctrl[i] = 1.0
      actuators.ctrl = ctrl
      mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
      # Free joint: world-frame force, then torque in the body frame (which
      # is the world frame here) about the body origin.
      generalized = physics.data.qfrc_actuator[dof:dof + 6]
      np.testing.assert_allclose(generalized[2], mixer[0, i], atol=1e-9)
      np.testing.assert_allclose(generalized[3:], mixer[1:, i], atol=1e-9)


class TestSaturation:

  def _allocation(self, calibration):
    return np.linalg.inv(control.mixer_matrix(calibration)).tolist()

  def test_feasible_wrench_is_untouched(self, calibration):
    allocation = self._allocation(calibration)
    forces, flags = control.saturate_rotors(allocation, 18.0, (0.2, -0.1, 0.02),
                                            15.0)
    expected = np.array(allocation) @ [18.0, 0.2, -0.1, 0.02]
    np.testing.assert_allclose(forces, expected)
    assert flags == (False, False, False)

  def test_large_roll_keeps_its_direction_and_limits(self, calibration):
    allocation = self._allocation(calibration)
    forces, (attitude, _, _) = control.saturate_rotors(
        allocation, 18.0, (20.0, 0.0, 0.0), 15.0)
    forces = np.array(forces)
    assert attitude
    assert np.all(forces >= 0.0) and np.all(forces <= 15.0)
    roll, pitch = (control.mixer_matrix(calibration) @ forces)[1:3]
    assert roll > 1.0 and abs(pitch) < 1e-9

  def test_thrust_moves_within_its_window_for_attitude(self, calibration):
    allocation = self._allocation(calibration)
    # Hover thrust with a roll torque that needs more than +-T/4 per rotor.
    forces, (attitude, thrust, _) = control.saturate_rotors(
        allocation, 18.0, (2.5, 0.0, 0.0), 15.0, (18.0 * 0.75, 18.0 * 1.25))
    total = sum(forces)
    assert thrust and not attitude
    assert 18.0 < total <= 18.0 * 1.25 + 1e-9
    np.testing.assert_allclose(
        (control.mixer_matrix(calibration) @ forces)[1], 2.5)

  def test_yaw_gives_way_first(self, calibration):
    allocation = self._allocation(calibration)
    forces, (attitude, thrust, yaw) = control.saturate_rotors(
        allocation, 18.0, (1.0, 0.0, 5.0), 15.0)
    wrench = control.mixer_matrix(calibration) @ forces
    assert yaw and not attitude and not thrust
    np.testing.assert_allclose(wrench[:2], (18.0, 1.0))
    assert 0.0 < wrench[3] < 5.0
    assert min(forces) >= 0.0 and max(forces) <= 15.0

  def test_rounding_at_a_rotor_limit_without_yaw(self, calibration):
    # Met in flight: the thrust window's low end puts a rotor at zero up to
    # rounding (a base of about -1e-16) while no yaw is asked for.
    allocation = self._allocation(calibration)
    forces, (_, _, yaw) = control.saturate_rotors(
        allocation, 28.299900000000004,
        (-3.0917092867735922, 0.7897673063260926, 0.0), 15.0,
        (21.224925000000002, 35.374875))
    assert not yaw
    assert min(forces) >= 0.0 and max(forces) <= 15.0

  def test_thrust_beyond_the_rotors_is_capped(self, calibration):
    allocation = self._allocation(calibration)
    forces, (_, thrust, _) = control.saturate_rotors(
        allocation, 100.0, (0.0, 0.0, 0.0), 15.0)
    assert thrust
    np.testing.assert_allclose(forces, 15.0)


def _hover_state(height_m=HOVER_HEIGHT_M):
  return dict(position=np.array([0.0, 0.0, height_m]), velocity=np.zeros(3),
              quaternion=np.array([1.0, 0.0, 0.0, 0.0]),
              body_rates=np.zeros(3))


class TestControllerOnNumbers:

  def test_reference_defaults(self):
    reference = control.Reference(position=(1, 2, 3))
    np.testing.assert_array_equal(reference.position, (1.0, 2.0, 3.0))
    np.testing.assert_array_equal(reference.velocity, np.zeros(3))
    np.testing.assert_array_equal(reference.acceleration, np.zeros(3))
    assert reference.yaw_rad == 0.0

  def test_gains_are_frozen(self):
    with pytest.raises(dataclasses.FrozenInstanceError):
      control.FlightGains().kp_z = 1.0

  @pytest.mark.parametrize('yaw', [0.0, 0.7, -2.9])
  def test_euler_angles(self, yaw):
    roll, pitch = 0.2, -0.3
    # q = q_z(yaw) q_y(pitch) q_x(roll).
    quat = np.zeros(4)
    rot = np.zeros(9)
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    matrix = (np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
              @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
              @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]]))
    rot[:] = matrix.ravel()
    mujoco.mju_mat2Quat(quat, rot)
    np.testing.assert_allclose(control.quaternion_to_euler(quat),
                               (roll, pitch, yaw), atol=1e-12)

  def test_hover_at_the_reference(self, calibration):
    controller = control.FlightController(calibration)
    state = _hover_state()
    thrusts = controller(**state, reference=control.Reference(
        state['position']), dt_s=0.02)
    np.testing.assert_allclose(
        thrusts, np.full(4, calibration.mass_kg * GRAVITY_M_S2 / 4))
    thrusts = controller(**state, reference=control.Reference(
        state['position']), dt_s=0.02, extra_mass_kg=0.4)
    np.testing.assert_allclose(
        thrusts, np.full(4, (calibration.mass_kg + 0.4) * GRAVITY_M_S2 / 4))

  def test_directions(self, calibration):
    controller = control.FlightController(calibration)
    state = _hover_state()
    ahead = controller(**state, dt_s=0.02, reference=control.Reference(
        (0.5, 0.0, HOVER_HEIGHT_M)))
    # To go +x the nose dips: the back rotors push harder.
    assert ahead[1] > ahead[0] and ahead[2] > ahead[3]
    controller.reset()
    left = controller(**state, dt_s=0.02, reference=control.Reference(
        (0.0, 0.5, HOVER_HEIGHT_M)))
    # To go +y the vehicle rolls left: the right rotors push harder.
    assert left[2] > left[1] and left[3] > left[0]
    controller.reset()
    up = controller(**state, dt_s=0.02, reference=control.Reference(
        (0.0, 0.0, HOVER_HEIGHT_M + 0.2)))
    assert np.all(up > calibration.mass_kg * GRAVITY_M_S2 / 4)
    controller.reset()
    turn = controller(**state, dt_s=0.02, reference=control.Reference(
        (0.0, 0.0, HOVER_HEIGHT_M), yaw_rad=0.5))
    # Counter-clockwise yaw: the clockwise-spinning rotors push harder.
    assert turn[1] > turn[0] and turn[3] > turn[2]

  def test_outputs_stay_in_range(self, calibration):
    controller = control.FlightController(calibration)
    rng = np.random.default_rng(0)
    for _ in range(200):
      quat = rng.normal(size=4)
      thrusts = controller(
          rng.normal(size=3) * 3, rng.normal(size=3) * 3,
          quat / np.linalg.norm(quat), rng.normal(size=3) * 5,
          control.Reference(rng.normal(size=3) * 3, rng.normal(size=3),
                            rng.normal(size=3) * 5, rng.normal()),
          0.02, extra_mass_kg=rng.uniform(-0.5, 1.0))
      assert thrusts.shape == (4,)
      assert np.all(np.isfinite(thrusts))
      assert np.all(thrusts >= 0.0)
      assert np.all(thrusts <= calibration.max_thrust_n)

  def test_integrators_are_clamped(self, calibration):
    # Open loop (the state never changes), so attitude integrators would
    # wind up and saturate the rotors: leave them out here.
    gains = control.FlightGains(ki_roll=0.0, ki_pitch=0.0, ki_yaw=0.0)
    controller = control.FlightController(calibration, gains)
    state = _hover_state()
    # A steady small error for a long time: far more than the clamp.
    reference = control.Reference((0.01, 0.0, HOVER_HEIGHT_M + 0.01))
    for _ in range(5000):
      controller(**state, reference=reference, dt_s=0.02)
    assert not controller.saturated
    z, x, y = controller.integrators[:3]
    assert gains.ki_z * z == pytest.approx(gains.max_integrator_z_m_s2)
    assert gains.ki_xy * x == pytest.approx(gains.max_integrator_xy_m_s2)
    assert y == 0.0

  def test_integrators_see_bounded_errors(self, calibration):
    gains = control.FlightGains()
    controller = control.FlightController(calibration, gains)
    state = _hover_state()
    controller(**state, dt_s=0.02, reference=control.Reference(
        (0.0, 0.0, HOVER_HEIGHT_M + 0.2)))
    assert controller.integrators[0] == pytest.approx(
        gains.max_integrated_error_z_m * 0.02)

  def test_no_integration_while_saturated(self, calibration):
    controller = control.FlightController(calibration)
    state = _hover_state()
    above = control.Reference((0.0, 0.0, HOVER_HEIGHT_M + 0.01))
    # Told it carries 6 kg, the vehicle asks more than the rotors give.
    for _ in range(50):
      thrusts = controller(**state, reference=above, dt_s=0.02,
                           extra_mass_kg=6.0)
    np.testing.assert_allclose(thrusts, calibration.max_thrust_n)
    assert controller.saturated
    assert controller.integrators[:3] == (0.0, 0.0, 0.0)
    # Far to the side, the lateral command is at its tilt limit: the
    # lateral integrators hold while the altitude one still works.
    controller.reset()
    aside = control.Reference((3.0, 0.0, HOVER_HEIGHT_M + 0.01))
    # Already leaning toward it (pitch 0.36 rad), so the rotors have room.
    state['quaternion'] = np.array([np.cos(0.18), 0.0, np.sin(0.18), 0.0])
    for _ in range(50):
      controller(**state, reference=aside, dt_s=0.02)
    assert not controller.saturated
    assert controller.integrators[1:3] == (0.0, 0.0)
    assert controller.integrators[0] > 0.0

  def test_integrate_false_holds(self, calibration):
    controller = control.FlightController(calibration)
    state = _hover_state()
    reference = control.Reference((0.0, 0.0, HOVER_HEIGHT_M + 0.01))
    controller(**state, reference=reference, dt_s=0.02)
    held = controller.integrators
    for _ in range(10):
      controller(**state, reference=reference, dt_s=0.02, integrate=False)
    assert controller.integrators == held
    controller.reset()
    assert controller.integrators == (0.0,) * 6


# -- Closed loop in the environment ---------------------------------------


def _minimum_jerk(start, end, t0_s, duration_s):
  start, end = np.asarray(start, float), np.asarray(end, float)

  def reference(t_s):
    s = float(np.clip((t_s - t0_s) / duration_s, 0.0, 1.0))
    delta = end - start
    position = start + delta * (10 * s**3 - 15 * s**4 + 6 * s**5)
    velocity = delta * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s
    acceleration = delta * (60 * s - 180 * s**2 + 120 * s**3) / duration_s**2
    return control.Reference(position, velocity, acceleration)

  return reference


def _hold(position, yaw_rad=0.0):
  reference = control.Reference(position, yaw_rad=yaw_rad)
  return lambda t_s: reference


def _fly(env, reference_fn, duration_s, start_m=(0.0, 0.0, HOVER_HEIGHT_M),
         extra_mass_fn=lambda t_s: 0.0, morph_fn=lambda t_s: 0.0):
  """Flies the controller; returns times, observed positions, references.

  `start_m` None takes off from the reset pose, standing on the members.
  """
  timestep = env.reset()
  calibration = env.task.calibration
  if start_m is not None:
    env.task.vehicle.set_pose(env.physics, position=start_m,
                              quaternion=(1.0, 0.0, 0.0, 0.0))
    # One step at hover thrust refreshes the observations.
    hover_n = calibration.mass_kg * GRAVITY_M_S2 / 4
    timestep = env.step(np.append(np.full(4, hover_n), 0.0))
  controller = control.FlightController(calibration)
  dt_s = env.control_timestep()
  times, positions, references, yaws = [], [], [], []
  for k in range(int(round(duration_s / dt_s))):
    t_s = k * dt_s
    obs = timestep.observation
    thrusts = controller(
        obs[_OBS + 'position'], obs[_OBS + 'linear_velocity'],
        obs[_OBS + 'orientation'], obs[_OBS + 'gyro'], reference_fn(t_s),
        dt_s, extra_mass_kg=extra_mass_fn(t_s))
    timestep = env.step(np.append(thrusts, morph_fn(t_s)))
    assert not env.task.progress.crashed, env.task.progress.failure_reason
    times.append(t_s + dt_s)
    positions.append(np.array(timestep.observation[_OBS + 'position']))
    references.append(reference_fn(t_s + dt_s).position)
    yaws.append(control.quaternion_to_euler(
        timestep.observation[_OBS + 'orientation'])[2])
  return dict(t=np.array(times), position=np.array(positions),
              reference=np.array(references), yaw=np.array(yaws))


def _errors(flight, after_s=0.0):
  keep = flight['t'] >= after_s
  return np.linalg.norm(flight['position'][keep] - flight['reference'][keep],
                        axis=1)


class TestClosedLoop:

  def test_hover_holds(self, env):
    flight = _fly(env, _hold((0.0, 0.0, HOVER_HEIGHT_M)), 3.0)
    assert _errors(flight).max() < 0.01
    # The com the task logs is ground truth; it hangs below the hub but
    # must stay put too.
    com = env.task.log.array('com')[-100:]
    assert np.ptp(com, axis=0).max() < 0.01

  def test_minimum_jerk_move_in_x(self, env):
    end = (3.0, 0.0, HOVER_HEIGHT_M)
    flight = _fly(env, _minimum_jerk((0.0, 0.0, HOVER_HEIGHT_M), end, 0.5, 3.5),
                  5.0)
    assert _errors(flight).max() < 0.02
    assert flight['position'][:, 0].max() - end[0] < 0.01
    assert np.abs(flight['position'][-1] - end).max() < 0.01

  def test_minimum_jerk_move_in_y(self, env):
    end = (0.0, 1.5, HOVER_HEIGHT_M)
    flight = _fly(env, _minimum_jerk((0.0, -1.5, HOVER_HEIGHT_M), end, 0.5,
                                     3.0), 4.5,
                  start_m=(0.0, -1.5, HOVER_HEIGHT_M))
    assert _errors(flight).max() < 0.02

  def test_smooth_climb(self, env):
    flight = _fly(env, _minimum_jerk((0.0, 0.0, 1.0), (0.0, 0.0, 2.0), 0.5,
                                     2.0), 4.0)
    assert _errors(flight).max() < 0.02
    assert flight['position'][:, 2].max() - 2.0 < 0.02

  def test_take_off_from_the_members(self, env):
    # Where the reset leaves the hub, standing on the open members.
    standing = env.reset().observation[_OBS + 'position'].copy()
    goal = np.array([0.0, 0.0, 1.5])
    flight = _fly(env, _minimum_jerk(standing, goal, 0.5, 2.5), 5.0,
                  start_m=None)
    assert _errors(flight).max() < 0.02
    assert flight['position'][:, 2].max() - goal[2] < 0.02
    assert np.abs(flight['position'][-1] - goal).max() < 0.01

  def test_raw_step_in_x(self, env):
    flight = _fly(env, _hold((1.0, 0.0, HOVER_HEIGHT_M)), 4.0)
    x, z = flight['position'][:, 0], flight['position'][:, 2]
    assert x.max() - 1.0 < 0.05
    assert np.abs(z - HOVER_HEIGHT_M).max() < 0.03
    assert _errors(flight, after_s=3.0).max() < 0.02

  def test_raw_step_in_z(self, env):
    goal = HOVER_HEIGHT_M + 0.5
    flight = _fly(env, _hold((0.0, 0.0, goal)), 3.0)
    assert flight['position'][:, 2].max() - goal < 0.03
    assert _errors(flight, after_s=2.0).max() < 0.01

  def test_raw_step_down(self, env):
    flight = _fly(env, _hold((0.0, 0.0, HOVER_HEIGHT_M)), 3.0,
                  start_m=(0.0, 0.0, HOVER_HEIGHT_M + 0.5))
    assert HOVER_HEIGHT_M - flight['position'][:, 2].min() < 0.03
    assert _errors(flight, after_s=2.0).max() < 0.01

  def test_raw_step_in_yaw_and_position(self, env):
    flight = _fly(env, _hold((1.0, -1.0, HOVER_HEIGHT_M), yaw_rad=2.0), 5.0)
    assert _errors(flight, after_s=4.0).max() < 0.02
    assert abs(flight['yaw'][-1] - 2.0) < 0.03

  @pytest.mark.parametrize('misreport_kg', [-0.4, 0.4])
  def test_integrator_absorbs_an_unknown_load(self, env, misreport_kg):
    # The controller is told the wrong load from t = 1 s on: -0.4 kg is a
    # 0.4 kg payload it does not know about.
    flight = _fly(env, _hold((0.0, 0.0, HOVER_HEIGHT_M)), 4.0,
                  extra_mass_fn=lambda t_s: misreport_kg if t_s >= 1.0 else 0.0)
    assert _errors(flight).max() < 0.05
    assert _errors(flight, after_s=3.0).max() < 0.01

  def test_hover_while_the_members_close_and_open(self, env):
    def morph(t_s):
      return 1.8 if 0.5 <= t_s < 2.5 else 0.0
    flight = _fly(env, _hold((0.0, 0.0, HOVER_HEIGHT_M)), 4.0, morph_fn=morph)
    assert _errors(flight).max() < 0.02



class TestTrackingMonitor:

  def test_running_rms_of_the_horizontal_error(self):
    monitor = control.TrackingMonitor(time_constant_s=2.0)
    assert monitor.rms_m == 0.0
    # Half a second in, the memory is far from full but the RMS is right.
    for _ in range(25):
      monitor.update((1.0, 0.0, 1.5), (0.97, 0.04, 1.2), 0.02)
    assert monitor.rms_m == pytest.approx(0.05)
    # And it forgets: ten time constants of a steady hold.
    for _ in range(1000):
      monitor.update((1.0, 0.0), (1.0, 0.01), 0.02)
    assert monitor.rms_m == pytest.approx(0.01, rel=1e-3)
    monitor.reset()
    assert monitor.rms_m == 0.0

  def test_bad_time_constant(self):
    with pytest.raises(ValueError, match='time_constant_s=0'):
      control.TrackingMonitor(time_constant_s=0)
