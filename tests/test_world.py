"""Tests of the world: registry, vehicle, payload, arena and transport task.

Every check reads the simulator's ground truth (or the environment's time
steps) after driving real episodes, as dm_control's own suite tests do.
"""

import gymnasium
import mujoco
import numpy as np
import pytest
import shimmy
from absl.testing import absltest
from dm_env import test_utils
from gymnasium.utils import env_checker

import morph_tasks
from morph_tasks import registry
from morph_tasks import sensing
from morph_tasks.metrics import arm_radius, footprint_area

from world_support import AIR_POSITION_M, control_steps, weight_n, rotor_action

IMAGE_KEYS = ('quadcopter/down_camera', 'quadcopter/front_camera')
TIP_FORCES_KEY = 'quadcopter/tip_forces'


# -- Helpers ------------------------------------------------------------------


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
  action = rotor_action(weight_n(env) / 4, morph_rad)
  for _ in range(control_steps(seconds)):
    timestep = env.step(action)
  return timestep


def _geom_ids(physics, geoms):
  return set(int(i) for i in np.atleast_1d(physics.bind(geoms).element_id))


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
    for _ in range(control_steps(1.0)):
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
    np.testing.assert_allclose(forces, weight_n(paper_env) / 4, rtol=0.15)


def test_hover_holds_position_and_attitude(paper_env):
  """At 1.5 m with m g / 4 per rotor for 1 s: within 5 cm, upright."""
  env = paper_env
  env.reset()
  vehicle = env.task.vehicle
  vehicle.set_pose(env.physics, position=AIR_POSITION_M,
                   quaternion=(1.0, 0.0, 0.0, 0.0))
  action = rotor_action(weight_n(env) / 4)
  for _ in range(control_steps(1.0)):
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
    action = rotor_action(weight_n(env) / 8)
    for _ in range(control_steps(1.0)):
      timestep = env.step(action)
    forces = timestep.observation[TIP_FORCES_KEY]
    assert np.all(forces > 0.0)
    assert forces.sum() == pytest.approx(weight_n(env) / 2, rel=0.15)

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
