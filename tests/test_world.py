"""Tests of the world: registry, vehicle, payload, arena and transport task.

Every check reads the simulator's ground truth (or the environment's time
steps) after driving real episodes, as dm_control's own suite tests do.
"""

import dataclasses

import gymnasium
import mujoco
import numpy as np
import pytest
import shimmy
from absl.testing import absltest
from dm_control import mjcf
from dm_control.composer.variation import deterministic
from dm_control.composer.variation import distributions
from dm_env import test_utils
from gymnasium.utils import env_checker

import morph_tasks
from arenas.transport import PAPER_LAYOUT, TransportArena, WorldLayout
from arenas.transport import random_layout
from morph_tasks import registry
from morph_tasks import sensing
from morph_tasks.metrics import arm_radius, footprint_area

CONTROL_TIMESTEP_S = 0.02
AIR_POSITION_M = (0.0, 0.0, 1.5)
IMAGE_KEYS = ('quadcopter/down_camera', 'quadcopter/front_camera')
TIP_FORCES_KEY = 'quadcopter/tip_forces'


# -- Helpers ------------------------------------------------------------------


def _steps(seconds):
  return int(round(seconds / CONTROL_TIMESTEP_S))


def _weight_n(env):
  """m g of the vehicle, m from its data sheet, g from the model."""
  return env.task.calibration.mass_kg * -env.physics.model.opt.gravity[2]


def _action(thrust_n, morph_rad=0.0):
  return np.array([thrust_n] * 4 + [morph_rad], dtype=float)


def _tilt_deg(physics, vehicle):
  zz = physics.bind(vehicle.body).xmat[8]
  return float(np.rad2deg(np.arccos(np.clip(zz, -1.0, 1.0))))


def _tips_and_com(physics, vehicle):
  tips = physics.bind(vehicle.tip_points).xpos.copy()
  com = physics.bind(vehicle.body).subtree_com.copy()
  return tips, com


def _tip_radii(tips, com):
  """Each tip's horizontal distance from the vehicle's vertical COM axis."""
  return np.array([arm_radius(tip[None], com) for tip in tips])


def _fly(env, morph_rad, seconds, position=AIR_POSITION_M):
  """Resets, places the vehicle in the air and holds m g / 4 per rotor.

  Returns the last time step; `env.physics` is the episode's physics.
  """
  env.reset()
  env.task.vehicle.set_pose(env.physics, position=position,
                            quaternion=(1.0, 0.0, 0.0, 0.0))
  action = _action(_weight_n(env) / 4, morph_rad)
  for _ in range(_steps(seconds)):
    timestep = env.step(action)
  return timestep


def _geom_ids(physics, geoms):
  return set(int(i) for i in np.atleast_1d(physics.bind(geoms).element_id))


def _corridor_faces(physics, arena):
  """(inner gap width, entrance x, exit x) of the compiled barrier walls."""
  walls = physics.bind(arena.barrier_walls)
  pos, size = walls.xpos, walls.size
  upper, lower = np.argmax(pos[:, 1]), np.argmin(pos[:, 1])
  gap = ((pos[upper, 1] - size[upper, 1]) - (pos[lower, 1] + size[lower, 1]))
  return (float(gap), float(np.max(pos[:, 0] - size[:, 0])),
          float(np.min(pos[:, 0] + size[:, 0])))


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


# -- 1. Every task compiles, resets and steps ---------------------------------


class TestEveryTask:

  @pytest.mark.parametrize('name', morph_tasks.ALL)
  def test_steps_with_random_actions_and_obs_match_spec(self, make_env, name):
    """Random in-spec actions step; observations, rewards match the specs."""
    env = make_env(name)
    obs_spec, action_spec = env.observation_spec(), env.action_spec()
    assert action_spec.shape == (5,)
    random_state = np.random.RandomState(7)
    timestep = env.reset()
    for _ in range(30):
      for key, spec in obs_spec.items():
        value = timestep.observation[key]
        assert value.shape == spec.shape, key
        assert value.dtype == spec.dtype, key
        spec.validate(value)
        assert np.all(np.isfinite(value)), key
      assert set(timestep.observation) == set(obs_spec)
      if not timestep.first():
        assert 0.0 <= timestep.reward <= 1.0
        assert timestep.discount in (0.0, 1.0)
      action = random_state.uniform(action_spec.minimum, action_spec.maximum)
      action_spec.validate(action)
      was_last, timestep = timestep.last(), env.step(action)
      assert timestep.first() == was_last  # A new episode only after LAST.

  @pytest.mark.parametrize('name', morph_tasks.ALL)
  def test_camera_images_are_rendered_uint8(self, make_env, name):
    """Both cameras give uint8 images within bounds; they see the world."""
    env = make_env(name)
    timestep = env.reset()
    spec = env.observation_spec()
    for key in IMAGE_KEYS:
      image = timestep.observation[key]
      assert image.dtype == np.uint8
      assert image.shape == spec[key].shape
      assert image.shape[-1] == 3
      assert spec[key].minimum <= image.min()
      assert image.max() <= spec[key].maximum
    # Hovering before the barrier the front camera sees its blue walls;
    # over the payload the down camera sees red, once they have refreshed.
    world = env.task.world
    front = self._hover_and_look(env, (world.corridor_x_m - 1.2,
                                       world.corridor_centre_y_m, 1.3))
    front = front['quadcopter/front_camera'].astype(int)
    assert np.mean(front[..., 2] > front[..., 0] + 40) > 0.2
    down = self._hover_and_look(env, (world.pickup_x_m, world.pickup_y_m, 1.3))
    down = down['quadcopter/down_camera'].astype(int)
    assert np.mean(down[..., 0] > down[..., 1] + 80) > 0.002

  @staticmethod
  def _hover_and_look(env, position):
    task = env.task
    task.vehicle.set_pose(env.physics, position=position)
    hover = np.append(np.full(4, task.calibration.mass_kg * 9.81 / 4), 0.0)
    slowest_period_s = max(task.sensors.camera_period_s(name)
                           for name in sensing.CAMERAS)
    for _ in range(int(np.ceil(slowest_period_s / env.control_timestep())) + 2):
      timestep = env.step(hover)  # Until both cameras have refreshed.
    return timestep.observation


# -- 2. The dm_env contract ---------------------------------------------------


class _DmEnvContract(test_utils.EnvironmentTestMixin):
  """dm_env's own contract tests, on a short action sequence that crashes."""
  task_name = None

  def make_object_under_test(self):
    return morph_tasks.load(self.task_name, seed=0)

  def make_action_sequence(self):
    # Full thrust on the two left rotors only: the vehicle rolls past the
    # tilt limit in about 16 steps, so the end-of-episode contract is
    # exercised too (LAST, then FIRST).
    spec = self.environment.action_spec()
    action = spec.minimum.copy()
    action[:2] = spec.maximum[:2]
    for _ in range(25):
      yield action


class TestDmEnvContractPaperBox(_DmEnvContract, absltest.TestCase):
  task_name = 'paper_box'


class TestDmEnvContractRandomAny(_DmEnvContract, absltest.TestCase):
  task_name = 'random_any'


# -- 3. Gymnasium -------------------------------------------------------------


# Unbounded sensor readings and newton-valued thrusts are by design.
@pytest.mark.filterwarnings('ignore:.*Box (action|observation) space')
def test_gymnasium_env_checker_passes():
  """Through shimmy, gymnasium's env checker accepts the environment."""
  env = shimmy.DmControlCompatibilityV0(morph_tasks.load('paper_sphere',
                                                          seed=0))
  try:
    assert isinstance(env.action_space, gymnasium.spaces.Box)
    assert env.action_space.shape == (5,)
    env_checker.check_env(env, skip_render_check=True)
  finally:
    env.close()


# -- 4. The model -------------------------------------------------------------


class TestModel:

  @pytest.fixture(params=morph_tasks.ALL)
  def env(self, request, make_env):
    env = make_env(request.param)
    env.reset()
    return env

  def test_five_actuators_four_thrusts_and_a_tendon_servo(self, env):
    """4 site thrusters in [0, 15] N and 1 tendon servo in [0, theta_max]."""
    model, vehicle = env.physics.model, env.task.vehicle
    assert model.nu == 5
    thrust = env.physics.bind(vehicle.thrust_actuators)
    morph = env.physics.bind(vehicle.morph_actuator)
    np.testing.assert_array_equal(thrust.trntype, mujoco.mjtTrn.mjTRN_SITE)
    np.testing.assert_allclose(thrust.ctrlrange, [[0.0, 15.0]] * 4)
    assert int(morph.trntype) == mujoco.mjtTrn.mjTRN_TENDON
    assert morph.ctrlrange[0] == 0.0
    assert 1.7 <= morph.ctrlrange[1] <= 2.0
    assert morph.ctrlrange[1] == pytest.approx(
        env.task.calibration.theta_max_rad)
    n_site = np.sum(model.actuator_trntype == mujoco.mjtTrn.mjTRN_SITE)
    n_tendon = np.sum(model.actuator_trntype == mujoco.mjtTrn.mjTRN_TENDON)
    assert (n_site, n_tendon) == (4, 1)
    assert int(morph.trnid[0]) == int(
        env.physics.bind(vehicle.morph_tendon).element_id)

  def test_one_tendon_no_equality_no_mocap(self, env):
    """Exactly one tendon; nothing welds or drives bodies kinematically."""
    model = env.physics.model
    assert model.ntendon == 1
    assert model.neq == 0
    assert model.nmocap == 0

  def test_payload_is_a_free_body_on_the_world(self, env):
    """The payload's body is a child of the world with one free joint."""
    model = env.physics.model
    body_id = int(env.physics.bind(env.task.payload.geom).bodyid)
    assert body_id != 0
    assert model.body_parentid[body_id] == 0
    assert model.body_jntnum[body_id] == 1
    assert (model.jnt_type[model.body_jntadr[body_id]]
            == mujoco.mjtJoint.mjJNT_FREE)
    assert model.body_mocapid[body_id] == -1


# -- 5. Footprint -------------------------------------------------------------


class TestFootprint:

  def test_open_members(self, paper_env):
    """Open: tips 0.60-0.70 m from the axis, footprint 0.80-0.90 m^2."""
    _fly(paper_env, morph_rad=0.0, seconds=1.0)
    tips, com = _tips_and_com(paper_env.physics, paper_env.task.vehicle)
    radii = _tip_radii(tips, com)
    assert np.all((0.60 <= radii) & (radii <= 0.70)), radii
    assert 0.80 <= footprint_area(tips[:, :2]) <= 0.90
    assert 0.60 <= arm_radius(tips, com) <= 0.70

  def test_closed_without_payload(self, paper_env):
    """Fully closed (theta_max) with no payload: footprint <= 0.10 m^2."""
    theta_max = paper_env.task.calibration.theta_max_rad
    _fly(paper_env, morph_rad=theta_max, seconds=1.0)
    tips, com = _tips_and_com(paper_env.physics, paper_env.task.vehicle)
    assert footprint_area(tips[:, :2]) <= 0.10
    assert arm_radius(tips, com) < 0.60

  def test_closing_shrinks_footprint_monotonically(self, paper_env):
    """A larger morph command never gives a larger footprint."""
    theta_max = paper_env.task.calibration.theta_max_rad
    areas = []
    for command in np.linspace(0.0, theta_max, 4):
      _fly(paper_env, morph_rad=command, seconds=0.6)
      tips, _ = _tips_and_com(paper_env.physics, paper_env.task.vehicle)
      areas.append(footprint_area(tips[:, :2]))
    assert np.all(np.diff(areas) <= 1e-6), areas
    assert areas[0] - areas[-1] > 0.5

  @pytest.mark.parametrize('fraction', [0.2, 0.4, 0.6])
  def test_members_close_together(self, paper_env, fraction):
    """At intermediate commands the four tip radii agree within 1 cm."""
    command = fraction * paper_env.task.calibration.theta_max_rad
    _fly(paper_env, morph_rad=command, seconds=0.5)
    tips, com = _tips_and_com(paper_env.physics, paper_env.task.vehicle)
    radii = _tip_radii(tips, com)
    assert np.ptp(radii) <= 0.01, radii
    assert radii.max() < 0.60  # The command did close them.

  def test_payload_size_limit_matches_the_open_cage(self, paper_env):
    """The payload_size override's top equals the simulated open cage span."""
    _fly(paper_env, morph_rad=0.0, seconds=0.5)
    tips, com = _tips_and_com(paper_env.physics, paper_env.task.vehicle)
    tip_radius = paper_env.task.calibration.tip_radius_m
    cage_span = 2 * (arm_radius(tips, com) - tip_radius)
    high = registry.OVERRIDES['payload_size'][1][0].high
    assert high == pytest.approx(cage_span, abs=0.01)


# -- 6. Standing, 7. hover, 8. tip sensors ------------------------------------


class TestStanding:

  @pytest.fixture
  def standing(self, paper_env):
    """The last time step after ~1 s on the floor with zero action."""
    paper_env.reset()
    for _ in range(_steps(1.0)):
      timestep = paper_env.step(np.zeros(5))
    return timestep

  def test_upright_at_standing_height(self, paper_env, standing):
    """Upright (tilt < 5 deg) with the hub 0.4-0.65 m above the floor."""
    del standing
    physics, vehicle = paper_env.physics, paper_env.task.vehicle
    assert _tilt_deg(physics, vehicle) < 5.0
    assert 0.40 <= physics.bind(vehicle.body).xpos[2] <= 0.65
    assert not paper_env.task.progress.crashed

  def test_only_tip_pads_touch_the_floor(self, paper_env, standing):
    """Every vehicle-floor contact is a tip, and all four tips touch."""
    del standing
    physics, task = paper_env.physics, paper_env.task
    floor = int(physics.bind(task.arena.floor_geoms[0]).element_id)
    vehicle_geoms = task.vehicle.mjcf_model.find_all('geom')
    vehicle_ids = _geom_ids(physics, vehicle_geoms)
    touching = set()
    contact = physics.data.contact
    for g1, g2 in zip(contact.geom1, contact.geom2):
      if floor in (g1, g2):
        other = int(g2 if g1 == floor else g1)
        if other in vehicle_ids:
          touching.add(physics.model.id2name(other, 'geom'))
    assert touching == {f'quadcopter/tip_{i}' for i in range(4)}

  def test_each_tip_carries_a_quarter_of_the_weight(self, paper_env, standing):
    """Each tip touch sensor reads about m g / 4."""
    forces = standing.observation[TIP_FORCES_KEY]
    np.testing.assert_allclose(forces, _weight_n(paper_env) / 4, rtol=0.15)


def test_hover_holds_position_and_attitude(paper_env):
  """At 1.5 m with m g / 4 per rotor for 1 s: within 5 cm, upright."""
  env = paper_env
  env.reset()
  vehicle = env.task.vehicle
  vehicle.set_pose(env.physics, position=AIR_POSITION_M,
                   quaternion=(1.0, 0.0, 0.0, 0.0))
  action = _action(_weight_n(env) / 4)
  for _ in range(_steps(1.0)):
    timestep = env.step(action)
    assert not timestep.last()
    drift = env.physics.bind(vehicle.body).xpos - AIR_POSITION_M
    assert np.linalg.norm(drift) < 0.05
    assert _tilt_deg(env.physics, vehicle) < 5.0


class TestTipSensors:

  def test_open_members_in_the_air_read_no_force(self, paper_env):
    """In the air with the members open, every tip force reads ~0."""
    timestep = _fly(paper_env, morph_rad=0.0, seconds=0.5)
    np.testing.assert_allclose(timestep.observation[TIP_FORCES_KEY], 0.0,
                               atol=1e-6)

  def test_tip_forces_follow_the_load(self, paper_env):
    """Standing with rotors carrying half the weight, pads sum to ~m g / 2."""
    env = paper_env
    env.reset()
    action = _action(_weight_n(env) / 8)
    for _ in range(_steps(1.0)):
      timestep = env.step(action)
    forces = timestep.observation[TIP_FORCES_KEY]
    assert np.all(forces > 0.0)
    assert forces.sum() == pytest.approx(_weight_n(env) / 2, rel=0.15)

  def test_member_touching_a_wall_reads_force(self, paper_env):
    """Only the member pressed against the barrier's face reads a force."""
    env = paper_env
    env.reset()
    physics, task = env.physics, env.task
    walls = physics.bind(task.arena.barrier_walls)
    upper = int(np.argmax(walls.xpos[:, 1]))
    face_x = walls.xpos[upper, 0] - walls.size[upper, 0]
    wall_y = float(walls.xpos[upper, 1])
    # Find the open tips' offsets, then put the front tip 1 mm into the face.
    task.vehicle.set_pose(physics, position=(0.0, wall_y, 1.5))
    physics.forward()
    tips = physics.bind(task.vehicle.tip_points).xpos
    front = int(np.argmax(tips[:, 0]))
    reach = tips[front, 0] + task.calibration.tip_radius_m
    task.vehicle.set_pose(physics, position=(face_x - reach + 1e-3, wall_y,
                                             1.5))
    physics.forward()
    forces = physics.bind(task.vehicle.sensors['tip_forces']).sensordata
    assert forces[front] > 0.1
    others = np.delete(forces, front)
    np.testing.assert_allclose(others, 0.0, atol=1e-9)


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
    return env.step(_action(_weight_n(env) / 4))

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
    hover = _action(_weight_n(env) / 4)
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
