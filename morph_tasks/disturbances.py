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
from dm_control import mjcf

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
  helicopter rotor in forward flight", ARC R&M 3021 (1955). On plain
  floats: it runs for every rotor every control step.
  """
  height_m = max(height_m,
                 GROUND_EFFECT_MIN_HEIGHT_PER_RADIUS * rotor_radius_m)
  return 1.0 / (1.0 - (rotor_radius_m / (4.0 * height_m)) ** 2)


def rotor_drag_force(air_velocity_m_s, body_z_axis, drag_n_per_m_s):
  """Lumped rotor drag (world frame, N): -k times the in-plane airspeed.

  `air_velocity_m_s` is the vehicle's velocity relative to the air; its
  component along the rotor axis (`body_z_axis`, unit) causes no drag here.
  Three-element sequences in, a list of three floats out.
  """
  ax, ay, az = air_velocity_m_s
  zx, zy, zz = body_z_axis
  along = 0.0 + ax * zx + ay * zy + az * zz  # Summed as `sum` sums floats.
  return [-drag_n_per_m_s * (ax - along * zx),
          -drag_n_per_m_s * (ay - along * zy),
          -drag_n_per_m_s * (az - along * zz)]


class _NoisyGears:
  """The rotors' gears under thrust noise, computed a batch of steps at a time.

  Step k's gear of rotor i is nominal_i * f_i * (1 + noise_frac * n_ki),
  n the stream's standard normal draws, `batch` steps' rows in one draw:
  the same products, element by element, as one step at a time,
  with one copy a step instead of a dozen small numpy and list operations.
  `next` gives the step's gears (a view: copy it out, do not keep it) and
  its thrust gears (the gears' thrust column) as a tuple of floats.
  """

  def __init__(self, random_state, nominal_gear, thrust_factor, noise_frac,
               batch=500):
    self._random_state, self._batch = random_state, batch
    self._nominal_gear = nominal_gear
    self._thrust_factor = np.array(thrust_factor)
    self._noise_frac = noise_frac
    self._nominal_thrust_gear = nominal_gear[:, 2].copy()
    # The batch's steps, taken one by one; the first batch is drawn at the
    # first step.
    self._take = iter(()).__next__

  def next(self):
    try:
      return self._take()
    except StopIteration:
      self._draw_batch()
      return self._take()

  def _draw_batch(self):
    """The next `batch` steps' gears, handed out by `zip`: the thrust gears
    from one flat list of floats, no list a step, so a batch makes no burst
    of objects the garbage collector counts (see `Wind._step_batch`)."""
    rotors = len(self._thrust_factor)
    draws = self._random_state.standard_normal((self._batch, rotors))
    factors = self._thrust_factor * (1.0 + self._noise_frac * draws)
    gears = self._nominal_gear * factors[:, :, None]
    thrust_gears = iter((self._nominal_thrust_gear * factors).ravel().tolist())
    self._take = zip(gears, zip(*[thrust_gears] * rotors)).__next__


class Wind:
  """A mean wind of random horizontal direction plus gusts, per axis.

  The gusts are Ornstein-Uhlenbeck processes stepped exactly: over a step
  dt, x' = a x + sigma sqrt(1 - a^2) n with a = exp(-dt / T), so they keep
  their standard deviation sigma and correlation exp(-t / T) at any step.
  """

  def __init__(self, mean_speed_m_s, gust_sigma_m_s, gust_time_constant_s,
               random_state, dt_s, batch=500):
    heading = random_state.uniform(0.0, 2.0 * np.pi)
    # The state as Python floats: it steps every control step, where
    # numpy's per-call cost on 3-vectors would be most of the work.
    self._mean_m_s = (mean_speed_m_s * np.array(
        [math.cos(heading), math.sin(heading), 0.0])).tolist()
    sigma_m_s = gust_sigma_m_s * np.array(
        [1.0, 1.0, GUST_VERTICAL_SIGMA_RATIO])
    # Started in its stationary distribution: no transient at take-off.
    gust_m_s = (sigma_m_s * random_state.standard_normal(3)).tolist()
    self._decay = math.exp(-dt_s / gust_time_constant_s)
    self._kick_m_s = (sigma_m_s * math.sqrt(1.0 - self._decay ** 2)).tolist()
    self._random_state, self._batch = random_state, batch
    # Steps are worked out a batch at a time (`_step_batch`) and taken one
    # by one (`_take`, raising StopIteration when the batch is used up);
    # before the first step, the start alone.
    self._now_m_s = tuple(m + g for m, g in zip(self._mean_m_s, gust_m_s))
    self._take = iter(()).__next__
    self._gust_m_s = gust_m_s  # The gusts at the batch's last step.

  @property
  def velocity_m_s(self):
    """The air's velocity now (world frame)."""
    return np.array(self._now_m_s)

  def step(self):
    """Advances the gusts by one step of `dt_s`; returns `velocity_m_s`
    as a tuple of three floats: they are written into `opt.wind` one by
    one, cheaper than a view's copy, and the rotor drag reads them as they
    are."""
    try:
      self._now_m_s = self._take()
    except StopIteration:
      self._step_batch()
      self._now_m_s = self._take()
    return self._now_m_s

  def _step_batch(self):
    """The next `batch` steps, each a step of the recursion on the stream's
    normal draws in order (the same floats as one step at a time), in one
    draw and one loop.

    Draws and steps are kept in flat lists of floats, three a step, and
    handed out by `zip` as tuples: no list a step, so a batch makes no
    burst of hundreds of objects the garbage collector counts (each burst
    could start a collection, billed to the step that made it).
    """
    decay = self._decay
    kick_x, kick_y, kick_z = self._kick_m_s
    mean_x, mean_y, mean_z = self._mean_m_s
    gust_x, gust_y, gust_z = self._gust_m_s
    draws = iter(self._random_state.standard_normal(
        (self._batch, 3)).ravel().tolist())
    steps = []
    append = steps.append
    for n_x, n_y, n_z in zip(draws, draws, draws):
      gust_x = decay * gust_x + kick_x * n_x
      gust_y = decay * gust_y + kick_y * n_y
      gust_z = decay * gust_z + kick_z * n_z
      append(mean_x + gust_x)
      append(mean_y + gust_y)
      append(mean_z + gust_z)
    self._gust_m_s = [gust_x, gust_y, gust_z]
    steps = iter(steps)
    self._take = zip(steps, steps, steps).__next__


class WorldDisturbances:
  """Applies the disturbances of one episode to the vehicle's physics."""

  def __init__(self, vehicle, rotor_radius_m, control_timestep_s):
    self._vehicle = vehicle
    self._rotor_radius_m = rotor_radius_m
    self._control_timestep_s = control_timestep_s
    self._bound_model = None
    self._bound_data = None
    self._wind = None

  def bind(self, physics, floor_height_m):
    """Reads the model's ids and nominal rotor gears once per compile."""
    model = physics.model.ptr
    if model is self._bound_model:
      return  # The same model, maybe varied already: keep its nominals.
    self._bound_model = model
    self._bound_data = None  # Its views use this model's ids.
    self._floor_height_m = floor_height_m
    self._actuator_ids = _index(
        physics.bind(self._vehicle.thrust_actuators).element_id)
    self._site_ids = _index(physics.bind(self._vehicle.thrust_sites).element_id)
    self._body_id = int(physics.bind(self._vehicle.body).element_id)
    self._nominal_gear = model.actuator_gear[self._actuator_ids].copy()
    self._has_rotor_lag = bool(
        (model.actuator_dyntype[self._actuator_ids]
         != mujoco.mjtDyn.mjDYN_NONE).all())
    self._free_joint_dof = int(physics.bind(
        mjcf.get_frame_freejoint(self._vehicle.mjcf_model)).dofadr)
    # Views into the model: written in place every control step.
    self._wind_view = model.opt.wind
    # The rotors' gears: a view into the model if their ids are contiguous.
    self._gear_in_model = isinstance(self._actuator_ids, slice)
    self._gear = (model.actuator_gear[self._actuator_ids]
                  if self._gear_in_model
                  else np.zeros_like(self._nominal_gear))
    self._gear_factor = np.zeros((len(self._nominal_gear), 1))
    self._nominal_thrust_gear = self._nominal_gear[:, 2].tolist()
    self._rotors = len(self._nominal_gear)

  def initialize_episode(self, physics, drawn):
    """Sets the episode's air, rotors and wind; call after the poses."""
    model, data = physics.model.ptr, physics.data.ptr
    tau_s = drawn.rotor_time_constant_s
    if tau_s > 0 and not self._has_rotor_lag:
      raise ValueError(f'rotor_time_constant_s={tau_s!r} needs a vehicle '
                       'built with rotor lag (rotor_time_constant_s > 0)')
    if self._has_rotor_lag:
      model.actuator_dynprm[self._actuator_ids, 0] = tau_s
    rotors = self._rotors
    spread = drawn.rotor_thrust_spread_frac
    self._thrust_factor = (1.0 + drawn.stream('rotor_spread').uniform(
        -spread, spread, rotors)).tolist()
    self._set_gear(model, self._thrust_factor)
    self._noisy_gears = None
    if drawn.rotor_thrust_noise_frac > 0:
      self._noisy_gears = _NoisyGears(
          drawn.stream('rotor_noise'), self._nominal_gear, self._thrust_factor,
          drawn.rotor_thrust_noise_frac)
    model.opt.density = drawn.air_density_kg_m3
    model.opt.viscosity = drawn.air_viscosity_pa_s
    self._wind = None
    if drawn.wind_mean_speed_m_s > 0 or drawn.wind_gust_sigma_m_s > 0:
      self._wind = Wind(drawn.wind_mean_speed_m_s, drawn.wind_gust_sigma_m_s,
                        drawn.wind_gust_time_constant_s,
                        drawn.stream('wind'), self._control_timestep_s)
    self._wind_view[:] = self.wind_m_s
    self._wind_now_m_s = self._wind_view.tolist()  # What the drag reads.
    data.xfrc_applied[self._body_id] = 0.0
    self._rotor_drag_n_per_m_s = drawn.rotor_drag_n_per_m_s
    self._ground_effect = drawn.ground_effect
    self._applies_force = self._rotor_drag_n_per_m_s > 0 or self._ground_effect

  @property
  def wind_m_s(self):
    """The air's velocity now (world frame, m/s): the world's, not the agent's."""
    return self._wind.velocity_m_s if self._wind else np.zeros(3)

  def _set_gear(self, model, factor):
    """Each rotor's nominal gear times its factor (a list of floats)."""
    self._gear_factor[:, 0] = factor
    np.multiply(self._nominal_gear, self._gear_factor, out=self._gear)
    self._write_gear(model)
    self._thrust_gear = [g * f for g, f in zip(self._nominal_thrust_gear,
                                               factor)]

  def _write_gear(self, model):
    """Puts `_gear` into the model, where it is not a view into it already."""
    if not self._gear_in_model:
      model.actuator_gear[self._actuator_ids] = self._gear

  def _bind_data(self, data):
    """Views into `data` of what the wrench reads and writes, made once per
    MjData: a view reads the current state; building one costs more than
    the arithmetic it feeds."""
    self._bound_data = data
    body, dof = self._body_id, self._free_joint_dof
    self._z_axis_view = data.xmat[body, 2::3]  # The rotation's third column.
    self._linear_velocity_view = data.qvel[dof:dof + 3]
    self._centre_view = data.xipos[body]
    self._wrench_view = data.xfrc_applied[body]
    self._rotor_forces = _reader(data.actuator_force, self._actuator_ids)
    self._rotor_positions = _reader(data.site_xpos, self._site_ids)

  def before_step(self, physics):
    """Advances the wind and the thrust noise, applies drag and ground effect."""
    data = physics.data.ptr
    if data is not self._bound_data:
      self._bind_data(data)
    if self._wind:
      wind = self._wind_view
      self._wind_now_m_s = wind[0], wind[1], wind[2] = self._wind.step()
    if self._noisy_gears is not None:
      gear, self._thrust_gear = self._noisy_gears.next()
      self._gear[:] = gear
      if not self._gear_in_model:
        self._write_gear(physics.model.ptr)
    if self._applies_force:
      # Element by element: cheaper than converting a list into the view.
      wrench = self._wrench_view
      (wrench[0], wrench[1], wrench[2], wrench[3], wrench[4],
       wrench[5]) = self._body_wrench()

  def _body_wrench(self):
    """Rotor drag and ground effect: (force, torque) at the body's centre.

    On plain floats: numpy's per-call overhead on 3- and 4-vectors would
    cost as much as the physics step. Six floats, a tuple.
    """
    z_axis = zx, zy, zz = self._z_axis_view.tolist()
    force_x = force_y = force_z = 0.0
    if self._rotor_drag_n_per_m_s > 0:
      # The free joint's linear velocity: the body origin's, world frame.
      vx, vy, vz = self._linear_velocity_view.tolist()
      wx, wy, wz = self._wind_now_m_s  # The floats in `opt.wind`.
      force_x, force_y, force_z = rotor_drag_force(
          (vx - wx, vy - wy, vz - wz), z_axis, self._rotor_drag_n_per_m_s)
    if not self._ground_effect:
      return force_x, force_y, force_z, 0.0, 0.0, 0.0
    cx, cy, cz = self._centre_view.tolist()
    floor_m, radius_m = self._floor_height_m, self._rotor_radius_m
    min_height_m = GROUND_EFFECT_MIN_HEIGHT_PER_RADIUS * radius_m
    total_n = arm_x = arm_y = arm_z = 0.0
    for actuator_force, gear, (rx, ry, rz) in zip(
        self._rotor_forces(), self._thrust_gear, self._rotor_positions()):
      # `ground_effect_gain(rz - floor_m, radius_m)`, written out: the call
      # would cost a third of the loop.
      height_m = rz - floor_m
      if height_m < min_height_m:
        height_m = min_height_m
      extra_n = actuator_force * gear * (
          1.0 / (1.0 - (radius_m / (4.0 * height_m)) ** 2) - 1.0)
      total_n += extra_n
      arm_x += extra_n * (rx - cx)
      arm_y += extra_n * (ry - cy)
      arm_z += extra_n * (rz - cz)
    # Each rotor's extra thrust e_i z at r_i: the moment is (sum e_i r_i) x z.
    return (force_x + total_n * zx, force_y + total_n * zy,
            force_z + total_n * zz, arm_y * zz - arm_z * zy,
            arm_z * zx - arm_x * zz, arm_x * zy - arm_y * zx)


def _reader(array, ids):
  """A function of no arguments giving `array[ids]` now, as lists: a view's
  `tolist` for a slice, else an index (a copy) at each call."""
  if isinstance(ids, slice):
    return array[ids].tolist
  return lambda: array[ids].tolist()


def _index(ids):
  """A slice for contiguous ids (reads are views), else the id array."""
  ids = np.asarray(ids)
  if np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids))):
    return slice(int(ids[0]), int(ids[0]) + len(ids))
  return ids
