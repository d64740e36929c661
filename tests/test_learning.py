"""The learning path: the Gymnasium sub-task, and PPO training after a render."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from gymnasium.utils import env_checker

from agents import hover_align
from entities import rendering


@pytest.mark.parametrize('camera', [False, True])
def test_spaces_hold_what_the_env_returns(camera):
  env = hover_align.HoverAlignEnv(camera=camera, seed=0)
  env_checker.check_env(env, skip_render_check=True)
  obs, _ = env.reset(seed=3)
  assert env.observation_space.contains(obs)
  state = obs['state'] if camera else obs
  assert state.shape == (len(hover_align.STATE_FIELDS),)
  if camera:
    assert obs['image'].shape == hover_align.IMAGE_SHAPE
    assert obs['image'].dtype == np.uint8
  assert env.action_space.shape == (2,)
  # The brief's pickup (2, 0) from the start (0, 0): the offset points there.
  np.testing.assert_allclose(state[:2], [2.0, 0.0], atol=1e-3)


def test_reward_is_minus_the_true_distance_and_episodes_truncate():
  env = hover_align.HoverAlignEnv(seed=0, episode_s=1.0)
  obs, _ = env.reset(seed=0)
  steps = 0
  while True:
    # Toward the pickup, from what the vehicle observes.
    obs, reward, terminated, truncated, info = env.step(
        np.clip(obs[:2] / hover_align.MAX_SETPOINT_OFFSET_M, -1, 1))
    steps += 1
    task = env.composer_env.task
    com, payload = task.log.last('com'), task.log.last('payload')
    assert reward == pytest.approx(-np.hypot(*(com[:2] - payload[:2])))
    assert info['distance_m'] == pytest.approx(-reward)
    if terminated or truncated:
      break
  assert truncated and not terminated
  assert steps == 10  # 1 s of 0.1 s actions.
  assert info['distance_m'] < 2.0 - 0.2  # It flew toward the payload.


def test_bad_arguments_name_the_value_and_range():
  with pytest.raises(ValueError, match=r'max_setpoint_offset_m=0.9.*\(0, 0.6\]'):
    hover_align.HoverAlignEnv(max_setpoint_offset_m=0.9)
  with pytest.raises(ValueError, match=r'action_repeat=0.*\[1, 50\]'):
    hover_align.HoverAlignEnv(action_repeat=0)


# A render first, then PPO: torch's optimizer imports triton (through
# torch._dynamo), whose bundled LLVM crashed the process once Mesa's EGL
# driver had put the system's libLLVM in the global scope (entities/
# rendering.py). A child process, so that the render and the import come in
# that order whatever the other tests imported, and a crash is a failure
# here instead of the end of the test run.
_TRAIN_AFTER_RENDER = textwrap.dedent("""
    import sys
    from agents import hover_align
    from entities import rendering
    env = hover_align.HoverAlignEnv(camera=True, seed=0)
    obs, _ = env.reset(seed=0)
    assert obs['image'].any(), 'no picture rendered'
    assert 'triton' not in sys.modules
    import torch
    torch.set_num_threads(1)  # Threads fight over the 2 cores: 4x slower.
    from stable_baselines3 import PPO
    from stable_baselines3.common import logger
    model = PPO('MultiInputPolicy', env, n_steps=128, batch_size=64,
                n_epochs=1, seed=0, device='cpu')
    # No output formats: otherwise SB3 leaves an empty SB3-<date> folder
    # in the system's temporary directory on every run.
    model.set_logger(logger.Logger(folder=None, output_formats=[]))
    model.learn(total_timesteps=256)
    print('llvm_in_global_scope', rendering.llvm_in_global_scope())
    print('triton_loaded', 'triton._C.libtriton' in sys.modules)
""")


def test_ppo_trains_after_a_render():
  result = subprocess.run(
      [sys.executable, '-c', _TRAIN_AFTER_RENDER],
      capture_output=True, text=True, timeout=240, check=False)
  assert result.returncode == 0, (
      f'exit code {result.returncode} (negative: killed by that signal)\n'
      f'{result.stderr[-3000:]}')
  # The guard is real only if the crash's ingredients were all there:
  # triton loaded after the render and, where Mesa renders (as in this
  # process), the system's LLVM in the global scope.
  assert 'triton_loaded True' in result.stdout, result.stdout
  if rendering.llvm_in_global_scope():
    assert 'llvm_in_global_scope True' in result.stdout, result.stdout
