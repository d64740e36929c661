"""Shared pytest setup for the morph-tasks tests, and the world's fixtures."""

# dm_control reads MUJOCO_GL once, when it is first imported: pick the
# headless backend before any test module imports dm_control.
from entities import rendering  # pylint: disable=unused-import  # noqa: F401

import pytest  # pylint: disable=wrong-import-position

import morph_tasks  # pylint: disable=wrong-import-position


@pytest.fixture(scope='module')
def make_env():
  """Builds environments once per module, keyed by task and overrides."""
  cache = {}

  def get(name, **overrides):
    key = (name, tuple(sorted(overrides.items())))
    if key not in cache:
      cache[key] = morph_tasks.load(name, seed=0, **overrides)
    return cache[key]

  yield get
  for env in cache.values():
    env.close()


@pytest.fixture(scope='module')
def paper_env(make_env):
  return make_env('paper_box')
