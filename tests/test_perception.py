"""Tests of perception: the payload from the down camera, the passage ahead.

Images are rendered from real worlds exactly as the camera observations
render them, with the vehicle placed by hand; the truth is the simulator's.
The bars are the issue's: payload position within 0.03 m, size within 15 %,
shape right, passage width within 0.03 m. A few tests feed synthetic images
of known geometry instead.
"""

import mujoco
import numpy as np
import pytest

import morph_tasks
from agents import perception
from entities import quadcopter

POSITION_TOLERANCE_M = 0.03
SIZE_TOLERANCE = 0.15
WIDTH_TOLERANCE_M = 0.03
# As MorphingQuadcopterObservables renders its cameras.
RENDER_FLAGS = {'shadow': False, 'reflection': False, 'skybox': False}
FLOOR_RGB = (174, 174, 174)
FRONT_FACE_RGB = (33, 65, 184)  # The barrier's front face as rendered.
PAYLOAD_TOP_RGB = (255, 55, 55)  # The payload's lit top as rendered.


# -- Helpers ------------------------------------------------------------------


def _quaternion(yaw_rad=0.0, roll_rad=0.0, pitch_rad=0.0):
  """Body-to-world quaternion (w, x, y, z) of z-y-x Euler angles."""
  quat = np.zeros(4)
  mujoco.mju_euler2Quat(quat, np.array([roll_rad, pitch_rad, yaw_rad]),
                        'XYZ')
  return quat


def _image(env, camera):
  element = (env.task.vehicle.down_camera if camera == 'down'
             else env.task.vehicle.front_camera)
  return env.physics.render(quadcopter.CAMERA_HEIGHT_PX,
                            quadcopter.CAMERA_WIDTH_PX,
                            camera_id=element.full_identifier,
                            render_flag_overrides=RENDER_FLAGS)


def _view(env, camera, position, quaternion=(1.0, 0.0, 0.0, 0.0),
          closed=False):
  """The camera's image with the vehicle put at a pose, members open/closed."""
  vehicle, physics = env.task.vehicle, env.physics
  vehicle.set_pose(physics, position=position, quaternion=quaternion)
  joints = physics.bind(vehicle.joints)
  joints.qpos = joints.range[:, 1] if closed else 0.0
  physics.forward()
  return _image(env, camera)


def _payload_xy(env):
  return env.physics.bind(env.task.payload.geom).xpos[:2].copy()


def _turn_payload(env, yaw_rad):
  payload, physics = env.task.payload, env.physics
  position = physics.bind(payload.geom).xpos.copy()
  payload.set_pose(physics, position=position,
                   quaternion=(np.cos(yaw_rad / 2), 0, 0, np.sin(yaw_rad / 2)))
  physics.forward()


def _camera_frame(camera, position, quaternion):
  """Camera centre and axes from the data sheet, with MuJoCo's quaternion."""
  body_to_world = np.zeros(9)
  mujoco.mju_quat2Mat(body_to_world, np.asarray(quaternion, float))
  body_to_world = body_to_world.reshape(3, 3)
  centre = np.asarray(position) + body_to_world @ camera.position_in_body_m
  return centre, body_to_world @ camera.rotation


def _project(camera, position, quaternion, point):
  """Pixel (u, v) of a world point, by the calibration's pinhole model."""
  centre, axes = _camera_frame(camera, position, quaternion)
  x, y, z = axes.T @ (np.asarray(point) - centre)
  return np.array([camera.cx_px + camera.fx_px * x / z,
                   camera.cy_px + camera.fy_px * y / z])


def _angle_error(a_rad, b_rad, period_rad):
  d = (a_rad - b_rad) % period_rad
  return min(d, period_rad - d)


@pytest.fixture(scope='module')
def calibration():
  return quadcopter.MorphingQuadcopter().calibration()


# -- Conventions --------------------------------------------------------------


def test_rendering_matches_the_observations():
  env = morph_tasks.load('paper_box', seed=0)
  observation = env.reset().observation
  for camera in ('down', 'front'):
    np.testing.assert_array_equal(
        _image(env, camera), observation[f'quadcopter/{camera}_camera'])


def test_rotation_from_quaternion_matches_mujoco():
  rng = np.random.default_rng(0)
  for quat in rng.normal(size=(10, 4)):
    quat /= np.linalg.norm(quat)
    expected = np.zeros(9)
    mujoco.mju_quat2Mat(expected, quat)
    np.testing.assert_allclose(perception.rotation_from_quaternion(quat),
                               expected.reshape(3, 3), atol=1e-12)


@pytest.mark.parametrize('camera, offset', [
    ('down', (0.15, -0.1, 1.2)),
    ('front', (-1.0, 0.15, 1.2)),
])
def test_calibration_projects_the_payload_where_it_is_seen(camera, offset):
  env = morph_tasks.load('paper_sphere', seed=0)
  env.reset()
  centre = env.physics.bind(env.task.payload.geom).xpos.copy()
  position = centre + np.array(offset)
  quaternion = _quaternion(yaw_rad=0.3, roll_rad=0.04, pitch_rad=-0.03)
  image = _view(env, camera, position, quaternion)
  rows, cols = np.nonzero(perception.segment_payload(image))
  calibration = getattr(env.task.calibration, f'{camera}_camera')
  expected = _project(calibration, position, quaternion, centre)
  # A small sphere's outline is centred on its centre's image.
  np.testing.assert_allclose([cols.mean(), rows.mean()], expected, atol=0.5)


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


@pytest.mark.parametrize('name, overrides', PAYLOADS)
def test_payload_size_shape_and_position(name, overrides):
  env = morph_tasks.load(name, seed=0, **overrides)
  env.reset()
  world, calibration = env.task.world, env.task.calibration.down_camera
  length_m = world.payload_length_m if world.payload_shape == 'cylinder' else (
      world.payload_size_m)
  for payload_yaw_rad in (0.0, -0.45):
    _turn_payload(env, payload_yaw_rad)
    truth_xy = _payload_xy(env)
    for offset_xy, height_m, attitude in PAYLOAD_VIEWS:
      position = (*(truth_xy + offset_xy), height_m)
      quaternion = _quaternion(*attitude)
      estimate = perception.detect_payload(
          _view(env, 'down', position, quaternion), calibration, position,
          quaternion)
      case = (payload_yaw_rad, offset_xy, height_m, attitude, estimate)
      assert estimate is not None, case
      assert estimate.shape == world.payload_shape, case
      assert np.linalg.norm(estimate.position_xy_m - truth_xy) <= (
          POSITION_TOLERANCE_M), case
      assert abs(estimate.width_m / world.payload_size_m - 1) <= (
          SIZE_TOLERANCE), case
      assert estimate.height_m == estimate.width_m
      assert abs(estimate.length_m / length_m - 1) <= SIZE_TOLERANCE, case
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
    estimate = perception.detect_payload(
        _view(env, 'down', position, quaternion),
        env.task.calibration.down_camera, position, quaternion)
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
  image = _view(env, 'down', position)
  mask = perception.segment_payload(image)
  assert mask[-1].any() and mask.any(axis=0).sum() > 5
  assert perception.detect_payload(
      image, env.task.calibration.down_camera, position, (1, 0, 0, 0)) is None


def test_segment_payload_keeps_red_only():
  colours = [PAYLOAD_TOP_RGB, (87, 10, 10),  # Lit top, shaded side.
             FLOOR_RGB, FRONT_FACE_RGB, (25, 180, 50),  # Floor, wall, zone.
             (255, 190, 40), (30, 30, 30)]  # A member and its tip.
  image = np.array([colours], dtype=np.uint8)
  mask = perception.segment_payload(image)
  assert mask.dtype == np.uint8 and mask.shape == (1, len(colours))
  np.testing.assert_array_equal(mask[0], [255, 255, 0, 0, 0, 0, 0])


def test_empty_images_give_no_estimates(calibration):
  grey = np.full((quadcopter.CAMERA_HEIGHT_PX, quadcopter.CAMERA_WIDTH_PX, 3),
                 FLOOR_RGB, dtype=np.uint8)
  pose = ((0.0, 0.0, 1.3), (1.0, 0.0, 0.0, 0.0))
  assert not perception.segment_payload(grey).any()
  assert perception.detect_payload(grey, calibration.down_camera,
                                   *pose) is None
  assert perception.detect_passage(grey, calibration.front_camera,
                                   *pose) is None
  blue = np.zeros_like(grey) + np.array(FRONT_FACE_RGB, np.uint8)
  assert perception.detect_passage(blue, calibration.front_camera,
                                   *pose) is None


def _draw_blob(camera, mask_of_samples, supersample=4):
  """Red where `mask_of_samples(u, v)` holds, on grey, anti-aliased."""
  offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
  v, u = np.mgrid[0:camera.height_px, 0:camera.width_px].astype(float)
  cover = np.mean([mask_of_samples(u + du, v + dv)
                   for du in offsets for dv in offsets], axis=0)
  image = (cover[..., None] * PAYLOAD_TOP_RGB
           + (1 - cover[..., None]) * np.array(FLOOR_RGB))
  return np.round(image).astype(np.uint8)


@pytest.mark.parametrize('shape', ['box', 'cylinder', 'sphere'])
def test_synthetic_top_views(calibration, shape):
  """Outlines of a 0.2 m payload (cylinder 0.3 m long) straight below."""
  camera = calibration.down_camera
  body = (0.0, 0.0, 1.3)
  height_m = body[2] + camera.position_in_body_m[2]
  # Half-sizes of the outline cast on the floor: a box's top face at 0.2 m,
  # a round one's widest part seen along the tangent rays.
  flat = 0.1 * height_m / (height_m - 0.2)
  round_ = height_m * np.tan(np.arcsin(0.1 / (height_m - 0.1)))
  x = lambda u: (u - camera.cx_px) / camera.fx_px * height_m
  y = lambda v: (v - camera.cy_px) / camera.fy_px * height_m
  inside = {
      'box': lambda u, v: (abs(x(u)) < flat) & (abs(y(v)) < flat),
      'cylinder': lambda u, v: (abs(x(u)) < round_) & (
          abs(y(v)) < 1.5 * flat),
      'sphere': lambda u, v: x(u) ** 2 + y(v) ** 2 < round_ ** 2,
  }[shape]
  estimate = perception.detect_payload(_draw_blob(camera, inside), camera,
                                       body, (1, 0, 0, 0))
  assert estimate.shape == shape
  assert np.linalg.norm(estimate.position_xy_m) < 0.003
  assert estimate.width_m == pytest.approx(0.2, rel=0.03)
  assert estimate.length_m == pytest.approx(
      0.3 if shape == 'cylinder' else 0.2, rel=0.05)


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


@pytest.mark.parametrize('width_m, length_m', [
    (0.45, 1.0), (0.6, 0.8), (0.69, 0.4), (0.8, 1.0), (0.9, 0.6)])
def test_passage_width_and_place(width_m, length_m):
  env = morph_tasks.load('paper_box', seed=0, corridor_width=width_m,
                         corridor_length=length_m)
  env.reset()
  world, calibration = env.task.world, env.task.calibration.front_camera
  for distance_m, height_m, aside_m, closed in PASSAGE_VIEWS:
    position = (world.corridor_x_m - distance_m,
                world.corridor_centre_y_m + aside_m, height_m)
    quaternion = _quaternion(yaw_rad=0.03, roll_rad=-0.02, pitch_rad=0.04)
    estimate = perception.detect_passage(
        _view(env, 'front', position, quaternion, closed=closed),
        calibration, position, quaternion)
    case = (distance_m, height_m, aside_m, closed, estimate)
    assert estimate is not None, case
    assert abs(estimate.width_m - width_m) <= WIDTH_TOLERANCE_M, case
    assert abs(estimate.centre_y_m - world.corridor_centre_y_m) <= (
        WIDTH_TOLERANCE_M), case
    assert abs(estimate.entrance_x_m - world.corridor_x_m) <= (
        WIDTH_TOLERANCE_M), case


def test_passage_in_random_worlds():
  env = morph_tasks.load('random_any', seed=5)
  rng = np.random.default_rng(5)
  for _ in range(5):
    env.reset()
    world, calibration = env.task.world, env.task.calibration.front_camera
    position = (world.corridor_x_m - rng.uniform(0.8, 2.0),
                world.corridor_centre_y_m + rng.uniform(-0.4, 0.4),
                rng.uniform(1.0, 1.6))
    quaternion = _quaternion(*rng.uniform(-0.05, 0.05, 3))
    estimate = perception.detect_passage(
        _view(env, 'front', position, quaternion, closed=True), calibration,
        position, quaternion)
    assert abs(estimate.width_m - world.corridor_width_m) <= (
        WIDTH_TOLERANCE_M), (world, estimate)
    assert abs(estimate.centre_y_m - world.corridor_centre_y_m) <= (
        WIDTH_TOLERANCE_M), (world, estimate)


def test_passage_seen_yawed_is_right_or_not_reported():
  """With an edge out of view the estimate is withheld, never wrong."""
  env = morph_tasks.load('paper_box', seed=0, corridor_width=0.69)
  env.reset()
  world, calibration = env.task.world, env.task.calibration.front_camera
  seen = 0
  for yaw_rad in (-0.5, 0.35, 0.5):
    for aside_m in (-0.3, 0.0, 0.3):
      position = (world.corridor_x_m - 1.2, aside_m, 1.5)
      quaternion = _quaternion(yaw_rad=yaw_rad)
      estimate = perception.detect_passage(
          _view(env, 'front', position, quaternion, closed=True), calibration,
          position, quaternion)
      if estimate is not None:
        seen += 1
        assert abs(estimate.width_m - 0.69) <= WIDTH_TOLERANCE_M, (
            yaw_rad, aside_m, estimate)
  assert seen >= 5


def _ray_cast_barrier(camera, position, quaternion, entrance_x_m, gap_m,
                      supersample=4):
  """A barrier's front face with a gap, over a floor, anti-aliased."""
  centre, axes = _camera_frame(camera, position, quaternion)
  offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
  v, u = np.mgrid[0:camera.height_px, 0:camera.width_px].astype(float)
  cover = 0.0
  for du in offsets:
    for dv in offsets:
      rays = np.stack([(u + du - camera.cx_px) / camera.fx_px,
                       (v + dv - camera.cy_px) / camera.fy_px,
                       np.ones_like(u)], axis=-1) @ axes.T
      t = (entrance_x_m - centre[0]) / rays[..., 0]
      hit = centre + t[..., None] * rays
      cover = cover + ((t > 0) & (hit[..., 2] > 0) & (
          (hit[..., 1] > gap_m[1]) | (hit[..., 1] < gap_m[0])))
  cover = cover[..., None] / supersample ** 2
  image = cover * FRONT_FACE_RGB + (1 - cover) * np.array(FLOOR_RGB)
  return np.round(image).astype(np.uint8)


@pytest.mark.parametrize('aside_m', [-0.3, 0.0, 0.25])
def test_passage_of_a_synthetic_barrier(calibration, aside_m):
  camera = calibration.front_camera
  position, quaternion = (1.5, aside_m, 1.4), _quaternion(yaw_rad=0.05)
  gap_m = (-0.32, 0.38)
  estimate = perception.detect_passage(
      _ray_cast_barrier(camera, position, quaternion, 3.0, gap_m), camera,
      position, quaternion)
  assert estimate.width_m == pytest.approx(0.7, abs=0.01)
  assert estimate.centre_y_m == pytest.approx(0.03, abs=0.01)
  assert estimate.entrance_x_m == pytest.approx(3.0, abs=0.01)
