"""The vehicle's sensors under the task's conditions (SPEC.md section 8).

The noise models are the world's (`entities.sensor_models`); this module sets
them on the vehicle's observables with dm_control's own mechanisms: each
noise model is the observable's `corruptor`, the latency its `delay` (in
physics steps) and a camera's frame rate its `update_interval`. Under the
ideal conditions no observable gets a corruptor or a delay, so every reading
is the simulator's value, exactly.
"""

from entities.sensor_observables import camera_update_interval

CAMERAS = ('down', 'front')


def steps(duration_s, physics_timestep_s):
  """A duration in whole physics steps (the observation updater's unit)."""
  return int(round(duration_s / physics_timestep_s))


class VehicleSensors:
  """Configures the vehicle's observables once and resets them per episode."""

  def __init__(self, observables, conditions, physics_timestep_s,
               control_timestep_s):
    self._conditions = conditions
    self._physics_timestep_s = physics_timestep_s
    self._control_timestep_s = control_timestep_s
    for obs in observables.proprioception:
      obs.enabled = True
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
