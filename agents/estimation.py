"""State estimation: an error-state Kalman filter on the IMU and the pose source.

The vehicle knows its motion from two sources: the IMU (gyro and
accelerometer, read every control step, fresh but biased) and the pose
source (motion capture or visual-inertial odometry: position, velocity and
attitude, noisy and `pose_latency_s` old when they arrive). The filter
propagates the state with the IMU and corrects it with the pose, in the
error-state form of PX4's EKF2 and RotorPy's estimators:

- nominal state: position p and velocity v (world frame, at the IMU, the
  point the pose source reports), attitude q (body -> world, w x y z), the
  gyro's and the accelerometer's biases b_g and b_a (body frame), and the
  external acceleration d (world frame): what pushes the vehicle besides
  gravity and its rotors (wind, drag, a payload's weight, contact, model
  error), per kilogram of the data sheet's mass;
- error state, 18 numbers: dp, dv, dtheta (body frame), db_g, db_a, dd.

Latency: the filter itself runs where the pose is, n control steps behind:
a pose taken at a control step and `pose_latency_s` late is first read n =
ceil(latency / control step) steps later. Each step the filter propagates
one step with the IMU samples of that time, fuses the pose that has just
arrived, and then re-propagates a copy to now with the last n IMU samples
it keeps.

External force: the accelerometer reads the specific force (thrust plus
external force over the mass, plus its bias) and the agent knows the thrust
it commanded, through the rotors' first-order lag of its data sheet; their
difference measures d + R b_a, and d is a random walk in the filter.

Its noises come from the sensors' data sheet (`DataSheet`). An exact pose
source (all its noises and its latency zero, the ideal world) is passed
through as it comes; the filter then still estimates the biases and the
external force.

Units: metres, seconds, kilograms, newtons, radians.
"""

import collections
import dataclasses
import itertools
import math
import operator

import numpy as np

GRAVITY_M_S2 = 9.81
_OBS = 'quadcopter/'
_E3 = np.array([0.0, 0.0, 1.0])
# Slices of the error state.
_P, _V, _TH, _BG, _BA, _D = (slice(3 * i, 3 * i + 3) for i in range(6))
_N = 18
# How far back `past_state` reaches: the data sheet's longest camera latency.
MAX_HISTORY_S = 0.5


@dataclasses.dataclass(frozen=True)
class EstimatorTuning:
  """What the filter assumes beyond the data sheet, in one place."""
  # Floors under the data sheet's pose noises: a filter told that a sensor
  # is perfect trusts it without bound, and rounding then upsets it.
  min_position_noise_m: float = 1e-3
  min_velocity_noise_m_s: float = 3e-3
  min_attitude_noise_rad: float = 1e-3
  # Per-sample noise of the IMU beyond its noise density: a reading is one
  # instant of a control step, the IMU sits above the centre of mass and the
  # members swing, all of which the data sheet does not cover.
  accel_model_noise_m_s2: float = 0.3
  gyro_model_noise_rad_s: float = 3e-3
  # The turn-on biases are constant; a slow random walk (this fraction of
  # the data sheet's bias per sqrt(s)) keeps the filter listening. A bias
  # the data sheet says is zero is not estimated.
  bias_walk_fraction_per_rt_s: float = 0.05
  # The external acceleration: a random walk of this density, measured each
  # step to within `external_accel_noise_m_s2` (thrust noise, rotor-lag
  # error, the IMU's lever arm). Together they set how fast the estimate
  # follows a change: about sqrt(walk^2 / (noise^2 dt)) = 2.4 rad/s, a
  # gust's time scale. Faster, a payload swinging in the cage is fed back
  # as if it were wind: carried cylinders then rocked the vehicle by 3-9 cm
  # (ideal procedural worlds, walk 0.3), against 2-7 mm here.
  external_accel_walk_m_s2_rt_s: float = 0.1
  external_accel_noise_m_s2: float = 0.3
  initial_external_accel_m_s2: float = 3.0


@dataclasses.dataclass(frozen=True)
class VehicleState:
  """What the agent believes of its own motion now (world frame unless said).

  `covariance` is the 18 x 18 covariance of the error state
  (position, velocity, attitude in the body frame, gyro bias, accelerometer
  bias, external acceleration).
  """
  time_s: float
  position: np.ndarray
  velocity: np.ndarray
  quaternion: np.ndarray  # Body -> world, (w, x, y, z).
  body_rates: np.ndarray  # rad/s, the gyro less its estimated bias.
  gyro_bias_rad_s: np.ndarray
  accel_bias_m_s2: np.ndarray
  external_accel_m_s2: np.ndarray
  external_force_n: np.ndarray
  covariance: np.ndarray

  @property
  def position_std_m(self):
    return np.sqrt(self.covariance.diagonal()[_P])

  @property
  def velocity_std_m_s(self):
    return np.sqrt(self.covariance.diagonal()[_V])

  @property
  def attitude_std_rad(self):
    return np.sqrt(self.covariance.diagonal()[_TH])

  @property
  def external_accel_std_m_s2(self):
    return np.sqrt(self.covariance.diagonal()[_D])

  def with_position(self, position):
    """This state at another position, every other field the same object
    (dataclasses.replace's result without its walk over the fields)."""
    return VehicleState(
        self.time_s, position, self.velocity, self.quaternion, self.body_rates,
        self.gyro_bias_rad_s, self.accel_bias_m_s2, self.external_accel_m_s2,
        self.external_force_n, self.covariance)


@dataclasses.dataclass
class _Nominal:
  """The filter's nominal state, each field a list of Python floats: the
  filter's arithmetic on 3- and 4-vectors is done on floats, where numpy's
  per-call cost would be most of the work. Fields are replaced, never
  written into, so a shallow copy is a copy."""
  position: list
  velocity: list
  quaternion: list
  gyro_bias: list
  accel_bias: list
  external_accel: list

  def copy(self):
    return _Nominal(self.position, self.velocity, self.quaternion,
                    self.gyro_bias, self.accel_bias, self.external_accel)


class _ImuSample:
  """One control step's IMU readings, also as Python floats (`_predict`
  reads them as floats), and the rotors' modelled collective thrust then."""

  __slots__ = ('gyro', 'accel', 'gyro_list', 'accel_list', 'thrust_n')

  def __init__(self, gyro, accel, thrust_n):
    self.gyro, self.accel, self.thrust_n = gyro, accel, thrust_n
    self.gyro_list, self.accel_list = gyro.tolist(), accel.tolist()


class StateEstimator:
  """Fuses the IMU and the delayed pose source; see the module docstring.

      estimator = StateEstimator(calibration, data_sheet, 0.02)
      state = estimator.step(timestep.observation, last_rotor_forces_n)
  """

  def __init__(self, calibration, data_sheet, control_timestep_s,
               tuning=EstimatorTuning()):
    if not control_timestep_s > 0.0:
      raise ValueError(f'control_timestep_s={control_timestep_s!r} must be '
                       'a positive number of seconds')
    t = tuning
    ds = data_sheet
    dt = float(control_timestep_s)
    self._dt = dt
    self._mass_kg = float(calibration.mass_kg)
    latency_s = float(ds.pose_latency_s)
    self._lag_steps = int(math.ceil(latency_s / dt - 1e-9))
    self._exact_pose = not any((ds.position_noise_m, ds.position_bias_m,
                                ds.velocity_noise_m_s, ds.attitude_noise_deg,
                                latency_s))
    self._force_only = self._exact_pose and not (ds.gyro_bias_rad_s
                                                 or ds.accel_bias_m_s2)
    tau_s = float(ds.rotor_time_constant_s)
    # The rotors' force after one step of a held command: f' = u + (f - u) a.
    self._rotor_decay = math.exp(-dt / tau_s) if tau_s > 0.0 else 0.0

    # Pose measurement noise: white noise and, for the position, the pose
    # source's slowly wandering bias, which no filter can tell from motion.
    position_var = max(ds.position_noise_m ** 2 + ds.position_bias_m ** 2,
                       t.min_position_noise_m ** 2)
    velocity_var = max(ds.velocity_noise_m_s, t.min_velocity_noise_m_s) ** 2
    attitude_var = max(math.radians(ds.attitude_noise_deg),
                       t.min_attitude_noise_rad) ** 2
    self._measurement_var = np.concatenate([
        np.full(3, position_var), np.full(3, velocity_var),
        np.full(3, attitude_var), np.full(3, t.external_accel_noise_m_s2 ** 2)])

    # Process noise per step. A sample's white noise is the density over
    # sqrt(dt) (the reading stands for its whole control step).
    accel_sample = math.hypot(ds.accel_noise_density_m_s2_rthz / math.sqrt(dt),
                              t.accel_model_noise_m_s2)
    gyro_sample = math.hypot(ds.gyro_noise_density_rad_s_rthz / math.sqrt(dt),
                             t.gyro_model_noise_rad_s)
    gyro_bias, accel_bias = ds.gyro_bias_rad_s, ds.accel_bias_m_s2
    walk = t.bias_walk_fraction_per_rt_s
    self._process_var = np.concatenate([
        np.full(3, (0.5 * accel_sample * dt * dt) ** 2),
        np.full(3, (accel_sample * dt) ** 2),
        np.full(3, (gyro_sample * dt) ** 2),
        np.full(3, (walk * gyro_bias) ** 2 * dt),
        np.full(3, (walk * accel_bias) ** 2 * dt),
        np.full(3, t.external_accel_walk_m_s2_rt_s ** 2 * dt)])
    self._initial_var = np.concatenate([
        np.full(3, position_var), np.full(3, velocity_var),
        np.full(3, attitude_var), np.full(3, gyro_bias ** 2),
        np.full(3, accel_bias ** 2),
        np.full(3, t.initial_external_accel_m_s2 ** 2)])
    # The same as diagonal matrices: adding one is a single numpy call (the
    # zeros leave the other elements as they are).
    self._process_noise = np.diag(self._process_var)
    # The process noise of k steps, k up to the samples kept (the same
    # products as computed at each step).
    self._process_noise_of_steps = [
        k * self._process_noise for k in range(self._lag_steps + 2)]
    self._measurement_noise = np.diag(self._measurement_var)
    # The error-state transition and the measurement matrix; the blocks that
    # change with the state are filled in each step.
    self._phi = np.eye(_N)
    self._phi[_P, _V] = np.eye(3) * dt
    self._phi[_TH, _BG] = -np.eye(3) * dt
    self._h = np.zeros((12, _N))
    self._h[0:3, _P] = np.eye(3)
    self._h[3:6, _V] = np.eye(3)
    self._h[6:9, _TH] = np.eye(3)
    self._h[9:12, _D] = np.eye(3)
    # An exact pose's covariance: the floors, and the external acceleration's
    # block (a unit here) scaled by its variance each step.
    self._exact_covariance = np.diag(self._initial_var)
    self._exact_covariance[_D, _D] = np.eye(3)
    self._history_steps = int(math.ceil(MAX_HISTORY_S / dt))
    self.reset()

  @property
  def lag_steps(self):
    """Whole control steps the filter runs behind now (the pose's latency)."""
    return self._lag_steps

  @property
  def exact_pose(self):
    """True when the data sheet's pose source is exact and immediate."""
    return self._exact_pose

  def reset(self):
    self._nominal = None  # The filter's state, at the pose's time.
    self._covariance = None
    # IMU samples from the filter's time to now.
    self._samples = collections.deque(maxlen=self._lag_steps + 2)
    self._force_var = None  # Of the external acceleration, if force-only.
    self._thrust_n = 0.0
    self._history = collections.deque(maxlen=self._history_steps + 1)
    self._ahead = None  # The last look-ahead's first motion (`_predict`).
    self.state = None

  def past_state(self, age_s):
    """The state of `age_s` ago (to the nearest step; the oldest kept is
    `MAX_HISTORY_S` old), e.g. where a camera was when it took a frame."""
    if not 0.0 <= age_s <= MAX_HISTORY_S:
      raise ValueError(f'age_s={age_s!r} must be within [0, {MAX_HISTORY_S}] s')
    if not self._history:
      raise ValueError('past_state before the first step')
    steps = min(int(round(age_s / self._dt)), len(self._history) - 1)
    return self._history[-1 - steps]

  def step(self, observation, rotor_forces_n):
    """Fuses one control step's observations; returns the `VehicleState`.

    Args:
      observation: the time step's observation dict (the 'quadcopter/'
        pose, gyro and accelerometer readings, 'mission_time').
      rotor_forces_n: the four rotor forces commanded at the previous step,
        which have driven the rotors since (zeros at the first step).
    """
    time_s = float(observation['mission_time'][0])
    position = np.array(observation[_OBS + 'position'], float)
    velocity = np.array(observation[_OBS + 'linear_velocity'], float)
    quaternion = _normalized(np.array(observation[_OBS + 'orientation'],
                                      float))
    gyro = np.array(observation[_OBS + 'gyro'], float)
    accel = np.array(observation[_OBS + 'accelerometer'], float)
    # The same sum as np.sum's over four numbers, without its call.
    f0, f1, f2, f3 = np.asarray(rotor_forces_n, float).tolist()
    command_n = f0 + f1 + f2 + f3
    self._thrust_n = command_n + (self._thrust_n - command_n) * self._rotor_decay
    self._samples.append(_ImuSample(gyro, accel, self._thrust_n))

    if self._force_only:
      nominal, covariance = self._follow_exact_pose(
          position, velocity, quaternion, self._samples[-1])
    else:
      nominal, covariance = self._filter(position, velocity, quaternion)
    gyro_bias = np.array(nominal.gyro_bias)
    external_accel = np.array(nominal.external_accel)
    self.state = VehicleState(
        time_s=time_s, position=np.array(nominal.position),
        velocity=np.array(nominal.velocity),
        quaternion=np.array(nominal.quaternion), body_rates=gyro - gyro_bias,
        gyro_bias_rad_s=gyro_bias,
        accel_bias_m_s2=np.array(nominal.accel_bias),
        external_accel_m_s2=external_accel,
        external_force_n=self._mass_kg * external_accel,
        covariance=covariance)
    self._history.append(self.state)
    return self.state

  # -- The filter ------------------------------------------------------------

  def _filter(self, position, velocity, quaternion):
    """The full filter; returns the nominal state and covariance of now."""
    if self._nominal is None:
      # At rest on the floor: start from the pose, biases and force unknown.
      self._nominal = _Nominal(position.tolist(), velocity.tolist(),
                               quaternion.tolist(), [0.0] * 3, [0.0] * 3,
                               [0.0] * 3)
      self._covariance = np.diag(self._initial_var)
    elif len(self._samples) > self._lag_steps + 1:
      # Bring the filter to the time of the pose that has just arrived.
      first = self._samples.popleft()
      self._predict(self._nominal, first, self._samples[0], self._covariance)
    self._update(position, velocity, quaternion, self._samples[0])

    # And from there to now, the state alone: the covariance ahead of the
    # filter grows by the process noise of the steps in between.
    nominal = self._nominal.copy()
    ahead = None
    for before, after in itertools.pairwise(self._samples):
      motion = self._predict(nominal, before, after)
      ahead = ahead or motion
    # The next step's filter predicts this first step again, from the same
    # state and samples, before its covariance: kept for it.
    self._ahead = ahead
    if len(self._samples) > 1:
      covariance = (self._covariance
                    + self._process_noise_of_steps[len(self._samples) - 1])
    else:
      covariance = self._covariance.copy()
    if self._exact_pose:
      nominal.position, nominal.velocity = position.tolist(), velocity.tolist()
      nominal.quaternion = quaternion.tolist()
    return nominal, covariance

  def _follow_exact_pose(self, position, velocity, quaternion, sample):
    """An exact pose and an unbiased IMU: only the external force is unknown.

    Each axis is then a random walk seen directly, a scalar Kalman filter
    with the full filter's noises, at a fraction of its cost.
    """
    measured = _rotation(quaternion) @ (
        sample.accel - _E3 * (sample.thrust_n / self._mass_kg))
    if self._nominal is None:
      self._nominal = _Nominal(None, None, None, [0.0] * 3, [0.0] * 3,
                               np.zeros(3))
      self._force_var = self._initial_var[_D][0]
    self._force_var += self._process_var[_D][0]
    gain = self._force_var / (self._force_var + self._measurement_var[-1])
    self._force_var *= 1.0 - gain
    x = self._nominal
    x.position, x.velocity = position.tolist(), velocity.tolist()
    x.quaternion = quaternion.tolist()
    # Kept as an array between steps: its update is numpy's arithmetic.
    x.external_accel = x.external_accel + gain * (measured - x.external_accel)
    covariance = self._exact_covariance.copy()
    covariance[_D, _D] *= self._force_var
    return x.copy(), covariance

  def _predict(self, nominal, before, after, covariance=None):
    """One control step with the IMU samples at its ends.

    Replaces `nominal`'s fields and, if given, propagates `covariance` in
    place. Returns the step's motion, (its inputs, its results); a motion
    kept in `_ahead` whose inputs are these very objects (never written
    into) is taken as it is.
    """
    dt = self._dt
    inputs = (before, after, nominal.position, nominal.velocity,
              nominal.quaternion, nominal.gyro_bias, nominal.accel_bias)
    ahead = self._ahead
    if ahead is not None and all(map(operator.is_, ahead[0], inputs)):
      motion = ahead
      position, velocity, q1, m, (sx, sy, sz), step = ahead[1]
    else:
      bgx, bgy, bgz = nominal.gyro_bias
      bax, bay, baz = nominal.accel_bias
      (g0x, g0y, g0z), (g1x, g1y, g1z) = before.gyro_list, after.gyro_list
      (a0x, a0y, a0z), (a1x, a1y, a1z) = before.accel_list, after.accel_list
      rates = (0.5 * (g0x + g1x) - bgx, 0.5 * (g0y + g1y) - bgy,
               0.5 * (g0z + g1z) - bgz)
      sx, sy, sz = (0.5 * (a0x + a1x) - bax, 0.5 * (a0y + a1y) - bay,
                    0.5 * (a0z + a1z) - baz)
      q0 = nominal.quaternion
      step = _exp_floats(rates[0] * dt, rates[1] * dt, rates[2] * dt)
      q1 = _unit_floats(_multiply_floats(q0, step))
      r0, r1 = _rotation_floats(q0), _rotation_floats(q1)
      m = [0.5 * (u + w) for u, w in zip(r0, r1)]
      ax = m[0] * sx + m[1] * sy + m[2] * sz
      ay = m[3] * sx + m[4] * sy + m[5] * sz
      az = m[6] * sx + m[7] * sy + m[8] * sz - GRAVITY_M_S2
      px, py, pz = nominal.position
      vx, vy, vz = nominal.velocity
      half = 0.5 * dt * dt
      position = [px + vx * dt + half * ax, py + vy * dt + half * ay,
                  pz + vz * dt + half * az]
      velocity = [vx + ax * dt, vy + ay * dt, vz + az * dt]
      motion = (inputs, (position, velocity, q1, m, (sx, sy, sz), step))
    nominal.position, nominal.velocity = position, velocity
    nominal.quaternion = q1
    if covariance is None:
      return motion
    half = 0.5 * dt * dt
    mean_rotation = np.array(m).reshape(3, 3)
    rotated_skew = mean_rotation @ np.array(
        [[0.0, -sz, sy], [sz, 0.0, -sx], [-sy, sx, 0.0]])
    phi = self._phi  # The constant blocks are set once, in __init__.
    phi[_P, _TH] = -half * rotated_skew
    phi[_P, _BA] = -half * mean_rotation
    phi[_V, _TH] = -dt * rotated_skew
    phi[_V, _BA] = -dt * mean_rotation
    phi[_TH, _TH] = np.array(_rotation_floats(step)).reshape(3, 3).T
    covariance[:] = phi @ covariance @ phi.T
    covariance += self._process_noise
    return motion

  def _update(self, position, velocity, quaternion, sample):
    """Fuses the pose of the filter's time and the external acceleration
    that the IMU and the thrust imply."""
    x = self._nominal
    rotation = np.array(_rotation_floats(x.quaternion)).reshape(3, 3)
    # The accelerometer reads (thrust + external) / m + b_a in the body.
    ax, ay, az = sample.accel_list
    external = (rotation @ np.array(
        [ax, ay, az - sample.thrust_n / self._mass_kg])).tolist()
    predicted = (rotation @ np.array(x.accel_bias)).tolist()
    w, i, j, k = x.quaternion
    attitude = _quat_log(np.array(_multiply_floats([w, -i, -j, -k],
                                                   quaternion.tolist())))
    residual = np.array(
        [a - b for a, b in zip(position.tolist(), x.position)]
        + [a - b for a, b in zip(velocity.tolist(), x.velocity)]
        + attitude.tolist()
        + [e - (d + r) for e, d, r in zip(external, x.external_accel,
                                          predicted)])
    h = self._h  # The constant blocks are set once, in __init__.
    h[9:12, _BA] = rotation
    p = self._covariance
    ph = p @ h.T
    innovation = h @ ph
    innovation += self._measurement_noise
    gain = ph @ np.linalg.inv(innovation)
    correction = gain @ residual
    p -= gain @ ph.T
    # Rounding must not make it lose its symmetry.
    p += p.T
    p *= 0.5
    c = correction.tolist()
    x.position = [a + b for a, b in zip(x.position, c[0:3])]
    x.velocity = [a + b for a, b in zip(x.velocity, c[3:6])]
    x.quaternion = _normalized(np.array(_multiply_floats(
        x.quaternion, _exp_floats(*c[6:9])))).tolist()
    x.gyro_bias = [a + b for a, b in zip(x.gyro_bias, c[9:12])]
    x.accel_bias = [a + b for a, b in zip(x.accel_bias, c[12:15])]
    x.external_accel = [a + b for a, b in zip(x.external_accel, c[15:18])]


class FloorHeightBias:
  """The pose source's vertical bias, seen against the floor by depth.

  The pose source's position wanders from the truth by a slow bias (the
  data sheet's `position_bias_m`, with its time constant), which no fusion
  with the IMU can remove. Height above the floor, though, the down
  camera's depth measures outright: the floor plane fitted to a frame puts
  the camera at its true height (`perception.see_floor`). Their difference
  is the bias, a first-order Gauss-Markov process here, filtered as a
  scalar Kalman filter over the frames. Heights the agent flies to (a grasp
  a few centimetres up the payload's side, a release just over the floor)
  then hold whatever the bias; under the harsh preset's 5 cm it set the
  tips on a box's top edge and tipped it out of the cage.
  """

  def __init__(self, data_sheet, measurement_sigma_m=0.005):
    # The floor fit's own error: millimetres of depth noise over thousands
    # of pixels, plus the camera mount's offset and tilt, which the data
    # sheet leaves out (about 5 mm at 1 m).
    if not measurement_sigma_m > 0.0:
      raise ValueError(f'measurement_sigma_m={measurement_sigma_m!r} must be '
                       'a positive number of metres')
    self._sigma_m = float(data_sheet.position_bias_m)
    self._tau_s = float(data_sheet.position_bias_time_constant_s)
    self._measurement_var = measurement_sigma_m ** 2
    self.reset()

  @property
  def active(self):
    """False when the data sheet's pose source has no bias to estimate."""
    return self._sigma_m > 0.0

  def reset(self):
    self.bias_m = 0.0  # Pose height less the true height.
    self._var = self._sigma_m ** 2
    self._time_s = None

  def observe(self, time_s, pose_height_m, floor_height_m):
    """Fuses one frame: the height of a point by the pose estimate and by the
    floor fit, at the frame's time; returns the bias estimate (m)."""
    if not self.active:
      return self.bias_m
    if self._time_s is not None and self._tau_s > 0.0:
      decay = math.exp(-max(time_s - self._time_s, 0.0) / self._tau_s)
      self.bias_m *= decay
      self._var = (decay * decay * self._var
                   + self._sigma_m ** 2 * (1.0 - decay * decay))
    self._time_s = float(time_s)
    gain = self._var / (self._var + self._measurement_var)
    self.bias_m += gain * (pose_height_m - floor_height_m - self.bias_m)
    self._var *= 1.0 - gain
    return self.bias_m


# -- Rotations (quaternions w, x, y, z; rotation vectors in radians) ----------
# These unpack to Python floats first: on 3- and 4-vectors, numpy's scalar
# arithmetic costs more than the arithmetic.


def _normalized(q):
  return q / math.sqrt(float(q @ q))


def _quat_log(q):
  """The rotation vector of a unit quaternion, the shorter way round."""
  if q[0] < 0.0:
    q = -q
  # np.linalg.norm's own arithmetic on a vector, without its dispatch.
  vector = q[1:]
  sine = math.sqrt(float(vector.dot(vector)))
  if sine < 1e-12:
    return 2.0 * q[1:]
  return q[1:] * (2.0 * math.atan2(sine, q[0]) / sine)


def _unit_floats(q):
  norm = math.sqrt(sum(v * v for v in q))
  return [v / norm for v in q]


def _multiply_floats(a, b):
  w1, x1, y1, z1 = a
  w2, x2, y2, z2 = b
  return [w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
          w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
          w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
          w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2]


def _exp_floats(x, y, z):
  angle = math.sqrt(x * x + y * y + z * z)
  if angle < 1e-12:
    return [1.0, 0.5 * x, 0.5 * y, 0.5 * z]
  scale = math.sin(angle / 2) / angle
  return [math.cos(angle / 2), scale * x, scale * y, scale * z]


def _rotation_floats(q):
  """The rotation matrix of a unit quaternion, row by row, 9 floats."""
  w, x, y, z = q
  return [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
          2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]


def _rotation(q):
  return np.array(_rotation_floats(q.tolist())).reshape(3, 3)
