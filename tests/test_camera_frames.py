"""The perception cameras' frames: they do not depend on the shadow map's
size, and the agent counts each new one.

The arena keeps its shadow map small, which only the video's cameras use
(arenas/transport.py); a perception frame must be the same, bit for bit, as
with MuJoCo's default map.
"""

import numpy as np
import pytest

from agents import ScriptedAgent
from morph_tasks import environment
from morph_tasks import registry

MUJOCO_DEFAULT_SHADOW_SIZE = 4096


def _frames(conditions, steps=60):
  env = registry.load('paper_box', seed=2, conditions=conditions)
  frames = []
  timestep = env.reset()
  for _ in range(steps):
    frames.append({name: value for name, value in timestep.observation.items()
                   if 'camera' in name})
    timestep = env.step(np.full(env.action_spec().shape, 4.0))
  shadow_size = int(env.physics.model.vis.quality.shadowsize)
  env.close()
  return frames, shadow_size


@pytest.mark.parametrize('conditions', ['ideal', 'realistic'])
def test_perception_frames_do_not_depend_on_the_shadow_map(monkeypatch,
                                                           conditions):
  frames, shadow_size = _frames(conditions)
  assert shadow_size < MUJOCO_DEFAULT_SHADOW_SIZE
  compile_model = environment.Physics.from_mjcf_model.__func__

  def with_default_shadow_map(cls, mjcf_model):
    physics = compile_model(cls, mjcf_model)
    # Before the first render makes the rendering context.
    physics.model.vis.quality.shadowsize = MUJOCO_DEFAULT_SHADOW_SIZE
    return physics

  monkeypatch.setattr(environment.Physics, 'from_mjcf_model',
                      classmethod(with_default_shadow_map))
  default_frames, default_size = _frames(conditions)
  assert default_size == MUJOCO_DEFAULT_SHADOW_SIZE
  assert len(frames) == len(default_frames)
  for frame, default in zip(frames, default_frames):
    assert frame.keys() == default.keys() and frame
    for name in frame:
      assert np.array_equal(frame[name], default[name]), name


def test_a_still_view_counts_once_a_camera_period():
  """The same image is a new frame again once the camera's period has
  passed (a noiseless camera hovering over a still world), not before; a
  changed image is new at once."""
  env = registry.load('paper_box', seed=0, conditions='ideal')
  agent = ScriptedAgent.for_env(env)
  period_s = 1.0 / env.task.sensor_data_sheet.down_camera_hz
  dt_s = env.control_timestep()
  image = np.zeros((4, 4, 3), np.uint8)
  assert agent._is_new_frame(image, 'down', 10.0)
  assert not agent._is_new_frame(image.copy(), 'down', 10.0 + dt_s)
  assert not agent._is_new_frame(image, 'down', 10.0 + period_s - dt_s)
  assert agent._is_new_frame(image, 'down', 10.0 + period_s)
  # The front camera's clock is its own.
  assert agent._is_new_frame(image, 'front', 10.0 + period_s)
  changed = image.copy()
  changed[0, 0, 0] = 1
  assert agent._is_new_frame(changed, 'down', 10.0 + period_s + dt_s)
  env.close()


def test_a_noisy_cameras_same_image_is_the_same_frame():
  env = registry.load('paper_box', seed=0, conditions='realistic')
  agent = ScriptedAgent.for_env(env)
  assert env.task.sensor_data_sheet.camera_noise_sigma_levels > 0
  period_s = 1.0 / env.task.sensor_data_sheet.down_camera_hz
  image = np.zeros((4, 4, 3), np.uint8)
  assert agent._is_new_frame(image, 'down', 10.0)
  assert not agent._is_new_frame(image, 'down', 10.0 + 2 * period_s)
  env.close()
