"""The project's observation updater gives composer's readings, bit for bit.

Two ways: synthetic observables driven through both updaters with every
kind of schedule composer knows (delays, update intervals, buffers,
variations, corruptors drawing from the random state); and whole episodes
of the task with both updaters, the same seed and actions, the cameras on.
"""

import collections
import types

import numpy as np
import pytest
from dm_control import composer
from dm_control.composer import variation
from dm_control.composer.observation import observable
from dm_control.composer.observation import updater as composer_updater

from entities import sensor_models
from morph_tasks import observation_updater
from morph_tasks import registry

STEPS_PER_CONTROL_STEP = 5


class _Clock:
  """What the synthetic observables read: a step count, as a physics."""

  def __init__(self):
    self.step = 0

  def suppress_physics_errors(self):
    return _NoErrors()


class _NoErrors:

  def __enter__(self):
    return self

  def __exit__(self, *exc):
    return False


def _noisy(value, random_state):
  return value + random_state.standard_normal(np.shape(value))


def _observables():
  """Observables of every schedule composer handles, fresh each call."""
  def reading(scale):
    return lambda clock: np.array([scale * clock.step, -clock.step], float)

  specs = collections.OrderedDict(
      plain={},
      plain_buffered=dict(buffer_size=3),
      delayed=dict(delay=3),
      delayed_long=dict(delay=12, buffer_size=2),
      slow=dict(update_interval=7),
      slow_delayed=dict(update_interval=4, delay=6),
      camera_like=dict(update_interval=25, delay=10),
      pose_like=dict(update_interval=5, delay=5),
      every_other=dict(update_interval=10, delay=7, buffer_size=2),
      drawn_interval=dict(update_interval=variation.distributions.UniformInteger(
          1, 6)),
      drawn_delay=dict(delay=variation.distributions.UniformInteger(0, 8),
                       buffer_size=2),
      corrupted=dict(corruptor=_noisy),
      corrupted_delayed=dict(corruptor=_noisy, delay=2),
      summed=dict(buffer_size=4, aggregator='sum'),
  )
  # Observables whose callable says it returns a new array each call (as
  # the noise models' readers do), kept without a copy.
  new_array_specs = collections.OrderedDict(
      new_arrays={}, new_arrays_pose_like=dict(update_interval=5, delay=5))
  observables = collections.OrderedDict()
  for i, (name, kwargs) in enumerate(specs.items()):
    obs = observable.Generic(reading(i + 1), **kwargs)
    obs.enabled = True
    observables[name] = obs
  for i, (name, kwargs) in enumerate(new_array_specs.items()):
    obs = _NewArrays(reading(len(specs) + i + 1), **kwargs)
    obs.enabled = True
    observables[name] = obs
  return observables


class _NewArrays(observable.Generic):
  """A `Generic` observable whose callable says it returns new arrays."""

  def observation_callable(self, physics, random_state=None):
    read = super().observation_callable(physics, random_state)
    new_array = lambda: read()  # A new array each call, `reading`'s.
    setattr(new_array, sensor_models.RETURNS_NEW_ARRAY, True)
    return new_array


@pytest.mark.parametrize('strip', [True, False])
@pytest.mark.parametrize('pad_with_initial_value', [True, False])
def test_synthetic_observables_read_the_same(strip, pad_with_initial_value):
  clocks, updaters, randoms = [], [], []
  for kind in (composer_updater.Updater, observation_updater.Updater):
    clock = _Clock()
    updater = kind(_observables(), STEPS_PER_CONTROL_STEP, strip,
                   pad_with_initial_value)
    random_state = np.random.RandomState(3)
    updater.reset(clock, random_state)
    clocks.append(clock)
    updaters.append(updater)
    randoms.append(random_state)
  reference, lean = updaters
  assert type(lean) is not type(reference)
  if strip:  # The buffers of one reading, the new arrays kept uncopied.
    buffers = {name: enabled.buffer for name, enabled in
               lean._enabled_structure.items()}  # pylint: disable=protected-access
    assert type(buffers['new_arrays']) is observation_updater._LatestNewReading  # pylint: disable=protected-access
    assert buffers['new_arrays_pose_like']._new_arrays  # pylint: disable=protected-access
    assert not buffers['pose_like']._new_arrays  # pylint: disable=protected-access
  _assert_same(reference.get_observation(), lean.get_observation())
  for control_step in range(120):
    for updater, clock in zip(updaters, clocks):
      updater.prepare_for_next_control_step()
      for _ in range(STEPS_PER_CONTROL_STEP):
        clock.step += 1
        updater.update()
    observation = lean.get_observation()
    _assert_same(reference.get_observation(), observation)
    # What is handed out is the reader's to change: no buffer shares it,
    # and a second read gives the same.
    for value in observation.values():
      value += 1000.0
    _assert_same(reference.get_observation(), lean.get_observation())
    if control_step == 60:  # A new episode mid-way.
      for updater, clock, random_state in zip(updaters, clocks, randoms):
        clock.step = 0
        updater.reset(clock, random_state)
  # The same draws, in the same order.
  assert np.array_equal(randoms[0].get_state()[1], randoms[1].get_state()[1])
  assert randoms[0].get_state()[2] == randoms[1].get_state()[2]


def _assert_same(expected, actual):
  assert list(expected) == list(actual)
  for name in expected:
    a, b = np.asarray(expected[name]), np.asarray(actual[name])
    assert a.dtype == b.dtype and a.shape == b.shape, name
    assert np.array_equal(a, b), name


def _composer_updater_env(task, conditions):
  """The task's environment observed by composer's own updater."""
  env = registry.load(task, seed=5, conditions=conditions)
  # On the instance: every later compile (a procedural world's every reset)
  # makes composer's updater too.
  env._make_observation_updater = types.MethodType(  # pylint: disable=protected-access
      composer.Environment._make_observation_updater, env)  # pylint: disable=protected-access
  return env


@pytest.mark.parametrize('task', ['paper_box', 'random_any'])
@pytest.mark.parametrize('conditions', ['ideal', 'realistic'])
def test_episodes_are_the_same_with_composers_updater(task, conditions):
  reference = _composer_updater_env(task, conditions)
  lean = registry.load(task, seed=5, conditions=conditions)
  first_reference, first_lean = reference.reset(), lean.reset()
  assert type(reference._observation_updater) is composer_updater.Updater  # pylint: disable=protected-access
  assert isinstance(lean._observation_updater, observation_updater.Updater)  # pylint: disable=protected-access
  _assert_same(first_reference.observation, first_lean.observation)
  spec = lean.action_spec()
  # Random thrusts, 3 s an episode (a procedural world compiles anew at the
  # second): the cameras take a few frames each.
  actions = np.random.RandomState(0).uniform(spec.minimum, spec.maximum,
                                             size=(300,) + spec.shape)
  for i, action in enumerate(actions):
    if i == 150:
      expected, actual = reference.reset(), lean.reset()
      assert type(reference._observation_updater) is composer_updater.Updater  # pylint: disable=protected-access
    else:
      expected, actual = reference.step(action), lean.step(action)
    assert expected.step_type == actual.step_type
    assert expected.reward == actual.reward
    _assert_same(expected.observation, actual.observation)
    assert np.array_equal(reference.physics.data.qpos, lean.physics.data.qpos)
