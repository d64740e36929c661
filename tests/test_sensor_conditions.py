"""The sensors under conditions: depth, rates, noise, bias, latency, scenes.

Each test drives real episodes and measures what an observation carries
against the preset's numbers.
"""

import numpy as np
import pytest

import morph_tasks
from entities import sensor_observables
from morph_tasks import sensing

_OBS = 'quadcopter/'
HOVER_POSITION_M = (0.0, 0.0, 1.3)


def _hover_action(env):
  thrust = env.task.calibration.mass_kg * 9.81 / 4
  return np.append(np.full(4, thrust), 0.0)


def _hold(env, position):
  """Puts the vehicle at `position`, level and still (a test stand)."""
  env.task.vehicle.set_pose(env.physics, position=position,
                            quaternion=(1.0, 0.0, 0.0, 0.0))
  env.task.vehicle.set_velocity(env.physics, velocity=np.zeros(3),
                                angular_velocity=np.zeros(3))


# -- Depth and camera rates -----------------------------------------------------


@pytest.fixture(scope='module')
def ideal_env():
  env = morph_tasks.load('paper_box', seed=0)
  yield env
  env.close()


def test_depth_is_exact_under_ideal(ideal_env):
  """Over the bare floor the down camera's z-depth is its height, everywhere."""
  env = ideal_env
  env.reset()
  steps_per_frame = int(round(env.task.sensors.camera_period_s('down')
                              / env.control_timestep()))
  for _ in range(steps_per_frame):
    _hold(env, HOVER_POSITION_M)
    timestep = env.step(_hover_action(env))
  depth = timestep.observation[_OBS + 'down_camera_depth']
  assert depth.dtype == np.float32 and depth.shape == (96, 128, 1)
  camera_height_m = (env.physics.bind(env.task.vehicle.down_camera).xpos[2])
  # The members reach into the corners of the view; the floor fills the rest.
  floor = np.abs(depth - camera_height_m) < 0.01
  assert floor.mean() > 0.5
  np.testing.assert_allclose(np.median(depth[floor]), camera_height_m,
                             atol=1e-3)


def test_colour_and_depth_share_one_render_per_frame(ideal_env, monkeypatch):
  env = ideal_env
  renders = []
  original = sensor_observables._ColourAndDepthCamera.render_colour_and_depth

  def counting(self, *args, **kwargs):
    renders.append(float(env.physics.data.time))
    return original(self, *args, **kwargs)

  monkeypatch.setattr(sensor_observables._ColourAndDepthCamera,
                      'render_colour_and_depth', counting)
  env.reset()
  duration_s = 2.0
  frames = 2  # One of each camera at the reset.
  for name in sensing.CAMERAS:
    frames += int(duration_s / env.task.sensors.camera_period_s(name) + 1e-9)
  for _ in range(int(round(duration_s / env.control_timestep()))):
    _hold(env, HOVER_POSITION_M)
    env.step(_hover_action(env))
  assert len(renders) == frames


@pytest.mark.parametrize('rate_hz', [2.5, 10.0])
def test_down_camera_rate_is_the_conditions(rate_hz):
  """A frame changes exactly when the rate says, while the vehicle climbs."""
  env = morph_tasks.load('paper_box', seed=0, conditions=dict(
      base='ideal', down_camera_hz=rate_hz))
  timestep = env.reset()
  last = timestep.observation[_OBS + 'down_camera_depth']
  changes = []
  for step in range(1, 61):
    _hold(env, (0.0, 0.0, 1.0 + 0.01 * step))
    timestep = env.step(_hover_action(env))
    frame = timestep.observation[_OBS + 'down_camera_depth']
    if not np.array_equal(frame, last):
      changes.append(step)
    last = frame
  steps_per_frame = int(round(1 / (rate_hz * env.control_timestep())))
  assert changes == list(range(steps_per_frame, 61, steps_per_frame))
  env.close()
