"""Tests of perception: objects and the payload, the passage, the drop zone.

Frames are rendered from real worlds (colour and depth, as the camera
observations render them), with the vehicle placed by hand; the truth is
the simulator's. Noise is added by the test where a test says so: the
realistic preset's depth noise (0.01 m per m^2 of range) and image noise of
sigma 8 of 255. The bars are the issue's: payload within 0.03 m and 10 % of
its size, shape right, passage width within 0.03 m, drop zone centre within
0.05 m. A few tests use synthetic frames of known geometry instead.
"""

import mujoco
import numpy as np
import pytest

import morph_tasks
from agents import perception
from agents import perception_fusion
from agents import perception_marker
from agents import perception_passage
from agents import perception_payload
from entities import quadcopter

POSITION_TOLERANCE_M = 0.03
SIZE_TOLERANCE = 0.10
WIDTH_TOLERANCE_M = 0.03
MARKER_TOLERANCE_M = 0.05
# The realistic preset's depth noise, and the image noise the issue names.
DEPTH_NOISE_M_PER_M2 = 0.01
IMAGE_NOISE_LEVELS = 8.0
RENDER_FLAGS = {'shadow': False, 'reflection': False, 'skybox': False}


# -- Helpers ------------------------------------------------------------------


def _quaternion(yaw_rad=0.0, roll_rad=0.0, pitch_rad=0.0):
  """Body-to-world quaternion (w, x, y, z) of z-y-x Euler angles."""
  quat = np.zeros(4)
  mujoco.mju_euler2Quat(quat, np.array([roll_rad, pitch_rad, yaw_rad]),
                        'XYZ')
  return quat


def _frame(env, camera, rng=None, depth_noise=0.0, image_noise=0.0):
  """(image, depth) of a camera now, with noise if asked."""
  element = (env.task.vehicle.down_camera if camera == 'down'
             else env.task.vehicle.front_camera)
  size = (quadcopter.CAMERA_HEIGHT_PX, quadcopter.CAMERA_WIDTH_PX)
  image = env.physics.render(*size, camera_id=element.full_identifier,
                             render_flag_overrides=RENDER_FLAGS)
  depth = env.physics.render(*size, camera_id=element.full_identifier,
                             depth=True).astype(np.float64)
  if rng is not None:
    depth = depth + rng.normal(size=depth.shape) * depth_noise * depth ** 2
    image = np.clip(image + rng.normal(size=image.shape) * image_noise, 0,
                    255).astype(np.uint8)
  return image, depth.astype(np.float32)[..., None]


def _view(env, camera, position, quaternion=(1.0, 0.0, 0.0, 0.0),
          closed=False, **noise):
  """The camera's frame with the vehicle put at a pose, members open/closed."""
  vehicle, physics = env.task.vehicle, env.physics
  vehicle.set_pose(physics, position=position, quaternion=quaternion)
  joints = physics.bind(vehicle.joints)
  joints.qpos = joints.range[:, 1] if closed else 0.0
  physics.forward()
  return _frame(env, camera, **noise)


def _payload_xy(env):
  return env.physics.bind(env.task.payload.geom).xpos[:2].copy()


def _pickup_xy(env):
  return (env.task.world.pickup_x_m, env.task.world.pickup_y_m)


def _turn_payload(env, yaw_rad):
  payload, physics = env.task.payload, env.physics
  position = physics.bind(payload.geom).xpos.copy()
  payload.set_pose(physics, position=position,
                   quaternion=(np.cos(yaw_rad / 2), 0, 0, np.sin(yaw_rad / 2)))
  physics.forward()


def _angle_error(a_rad, b_rad, period_rad):
  d = (a_rad - b_rad) % period_rad
  return min(d, period_rad - d)


def _noisy(seed):
  return dict(rng=np.random.default_rng(seed),
              depth_noise=DEPTH_NOISE_M_PER_M2, image_noise=IMAGE_NOISE_LEVELS)


def _detect_payload(env, frame, position, quaternion, noisy):
  image, depth = frame
  return perception_payload.detect_payload(
      image, depth, env.task.calibration.down_camera, position, quaternion,
      _pickup_xy(env),
      depth_noise_m_per_m2=DEPTH_NOISE_M_PER_M2 if noisy else 0.0,
      image_noise_levels=IMAGE_NOISE_LEVELS if noisy else 0.0)


@pytest.fixture(scope='module')
def calibration():
  return quadcopter.MorphingQuadcopter().calibration()


# -- Conventions --------------------------------------------------------------


def test_rendering_matches_the_observations():
  env = morph_tasks.load('paper_box', seed=0)
  observation = env.reset().observation
  for camera in ('down', 'front'):
    image, depth = _frame(env, camera)
    np.testing.assert_array_equal(image,
                                  observation[f'quadcopter/{camera}_camera'])
    np.testing.assert_allclose(
        depth, observation[f'quadcopter/{camera}_camera_depth'], atol=1e-6)


def test_rotation_from_quaternion_matches_mujoco():
  rng = np.random.default_rng(0)
  for quat in rng.normal(size=(10, 4)):
    quat /= np.linalg.norm(quat)
    expected = np.zeros(9)
    mujoco.mju_quat2Mat(expected, quat)
    np.testing.assert_allclose(perception.rotation_from_quaternion(quat),
                               expected.reshape(3, 3), atol=1e-12)


def test_median_is_numpys_to_the_bit():
  # Odd and even counts, ties, signed zeros, NaN and infinities, and types
  # np.median averages in their own precision.
  rng = np.random.default_rng(0)
  arrays = [rng.normal(size=n) for n in (1, 2, 3, 4, 7, 50, 51, 3000)]
  arrays += [np.round(rng.normal(size=40), 1), np.array([-0.0, -0.0]),
             np.array([-0.0, -0.0, -0.0]), np.array([2.0, -0.0, 0.0, 3.0]),
             np.array([1.0, np.nan, 2.0]), np.array([np.inf, -np.inf, 1.0]),
             rng.normal(size=9).astype(np.float32), np.arange(6),
             rng.normal(size=(3, 4))]
  for values in arrays:
    with np.errstate(invalid='ignore'):
      expected = float(np.median(values))
    got = perception.median(values)
    assert type(got) is float
    assert np.array(got).tobytes() == np.array(expected).tobytes(), values
  assert perception.median([0.1, 0.3]) == float(np.median([0.1, 0.3]))


def test_floor_fit_undoes_a_tilted_and_high_pose_estimate():
  """The floor seen in depth corrects the estimate's roll, pitch and height."""
  env = morph_tasks.load('paper_box', seed=0)
  env.reset()
  truth_xy = _payload_xy(env)
  position = (*(truth_xy + (0.05, -0.05)), 1.3)
  quaternion = _quaternion(yaw_rad=0.2)
  frame = _view(env, 'down', position, quaternion)
  camera = env.task.calibration.down_camera
  # The estimate: 3 degrees of roll, 2 of pitch and 5 cm too high.
  wrong_quaternion = _quaternion(0.2, np.deg2rad(3), np.deg2rad(-2))
  wrong_position = np.array(position) + (0.0, 0.0, 0.05)
  floor = perception.see_floor(frame[1], camera, wrong_position,
                               wrong_quaternion, 0.0)
  true_centre, _ = perception.camera_pose(camera, position, quaternion)
  assert floor.tilt_correction_rad == pytest.approx(
      np.deg2rad(np.hypot(3, 2)), abs=np.deg2rad(0.3))
  assert floor.centre_m[2] == pytest.approx(true_centre[2], abs=0.005)
  assert np.median(floor.height_m[floor.floor]) == pytest.approx(0, abs=1e-3)
  estimate = _detect_payload(env, frame, wrong_position, wrong_quaternion,
                             noisy=False)
  assert np.linalg.norm(estimate.position_xy_m - truth_xy) <= 0.01
  assert estimate.width_m == pytest.approx(env.task.world.payload_size_m,
                                           rel=0.02)


def test_a_frame_without_floor_is_not_used(calibration):
  wall = np.full((quadcopter.CAMERA_HEIGHT_PX, quadcopter.CAMERA_WIDTH_PX, 1),
                 0.3, np.float32)
  assert perception.see_floor(wall, calibration.down_camera, (0, 0, 1.3),
                              (1, 0, 0, 0), 0.0) is None


# -- Payload ------------------------------------------------------------------

PAYLOADS = [
    ('paper_box', dict(payload_size=0.15)),
    ('paper_box', dict(payload_size=0.26)),
    ('paper_cylinder', dict(payload_size=0.15, payload_length=0.27)),
    ('paper_cylinder', dict(payload_size=0.26, payload_length=0.312)),
    ('paper_sphere', dict(payload_size=0.15)),
    ('paper_sphere', dict(payload_size=0.26)),
]
# Above the payload at 1.0-1.6 m, up to 0.3 m aside, near level.
PAYLOAD_VIEWS = [
    (offset_xy, height_m, attitude)
    for offset_xy in ((0.0, 0.0), (0.08, -0.05), (-0.2, 0.2))
    for height_m in (1.0, 1.6)
    for attitude in ((0.0, 0.0, 0.0), (0.3, 0.06, -0.05))
]


@pytest.mark.parametrize('noisy', [False, True], ids=['exact', 'noisy'])
@pytest.mark.parametrize('name, overrides', PAYLOADS)
def test_payload_size_shape_and_position(name, overrides, noisy):
  env = morph_tasks.load(name, seed=0, **overrides)
  env.reset()
  world = env.task.world
  length_m = world.payload_length_m if world.payload_shape == 'cylinder' else (
      world.payload_size_m)
  noise = _noisy(1) if noisy else {}
  for payload_yaw_rad in (0.0, -0.45):
    _turn_payload(env, payload_yaw_rad)
    truth_xy = _payload_xy(env)
    for offset_xy, height_m, attitude in PAYLOAD_VIEWS:
      position = (*(truth_xy + offset_xy), height_m)
      quaternion = _quaternion(*attitude)
      estimate = _detect_payload(
          env, _view(env, 'down', position, quaternion, **noise), position,
          quaternion, noisy)
      case = (payload_yaw_rad, offset_xy, height_m, attitude, estimate)
      assert estimate is not None, case
      assert estimate.shape == world.payload_shape, case
      assert np.linalg.norm(estimate.position_xy_m - truth_xy) <= (
          POSITION_TOLERANCE_M), case
      assert abs(estimate.width_m / world.payload_size_m - 1) <= (
          SIZE_TOLERANCE), case
      assert estimate.height_m == estimate.width_m
      assert 0 < estimate.position_sigma_m < POSITION_TOLERANCE_M
      assert 0 < estimate.width_sigma_m < SIZE_TOLERANCE * estimate.width_m
      if noisy:
        continue
      assert abs(estimate.length_m / length_m - 1) <= 0.15, case
      if world.payload_shape == 'cylinder':
        assert _angle_error(estimate.yaw_rad, payload_yaw_rad, np.pi) < 0.1
      elif world.payload_shape == 'box':
        assert _angle_error(estimate.yaw_rad, payload_yaw_rad,
                            np.pi / 2) < 0.1
      else:
        assert estimate.yaw_rad == 0.0
      assert -np.pi / 2 < estimate.yaw_rad <= np.pi / 2


def test_payload_in_random_worlds():
  env = morph_tasks.load('random_any', seed=3)
  rng = np.random.default_rng(3)
  for _ in range(6):
    env.reset()
    world = env.task.world
    truth_xy = _payload_xy(env)
    # The final look: from right above, within 0.1 m.
    position = (*(truth_xy + rng.uniform(-0.07, 0.07, 2)),
                rng.uniform(1.0, 1.6))
    quaternion = _quaternion(*rng.uniform(-0.05, 0.05, 3))
    estimate = _detect_payload(
        env, _view(env, 'down', position, quaternion, **_noisy(4)), position,
        quaternion, noisy=True)
    case = (world, estimate)
    assert estimate.shape == world.payload_shape, case
    assert np.linalg.norm(estimate.position_xy_m - truth_xy) <= (
        POSITION_TOLERANCE_M), case
    assert abs(estimate.width_m / world.payload_size_m - 1) <= (
        SIZE_TOLERANCE), case


def test_payload_cut_by_the_image_border_is_not_reported():
  env = morph_tasks.load('paper_box', seed=0)
  env.reset()
  position = (*(_payload_xy(env) + (0.6, 0.0)), 1.0)
  image, depth = _view(env, 'down', position)
  floor = perception.see_floor(depth, env.task.calibration.down_camera,
                               position, (1, 0, 0, 0), 0.0)
  raised = floor.height_m > 0.1
  assert raised[-1].any() and raised.any(axis=0).sum() > 5
  objects, cut = perception_payload.detect_objects(
      image, floor, env.task.calibration.down_camera)
  assert not objects
  # The payload, and the barrier's two walls beyond it, all cut.
  assert np.min(np.linalg.norm(cut - _payload_xy(env), axis=1)) < 0.15
  assert _detect_payload(env, (image, depth), position, (1, 0, 0, 0),
                         noisy=False) is None


def test_a_bare_floor_shows_no_object(calibration):
  camera = calibration.down_camera
  rays = perception.pixel_rays(camera, camera.rotation, *np.meshgrid(
      np.arange(camera.width_px), np.arange(camera.height_px)))
  depth = (1.3 / -rays[..., 2]).astype(np.float32)[..., None]
  grey = np.full(depth.shape[:2] + (3,), 140, np.uint8)
  assert perception_payload.detect_payload(
      grey, depth, camera, (0.0, 0.0, 1.3 - camera.position_in_body_m[2]),
      (1, 0, 0, 0), (0.0, 0.0)) is None


def test_the_nearest_object_to_the_pickup_is_the_payload():
  near = perception_payload.PayloadEstimate(
      position_xy_m=np.array([2.1, 0.0]), width_m=0.2, length_m=0.2,
      height_m=0.2, shape='box', yaw_rad=0.0, pixel_area=50.0)
  far = perception_payload.PayloadEstimate(
      position_xy_m=np.array([2.8, 0.3]), width_m=0.1, length_m=0.1,
      height_m=0.1, shape='sphere', yaw_rad=0.0, pixel_area=20.0)
  no_cut = np.zeros((0, 2))
  assert perception_payload.nearest_object(
      [far, near], no_cut, (2.0, 0.0)) is near
  # A region cut by the border nearer the pickup may be the payload.
  assert perception_payload.nearest_object(
      [far, near], np.array([[2.0, 0.05]]), (2.0, 0.0)) is None
  assert perception_payload.nearest_object([], no_cut, (2.0, 0.0)) is None


def test_an_object_lower_than_wide_is_never_the_payload():
  flat = perception_payload.PayloadEstimate(
      position_xy_m=np.array([2.05, 0.0]), width_m=0.12, length_m=0.18,
      height_m=0.12, shape='cylinder', yaw_rad=0.0, pixel_area=40.0,
      payload_shaped=False)
  payload = perception_payload.PayloadEstimate(
      position_xy_m=np.array([2.6, 0.4]), width_m=0.15, length_m=0.15,
      height_m=0.15, shape='box', yaw_rad=0.0, pixel_area=45.0)
  no_cut = np.zeros((0, 2))
  assert perception_payload.nearest_object(
      [flat, payload], no_cut, (2.0, 0.0)) is payload
  assert perception_payload.nearest_object(
      [flat], no_cut, (2.0, 0.0), like=(0.12, None, 0.35)) is None


# -- Passage ------------------------------------------------------------------

# From 1.0-1.6 m up, 0.8-2.0 m before the barrier, the corridor's centre line
# up to 0.4 m aside; members open (scouting) or closed (carrying).
PASSAGE_VIEWS = [
    (distance_m, height_m, aside_m, closed)
    for distance_m in (0.8, 1.3, 2.0)
    for height_m in (1.0, 1.6)
    for aside_m, closed in ((-0.35, True), (-0.1, False), (0.0, True),
                            (0.2, False), (0.4, True))
]


def _detect_passage(env, frame, position, quaternion, noisy):
  image, depth = frame
  return perception_passage.detect_passage(
      image, depth, env.task.calibration.front_camera, position, quaternion,
      depth_noise_m_per_m2=DEPTH_NOISE_M_PER_M2 if noisy else 0.0)


@pytest.mark.parametrize('width_m, length_m', [
    (0.45, 1.0), (0.6, 0.8), (0.69, 0.4), (0.8, 1.0), (0.9, 0.6)])
def test_passage_width_and_place(width_m, length_m):
  env = morph_tasks.load('paper_box', seed=0, corridor_width=width_m,
                         corridor_length=length_m)
  env.reset()
  world = env.task.world
  for distance_m, height_m, aside_m, closed in PASSAGE_VIEWS:
    position = (world.corridor_x_m - distance_m,
                world.corridor_centre_y_m + aside_m, height_m)
    quaternion = _quaternion(yaw_rad=0.03, roll_rad=-0.02, pitch_rad=0.04)
    estimate = _detect_passage(
        env, _view(env, 'front', position, quaternion, closed=closed),
        position, quaternion, noisy=False)
    case = (distance_m, height_m, aside_m, closed, estimate)
    assert estimate is not None, case
    assert abs(estimate.width_m - width_m) <= WIDTH_TOLERANCE_M, case
    assert abs(estimate.centre_y_m - world.corridor_centre_y_m) <= (
        WIDTH_TOLERANCE_M), case
    assert abs(estimate.entrance_x_m - world.corridor_x_m) <= (
        WIDTH_TOLERANCE_M), case
    assert 0 < estimate.width_sigma_m < WIDTH_TOLERANCE_M


def _fused_passage(estimates):
  """The passage over frames, as the planner combines them."""
  fused, _ = perception_fusion.fuse(
      [(e.width_m, e.centre_y_m) for e in estimates],
      [(e.width_sigma_m, e.centre_sigma_m) for e in estimates], (0.01, 0.01))
  return fused


@pytest.mark.parametrize('width_m', [0.6, 0.69, 0.9])
def test_noisy_passage_over_frames(width_m):
  """Noise sigma 8 and depth noise: rows no longer disagree, frames agree."""
  env = morph_tasks.load('paper_box', seed=0, corridor_width=width_m)
  env.reset()
  world = env.task.world
  rng = np.random.default_rng(7)
  for distance_m, height_m, aside_m in ((1.2, 1.5, 0.0), (1.3, 1.0, 0.3),
                                        (0.9, 1.6, -0.2), (2.0, 1.5, 0.1)):
    position = (world.corridor_x_m - distance_m,
                world.corridor_centre_y_m + aside_m, height_m)
    quaternion = _quaternion(yaw_rad=-0.02, roll_rad=0.01, pitch_rad=0.02)
    estimates = [
        _detect_passage(env, _view(env, 'front', position, quaternion,
                                   closed=True, rng=rng,
                                   depth_noise=DEPTH_NOISE_M_PER_M2,
                                   image_noise=IMAGE_NOISE_LEVELS),
                        position, quaternion, noisy=True)
        for _ in range(3)]
    case = (distance_m, height_m, aside_m, estimates)
    assert all(e is not None for e in estimates), case
    fused = _fused_passage(estimates)
    assert fused.frames >= 2, case
    assert abs(fused.value[0] - width_m) <= WIDTH_TOLERANCE_M, case
    assert abs(fused.value[1] - world.corridor_centre_y_m) <= (
        WIDTH_TOLERANCE_M), case
    # Its claimed uncertainty covers its error.
    assert abs(fused.value[0] - width_m) <= 3 * fused.sigma[0] + 0.005, case


def test_passage_seen_yawed_is_right_or_not_reported():
  """With an edge out of view the estimate is withheld, never wrong."""
  env = morph_tasks.load('paper_box', seed=0, corridor_width=0.69)
  env.reset()
  world = env.task.world
  seen = 0
  for yaw_rad in (-0.5, 0.35, 0.5):
    for aside_m in (-0.3, 0.0, 0.3):
      position = (world.corridor_x_m - 1.2, aside_m, 1.5)
      quaternion = _quaternion(yaw_rad=yaw_rad)
      estimate = _detect_passage(
          env, _view(env, 'front', position, quaternion, closed=True),
          position, quaternion, noisy=False)
      if estimate is not None:
        seen += 1
        assert abs(estimate.width_m - 0.69) <= WIDTH_TOLERANCE_M, (
            yaw_rad, aside_m, estimate)
  assert seen >= 5


def test_no_barrier_no_passage(calibration):
  camera = calibration.front_camera
  rays = perception.pixel_rays(camera, camera.rotation, *np.meshgrid(
      np.arange(camera.width_px), np.arange(camera.height_px)))
  # The front camera over a bare floor: rays above the horizon see far.
  depth = np.where(rays[..., 2] < -1e-3, 1.3 / -np.minimum(rays[..., 2], -1e-3),
                   20.0).astype(np.float32)[..., None]
  grey = np.full(depth.shape[:2] + (3,), 140, np.uint8)
  assert perception_passage.detect_passage(
      grey, depth, camera, (0.0, 0.0, 1.3), (1, 0, 0, 0)) is None


# -- Drop zone marker ---------------------------------------------------------


def _marker_frame(camera, position, quaternion, centre_xy, floor_rgb,
                  hidden_px=0, supersample=3):
  """A floor with the marker (and a near object over the image centre)."""
  origin, axes = perception.camera_pose(camera, position, quaternion)
  v, u = np.mgrid[0:camera.height_px, 0:camera.width_px].astype(float)
  offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
  image = 0.0
  for du in offsets:
    for dv in offsets:
      rays = perception.pixel_rays(camera, axes, u + du, v + dv)
      hit = origin + (-origin[2] / rays[..., 2])[..., None] * rays
      r = np.hypot(hit[..., 0] - centre_xy[0], hit[..., 1] - centre_xy[1])
      image = image + np.where(
          (r < perception_marker.MARKER_INNER_RADIUS_M)[..., None], 20.0,
          np.where((r < perception_marker.MARKER_OUTER_RADIUS_M)[..., None],
                   235.0, np.asarray(floor_rgb, float)))
  image = image / supersample ** 2
  depth = -origin[2] / perception.pixel_rays(camera, axes, u, v)[..., 2]
  near = np.hypot(u - camera.cx_px, v - camera.cy_px) < hidden_px
  depth = np.where(near, 0.5, depth)
  image[near] = (200, 40, 160)
  return image, depth.astype(np.float32)


@pytest.mark.parametrize('noisy', [False, True], ids=['exact', 'noisy'])
def test_marker_seen_from_beside_the_zone(calibration, noisy):
  camera = calibration.down_camera
  rng = np.random.default_rng(2)
  brief = np.array([5.0, 0.0])
  for _ in range(8):
    centre = brief + rng.uniform(-0.2, 0.2, 2)
    position = (*(brief + (0.0, 0.6) + rng.uniform(-0.1, 0.1, 2)),
                rng.uniform(1.2, 1.6))
    quaternion = _quaternion(*rng.uniform(-0.05, 0.05, 3))
    image, depth = _marker_frame(camera, position, quaternion, centre,
                                 rng.uniform(40, 200, 3), hidden_px=14)
    if noisy:
      depth = depth + rng.normal(size=depth.shape) * (
          DEPTH_NOISE_M_PER_M2 * depth ** 2)
      image = image + rng.normal(size=image.shape) * IMAGE_NOISE_LEVELS
    estimate = perception_marker.detect_marker(
        np.clip(image, 0, 255).astype(np.uint8), depth, camera, position,
        quaternion, brief, 0.3,
        depth_noise_m_per_m2=DEPTH_NOISE_M_PER_M2 if noisy else 0.0)
    assert estimate is not None
    assert np.linalg.norm(estimate.centre_xy_m - centre) <= 0.01
    assert 0 < estimate.sigma_m < MARKER_TOLERANCE_M


def test_no_marker_hidden_marker_none(calibration):
  camera = calibration.down_camera
  brief, position = np.array([5.0, 0.0]), (5.0, 0.0, 1.4)
  plain, depth = _marker_frame(camera, position, (1, 0, 0, 0), (50.0, 0.0),
                               (120, 120, 120))
  assert perception_marker.detect_marker(
      plain.astype(np.uint8), depth, camera, position, (1, 0, 0, 0), brief,
      0.3) is None
  # Right below a payload carried over it, the marker is mostly hidden.
  hidden, depth = _marker_frame(camera, position, (1, 0, 0, 0), brief,
                                (120, 120, 120), hidden_px=30)
  assert perception_marker.detect_marker(
      hidden.astype(np.uint8), depth, camera, position, (1, 0, 0, 0), brief,
      0.3) is None


def _carried_over_marker(camera, position, quaternion, centre_xy,
                         payload_xy, top_m=0.22, half_m=0.1):
  """Low over the marker: a carried box's top, crossed by the members.

  The members run from the image centre along its rows and columns, three
  pixels wide: high (higher than any payload) over the payload, lower
  beyond it.
  """
  image, depth = _marker_frame(camera, position, quaternion, centre_xy,
                               (120, 120, 120))
  origin, axes = perception.camera_pose(camera, position, quaternion)
  v, u = np.mgrid[0:camera.height_px, 0:camera.width_px].astype(float)
  rays = perception.pixel_rays(camera, axes, u, v)
  along = (top_m - origin[2]) / rays[..., 2]
  hit = origin + along[..., None] * rays
  on_top = ((np.abs(hit[..., 0] - payload_xy[0]) < half_m)
            & (np.abs(hit[..., 1] - payload_xy[1]) < half_m))
  depth = np.where(on_top, along, depth)
  image[on_top] = (200, 40, 160)
  member = ((np.abs(u - camera.cx_px) < 1.5) | (np.abs(v - camera.cy_px) < 1.5))
  radius_px = np.hypot(u - camera.cx_px, v - camera.cy_px)
  depth = np.where(member, np.where(radius_px < 20, 0.25, 0.55), depth)
  image[member] = (90, 60, 30)
  return image.astype(np.uint8), depth.astype(np.float32)


def test_carried_payload_against_the_marker_whatever_the_pose_drift(
    calibration):
  camera = calibration.down_camera
  centre, payload_xy = np.array([5.0, 0.0]), np.array([5.03, 0.06])
  position = np.array([5.02, 0.01, 0.84])
  quaternion = _quaternion(0.02, 0.01, -0.01)
  image, depth = _carried_over_marker(camera, position, quaternion, centre,
                                      payload_xy)
  offsets = []
  # The frame placed with a pose estimate off by up to 5 cm each way.
  for drift in ((0.0, 0.0), (0.05, -0.03), (-0.04, 0.05)):
    estimate = perception_marker.detect_placement_error(
        image, depth, camera, position + (*drift, 0.0), quaternion,
        (5.02, -0.01), 0.08, payload_width_m=0.2)
    assert estimate is not None
    assert 0 < estimate.sigma_m < MARKER_TOLERANCE_M
    offsets.append(estimate.offset_xy_m)
  np.testing.assert_allclose(offsets[0], centre - payload_xy, atol=0.01)
  np.testing.assert_allclose(offsets, [offsets[0]] * 3, atol=0.002)
  # Nothing carried: no payload to measure against the marker.
  bare, bare_depth = _marker_frame(camera, position, quaternion, centre,
                                   (120, 120, 120))
  assert perception_marker.detect_placement_error(
      bare.astype(np.uint8), bare_depth, camera, position, quaternion,
      (5.02, -0.01), 0.08, payload_width_m=0.2) is None


# -- Over frames --------------------------------------------------------------


def test_fusion_drops_a_wrong_frame_and_reports_the_spread():
  values = [[0.60], [0.61], [0.59], [0.75], [0.60]]
  fused, agree = perception_fusion.fuse(values, [[0.005]] * 5, (0.01,))
  np.testing.assert_array_equal(agree, [True, True, True, False, True])
  assert fused.frames == 4 and fused.seen == 5
  assert fused.value[0] == pytest.approx(0.6, abs=1e-9)
  # The scatter (std 0.0082 over 4 frames) is more than the frames claim.
  assert fused.sigma[0] == pytest.approx(np.std([.6, .61, .59, .6], ddof=1)
                                         / 2)
  assert fused.settled(4, 0.005) and not fused.settled(5, 0.005)
  assert not fused.settled(4, 0.003)


def test_fusion_of_frames_that_all_disagree_knows_nothing():
  fused, agree = perception_fusion.fuse([[0.0], [1.0]], [[0.01], [0.01]],
                                        (0.01,))
  assert fused.frames == 0 and not agree.any()
  assert not fused.settled(1, 1.0)


def test_track_keeps_its_window():
  track = perception_fusion.Track(lambda e: ((e,), (0.01,)), window=3,
                                  min_disagreement=(0.01,))
  assert track.fused() == (None, [])
  for value in (5.0, 1.0, 1.0, 1.0):
    track.add(value)
  fused, agreeing = track.fused()
  assert len(track) == 3 and agreeing == [1.0, 1.0, 1.0]
  assert fused.value[0] == pytest.approx(1.0) and fused.frames == 3
