"""The transport task with several payloads, and one payload as before."""

import os

import numpy as np
import pytest

import morph_tasks
from tests.data.record_episodes import EPISODES
from tests.data.record_episodes import replay

RECORDED = os.path.join(os.path.dirname(__file__), 'data',
                        'one_payload_episodes.npz')


@pytest.mark.parametrize('name,seed', EPISODES)
def test_one_payload_episodes_are_those_of_main(name, seed):
  """Bit for bit what main's task (b2a95ea) made of the same actions."""
  recorded = np.load(RECORDED)
  key = f'{name}_{seed}'
  env = morph_tasks.load(name, seed=seed, conditions='ideal')
  qpos, obs, rewards, flags = replay(env, recorded[f'{key}_actions'])
  assert qpos == str(recorded[f'{key}_qpos_sha1'])
  assert obs == str(recorded[f'{key}_obs_sha1'])
  np.testing.assert_array_equal(rewards, recorded[f'{key}_rewards'])
  np.testing.assert_array_equal(flags, recorded[f'{key}_flags'])
