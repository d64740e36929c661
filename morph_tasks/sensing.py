"""The vehicle's sensors and the brief under the conditions (SPEC.md 8).

The noise models are the world's (`entities.sensor_models`); this module sets
them on the vehicle's observables with dm_control's own mechanisms: each
noise model is the observable's `corruptor`, the latency its `delay` (in
physics steps) and a camera's frame rate its `update_interval`. Under the
ideal conditions no observable gets a corruptor or a delay, so every reading
is the simulator's value, exactly.

The pose source (position, orientation, linear and angular velocity) is an
estimate arriving `pose_latency_s` late: white noise on each, a wandering
bias on the position. The angular velocity is the estimator's bias-corrected
gyro, so it carries the gyro's white noise without its bias. The IMU (gyro,
accelerometer) has white noise of the data sheet's noise density at the
sample rate plus a turn-on bias per axis and no latency. The observation
updater evaluates each of these once per control step (the value the agent
receives), so the sample rate is the control rate.
"""

import numpy as np

from entities import sensor_models
from entities.sensor_observables import camera_update_interval

CAMERAS = ('down', 'front')
POSE = ('position', 'orientation', 'linear_velocity', 'angular_velocity')


def brief_drop_offset_m(drawn):
  """The brief's error on the drop zone's centre: uniform in a disc.

  (0, 0) when `drawn.drop_zone_brief_error_m` is 0 (the ideal brief).
  """
  radius_m = drawn.drop_zone_brief_error_m
  if radius_m <= 0:
    return (0.0, 0.0)
  random_state = drawn.stream('drop_zone_brief')
  r = radius_m * np.sqrt(random_state.uniform())
  angle = random_state.uniform(0.0, 2 * np.pi)
  return (float(r * np.cos(angle)), float(r * np.sin(angle)))


def steps(duration_s, physics_timestep_s):
  """A duration in whole physics steps (the observation updater's unit)."""
  return int(round(duration_s / physics_timestep_s))


class VehicleSensors:
  """Configures the vehicle's observables; new noise models every episode."""

  def __init__(self, observables, conditions, physics_timestep_s,
               control_timestep_s):
    self._observables = observables
    self._conditions = conditions
    self._physics_timestep_s = physics_timestep_s
    self._sample_period_s = control_timestep_s
    self._models = {}
    for obs in observables.proprioception:
      obs.enabled = True
    pose_delay = steps(conditions.pose_latency_s, physics_timestep_s)
    for name in POSE:
      obs = getattr(observables, name)
      obs.delay = pose_delay or None
      if pose_delay:
        # One estimate per control step, at the control step's end; it
        # arrives `pose_delay` later and is read at the next control step
        # from then (a latency counts in whole control steps, as an agent
        # reading at control steps sees it). Otherwise composer plans a
        # sample every physics step and searches out the unseen ones.
        obs.update_interval = steps(control_timestep_s, physics_timestep_s)
    camera_delay = steps(conditions.camera_latency_s, physics_timestep_s)
    for name, pair in observables.cameras.items():
      interval = camera_update_interval(
          getattr(conditions, f'{name}_camera_hz'), physics_timestep_s)
      for obs in pair:
        obs.enabled = True
        obs.update_interval = interval
        obs.delay = camera_delay or None

  def camera_period_s(self, name):
    """Seconds between two frames of camera `name` ('down' or 'front')."""
    return camera_update_interval(
        getattr(self._conditions, f'{name}_camera_hz'),
        self._physics_timestep_s) * self._physics_timestep_s

  @property
  def models(self):
    """This episode's noise model of each observable (None: exact)."""
    return dict(self._models)

  def initialize_episode(self, drawn):
    """Builds this episode's noise models from the drawn conditions.

    Call before the observation updater resets (composer does so after
    `initialize_episode`): it reads each observable's corruptor then.
    """
    models = _models(drawn, self._sample_period_s)
    for name, model in models.items():
      getattr(self._observables, name).corruptor = model
    self._models = models


def _models(drawn, sample_period_s):
  """{observable name: its noise model, or None where the reading is exact}."""
  d = drawn
  sm = sensor_models

  def stream(name):
    return d.stream(f'sensor/{name}')

  gyro_sigma = sm.white_noise_sigma(d.gyro_noise_density_rad_s_rthz,
                                    sample_period_s)
  accel_sigma = sm.white_noise_sigma(d.accel_noise_density_m_s2_rthz,
                                     sample_period_s)
  models = dict(
      position=(d.position_noise_m or d.position_bias_m) and
      sm.PositionEstimate(stream('position'), d.position_noise_m,
                          d.position_bias_m, d.position_bias_time_constant_s,
                          sample_period_s),
      orientation=d.attitude_noise_deg and sm.AttitudeNoise(
          stream('orientation'), np.deg2rad(d.attitude_noise_deg)),
      linear_velocity=d.velocity_noise_m_s and sm.AdditiveNoise(
          stream('linear_velocity'), 3, d.velocity_noise_m_s),
      angular_velocity=gyro_sigma and sm.AdditiveNoise(
          stream('angular_velocity'), 3, gyro_sigma),
      gyro=(gyro_sigma or d.gyro_bias_rad_s) and sm.AdditiveNoise(
          stream('gyro'), 3, gyro_sigma, d.gyro_bias_rad_s),
      accelerometer=(accel_sigma or d.accel_bias_m_s2) and sm.AdditiveNoise(
          stream('accelerometer'), 3, accel_sigma, d.accel_bias_m_s2),
      tip_forces=(d.tip_force_noise_n or d.tip_force_resolution_n) and
      sm.ForcePads(stream('tip_forces'), 4, d.tip_force_noise_n,
                   d.tip_force_resolution_n),
      morph_state=d.tendon_encoder_resolution_rad and sm.Encoder(
          stream('morph_state'), d.tendon_encoder_resolution_rad))
  for camera in CAMERAS:
    colour = (d.camera_noise_sigma_levels or d.camera_exposure_drift_frac
              or d.camera_white_balance_drift_frac)
    models[f'{camera}_camera'] = colour and sm.CameraImage(
        stream(f'{camera}_camera'), d.camera_noise_sigma_levels,
        d.camera_exposure_drift_frac, d.camera_white_balance_drift_frac)
    models[f'{camera}_camera_depth'] = d.depth_noise_m_per_m2 and (
        sm.DepthImage(stream(f'{camera}_camera_depth'),
                      d.depth_noise_m_per_m2))
  # A zero from `and` means exact: no corruptor.
  return {name: model or None for name, model in models.items()}
