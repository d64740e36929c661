"""Flight control: the paper's PID position-attitude controller and mixer.

The position loop turns position and velocity errors into a commanded
acceleration; its vertical part is the paper's altitude law

  T = m g + K_pz e_z + K_iz int e_z dt + K_dz de_z/dt,

here written per unit mass (K_pz = m kp_z, ...) so one set of gains suits any
load, and divided by the tilt so that a leaning vehicle still holds its
height. The horizontal part becomes desired roll and pitch, rotated into the
heading frame. Attitude PIDs turn angle errors into body torques, and the
mixer, built from the rotor positions and spins, shares collective thrust and
torques among the rotors as the paper's

  u_i = sat(T / 4 + du_phi,i + du_theta,i + du_psi,i).

The saturation keeps roll and pitch first, then collective thrust, then yaw,
which on a quadrotor has the least authority and matters least.

At a 50 Hz control step the attitude loop trails a moving reference by a
few control steps; feeding forward the tilt rate that the reference's jerk
asks for removes most of that lag. The integrators see bounded errors, hold
while the rotors saturate or while the error is closing fast anyway, and
are clamped, so steps and take-offs do not wind them up.

The controlled point is the 'position' observation, the IMU at the hub
centre; the vehicle's centre of mass hangs below it (about 5 cm with the
members open and no payload).

Everything here reads the vehicle's observations and its calibration, never
the simulator. Units: metres, seconds, kilograms, newtons, radians.
"""

import dataclasses
import math

import numpy as np

GRAVITY_M_S2 = 9.81
# The tilt compensation 1 / cos(tilt) never grows beyond 1 / this.
_MIN_TILT_COSINE = 0.5
# The true mass over the data sheet's that the feed-forward believes of the
# external force's vertical part is kept within these (ground effect and
# gusts move it too).
_MIN_MASS_RATIO, _MAX_MASS_RATIO = 0.8, 2.0


@dataclasses.dataclass(frozen=True)
class FlightGains:
  """Every gain and limit of the flight controller.

  The position gains are accelerations per unit error (1/s^2 per m, 1/s per
  m/s, 1/s^3 per m s) and are multiplied by the mass; the attitude gains are
  angular accelerations per unit error and are multiplied by the inertia.
  """
  # Altitude PID (the paper's K_pz, K_iz, K_dz divided by the mass).
  kp_z: float = 80.0
  ki_z: float = 150.0
  kd_z: float = 16.0
  # Lateral position PID (x and y alike, world frame).
  kp_xy: float = 8.0
  ki_xy: float = 1.0
  kd_xy: float = 5.2
  # Attitude PIDs: roll, pitch, yaw.
  kp_roll: float = 225.0
  ki_roll: float = 20.0
  kd_roll: float = 24.0
  kp_pitch: float = 225.0
  ki_pitch: float = 20.0
  kd_pitch: float = 24.0
  kp_yaw: float = 16.0
  ki_yaw: float = 2.0
  kd_yaw: float = 8.0
  # Limits.
  max_tilt_rad: float = math.radians(25.0)
  max_lateral_accel_m_s2: float = 4.0
  max_climb_accel_m_s2: float = 6.0
  max_descent_accel_m_s2: float = 5.0
  # The attitude P terms ask for at most these body rates.
  max_tilt_rate_rad_s: float = 3.0
  max_yaw_rate_rad_s: float = 1.0
  # Share (0 to 1) of the reference's tilt rate fed forward.
  rate_feedforward: float = 1.0
  # Share (0 to 1) of the estimated horizontal external acceleration (wind,
  # drag, model error) cancelled by feed-forward, a disturbance observer:
  # the PID then holds the reference against a steady push without the
  # standing error of kp_xy alone or the slow build-up of its integrator.
  disturbance_feedforward: float = 1.0
  # The feed-forward asks for at most this much acceleration: an estimate
  # gone wrong must not tip the vehicle over.
  max_disturbance_feedforward_m_s2: float = 3.0
  # When the rotors cannot give the roll and pitch torques at the commanded
  # thrust, the mixer may move the thrust by this fraction to make room.
  thrust_shift_fraction: float = 0.25
  # The proportional terms see at most this much error: a far set point then
  # gives a steady approach speed instead of a violent lunge.
  max_position_error_xy_m: float = 0.6
  # Gusts: where the estimated horizontal external acceleration wanders by
  # more than `gust_sd_low_m_s2` (one sigma, `GustMonitor`), the lateral
  # loop's bandwidth is raised, up to `max_gust_stiffening` times from
  # `gust_sd_high_m_s2` on (kp_xy by its square, kd_xy by it: the same
  # damping). The feed-forward's estimate trails a gust; a stiffer loop
  # holds what it leaves. Hovering in the harsh preset's gusts (rotors of
  # 70 ms) the hub strayed 5.0 cm RMS at 1, 3.4 cm at 1.32; at 1.58 the
  # loop came too near the slowed attitude loop and strayed 5.6 cm.
  gust_sd_low_m_s2: float = 0.15
  gust_sd_high_m_s2: float = 0.3
  max_gust_stiffening: float = 1.32
  max_position_error_z_m: float = 0.3
  # Clamps of the integrators' contributions (m/s^2 and rad/s^2). The
  # altitude one carries weight the mass leaves out: up to 2.2 kg of unknown
  # payload on the bare vehicle, but little the other way, because a vehicle
  # lighter than it thinks is rare while members pushing on the floor (a
  # grasp) look just like it and must not wind the thrust down to nothing.
  max_integrator_z_m_s2: float = 12.0
  min_integrator_z_m_s2: float = -3.0
  max_integrator_xy_m_s2: float = 1.0
  max_integrator_attitude_rad_s2: float = 10.0
  # The integrators see at most this much error, so that a take-off or a
  # raw step does not wind them up while the errors are large.
  max_integrated_error_z_m: float = 0.05
  max_integrated_error_xy_m: float = 0.02
  max_integrated_error_attitude_rad: float = 0.02
  # Nor do they integrate a position error that is already closing faster
  # than this: the error will be gone without them (a step, a take-off),
  # whereas an unknown load leaves a standing error.
  max_integrating_closing_speed_m_s: float = 0.2
  # The attitude gains above suit rotors whose thrust lags by up to this
  # time constant (a 7-inch set in good shape: 30-50 ms); `for_rotor_lag`
  # slows the loops for slower ones. Hovering in the harsh preset's gusts
  # (rotors of 67-75 ms), the unscaled loops tilted to 40-49 degrees; scaled
  # from 50 ms, to at most 26.
  design_rotor_time_constant_s: float = 0.05
  # Slowed, the attitude loop's bandwidth (sqrt(kp_roll)) stays at least
  # this many times the lateral position loop's (sqrt(kp_xy)): 5.3 as
  # designed; below 3.75 the position loops are slowed too (at rotors of
  # 150 ms, unslowed, a scouting circle diverged).
  min_bandwidth_ratio: float = 3.75

  def gust_stiffening(self, gust_sd_m_s2):
    """The lateral bandwidth factor (1 to `max_gust_stiffening`) for gusts
    that move the external acceleration by this much (one sigma)."""
    share = (gust_sd_m_s2 - self.gust_sd_low_m_s2) / (
        self.gust_sd_high_m_s2 - self.gust_sd_low_m_s2)
    return 1.0 + (self.max_gust_stiffening - 1.0) * min(max(share, 0.0), 1.0)

  def for_rotor_lag(self, rotor_time_constant_s):
    """These gains, slowed for rotors of this first-order time constant.

    A rotor lag tau costs the attitude loop a phase of atan(w tau) at its
    crossover w (about kd), so beyond the design lag the attitude
    bandwidth is scaled by s = design / tau (kd by s, kp by s^2, ki by
    s^3, which keeps the damping ratio). The position loops keep theirs
    while the attitude loop stays `min_bandwidth_ratio` times faster
    (slowing them too let the harsh preset's gusts push a hover 20-30 %
    further), and beyond that are slowed alike to keep that ratio.
    """
    if not 0.0 <= rotor_time_constant_s < math.inf:
      raise ValueError(f'rotor_time_constant_s={rotor_time_constant_s!r} '
                       'must be a non-negative number of seconds')
    if rotor_time_constant_s <= self.design_rotor_time_constant_s:
      return self
    s = self.design_rotor_time_constant_s / rotor_time_constant_s
    ratio = s * math.sqrt(self.kp_roll / self.kp_xy)
    r = min(1.0, ratio / self.min_bandwidth_ratio)
    return dataclasses.replace(
        self,
        kp_roll=self.kp_roll * s * s, ki_roll=self.ki_roll * s ** 3,
        kd_roll=self.kd_roll * s,
        kp_pitch=self.kp_pitch * s * s, ki_pitch=self.ki_pitch * s ** 3,
        kd_pitch=self.kd_pitch * s,
        kp_yaw=self.kp_yaw * s * s, ki_yaw=self.ki_yaw * s ** 3,
        kd_yaw=self.kd_yaw * s,
        kp_xy=self.kp_xy * r * r, ki_xy=self.ki_xy * r ** 3,
        kd_xy=self.kd_xy * r,
        kp_z=self.kp_z * r * r, ki_z=self.ki_z * r ** 3, kd_z=self.kd_z * r)


@dataclasses.dataclass
class Reference:
  """A point of the commanded path, in the world frame."""
  position: np.ndarray
  velocity: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
  acceleration: np.ndarray = dataclasses.field(
      default_factory=lambda: np.zeros(3))  # Feed-forward.
  yaw_rad: float = 0.0

  def __post_init__(self):
    self.position = np.asarray(self.position, dtype=float).reshape(3)
    self.velocity = np.asarray(self.velocity, dtype=float).reshape(3)
    self.acceleration = np.asarray(self.acceleration, dtype=float).reshape(3)
    self.yaw_rad = float(self.yaw_rad)


def mixer_matrix(calibration):
  """Maps rotor forces to [total thrust, roll, pitch, yaw torque].

  A rotor at (x, y) pushing f along the body z gives the torque
  (y f, -x f, 0); its drag adds -spin k f about z (spin +1 is
  counter-clockwise seen from above, whose reaction turns the frame
  clockwise), as the rotor actuators of the vehicle model do.
  """
  k = calibration.yaw_torque_per_thrust_m
  columns = [(1.0, y, -x, -spin * k) for (x, y, _), spin in zip(
      calibration.rotor_positions_m, calibration.rotor_spin)]
  return np.array(columns, dtype=float).T


def quaternion_to_euler(quaternion):
  """Roll, pitch, yaw (Z-Y-X) of a body->world quaternion (w, x, y, z)."""
  return _euler_of_floats(*_floats(quaternion))


def _euler_of_floats(w, x, y, z):
  roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
  pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
  yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
  return roll, pitch, yaw


def saturate_rotors(allocation, thrust_n, torques_nm, max_thrust_n,
                    thrust_window_n=(0.0, math.inf)):
  """Rotor forces for a wrench, each within [0, max_thrust_n].

  Roll and pitch come first: the collective thrust may move within
  `thrust_window_n` to make room for them, and they shrink (keeping their
  direction) only when no thrust in the window fits them. Yaw gets whatever
  room is left.

  Args:
    allocation: (4, 4) inverse of the mixer matrix, as nested lists or array.
    thrust_n: desired collective thrust.
    torques_nm: desired (roll, pitch, yaw) torques.
    max_thrust_n: a rotor's maximum force.
    thrust_window_n: (low, high) collective thrusts acceptable instead of
      `thrust_n` when the torques need room.

  Returns:
    (forces, flags): the four rotor forces (list of floats) and a tuple of
    booleans (attitude, thrust, yaw) saying which part had to give.
  """
  tx, ty, tz = torques_nm
  share = [row[0] for row in allocation]
  attitude = [row[1] * tx + row[2] * ty for row in allocation]
  yaw = [row[3] * tz for row in allocation]
  # Rotor i allows collective thrusts in [-d_i / s_i, (u_max - d_i) / s_i]
  # for its roll-pitch share d_i; the scale k of all d_i must leave these
  # intervals and the window a common point, which is linear in k.
  most = min(max_thrust_n / s for s in share)
  window_low = min(max(thrust_window_n[0], 0.0), most)
  window_high = max(min(thrust_window_n[1], most), window_low)
  scale = 1.0
  # Each rotor's d / s and u_max / s, divided once for all the pairs.
  ratios = [d / s for s, d in zip(share, attitude)]
  reaches = [max_thrust_n / s for s in share]
  for s_i, d_i, ratio_i in zip(share, attitude, ratios):
    if d_i < 0.0 and -d_i * scale > window_high * s_i:
      scale = window_high * s_i / -d_i
    if d_i > 0.0 and d_i * scale > max_thrust_n - window_low * s_i:
      scale = (max_thrust_n - window_low * s_i) / d_i
    for ratio_j, reach_j in zip(ratios, reaches):
      gap = ratio_j - ratio_i
      if gap * scale > reach_j:
        scale = reach_j / gap
  attitude_saturated = scale < 1.0
  if attitude_saturated:
    attitude = [scale * d for d in attitude]
  low = max([window_low] + [-d / s for d, s in zip(attitude, share)])
  high = min([window_high]
             + [(max_thrust_n - d) / s for d, s in zip(attitude, share)])
  thrust = min(max(thrust_n, low), high)
  thrust_saturated = thrust != thrust_n
  base = [thrust * s + d for s, d in zip(share, attitude)]
  yaw_scale = 1.0
  for b, dy in zip(base, yaw):
    # A rotor with no yaw share has nothing to scale; a base that rounding
    # put a hair outside [0, max_thrust_n] is clipped below.
    if dy == 0.0:
      continue
    if b + dy * yaw_scale > max_thrust_n:
      yaw_scale = max(0.0, (max_thrust_n - b) / dy)
    elif b + dy * yaw_scale < 0.0:
      yaw_scale = max(0.0, -b / dy)
  forces = [min(max(b + yaw_scale * dy, 0.0), max_thrust_n)
            for b, dy in zip(base, yaw)]
  return forces, (attitude_saturated, thrust_saturated, yaw_scale < 1.0)


class FlightController:
  """PID position-attitude controller of the quadrotor (paper, section II).

  After each call, `saturated` says whether the rotors could not give the
  whole wrench asked of them.
  """

  def __init__(self, calibration, gains=FlightGains()):
    self._gains = gains
    self._mass_kg = float(calibration.mass_kg)
    self._inertia = tuple(float(v) for v in calibration.inertia_kgm2)
    self._max_thrust_n = float(calibration.max_thrust_n)
    self._allocation = np.linalg.inv(mixer_matrix(calibration)).tolist()
    self.reset()

  @property
  def gains(self):
    return self._gains

  @property
  def integrators(self):
    """Integrated errors: z, x, y (m s), roll, pitch, yaw (rad s)."""
    return tuple(self._integral)

  @property
  def altitude_integral(self):
    """The altitude integrator's state (m s): it carries unknown loads."""
    return self._integral[0]

  @altitude_integral.setter
  def altitude_integral(self, value):
    # Set by the agent when it lets a payload go: the share of thrust that
    # held the payload's weight goes with it, instead of lifting the vehicle
    # until the integrator unwinds.
    self._integral[0] = float(value)

  def reset(self):
    self._integral = [0.0] * 6
    self._last_reference_accel = None
    self.saturated = False
    # The lateral loop's bandwidth factor, set by the agent for the gusts
    # it measures (`FlightGains.gust_stiffening`).
    self.lateral_stiffening = 1.0

  def __call__(self, position, velocity, quaternion, body_rates, reference,
               dt_s, extra_mass_kg=0.0, integrate=True,
               external_accel_m_s2=(0.0, 0.0, 0.0)):
    """Rotor thrusts (N, front-left, back-left, back-right, front-right).

    Args:
      position: world position (m), the 'position' observation.
      velocity: world velocity (m/s), the 'linear_velocity' observation.
      quaternion: body->world orientation (w, x, y, z).
      body_rates: body angular rates (rad/s), the gyro.
      reference: a `Reference`.
      dt_s: time since the last call (the control step).
      extra_mass_kg: what the vehicle believes it carries beyond its own mass
        (a payload); the altitude integrator absorbs any error in it.
      integrate: False holds the integrators, e.g. while the members push on
        the floor or a payload and the errors say nothing about the flight.
      external_accel_m_s2: the estimated external acceleration (world frame,
        m/s^2 per kilogram of the vehicle's mass); its horizontal part is
        cancelled by feed-forward, shared by the mass its vertical part
        implies (the vertical force itself is the altitude integrator's,
        which also carries a payload's weight).

    Returns:
      (4,) array of rotor forces within [0, max_thrust_n].
    """
    g = self._gains
    px, py, pz = _floats(position)
    vx, vy, vz = _floats(velocity)
    rx, ry, rz = _floats(reference.position)
    rvx, rvy, rvz = _floats(reference.velocity)
    rax, ray, raz = _floats(reference.acceleration)
    p, q, r = _floats(body_rates)
    w, x, y, z = _floats(quaternion)
    roll, pitch, yaw = _euler_of_floats(w, x, y, z)
    mass = max(self._mass_kg + extra_mass_kg, 0.1 * self._mass_kg)
    integral = self._integral

    # Altitude: the paper's PID per unit mass, with feed-forward. The
    # acceleration limits bound the motion asked for; the integral, which
    # stands for weight the mass does not account for, comes on top.
    ez = rz - pz
    az = (g.kp_z * _clip(ez, g.max_position_error_z_m) + g.kd_z * (rvz - vz)
          + raz)
    az = min(max(az, -g.max_descent_accel_m_s2), g.max_climb_accel_m_s2)
    unknown_weight = min(max(g.ki_z * integral[0], g.min_integrator_z_m_s2),
                         g.max_integrator_z_m_s2)
    # Lateral: PID to an acceleration, limited in size and in tilt.
    ex, ey = rx - px, ry - py
    ex_p, ey_p = _clip_norm(ex, ey, g.max_position_error_xy_m)
    # The estimate is per kilogram of the data sheet's mass. Its vertical
    # part says how much more the vehicle really weighs (a carried payload,
    # mass error), and that much more mass shares the push.
    ex_x, ex_y, ex_z = _floats(external_accel_m_s2)
    share = g.disturbance_feedforward / min(
        max(1.0 - ex_z / GRAVITY_M_S2, _MIN_MASS_RATIO), _MAX_MASS_RATIO)
    dx, dy = _clip_norm(-share * ex_x, -share * ex_y,
                        g.max_disturbance_feedforward_m_s2)
    kp_xy = g.kp_xy * self.lateral_stiffening * self.lateral_stiffening
    kd_xy = g.kd_xy * self.lateral_stiffening
    ax = (kp_xy * ex_p + kd_xy * (rvx - vx) + rax + dx
          + _clip(g.ki_xy * integral[1], g.max_integrator_xy_m_s2))
    ay = (kp_xy * ey_p + kd_xy * (rvy - vy) + ray + dy
          + _clip(g.ki_xy * integral[2], g.max_integrator_xy_m_s2))
    lift = GRAVITY_M_S2 + az
    max_lateral = min(g.max_lateral_accel_m_s2,
                      lift * math.tan(g.max_tilt_rad))
    ax_c, ay_c = _clip_norm(ax, ay, max_lateral)
    lateral_saturated = (ax_c, ay_c) != (ax, ay)

    # Desired tilt: the force m (a + g e_z) seen in the heading frame.
    cy, sy = math.cos(yaw), math.sin(yaw)
    forward = cy * ax_c + sy * ay_c
    left = -sy * ax_c + cy * ay_c
    pitch_d = math.atan2(forward, lift)
    roll_d = math.atan2(-left, math.hypot(forward, lift))
    # Feed-forward of the tilt rates the reference's jerk asks for (by a
    # finite difference of its acceleration), which the P terms would
    # otherwise trail.
    roll_rate_ff = pitch_rate_ff = 0.0
    if self._last_reference_accel is not None and dt_s > 0.0:
      jx_ref = (rax - self._last_reference_accel[0]) / dt_s
      jy_ref = (ray - self._last_reference_accel[1]) / dt_s
      pitch_rate_ff = g.rate_feedforward * (cy * jx_ref + sy * jy_ref) / lift
      roll_rate_ff = g.rate_feedforward * (sy * jx_ref - cy * jy_ref) / lift
    self._last_reference_accel = (rax, ray)

    # Collective thrust: vertical force over the body z's vertical share.
    tilt_cosine = max(1.0 - 2.0 * (x * x + y * y), _MIN_TILT_COSINE)
    thrust = mass * (lift + unknown_weight) / tilt_cosine

    # Attitude PIDs, damped on the gyro's body rates; the P terms ask for
    # limited rates so that a large error is closed at a steady pace.
    e_roll = roll_d - roll
    e_pitch = pitch_d - pitch
    e_yaw = _wrap(reference.yaw_rad - yaw)
    att_i = g.max_integrator_attitude_rad_s2
    tilt_rate = g.max_tilt_rate_rad_s
    jx, jy, jz = self._inertia
    torques = (
        jx * (g.kd_roll * (_clip(g.kp_roll / g.kd_roll * e_roll
                                 + roll_rate_ff, tilt_rate) - p)
              + _clip(g.ki_roll * integral[3], att_i)),
        jy * (g.kd_pitch * (_clip(g.kp_pitch / g.kd_pitch * e_pitch
                                  + pitch_rate_ff, tilt_rate) - q)
              + _clip(g.ki_pitch * integral[4], att_i)),
        jz * (g.kd_yaw * (_clip(g.kp_yaw / g.kd_yaw * e_yaw,
                                g.max_yaw_rate_rad_s) - r)
              + _clip(g.ki_yaw * integral[5], att_i)))

    shift = g.thrust_shift_fraction * thrust
    forces, (att_sat, thrust_sat, yaw_sat) = saturate_rotors(
        self._allocation, thrust, torques, self._max_thrust_n,
        (thrust - shift, thrust + shift))

    # Anti-windup: integrate bounded errors, and not at all along an axis
    # whose command is saturated.
    if not integrate:
      dt_s = 0.0
    vertical_saturated = thrust_sat or att_sat
    closing = g.max_integrating_closing_speed_m_s
    if not vertical_saturated and _closing_speed(ez, vz - rvz) < closing:
      integral[0] += _clip(ez, g.max_integrated_error_z_m) * dt_s
    if not (lateral_saturated or vertical_saturated):
      if _closing_speed(ex, vx - rvx) < closing:
        integral[1] += _clip(ex, g.max_integrated_error_xy_m) * dt_s
      if _closing_speed(ey, vy - rvy) < closing:
        integral[2] += _clip(ey, g.max_integrated_error_xy_m) * dt_s
    max_att_error = g.max_integrated_error_attitude_rad
    if not att_sat:
      integral[3] += _clip(e_roll, max_att_error) * dt_s
      integral[4] += _clip(e_pitch, max_att_error) * dt_s
    if not (att_sat or yaw_sat):
      integral[5] += _clip(e_yaw, max_att_error) * dt_s
    # Clamp the stored states too, so they never hold more than they give.
    if g.ki_z:
      integral[0] = min(max(integral[0], g.min_integrator_z_m_s2 / g.ki_z),
                        g.max_integrator_z_m_s2 / g.ki_z)
    else:
      integral[0] = 0.0
    for k, (limit, gain) in enumerate(
        ((g.max_integrator_xy_m_s2, g.ki_xy),
         (g.max_integrator_xy_m_s2, g.ki_xy),
         (att_i, g.ki_roll), (att_i, g.ki_pitch), (att_i, g.ki_yaw)), 1):
      integral[k] = _clip(integral[k], limit / gain if gain else 0.0)
    self.saturated = att_sat or thrust_sat or yaw_sat
    return np.array(forces)


def _floats(values):
  if isinstance(values, np.ndarray):
    return values.tolist()
  return [float(v) for v in values]


def _closing_speed(error, velocity_error):
  """How fast |error| shrinks, with error = reference - position."""
  return velocity_error if error > 0.0 else -velocity_error


def _clip(value, limit):
  # min(max(value, -limit), limit) as the builtins compare it, in every
  # case, without their two calls.
  low = -limit
  if low > value:
    value = low
  return limit if limit < value else value


def _clip_norm(x, y, limit):
  norm = math.hypot(x, y)
  if norm <= limit:
    return x, y
  scale = limit / norm
  return x * scale, y * scale


def _wrap(angle_rad):
  return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


class _RunningMemory:
  """An exponential memory of `time_constant_s`: the running statistics of
  the monitors below, which say how much of it is filled (`_weight`)."""

  def __init__(self, time_constant_s):
    if not 0.0 < time_constant_s < math.inf:
      raise ValueError(f'time_constant_s={time_constant_s!r} must be a '
                       'positive number of seconds')
    self._time_constant_s = float(time_constant_s)
    self.reset()

  def _keep(self, dt_s):
    """The share of the memory kept over `dt_s`."""
    return math.exp(-dt_s / self._time_constant_s)


class TrackingMonitor(_RunningMemory):
  """How far the vehicle strays from its reference sideways, as it flies.

  A running RMS of the horizontal error between the reference and the
  estimated position, with memory `time_constant_s`: what the gusts, the
  rotor lag and the pose noise leave of the controller's hold, measured
  rather than assumed. The planner sizes its clearances by it.
  """

  def __init__(self, time_constant_s=10.0):
    super().__init__(time_constant_s)

  def reset(self):
    self._mean_square_m2 = 0.0
    self._weight = 0.0  # Share of a full memory seen so far, 0 to 1.

  @property
  def rms_m(self):
    """The RMS horizontal error (m); 0 before anything was flown."""
    if not self._weight:
      return 0.0
    return math.sqrt(self._mean_square_m2 / self._weight)

  def update(self, reference_xy_m, position_xy_m, dt_s):
    """Takes one control step's error into the running RMS."""
    ex = float(reference_xy_m[0]) - float(position_xy_m[0])
    ey = float(reference_xy_m[1]) - float(position_xy_m[1])
    keep = self._keep(dt_s)
    # A bias-corrected exponential mean: the weight tells how much of the
    # memory is filled, so the first seconds are not read as near zero.
    self._mean_square_m2 = keep * self._mean_square_m2 + (1.0 - keep) * (
        ex * ex + ey * ey)
    self._weight = keep * self._weight + (1.0 - keep)


class GustMonitor(_RunningMemory):
  """How much the estimated horizontal external acceleration wanders.

  A running standard deviation (memory `time_constant_s`) of the
  estimator's external acceleration, x and y pooled (the RMS of their
  standard deviations): a steady wind has none, gusts have it. Fed only
  while nothing but the air pushes.
  """

  def __init__(self, time_constant_s=5.0):
    super().__init__(time_constant_s)

  def reset(self):
    self._mean = (0.0, 0.0)
    self._square = 0.0
    self._weight = 0.0

  @property
  def sd_m_s2(self):
    """The running standard deviation (m/s^2); 0 before anything was seen."""
    if not self._weight:
      return 0.0
    mx, my = (m / self._weight for m in self._mean)
    return math.sqrt(max(self._square / self._weight - mx * mx - my * my,
                         0.0) / 2.0)

  def update(self, external_accel_m_s2, dt_s):
    ax, ay = float(external_accel_m_s2[0]), float(external_accel_m_s2[1])
    keep = self._keep(dt_s)
    new = 1.0 - keep
    self._mean = (keep * self._mean[0] + new * ax,
                  keep * self._mean[1] + new * ay)
    self._square = keep * self._square + new * (ax * ax + ay * ay)
    self._weight = keep * self._weight + new
