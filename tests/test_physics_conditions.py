"""The world's physics under conditions: rotors, air, wind, calibration, contact.

Each test shows one effect acting, with numbers, through the task's own
machinery (`morph_tasks.load` and its hooks).
"""

import math

import mujoco
import numpy as np
import pytest
from dm_control import mjcf

import morph_tasks
from entities import quadcopter
from entities.payloads import FLUID_BLUNT_DRAG_COEF
from morph_tasks import disturbances


def _load(conditions, name='paper_sphere', seed=3):
  env = morph_tasks.load(name, seed=seed, conditions=conditions)
  env.reset()
  return env


def _body_id(env, element):
  return int(env.physics.bind(element).element_id)


# -- Rotors -----------------------------------------------------------------

def test_thrust_step_response_has_the_drawn_time_constant():
  env = _load('realistic')
  physics, task = env.physics, env.task
  tau_s = task.drawn_conditions.rotor_time_constant_s
  assert 0.03 <= tau_s <= 0.05
  ids = np.array(physics.bind(task.vehicle.thrust_actuators).element_id)
  np.testing.assert_array_equal(physics.model.actuator_dynprm[ids, 0], tau_s)
  step_n = 8.0
  physics.data.ctrl[ids] = step_n
  times, forces = [0.0], [0.0]
  start = physics.data.time
  for _ in range(100):
    physics.step()
    times.append(physics.data.time - start)
    forces.append(float(physics.data.actuator_force[ids[0]]))
  # A first-order lag reaches 1 - 1/e of the step after one time constant.
  measured_s = np.interp(step_n * (1 - math.exp(-1)), forces, times)
  assert measured_s == pytest.approx(tau_s, rel=0.10)
  assert forces[-1] == pytest.approx(step_n, rel=1e-3)


def test_rotor_spread_and_noise_scale_thrust_and_yaw_torque_together():
  env = _load('harsh')
  physics, task = env.physics, env.task
  ids = np.array(physics.bind(task.vehicle.thrust_actuators).element_id)
  gears = []
  for _ in range(200):  # Control steps, without the physics in between.
    task.before_step(physics, np.array([5.0] * 4 + [0.0]),
                     np.random.RandomState(0))
    gears.append(physics.model.actuator_gear[ids].copy())
  gears = np.array(gears)
  thrust, yaw = gears[:, :, 2], gears[:, :, 5]
  nominal_yaw = -np.array(quadcopter.ROTOR_SPIN) * (
      task.vehicle.geometry.yaw_torque_per_thrust_m)
  np.testing.assert_allclose(yaw, thrust * nominal_yaw, rtol=1e-12)
  spread = task.drawn_conditions.rotor_thrust_spread_frac
  noise = task.drawn_conditions.rotor_thrust_noise_frac
  means = thrust.mean(0)
  # Each rotor off nominal within the spread; its noise the preset's, to 20 %
  # on 200 samples.
  assert np.all(np.abs(means - 1.0) <= spread + 4 * noise / math.sqrt(200))
  assert np.ptp(means) > noise
  np.testing.assert_allclose(thrust.std(0) / means, noise, rtol=0.2)


def test_noisy_gears_are_the_step_by_step_products_across_batches():
  # A batch of steps at a time gives, bit for bit, each step's
  # nominal * factor * (1 + frac * n) on the stream's draws in order.
  nominal = np.arange(1.0, 25.0).reshape(4, 6) / 7.0
  factor, frac = [1.01, 0.98, 1.02, 0.995], 0.02
  gears = disturbances._NoisyGears(np.random.RandomState(3), nominal, factor,
                                   frac, batch=7)
  draws = np.random.RandomState(3).standard_normal((3, 7, 4)).reshape(21, 4)
  for n in draws:
    gear, thrust_gear = gears.next()
    step = [f * (1.0 + frac * d) for f, d in zip(factor, n.tolist())]
    expected = nominal * np.array(step)[:, None]
    assert gear.tobytes() == expected.tobytes()
    assert list(thrust_gear) == [
        g * f for g, f in zip(nominal[:, 2].tolist(), step)]


# -- Air and wind -----------------------------------------------------------

def test_sphere_in_a_steady_wind_feels_its_drag():
  wind_m_s = 2.0
  env = _load(dict(base='realistic', wind_mean_speed_m_s=wind_m_s,
                   wind_gust_sigma_m_s=0.0))
  physics, task = env.physics, env.task
  env.step(np.zeros(5))
  wind = physics.model.opt.wind.copy()
  assert np.linalg.norm(wind) == pytest.approx(wind_m_s)
  assert wind[2] == 0.0
  # The payload held still in the wind: the fluid force on its free joint.
  joint = physics.bind(_payload_free_joint(env))
  physics.data.qvel[joint.dofadr:joint.dofadr + 6] = 0.0
  physics.forward()
  force_n = physics.data.qfrc_fluid[joint.dofadr:joint.dofadr + 3]
  radius_m = task.payload.size_m / 2
  rho = task.drawn_conditions.air_density_kg_m3
  mu = task.drawn_conditions.air_viscosity_pa_s
  # MuJoCo's ellipsoid model for a sphere: blunt drag C rho pi r^2 |v| v plus
  # Stokes' viscous drag 6 pi mu r v (the slender term vanishes: projected
  # and largest areas are equal); C = Cd / 2 of a sphere, Cd 0.47.
  expected_n = (FLUID_BLUNT_DRAG_COEF['sphere'] * rho * math.pi
                * radius_m ** 2 * wind_m_s ** 2
                + 6 * math.pi * mu * radius_m * wind_m_s)
  assert np.linalg.norm(force_n) == pytest.approx(expected_n, rel=0.15)
  # Against the closed form 0.5 rho Cd A v^2 of a sphere, Cd 0.47.
  closed_form_n = 0.5 * rho * 0.47 * math.pi * radius_m ** 2 * wind_m_s ** 2
  assert np.linalg.norm(force_n) == pytest.approx(closed_form_n, rel=0.15)
  # Downwind.
  assert np.dot(force_n, wind) / (np.linalg.norm(force_n) * wind_m_s) > 0.999


def test_fluid_model_on_vehicle_members_and_payload_not_rotor_discs():
  env = _load('realistic')
  model = env.physics.model
  with_fluid = {model.geom(i).name for i in range(model.ngeom)
                if model.geom_fluid[i, 0] > 0}
  vehicle = {g.full_identifier for g in
             env.task.vehicle.mjcf_model.find_all('geom')}
  rotors = {name for name in vehicle if '/rotor_' in name}
  assert len(rotors) == 4
  assert with_fluid == (vehicle - rotors) | {
      env.task.payload.geom.full_identifier}


def _payload_free_joint(env):
  return mjcf.get_frame_freejoint(env.task.payload.mjcf_model)


def test_gusts_have_the_presets_sigma_and_time_constant():
  sigma, tau_s, dt_s = 0.5, 2.0, 0.02
  wind = disturbances.Wind(1.0, sigma, tau_s, np.random.RandomState(0), dt_s)
  samples = []
  for _ in range(200_000):
    wind.step()
    samples.append(wind.velocity_m_s)
  samples = np.array(samples)
  gusts = samples - samples.mean(0)
  assert np.linalg.norm(samples.mean(0)[:2]) == pytest.approx(1.0, abs=0.05)
  np.testing.assert_allclose(
      gusts.std(0), sigma * np.array(
          [1, 1, disturbances.GUST_VERTICAL_SIGMA_RATIO]), rtol=0.10)
  lag = int(tau_s / dt_s)
  correlation = np.mean(gusts[lag:, 0] * gusts[:-lag, 0]) / gusts[:, 0].var()
  assert correlation == pytest.approx(math.exp(-1), abs=0.05)


def test_wind_batches_are_the_step_by_step_recursion():
  # A batch of steps at a time gives, bit for bit, each step's
  # a g + k n on the stream's draws in order, plus the mean.
  sigma, tau_s, dt_s = 0.5, 2.0, 0.02
  wind = disturbances.Wind(1.5, sigma, tau_s, np.random.RandomState(4), dt_s,
                           batch=7)
  stream = np.random.RandomState(4)
  heading = stream.uniform(0.0, 2.0 * np.pi)
  mean = (1.5 * np.array([math.cos(heading), math.sin(heading), 0.0])).tolist()
  scale = sigma * np.array([1.0, 1.0, disturbances.GUST_VERTICAL_SIGMA_RATIO])
  gust = (scale * stream.standard_normal(3)).tolist()
  decay = math.exp(-dt_s / tau_s)
  kick = (scale * math.sqrt(1.0 - decay ** 2)).tolist()
  assert wind.velocity_m_s.tolist() == [m + g for m, g in zip(mean, gust)]
  for n in stream.standard_normal((3, 7, 3)).reshape(21, 3).tolist():
    gust = [decay * g + k * x for g, k, x in zip(gust, kick, n)]
    row = wind.step()
    expected = [m + g for m, g in zip(mean, gust)]
    assert np.array(row).tobytes() == np.array(expected).tobytes()
    assert wind.velocity_m_s.tolist() == expected
    assert wind.velocity_m_s.tobytes() == np.array(expected).tobytes()


def test_rotor_drag_opposes_the_airspeed_in_the_rotor_plane():
  env = _load(dict(base='ideal', rotor_drag_n_per_m_s=0.4))
  physics, task = env.physics, env.task
  body = _body_id(env, task.vehicle.body)
  free = physics.bind(_vehicle_free_joint(env))
  physics.data.qvel[free.dofadr:free.dofadr + 3] = (1.5, -0.5, 2.0)
  physics.forward()
  task.before_step(physics, np.zeros(5), np.random.RandomState(0))
  force = physics.data.xfrc_applied[body, :3]
  # Upright vehicle: the vertical airspeed is along the rotor axis.
  np.testing.assert_allclose(force, (-0.6, 0.2, 0.0), atol=1e-9)


def _vehicle_free_joint(env):
  return mjcf.get_frame_freejoint(env.task.vehicle.mjcf_model)


def test_each_step_writes_the_wind_and_drags_against_it_bit_for_bit():
  # The wind's step into opt.wind, and the rotor drag on the airspeed
  # against that wind: the plain formula's floats, step after step.
  env = _load(dict(base='realistic', ground_effect=False))
  physics, task = env.physics, env.task
  body = _body_id(env, task.vehicle.body)
  free = physics.bind(_vehicle_free_joint(env))
  drag = task.drawn_conditions.rotor_drag_n_per_m_s
  assert drag > 0 and task.drawn_conditions.wind_gust_sigma_m_s > 0
  winds = set()
  for step in range(600):  # Past a batch of the wind's steps.
    env.step(np.array([6.0] * 4 + [0.0]))
    physics.data.qvel[free.dofadr:free.dofadr + 3] = (
        math.sin(step), math.cos(step), 0.3)
    task.before_step(physics, np.zeros(5), np.random.RandomState(0))
    wind = physics.model.opt.wind
    assert wind.tobytes() == task._disturbances.wind_m_s.tobytes()  # pylint: disable=protected-access
    velocity = physics.data.qvel[free.dofadr:free.dofadr + 3].tolist()
    z_axis = physics.data.xmat[body, 2::3].tolist()
    expected = disturbances.rotor_drag_force(
        [v - w for v, w in zip(velocity, wind.tolist())], z_axis, drag)
    assert physics.data.xfrc_applied[body, :3].tobytes() == np.array(
        expected).tobytes()
    winds.add(wind.tobytes())
  assert len(winds) == 600  # A new wind every step.


def test_ground_effect_raises_thrust_near_the_floor():
  geometry = quadcopter.VehicleGeometry()
  gain = [disturbances.ground_effect_gain(z, geometry.rotor_radius_m)
          for z in (0.035, 0.07, 0.14, 0.5, 2.0)]
  np.testing.assert_allclose(gain, [4 / 3, 1 / (1 - 1 / 16), 1 / (1 - 1 / 64),
                                    1 / (1 - (0.07 / 2.0) ** 2),
                                    1 / (1 - (0.07 / 8.0) ** 2)])
  assert np.all(np.diff(gain) < 0)
  env = _load(dict(base='ideal', ground_effect=True))
  physics, task = env.physics, env.task
  body = _body_id(env, task.vehicle.body)
  free = physics.bind(_vehicle_free_joint(env))
  lifts = []
  heights_m = (0.1, 0.2, 0.5, 1.0)
  for hub_height_m in heights_m:
    physics.data.qpos[free.qposadr + 2] = hub_height_m
    physics.data.ctrl[:4] = 5.0
    physics.forward()
    task.before_step(physics, np.array([5.0] * 4 + [0.0]),
                     np.random.RandomState(0))
    lifts.append(physics.data.xfrc_applied[body, 2])
  rotor_heights = np.array(heights_m) + geometry.rotor_height_m
  expected = [4 * 5.0 * (disturbances.ground_effect_gain(
      z, geometry.rotor_radius_m) - 1) for z in rotor_heights]
  np.testing.assert_allclose(lifts, expected, rtol=1e-9)
  assert lifts[0] > 0.3 and np.all(np.diff(lifts) < 0)


# -- Calibration error ------------------------------------------------------

def _vehicle_mass_and_com(env):
  physics, task = env.physics, env.task
  body = _body_id(env, task.vehicle.body)
  ids = [body] + [_body_id(env, b) for b in task.vehicle.mjcf_model.find_all(
      'body') if _body_id(env, b) != body]
  masses = physics.model.body_mass[ids]
  com = (masses[:, None] * physics.data.xipos[ids]).sum(0) / masses.sum()
  return float(masses.sum()), com - physics.data.xpos[body]


def test_true_vehicle_differs_from_its_data_sheet():
  ideal = _load('ideal')
  ideal_mass, ideal_com = _vehicle_mass_and_com(ideal)
  harsh = _load('harsh')
  calibration = harsh.task.calibration
  assert calibration == ideal.task.calibration  # The data sheet is nominal.
  assert ideal_mass == pytest.approx(calibration.mass_kg, rel=1e-12)
  mass, com = _vehicle_mass_and_com(harsh)
  drawn = harsh.task.drawn_conditions
  assert 0 < abs(mass / calibration.mass_kg - 1) <= drawn.mass_error_frac
  offset = com - ideal_com
  assert np.all(np.abs(offset) <= drawn.com_offset_m + 1e-3)
  assert np.linalg.norm(offset) > 1e-3
  cameras = [harsh.task.vehicle.down_camera, harsh.task.vehicle.front_camera]
  moved = harsh.physics.bind(cameras).pos - ideal.physics.bind(cameras).pos
  assert np.all(np.abs(moved) <= drawn.camera_mount_offset_m)
  turned = [_angle_deg(a, b) for a, b in zip(
      harsh.physics.bind(cameras).quat, ideal.physics.bind(cameras).quat)]
  assert all(0 < t <= drawn.camera_mount_angle_error_deg * math.sqrt(3)
             for t in turned)


def _angle_deg(quat_a, quat_b):
  return math.degrees(2 * math.acos(min(1.0, abs(float(np.dot(quat_a,
                                                              quat_b))))))


def test_inertia_error_scales_the_vehicles_inertia():
  env = _load(dict(base='ideal', inertia_error_frac=0.2), seed=5)
  error_inertia = _composite_inertia_trace(env)
  nominal = float(np.sum(env.task.calibration.inertia_kgm2))
  ratio = error_inertia / nominal
  assert 0.01 < abs(ratio - 1) <= 0.2 * 1.15
  mass, _ = _vehicle_mass_and_com(env)
  assert mass == pytest.approx(env.task.calibration.mass_kg, rel=1e-9)


def _composite_inertia_trace(env):
  physics, task = env.physics, env.task
  body = _body_id(env, task.vehicle.body)
  total = 0.0
  ids = [body] + [_body_id(env, b) for b in task.vehicle.mjcf_model.find_all(
      'body') if _body_id(env, b) != body]
  masses = physics.model.body_mass[ids]
  com = (masses[:, None] * physics.data.xipos[ids]).sum(0) / masses.sum()
  for i, m in zip(ids, masses):
    d = physics.data.xipos[i] - com
    total += physics.model.body_inertia[i].sum() + 2 * m * d @ d
  return total


# -- Payload contact --------------------------------------------------------

@pytest.mark.parametrize('conditions, rolls', [('ideal', True),
                                              ('realistic', False)])
def test_a_rolling_sphere_comes_to_rest_on_a_real_floor(conditions, rolls):
  env = _load(dict(base=conditions, wind_mean_speed_m_s=0.0,
                   wind_gust_sigma_m_s=0.0))
  physics, task = env.physics, env.task
  free = physics.bind(_payload_free_joint(env))
  start = physics.data.qpos[free.qposadr:free.qposadr + 2].copy()
  speed_m_s = 0.5
  physics.data.qvel[free.dofadr + 1] = speed_m_s
  physics.data.qvel[free.dofadr + 3] = -speed_m_s / (task.payload.size_m / 2)
  for _ in range(int(3.0 / physics.timestep())):
    physics.step()
  payload_geom = int(physics.bind(task.payload.geom).element_id)
  floor_contacts = [c for c in physics.data.contact
                    if payload_geom in (c.geom1, c.geom2)]
  assert len(floor_contacts) == 1
  # MuJoCo's rolling friction needs the contact's 6 dimensions.
  assert floor_contacts[0].dim == (4 if rolls else 6)
  speed = np.linalg.norm(physics.data.qvel[free.dofadr:free.dofadr + 2])
  if rolls:
    assert speed > 0.45  # Rolling without resistance keeps going.
  else:
    # Rolling friction 3 mm: deceleration (5/7) g mu_r / r, at rest in
    # 0.5 m/s / (0.21 m/s^2) = 2.4 s, within about 0.6 m.
    assert speed < 0.02
    travel = np.linalg.norm(
        physics.data.qpos[free.qposadr:free.qposadr + 2] - start)
    assert travel < 0.8


def test_a_box_on_the_floor_needs_no_rolling_friction():
  env = _load('realistic', name='paper_box')
  # A box lies on a face: its floor contacts keep 4 dimensions.
  assert list(env.physics.model.pair_dim) == [4]
  cylinder = _load('realistic', name='paper_cylinder')
  assert list(cylinder.physics.model.pair_dim) == [6]


# -- Determinism and the ideal world ---------------------------------------

def _qpos_after_random_actions(conditions, seed, steps=40):
  env = morph_tasks.load('paper_box', seed=seed, conditions=conditions)
  actions = np.random.RandomState(99)
  qpos = []
  for _ in range(2):  # Two episodes: the second one redraws its conditions.
    env.reset()
    for _ in range(steps):
      env.step(np.append(actions.uniform(4.0, 5.5, 4), actions.uniform(0, 1)))
    qpos.append(env.physics.data.qpos.copy())
  return np.concatenate(qpos)


@pytest.mark.parametrize('conditions', ['ideal', 'realistic', 'harsh'])
def test_same_seed_same_episode_bit_for_bit(conditions):
  first = _qpos_after_random_actions(conditions, seed=11)
  np.testing.assert_array_equal(first,
                                _qpos_after_random_actions(conditions, 11))
  if conditions != 'ideal':  # Under ideal a paper world has nothing to draw.
    assert not np.array_equal(first,
                              _qpos_after_random_actions(conditions, 12))


def test_episodes_of_a_fixed_world_draw_their_own_conditions():
  env = morph_tasks.load('paper_box', seed=2, conditions='realistic')
  env.reset()
  first = env.task.drawn_conditions
  env.reset()
  assert env.task.drawn_conditions != first


def test_ideal_model_is_todays():
  env = _load('ideal')
  model = env.physics.model
  assert model.na == 0
  assert np.all(model.actuator_dyntype == mujoco.mjtDyn.mjDYN_NONE)
  assert model.opt.density == 0 and model.opt.viscosity == 0
  np.testing.assert_array_equal(model.opt.wind, 0.0)
  assert np.all(model.geom_fluid[:, 0] == 0)  # No ellipsoid fluid model.
  payload = env.physics.bind(env.task.payload.geom)
  assert payload.condim == 4 and model.npair == 0
  for _ in range(20):
    env.step(np.array([5.0] * 4 + [0.5]))
  np.testing.assert_array_equal(env.physics.data.xfrc_applied, 0.0)
  np.testing.assert_array_equal(model.actuator_gear[:4, 2], 1.0)


def test_mass_error_keeps_the_centre_of_mass_right():
  env = morph_tasks.load('paper_box', seed=5, conditions=dict(
      base='ideal', mass_error_frac=0.1))
  env.reset()
  physics = env.physics
  model, data = physics.model, physics.data
  root = int(physics.bind(env.task.vehicle.body).element_id)
  ids = [b for b in range(model.nbody) if b == root
         or quadcopter._is_descendant(model, b, root)]
  masses = model.body_mass[ids]
  assert abs(masses.sum() / env.task.calibration.mass_kg - 1) > 1e-3
  mujoco.mj_forward(model.ptr, data.ptr)
  expected = (masses[:, None] * data.xipos[ids]).sum(0) / masses.sum()
  np.testing.assert_allclose(data.subtree_com[root], expected, atol=1e-9)
  assert model.body_subtreemass[root] == pytest.approx(masses.sum())

