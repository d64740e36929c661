"""The world's disturbance model: rotors, wind, rotor drag and ground effect.

What the air and the drivetrain do to the vehicle beyond the rigid-body
model, drawn per episode from `DrawnConditions` (SPEC.md section 5: these are
physics of the world; the agent never sets them and never reads them):

- Rotors: each rotor's thrust lags its command (MuJoCo's first-order
  actuator dynamics, the episode's time constant in `actuator_dynprm`), its
  thrust coefficient is off nominal by a per-episode spread, and its thrust
  carries white noise; spread and noise scale the actuator's gear, so thrust
  and yaw reaction torque move together.
- Air: density and viscosity switch on MuJoCo's ellipsoid fluid model on the
  vehicle and the payload.
- Wind: a mean of random horizontal direction plus Ornstein-Uhlenbeck gusts
  per axis, written to `opt.wind`: it reaches vehicle and payload alike
  through the fluid model.
- Rotor drag: the rotors' induced drag, linear in the air-relative velocity
  in the rotor plane (RotorPy's lumped model), on the vehicle's body.
- Ground effect: Cheeseman and Bennett's thrust gain of each rotor near the
  floor, the extra thrust at the rotor along the body's z axis.

Rotor drag and ground effect are forces on the vehicle body
(`xfrc_applied`), never on the payload. Wind, noise and those forces change
once per control step (`before_step`) and are held over its physics steps.
"""

import math

import mujoco
import numpy as np

# Near the ground, vertical turbulence is weaker than horizontal: MIL-F-8785C's
# low-altitude model gives sigma_w / sigma_u = (0.177 + 0.000823 h)^0.4, about
# 0.5 at a hall's flight heights (h of 3-10 ft).
GUST_VERTICAL_SIGMA_RATIO = 0.5
# Cheeseman and Bennett's gain diverges at z = R / 4 and is fitted for z/R
# above about 0.5; below that it is held at its value there (a gain of 4/3).
GROUND_EFFECT_MIN_HEIGHT_PER_RADIUS = 0.5


def ground_effect_gain(height_m, rotor_radius_m):
  """Thrust in ground effect over thrust out of it: 1 / (1 - (R / 4z)^2).

  Cheeseman, I. C. and Bennett, W. E., "The effect of the ground on a
  helicopter rotor in forward flight", ARC R&M 3021 (1955).
  """
  height_m = np.maximum(height_m,
                        GROUND_EFFECT_MIN_HEIGHT_PER_RADIUS * rotor_radius_m)
  return 1.0 / (1.0 - (rotor_radius_m / (4.0 * height_m)) ** 2)


def ou_step(state, dt_s, time_constant_s, sigma, noise):
  """One exact step of a zero-mean Ornstein-Uhlenbeck process.

  x' = a x + sigma sqrt(1 - a^2) n, a = exp(-dt / T): the process keeps its
  stationary standard deviation `sigma` and correlation exp(-t / T) for any
  step, however coarse.
  """
  decay = math.exp(-dt_s / time_constant_s)
  return decay * state + sigma * math.sqrt(1.0 - decay * decay) * noise


def rotor_drag_force(air_velocity_m_s, body_z_axis, drag_n_per_m_s):
  """Lumped rotor drag (world frame, N): -k times the in-plane airspeed.

  `air_velocity_m_s` is the vehicle's velocity relative to the air; its
  component along the rotor axis (`body_z_axis`, unit) causes no drag here.
  """
  in_plane = air_velocity_m_s - np.dot(air_velocity_m_s,
                                       body_z_axis) * body_z_axis
  return -drag_n_per_m_s * in_plane


class Wind:
  """A mean wind of random horizontal direction plus gusts, per axis."""

  def __init__(self, mean_speed_m_s, gust_sigma_m_s, gust_time_constant_s,
               random_state):
    heading = random_state.uniform(0.0, 2.0 * np.pi)
    self._mean_m_s = mean_speed_m_s * np.array(
        [math.cos(heading), math.sin(heading), 0.0])
    self._sigma_m_s = gust_sigma_m_s * np.array(
        [1.0, 1.0, GUST_VERTICAL_SIGMA_RATIO])
    self._time_constant_s = gust_time_constant_s
    self._random_state = random_state
    # Started in its stationary distribution: no transient at take-off.
    self._gust_m_s = self._sigma_m_s * random_state.standard_normal(3)

  @property
  def velocity_m_s(self):
    """The air's velocity now (world frame)."""
    return self._mean_m_s + self._gust_m_s

  def step(self, dt_s):
    self._gust_m_s = ou_step(
        self._gust_m_s, dt_s, self._time_constant_s, self._sigma_m_s,
        self._random_state.standard_normal(3))


class WorldDisturbances:
  """Applies the disturbances of one episode to the vehicle's physics."""

  def __init__(self, vehicle, rotor_radius_m, control_timestep_s):
    self._vehicle = vehicle
    self._rotor_radius_m = rotor_radius_m
    self._control_timestep_s = control_timestep_s
    self._bound_model = None
    self._wind = None
    self._drawn = None

  def bind(self, physics, floor_height_m):
    """Reads the model's ids and nominal rotor gears once per compile."""
    model = physics.model.ptr
    if model is self._bound_model:
      return  # The same model, maybe varied already: keep its nominals.
    self._bound_model = model
    self._floor_height_m = floor_height_m
    self._actuator_ids = np.array(
        physics.bind(self._vehicle.thrust_actuators).element_id)
    self._site_ids = np.array(
        physics.bind(self._vehicle.thrust_sites).element_id)
    self._body_id = int(physics.bind(self._vehicle.body).element_id)
    self._nominal_gear = model.actuator_gear[self._actuator_ids].copy()
    self._has_rotor_lag = bool(
        (model.actuator_dyntype[self._actuator_ids]
         != mujoco.mjtDyn.mjDYN_NONE).all())
    self._body_velocity = np.zeros(6)

  def initialize_episode(self, physics, drawn):
    """Sets the episode's air, rotors and wind; call after the poses."""
    model, data = physics.model.ptr, physics.data.ptr
    self._drawn = drawn
    tau_s = drawn.rotor_time_constant_s
    if tau_s > 0 and not self._has_rotor_lag:
      raise ValueError(f'rotor_time_constant_s={tau_s!r} needs a vehicle '
                       'built with rotor lag (rotor_time_constant_s > 0)')
    if self._has_rotor_lag:
      model.actuator_dynprm[self._actuator_ids, 0] = tau_s
    spread = drawn.rotor_thrust_spread_frac
    self._thrust_factor = 1.0 + drawn.stream('rotor_spread').uniform(
        -spread, spread, len(self._actuator_ids))
    self._set_gear(model, self._thrust_factor)
    self._thrust_noise = drawn.stream('rotor_noise')
    model.opt.density = drawn.air_density_kg_m3
    model.opt.viscosity = drawn.air_viscosity_pa_s
    self._wind = None
    if drawn.wind_mean_speed_m_s > 0 or drawn.wind_gust_sigma_m_s > 0:
      self._wind = Wind(drawn.wind_mean_speed_m_s, drawn.wind_gust_sigma_m_s,
                        drawn.wind_gust_time_constant_s,
                        drawn.stream('wind'))
    model.opt.wind[:] = (self._wind.velocity_m_s if self._wind
                         else np.zeros(3))
    data.xfrc_applied[self._body_id] = 0.0
    self._applies_force = (drawn.rotor_drag_n_per_m_s > 0
                           or drawn.ground_effect)

  @property
  def wind_m_s(self):
    """The air's velocity now (world frame, m/s): the world's, not the agent's."""
    return self._wind.velocity_m_s if self._wind else np.zeros(3)

  def _set_gear(self, model, factor):
    model.actuator_gear[self._actuator_ids] = (self._nominal_gear
                                               * factor[:, None])

  def before_step(self, physics):
    """Advances the wind and the thrust noise, applies drag and ground effect."""
    model, data = physics.model.ptr, physics.data.ptr
    drawn = self._drawn
    if self._wind:
      self._wind.step(self._control_timestep_s)
      model.opt.wind[:] = self._wind.velocity_m_s
    if drawn.rotor_thrust_noise_frac > 0:
      self._set_gear(model, self._thrust_factor * (
          1.0 + drawn.rotor_thrust_noise_frac
          * self._thrust_noise.standard_normal(len(self._actuator_ids))))
    if self._applies_force:
      data.xfrc_applied[self._body_id] = self._body_wrench(model, data)

  def _body_wrench(self, model, data):
    """Rotor drag and ground effect: (force, torque) at the body's centre."""
    body = self._body_id
    z_axis = data.xmat[body, 2::3]  # The rotation's third column.
    wrench = np.zeros(6)
    drawn = self._drawn
    if drawn.rotor_drag_n_per_m_s > 0:
      mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, body,
                               self._body_velocity, 0)
      wrench[:3] = rotor_drag_force(
          self._body_velocity[3:] - model.opt.wind, z_axis,
          drawn.rotor_drag_n_per_m_s)
    if drawn.ground_effect:
      ids = self._actuator_ids
      thrust_n = data.actuator_force[ids] * model.actuator_gear[ids, 2]
      rotors = data.site_xpos[self._site_ids]
      gain = ground_effect_gain(rotors[:, 2] - self._floor_height_m,
                                self._rotor_radius_m)
      forces = np.outer(thrust_n * (gain - 1.0), z_axis)
      wrench[:3] += forces.sum(0)
      wrench[3:] = np.cross(rotors - data.xipos[body], forces).sum(0)
    return wrench
