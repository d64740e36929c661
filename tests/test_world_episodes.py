"""Tests of the world's episodes: overrides, determinism, regeneration,
termination and reward, wall contacts.

Every check reads the simulator's ground truth (or the environment's time
steps) after driving real episodes, as dm_control's own suite tests do.
"""

import dataclasses

import numpy as np
import pytest
from dm_control import mjcf
from dm_control.composer.variation import deterministic
from dm_control.composer.variation import distributions

import morph_tasks
from arenas.transport import PAPER_LAYOUT, TransportArena, WorldLayout
from arenas.transport import random_layout
from morph_tasks import registry

from world_support import AIR_POSITION_M, weight_n, rotor_action


def _corridor_faces(physics, arena):
  """(inner gap width, entrance x, exit x) of the compiled barrier walls."""
  walls = physics.bind(arena.barrier_walls)
  pos, size = walls.xpos, walls.size
  upper, lower = np.argmax(pos[:, 1]), np.argmin(pos[:, 1])
  gap = ((pos[upper, 1] - size[upper, 1]) - (pos[lower, 1] + size[lower, 1]))
  return (float(gap), float(np.max(pos[:, 0] - size[:, 0])),
          float(np.min(pos[:, 0] + size[:, 0])))


# -- 9. Overrides -------------------------------------------------------------


class TestOverrides:

  def test_corridor_geometry(self, make_env):
    """corridor_width / _length / _x set the compiled walls' inner faces."""
    env = make_env('paper_box', corridor_width=0.8, corridor_length=0.5,
                   corridor_x=3.5)
    env.reset()
    gap, entrance, exit_ = _corridor_faces(env.physics, env.task.arena)
    assert gap == pytest.approx(0.8, abs=1e-9)
    assert entrance == pytest.approx(3.5, abs=1e-9)
    assert exit_ == pytest.approx(4.0, abs=1e-9)

  @pytest.mark.parametrize('shape', ['box', 'cylinder', 'sphere'])
  def test_payload_parameters(self, make_env, shape):
    """payload_size / _length / _mass / _friction reach the payload geom."""
    overrides = dict(payload_size=0.25, payload_mass=0.7,
                     payload_friction=0.5)
    if shape == 'cylinder':
      overrides['payload_length'] = 0.4
    env = make_env(f'paper_{shape}', **overrides)
    env.reset()
    geom = env.physics.bind(env.task.payload.geom)
    expected_size = {'box': [0.125, 0.125, 0.125],
                     'cylinder': [0.125, 0.2], 'sphere': [0.125]}[shape]
    np.testing.assert_allclose(geom.size[:len(expected_size)], expected_size)
    assert env.physics.model.body_mass[geom.bodyid] == pytest.approx(0.7)
    assert geom.friction[0] == pytest.approx(0.5)

  def test_pickup_and_drop_locations(self, make_env):
    """pickup_xy places the payload; drop_xy moves the drop zone."""
    env = make_env('paper_box', pickup_xy=(1.8, 0.4), drop_xy=(5.5, -0.6))
    env.reset()
    physics, task = env.physics, env.task
    np.testing.assert_allclose(physics.bind(task.payload.geom).xpos[:2],
                               (1.8, 0.4), atol=1e-6)
    np.testing.assert_allclose(physics.bind(task.arena.drop_zone.geom).xpos[:2],
                               (5.5, -0.6), atol=1e-9)

  def test_an_override_leaves_the_rest_of_the_seeds_world(self):
    """Fixing one factor changes only that factor of a seed's world."""
    free = morph_tasks.load('random_any', seed=5)
    free.reset()
    pinned = morph_tasks.load('random_any', seed=5, corridor_width=0.8)
    pinned.reset()
    changed = {k for k, v in free.task.world.as_dict().items()
               if pinned.task.world.as_dict()[k] != v}
    assert changed == {'corridor_width_m'}

  def test_payload_yaw_turns_the_payload(self, make_env):
    """payload_yaw sets the payload's heading about the vertical."""
    env = make_env('paper_cylinder', payload_yaw=0.4)
    env.reset()
    xmat = env.physics.bind(env.task.payload.geom).xmat.reshape(3, 3)
    # The cylinder's axis lies along its geom z, horizontal.
    axis = xmat[:, 2]
    assert axis[2] == pytest.approx(0.0, abs=1e-6)
    assert np.arctan2(axis[1], axis[0]) == pytest.approx(0.4, abs=1e-6)

  def test_overrides_pin_procedural_draws(self, make_env):
    """On a procedural task an override holds in every episode's draw."""
    env = make_env('random_any', corridor_width=0.8, payload_mass=0.7)
    worlds = []
    for _ in range(3):
      env.reset()
      worlds.append(env.task.world)
      gap, _, _ = _corridor_faces(env.physics, env.task.arena)
      assert gap == pytest.approx(0.8, abs=1e-9)
    assert all(w.corridor_width_m == 0.8 for w in worlds)
    assert all(w.payload_mass_kg == 0.7 for w in worlds)
    assert len({w.pickup_x_m for w in worlds}) == 3  # The rest still varies.

  @pytest.fixture
  def nothing_built(self, monkeypatch):
    """Makes building a task fail, so validation must come first."""

    def fail(*args, **kwargs):
      raise AssertionError('a task was built before the overrides were checked')

    monkeypatch.setattr(registry, 'Transport', fail)

  @staticmethod
  def _range_text(name, index=0):
    allowed = registry.OVERRIDES[name][1][index]
    return [f'{allowed.low:g}', f'{allowed.high:g}']

  @pytest.mark.parametrize('overrides, fragments', [
      (dict(payload_colour='red'),
       ['payload_colour', 'payload_size', 'corridor_width', 'pickup_xy']),
      (dict(payload_mass='heavy'), ['payload_mass', 'number']),
      (dict(corridor_width='wide'), ['corridor_width', 'number']),
      (dict(corridor_width=0.3), ['corridor_width', '0.38']),
      (dict(payload_size=2.0), ['payload_size']),
      (dict(payload_mass=0), ['payload_mass']),
      (dict(payload_mass=-1), ['payload_mass']),
      (dict(pickup_xy=2.0), ['pickup_xy', 'pair']),
      (dict(pickup_xy=(2.0,)), ['pickup_xy', 'pair']),
      (dict(pickup_xy=(2.0, 0.0, 0.0)), ['pickup_xy', 'pair']),
      (dict(payload_yaw=2.0), ['payload_yaw']),
  ])
  def test_bad_override_raises_before_building(self, nothing_built, overrides,
                                               fragments):
    """A bad override raises ValueError naming it and its allowed range."""
    del nothing_built
    with pytest.raises(ValueError) as error:
      morph_tasks.load('paper_box', seed=0, **overrides)
    message = str(error.value)
    (name,) = overrides
    if name in registry.OVERRIDES:
      fragments = fragments + self._range_text(name)
    for fragment in fragments:
      assert fragment in message, (fragment, message)

  def test_corridor_limit_is_the_rotor_frame(self, paper_env):
    """No corridor may be narrower than the rigid rotor frame."""
    low = registry.OVERRIDES['corridor_width'][1][0].low
    frame_width = 2 * paper_env.task.calibration.frame_half_width_m
    assert low == pytest.approx(frame_width, abs=1e-3)

  def test_unknown_task_lists_known_ones(self, nothing_built):
    """An unknown task name raises ValueError listing every known task."""
    del nothing_built
    with pytest.raises(ValueError) as error:
      morph_tasks.load('paper_cube', seed=0)
    message = str(error.value)
    assert 'paper_cube' in message
    for name in morph_tasks.ALL:
      assert name in message

  def test_names_for_tags(self):
    """Tags resolve to their tasks; an unknown tag lists tasks and tags."""
    assert registry.names_for('paper') == (
        'paper_box', 'paper_cylinder', 'paper_sphere')
    assert set(registry.names_for('procedural')) == {
        'random_box', 'random_cylinder', 'random_sphere', 'random_any'}
    assert registry.names_for('random_any') == ('random_any',)
    assert {'paper', 'procedural'} <= set(morph_tasks.TAGS)
    with pytest.raises(ValueError, match='paper_box'):
      registry.names_for('nonsense')


# -- 10. Determinism and regeneration -----------------------------------------


class TestDeterminism:

  def test_same_seed_same_world_bit_for_bit(self):
    """Two loads with seed 3 draw the same world, model, state, observations."""
    env_a = morph_tasks.load('random_any', seed=3)
    env_b = morph_tasks.load('random_any', seed=3)
    try:
      step_a, step_b = env_a.reset(), env_b.reset()
      assert env_a.task.world == env_b.task.world
      model_a, model_b = env_a.physics.model, env_b.physics.model
      for field in ('geom_size', 'geom_pos', 'geom_friction', 'body_mass'):
        assert (getattr(model_a, field).tobytes()
                == getattr(model_b, field).tobytes()), field
      assert (env_a.physics.data.qpos.tobytes()
              == env_b.physics.data.qpos.tobytes())
      spec = env_a.action_spec()
      actions = np.random.RandomState(0).uniform(
          spec.minimum, spec.maximum, size=(12, spec.shape[0]))
      for action in actions:
        step_a, step_b = env_a.step(action), env_b.step(action)
        assert step_a.reward == step_b.reward
        for key in step_a.observation:
          np.testing.assert_array_equal(step_a.observation[key],
                                        step_b.observation[key], err_msg=key)
    finally:
      env_a.close()
      env_b.close()

  def test_different_seeds_different_worlds(self):
    """Seeds 3 and 4 draw different worlds; so do successive episodes."""
    worlds = []
    for seed in (3, 4):
      env = morph_tasks.load('random_any', seed=seed)
      env.reset()
      worlds.append(env.task.world)
      env.reset()
      worlds.append(env.task.world)
      env.close()
    assert len(set(worlds)) == 4

  def test_paper_world_is_fixed(self, make_env):
    """A paper task has the same world in every episode."""
    env = make_env('paper_cylinder')
    env.reset()
    first = env.task.world
    env.reset()
    assert env.task.world == first
    assert first.pickup_x_m == PAPER_LAYOUT.pickup_x_m
    assert first.drop_x_m == PAPER_LAYOUT.drop_x_m
    assert first.payload_shape == 'cylinder'


class TestArenaRegeneration:

  def test_regenerate_follows_a_deterministic_sequence(self):
    """Each regenerate takes the next values and rewrites the geometry."""
    widths = [0.65, 0.75, 0.85]
    lengths = [0.5, 0.7, 0.9]
    entrances = [3.0, 3.1, 3.3]
    drops = [(4.8, 0.2), (5.0, 0.0), (5.2, -0.2)]
    layout = WorldLayout(
        corridor_width_m=deterministic.Sequence(widths),
        corridor_length_m=deterministic.Sequence(lengths),
        corridor_x_m=deterministic.Sequence(entrances),
        drop_x_m=deterministic.Sequence([x for x, _ in drops]),
        drop_y_m=deterministic.Sequence([y for _, y in drops]))
    arena = TransportArena(layout=layout)
    seen = []
    for _ in range(2 * len(widths)):
      # No random state needed: the variations are deterministic.
      arena.regenerate(random_state=None)
      world = arena.current
      index = widths.index(world.corridor_width_m)
      assert world.corridor_length_m == lengths[index]
      assert world.corridor_x_m == entrances[index]
      assert (world.drop_x_m, world.drop_y_m) == drops[index]
      seen.append(index)
      physics = mjcf.Physics.from_mjcf_model(arena.mjcf_model)
      gap, entrance, exit_ = _corridor_faces(physics, arena)
      assert gap == pytest.approx(widths[index], abs=1e-9)
      assert entrance == pytest.approx(entrances[index], abs=1e-9)
      assert exit_ == pytest.approx(entrances[index] + lengths[index],
                                    abs=1e-9)
      np.testing.assert_allclose(
          physics.bind(arena.drop_zone.geom).xpos[:2], drops[index], atol=1e-9)
    # Consecutive regenerations walk the sequence in order, wrapping round.
    assert all((b - a) % len(widths) == 1 for a, b in zip(seen, seen[1:]))

  def test_regenerate_draws_within_the_distribution(self):
    """Random layouts draw every field within its range, from random_state."""
    layout = random_layout(None)
    arena = TransportArena(layout=layout)
    draws = []
    for seed in range(20):
      arena.regenerate(np.random.RandomState(seed))
      draws.append(arena.current)
    for field in dataclasses.fields(WorldLayout):
      distribution = getattr(layout, field.name)
      values = [getattr(world, field.name) for world in draws]
      if isinstance(distribution, distributions.Uniform):
        assert all(distribution.low <= v <= distribution.high for v in values)
        assert len(set(values)) > 1, field.name
    assert {w.payload_shape for w in draws} == {'box', 'cylinder', 'sphere'}
    arena.regenerate(np.random.RandomState(5))
    assert arena.current == draws[5]


# -- 11. Termination and reward -----------------------------------------------


class TestTermination:

  @staticmethod
  def _tilted_step(env, tilt_deg):
    env.reset()
    half = np.deg2rad(tilt_deg) / 2
    env.task.vehicle.set_pose(env.physics, position=AIR_POSITION_M,
                              quaternion=(np.cos(half), np.sin(half), 0, 0))
    return env.step(rotor_action(weight_n(env) / 4))

  @pytest.mark.parametrize('tilt_deg', [65.0, 120.0])
  def test_tilt_past_60_degrees_crashes(self, paper_env, tilt_deg):
    """Tilted past 60 deg: LAST step, discount 0, reason 'crash_tilt'."""
    timestep = self._tilted_step(paper_env, tilt_deg)
    assert timestep.last()
    assert timestep.discount == 0.0
    assert timestep.reward == 0.0
    progress = paper_env.task.progress
    assert progress.crashed
    assert progress.failure_reason == 'crash_tilt'

  def test_moderate_tilt_does_not_end_the_episode(self, paper_env):
    """Tilted 45 deg in the air: the episode goes on with discount 1."""
    timestep = self._tilted_step(paper_env, 45.0)
    assert timestep.mid()
    assert timestep.discount == 1.0
    assert paper_env.task.progress.failure_reason is None

  @pytest.mark.parametrize('name', ['paper_box', 'random_any'])
  def test_reward_stays_in_unit_interval(self, make_env, name):
    """Reward lies in [0, 1] on every step, including through a crash."""
    env = make_env(name)
    spec = env.action_spec()
    random_state = np.random.RandomState(1)
    rewards = []
    env.reset()
    for _ in range(40):
      action = random_state.uniform(spec.minimum, spec.maximum)
      timestep = env.step(action)
      if timestep.reward is not None:
        rewards.append(timestep.reward)
    assert rewards
    assert all(0.0 <= r <= 1.0 for r in rewards), rewards


class TestWallContacts:

  def test_touching_the_barrier_counts_one_contact_per_onset(self, paper_env):
    """Each new touch of a corridor wall counts once; clear flight counts 0."""
    env = paper_env
    env.reset()
    hover = rotor_action(weight_n(env) / 4)
    for _ in range(5):
      env.step(hover)
    assert env.task.wall_contacts == 0
    # The front tip (0.64 m ahead of the hub) into the barrier's face.
    entrance = env.task.world.corridor_x_m
    env.task.vehicle.set_pose(env.physics, position=(entrance - 0.6, 1.0, 1.5))
    env.step(hover)
    assert env.task.wall_contacts == 1
    assert env.task.min_wall_clearance_m < 0.0
    # Pulled back clear and pushed in again: a second onset.
    env.task.vehicle.set_pose(env.physics, position=(entrance - 1.5, 1.0, 1.5))
    env.step(hover)
    env.task.vehicle.set_pose(env.physics, position=(entrance - 0.6, 1.0, 1.5))
    env.step(hover)
    assert env.task.wall_contacts == 2
