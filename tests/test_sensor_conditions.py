"""The sensors under conditions: depth, rates, noise, bias, latency, scenes.

Each test drives real episodes and measures what an observation carries
against the preset's numbers.
"""

import numpy as np
import pytest
from dm_control.composer import observation

import morph_tasks
from entities import sensor_models
from entities import sensor_observables
from morph_tasks import observation_updater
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
  # composer resets the observations twice on an environment's first reset.
  env.reset()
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


# -- Noise and bias of a long standing sample ---------------------------------

STANDING_STEPS = 2000
SETTLE_STEPS = 50


def _standing_sample(conditions, seed=0, steps=STANDING_STEPS):
  """Readings and truths of the vehicle resting on the floor, motors off.

  Returns (observations, truths, env): dicts of (steps, ...) arrays; a truth
  is the simulator's sensor value when the reading is taken.
  """
  env = morph_tasks.load('paper_box', seed=seed, conditions=conditions)
  for obs in env.task.vehicle.observables.vision:
    obs.enabled = False  # Not needed here; rendering would dominate.
  env.reset()
  sensors = env.task.vehicle.sensors
  keys = ('position', 'orientation', 'linear_velocity', 'angular_velocity',
          'gyro', 'accelerometer', 'tip_forces', 'morph_state')
  readings = {k: [] for k in keys}
  truths = {k: [] for k in keys}
  for step in range(SETTLE_STEPS + steps):
    timestep = env.step(np.zeros(5))
    if step < SETTLE_STEPS:
      continue
    for k in keys:
      readings[k].append(np.array(timestep.observation[_OBS + k]))
      truths[k].append(np.array(env.physics.bind(sensors[k]).sensordata))
  return ({k: np.array(v) for k, v in readings.items()},
          {k: np.array(v) for k, v in truths.items()}, env)


def _rotation_angles(q_true, q_read):
  """Per-axis small angles (rad) of the rotation from true to read."""
  w, v = q_true[:, :1], -q_true[:, 1:]  # Conjugates of the true ones.
  rw, rv = q_read[:, :1], q_read[:, 1:]
  vector = w * rv + rw * v + np.cross(v, rv)
  scalar = w * rw - np.sum(v * rv, axis=1, keepdims=True)
  return 2 * vector * np.sign(scalar)


@pytest.fixture(scope='module')
def realistic_standing():
  return _standing_sample('realistic')


def _within(measured, expected, tolerance=0.10):
  assert abs(measured - expected) <= tolerance * expected, (measured, expected)


def test_pose_white_noise_matches_the_preset(realistic_standing):
  readings, truths, env = realistic_standing
  preset = env.task.conditions
  errors = readings['position'] - truths['position']
  # First differences cancel the slow bias: var = 2 sigma^2 (+ 0.1 %).
  _within(np.diff(errors, axis=0).std() / np.sqrt(2), preset.position_noise_m)
  velocity_errors = readings['linear_velocity'] - truths['linear_velocity']
  _within(velocity_errors.std(), preset.velocity_noise_m_s)
  angles = _rotation_angles(truths['orientation'], readings['orientation'])
  _within(np.rad2deg(angles.std()), preset.attitude_noise_deg)


def test_position_bias_wanders_with_the_presets_sigma_and_time():
  """The drift's stationary sigma and its correlation time, measured.

  The preset's 20 s correlation time makes a 40 s sample one drift long,
  too short to measure it; the same model with a 0.1 s time constant is
  measured here (400 correlation times), the preset's own below.
  """
  tau_s = 0.1
  readings, truths, env = _standing_sample(
      dict(base='realistic', position_bias_time_constant_s=tau_s))
  preset = env.task.conditions
  errors = readings['position'] - truths['position']
  errors = errors - errors.mean(axis=0)
  bias_variance = errors.var() - preset.position_noise_m ** 2
  _within(np.sqrt(bias_variance), preset.position_bias_m)
  lag = int(round(tau_s / env.control_timestep()))
  covariance = np.mean(errors[lag:] * errors[:-lag])
  _within(-lag * env.control_timestep() / np.log(covariance / bias_variance),
          tau_s, tolerance=0.2)


def test_gauss_markov_bias_at_the_presets_time_constant():
  """10 000 drifts at once, 20 s correlation, 20 ms samples: the ensemble."""
  preset = morph_tasks.CONDITIONS['realistic']
  tau_s, period_s = preset.position_bias_time_constant_s, 0.02
  bias = sensor_models.GaussMarkovBias(
      np.random.RandomState(0), 10_000, preset.position_bias_m, tau_s,
      period_s)
  start = bias.value.copy()
  _within(start.std(), preset.position_bias_m)
  values = bias.steps(int(round(tau_s / period_s)))
  _within(values[-1].std(), preset.position_bias_m)
  # One correlation time later the correlation is 1/e.
  _within(np.corrcoef(start, values[-1])[0, 1], np.exp(-1.0))


def test_imu_noise_from_the_densities_and_turn_on_biases(realistic_standing):
  readings, truths, env = realistic_standing
  preset, models = env.task.conditions, env.task.sensors.models
  rate_hz = 1 / env.control_timestep()
  for key, density, bias_sigma in (
      ('gyro', preset.gyro_noise_density_rad_s_rthz, preset.gyro_bias_rad_s),
      ('accelerometer', preset.accel_noise_density_m_s2_rthz,
       preset.accel_bias_m_s2)):
    errors = readings[key] - truths[key]
    sigma = density * np.sqrt(rate_hz)
    _within((errors - errors.mean(axis=0)).std(), sigma)
    # The mean error is this episode's turn-on bias.
    np.testing.assert_allclose(errors.mean(axis=0), models[key].bias,
                               atol=4 * sigma / np.sqrt(len(errors)))
    # Turn-on biases over many power-ups have the data sheet's sigma.
    biases = [sensor_models.AdditiveNoise(np.random.RandomState(i), 3, 0.0,
                                          bias_sigma).bias
              for i in range(2000)]
    _within(np.std(biases), bias_sigma)
  # The estimator's angular rate has the gyro's white noise, no bias.
  errors = readings['angular_velocity'] - truths['angular_velocity']
  _within(errors.std(), preset.gyro_noise_density_rad_s_rthz
          * np.sqrt(rate_hz))


def test_tip_pads_and_encoder_quantized(realistic_standing):
  readings, truths, env = realistic_standing
  preset = env.task.conditions
  resolution = preset.tip_force_resolution_n
  pads = readings['tip_forces']
  np.testing.assert_allclose(pads / resolution, np.round(pads / resolution),
                             atol=1e-6)
  assert truths['tip_forces'].min() > 1.0  # Standing: every pad loaded.
  _within((pads - truths['tip_forces']).std(),
          np.hypot(preset.tip_force_noise_n, resolution / np.sqrt(12)))
  # Unloaded pads read zero or more, never less.
  unloaded = sensor_models.ForcePads(np.random.RandomState(0), 4,
                                     preset.tip_force_noise_n, resolution)
  readings_n = np.array([unloaded(np.zeros(4)) for _ in range(1000)])
  assert readings_n.min() == 0.0 and 0.3 < np.mean(readings_n == 0) < 0.7
  step = preset.tendon_encoder_resolution_rad
  morph = readings['morph_state']
  np.testing.assert_allclose(morph / step, np.round(morph / step), atol=1e-6)
  assert np.abs(morph - truths['morph_state']).max() <= step / 2 + 1e-12


# -- Latency ----------------------------------------------------------------------


@pytest.mark.parametrize('preset', ['ideal', 'realistic', 'harsh'])
def test_pose_latency_is_the_presets(preset):
  """A 1 m jump of the vehicle is seen exactly latency / step steps late."""
  env = morph_tasks.load('paper_box', seed=0, conditions=preset)
  for obs in env.task.vehicle.observables.vision:
    obs.enabled = False
  env.reset()
  for _ in range(5):
    _hold(env, HOVER_POSITION_M)
    env.step(_hover_action(env))
  moved = np.add(HOVER_POSITION_M, (1.0, 0.0, 0.0))
  seen_after = None
  for step in range(1, 10):
    _hold(env, moved)
    timestep = env.step(_hover_action(env))
    if timestep.observation[_OBS + 'position'][0] > 0.5:
      seen_after = step
      break
  latency_steps = int(round(env.task.conditions.pose_latency_s
                            / env.control_timestep()))
  # Without latency the jump is seen at the end of the first step.
  assert seen_after == 1 + latency_steps
  env.close()


def test_camera_latency_is_the_presets():
  """Each frame arrives camera_latency_s after the instant it shows."""
  env = morph_tasks.load('paper_box', seed=0, conditions='realistic')
  env.reset()
  last, changes = None, []
  for step in range(1, 85):
    _hold(env, HOVER_POSITION_M)
    timestep = env.step(_hover_action(env))
    frame = timestep.observation[_OBS + 'front_camera_depth']
    if last is not None and not np.array_equal(frame, last):
      changes.append(step)
    last = frame
  period = int(round(env.task.sensors.camera_period_s('front')
                     / env.control_timestep()))
  delay = int(round(env.task.conditions.camera_latency_s
                    / env.control_timestep()))
  assert delay == 2
  assert changes == [period + delay, 2 * period + delay]
  env.close()


# -- Camera noise on a static frame ---------------------------------------------

_EXACT_CAMERAS = dict(base='realistic', camera_noise_sigma_levels=0.0,
                      camera_exposure_drift_frac=0.0,
                      camera_white_balance_drift_frac=0.0,
                      depth_noise_m_per_m2=0.0)


@pytest.fixture(scope='module')
def noisy_and_exact_frames():
  """The same first frames of one seed, with and without camera noise."""
  frames = []
  for conditions in ('realistic', _EXACT_CAMERAS):
    env = morph_tasks.load('paper_box', seed=0, conditions=conditions)
    env.reset()
    steps = int(round(env.task.sensors.camera_period_s('down')
                      / env.control_timestep()))
    steps += int(round(env.task.conditions.camera_latency_s
                       / env.control_timestep()))
    for _ in range(steps):
      _hold(env, HOVER_POSITION_M)
      timestep = env.step(_hover_action(env))
    frames.append((dict(timestep.observation), env))
  return frames


def test_camera_noise_sigma_matches_the_draw(noisy_and_exact_frames):
  (noisy, env), (exact, _) = noisy_and_exact_frames
  drawn = env.task.drawn_conditions
  sigma = drawn.camera_noise_sigma_levels
  low, high = env.task.conditions.camera_noise_sigma_levels
  assert low <= sigma <= high
  for camera in sensing.CAMERAS:
    model = env.task.sensors.models[f'{camera}_camera']
    exposure = drawn.camera_exposure_drift_frac
    balance = drawn.camera_white_balance_drift_frac
    assert np.all(model.gains >= (1 - exposure) * (1 - balance))
    assert np.all(model.gains <= (1 + exposure) * (1 + balance))
    signal = np.minimum(
        exact[_OBS + f'{camera}_camera'] * model.gains, 255.0)
    residual = noisy[_OBS + f'{camera}_camera'] - signal
    # Pixels clear of 0 and 255, which clip the noise.
    unclipped = (signal > 4 * sigma) & (signal < 255 - 4 * sigma)
    assert unclipped.mean() > 0.5
    # Rounding to whole levels adds 1/12 level^2.
    expected = np.sqrt(np.mean(sensor_models.camera_noise_variance(
        signal[unclipped], sigma)) + 1 / 12)
    _within(residual[unclipped].std(), expected)
    assert abs(residual[unclipped].mean()) < 0.1 * sigma


def test_depth_noise_grows_with_range_squared(noisy_and_exact_frames):
  (noisy, env), (exact, _) = noisy_and_exact_frames
  k = env.task.conditions.depth_noise_m_per_m2
  for camera in sensing.CAMERAS:
    depth = exact[_OBS + f'{camera}_camera_depth']
    relative = (noisy[_OBS + f'{camera}_camera_depth'] - depth) / depth ** 2
    _within(relative.std(), k)
  # The front camera sees the floor from under 1 m to beyond 2 m: far
  # pixels are several times noisier than near ones.
  depth = exact[_OBS + 'front_camera_depth']
  error = np.abs(noisy[_OBS + 'front_camera_depth'] - depth)
  assert error[depth > 2.0].mean() > 4 * error[depth < 1.0].mean()


# -- The brief's drop zone --------------------------------------------------------


def test_brief_gives_the_drop_zone_within_its_error():
  offsets = []
  for preset in ('realistic', 'harsh'):
    env = morph_tasks.load('random_box', seed=5, conditions=preset)
    error_m = env.task.conditions.drop_zone_brief_error_m
    for _ in range(10):
      timestep = env.reset()
      world = env.task.world
      brief = timestep.observation['mission_brief']
      offsets.append(np.hypot(brief[2] - world.drop_x_m,
                              brief[3] - world.drop_y_m) / error_m)
    env.close()
  offsets = np.array(offsets)
  assert offsets.max() <= 1.0
  # Uniform in the disc: the squared radius is uniform on [0, 1].
  assert 0.3 < np.mean(offsets ** 2) < 0.7
  env = morph_tasks.load('random_box', seed=5)
  timestep = env.reset()
  brief, world = timestep.observation['mission_brief'], env.task.world
  assert tuple(brief[2:]) == (world.drop_x_m, world.drop_y_m)


# -- Visual variety ------------------------------------------------------------------


def _scene_of(env):
  """Floor colour, payload colour and the distractors' (x, y) in the model."""
  physics, arena = env.physics, env.task.arena
  distractors = physics.bind(list(arena.scenery.distractors)).xpos
  shown = distractors[distractors[:, 2] > 0]
  return (physics.bind(arena.floor_geoms[0]).rgba.copy(),
          physics.bind(env.task.payload.geom).rgba.copy(), shown.copy())


def test_seeds_give_different_scenes_and_a_seed_the_same():
  scenes, frames = [], []
  for seed in (0, 0, 1, 2):
    env = morph_tasks.load('paper_box', seed=seed, conditions='realistic')
    timestep = env.reset()
    scenes.append(_scene_of(env))
    frames.append(timestep.observation[_OBS + 'front_camera'])
    env.close()
  (floor_a, payload_a, clutter_a), (floor_b, payload_b, clutter_b) = scenes[:2]
  assert np.array_equal(floor_a, floor_b)
  assert np.array_equal(payload_a, payload_b)
  assert np.array_equal(clutter_a, clutter_b)
  assert np.array_equal(frames[0], frames[1])
  for floor, payload, clutter in scenes[2:]:
    assert not np.array_equal(floor, floor_a)
    assert not np.array_equal(payload, payload_a)
    assert clutter.shape != clutter_a.shape or not np.allclose(clutter,
                                                               clutter_a)
  assert not np.array_equal(frames[2], frames[0])


def test_distractors_lie_clear_of_the_mission():
  """Over many episodes: on the floor, >= 0.6 m from the pickup, off the
  barrier's approaches, the start and the drop zone."""
  env = morph_tasks.load('paper_box', seed=3, conditions='realistic')
  arena, counts = env.task.arena, []
  max_distractors = env.task.conditions.max_distractors
  for _ in range(40):
    env.reset()
    world, corridor = env.task.world, arena.barrier
    _, _, clutter = _scene_of(env)
    counts.append(len(clutter))
    for slot, (x, y, z) in enumerate(clutter):
      radius = arena.scenery.distractor_radius_m(slot)
      # SPEC's 0.6 m, and beyond the open members' reach over the payload.
      assert np.hypot(x - world.pickup_x_m, y - world.pickup_y_m) - radius \
          >= max(0.6, env.task.calibration.open_reach_m)
      assert np.hypot(x, y) - radius >= env.task.calibration.open_reach_m
      assert np.hypot(x - world.drop_x_m, y - world.drop_y_m) - radius >= (
          arena.drop_zone.radius_m
          + env.task.conditions.drop_zone_brief_error_m)
      assert not (corridor.entrance_x_m - 0.5 < x + radius
                  and x - radius < corridor.exit_x_m + 0.5)
      assert 0 < z < 0.1  # Lying on the floor.
  assert set(counts) == set(range(max_distractors + 1))
  env.close()


def test_payload_colour_stands_apart_from_the_floor():
  import colorsys  # pylint: disable=import-outside-toplevel
  env = morph_tasks.load('paper_box', seed=4, conditions='realistic')
  hues = []
  for _ in range(30):
    env.reset()
    floor, payload, _ = _scene_of(env)
    floor_h, _, _ = colorsys.rgb_to_hsv(*floor[:3])
    payload_h, payload_s, _ = colorsys.rgb_to_hsv(*payload[:3])
    distance = abs((payload_h - floor_h + 0.5) % 1.0 - 0.5)
    assert distance >= 0.15 - 1e-6 and payload_s >= 0.6 - 1e-6
    hues.append(payload_h)
  # Any hue: the draws spread over the whole circle.
  assert np.histogram(hues, bins=4, range=(0, 1))[0].min() > 0
  env.close()


def test_ideal_keeps_its_one_plain_scene():
  env = morph_tasks.load('paper_box', seed=0)
  env.reset()
  arena = env.task.arena
  assert arena.scenery is None
  assert env.physics.model.nmat == 0
  assert not [g for g in arena.mjcf_model.find_all('geom')
              if g.name.startswith(('distractor', 'drop_zone_centre'))]
  env.close()


# -- The data sheet ----------------------------------------------------------------


def test_data_sheet_describes_the_marker_and_the_cameras():
  env = morph_tasks.load('paper_box', seed=0, conditions='realistic')
  env.reset()
  sheet, conditions = env.task.sensor_data_sheet, env.task.conditions
  inner_m, outer_m = sheet.drop_zone_marker_radii_m
  zone = env.task.arena.drop_zone
  assert env.physics.bind(zone.geom).size[0] == outer_m
  assert env.physics.bind(zone.centre_geom).size[0] == inner_m
  assert (sheet.down_camera_hz, sheet.front_camera_hz) == (
      conditions.down_camera_hz, conditions.front_camera_hz)
  assert sheet.camera_exposure_drift_frac == (
      conditions.camera_exposure_drift_frac)
  assert sheet.scene_variety and sheet.max_distractors == 3
  env.close()
  assert morph_tasks.CONDITIONS['ideal'].data_sheet().drop_zone_marker_radii_m \
      is None


def test_updater_plans_the_same_observations_as_composers():
  """The environment's `Updater` trims composer's; the readings are equal."""
  runs = []
  for updater_class in (observation_updater.Updater, observation.Updater):
    env = morph_tasks.load('paper_box', seed=0, conditions='harsh')
    env.reset()
    assert isinstance(env._observation_updater, observation_updater.Updater)  # pylint: disable=protected-access
    env._observation_updater = updater_class(  # pylint: disable=protected-access
        env.task.observables, env.task.physics_steps_per_control_step,
        True, True)
    timestep = env.reset()
    observations = [timestep.observation]
    for step in range(60):
      _hold(env, (0.01 * step, 0.0, 1.3))
      observations.append(env.step(_hover_action(env)).observation)
    runs.append(observations)
    env.close()
  for ours, composers in zip(*runs):
    assert ours.keys() == composers.keys()
    for key in ours:
      np.testing.assert_array_equal(ours[key], composers[key], err_msg=key)
