"""Perception in the realistic preset's varied scenes.

Floors and walls of any colour and texture, lights from anywhere, payloads
of any hue, distractors on the floor, the drop zone's ring marker: each
seed draws another scene. Frames are rendered from the scene with the
vehicle placed by hand; the test adds depth noise (0.01 m per m^2 of range)
and image noise of sigma 8 of 255. Bars: payload within 0.03 m and 10 % of
its size with its shape right and the distractors ignored, passage width
within 0.03 m, drop zone centre within 0.05 m. The preset's camera mount
errors are in the scene: the calibration the agent holds is nominal.
"""

import numpy as np
import pytest

import morph_tasks
from agents import perception
from agents import perception_fusion
from agents import perception_marker
from agents import perception_passage
from agents import perception_payload
from tests import test_perception as helpers

SEEDS = range(8)


def _scene(seed, name='random_any'):
  env = morph_tasks.load(name, seed=seed, conditions='realistic')
  env.brief = np.asarray(env.reset().observation['mission_brief'],
                         float).ravel()
  return env


def _noisy_view(env, camera, position, quaternion, rng, closed=False):
  return helpers._view(env, camera, position, quaternion, closed=closed,
                       rng=rng, depth_noise=helpers.DEPTH_NOISE_M_PER_M2,
                       image_noise=helpers.IMAGE_NOISE_LEVELS)


def _objects_seen_down(env, position, quaternion, rng):
  """The down camera's noisy frame from there, and the objects found in it."""
  camera = env.task.calibration.down_camera
  image, depth = _noisy_view(env, 'down', position, quaternion, rng)
  floor = perception.see_floor(depth, camera, position, quaternion,
                               helpers.DEPTH_NOISE_M_PER_M2)
  objects, _ = perception_payload.detect_objects(
      image, floor, camera, helpers.IMAGE_NOISE_LEVELS)
  return image, depth, objects


@pytest.mark.parametrize('seed', SEEDS)
def test_payload_among_distractors(seed):
  env = _scene(seed)
  world = env.task.world
  rng = np.random.default_rng(seed)
  truth_xy = helpers._payload_xy(env)
  objects_seen = 0
  for _ in range(3):
    position = (*(truth_xy + rng.uniform(-0.2, 0.2, 2)),
                rng.uniform(1.1, 1.5))
    quaternion = helpers._quaternion(*rng.uniform(-0.05, 0.05, 3))
    image, depth, objects = _objects_seen_down(env, position, quaternion,
                                               rng)
    objects_seen = max(objects_seen, len(objects))
    estimate = helpers._detect_payload(env, (image, depth), position,
                                       quaternion, noisy=True)
    case = (seed, world, position, estimate)
    assert estimate is not None, case
    assert estimate.shape == world.payload_shape, case
    assert np.linalg.norm(estimate.position_xy_m - truth_xy) <= (
        helpers.POSITION_TOLERANCE_M), case
    assert abs(estimate.width_m / world.payload_size_m - 1) <= (
        helpers.SIZE_TOLERANCE), case
  assert objects_seen >= 1


def test_distractors_are_seen_and_ignored():
  """Looking between the payload and a distractor: both seen, one chosen."""
  crowded = 0
  for seed in range(16):
    env = _scene(seed)
    camera = env.task.calibration.down_camera
    truth_xy = helpers._payload_xy(env)
    shown = [xy for xy in env.physics.bind(
        env.task.arena.scenery.distractors).xpos if xy[2] > -1.0]
    near = [xy[:2] for xy in shown
            if np.linalg.norm(xy[:2] - truth_xy) < 2.4]
    if not near:
      continue
    crowded += 1
    # The image's long side (the body's y) along the line between them.
    line = near[0] - truth_xy
    position = (*((truth_xy + near[0]) / 2), 1.8)
    quaternion = helpers._quaternion(np.arctan2(line[1], line[0]) - np.pi / 2)
    image, depth = helpers._view(env, 'down', position, quaternion)
    floor = perception.see_floor(depth, camera, position, quaternion, 0.0)
    objects, cut = perception_payload.detect_objects(image, floor, camera)
    seen = list(objects) + [None] * len(cut)
    assert len(seen) >= 2, (seed, objects, cut)
    payload = perception_payload.nearest_object(
        objects, cut, helpers._pickup_xy(env))
    assert payload is not None, seed
    assert np.linalg.norm(payload.position_xy_m - truth_xy) <= 0.03, seed
  assert crowded >= 3


def test_flat_distractors_are_not_payload_shaped():
  """Seen from the heights the agent scouts and aligns from, the flat box
  distractor (0.18 x 0.12 x 0.08 m) is measured but never payload-shaped;
  the payload always is, from there and from higher up."""
  flat_seen = 0
  for seed in range(24):
    env = _scene(seed)
    box = env.physics.bind(env.task.arena.scenery.distractors[0]).xpos
    if box[2] < -1.0:
      continue
    rng = np.random.default_rng(seed)
    for height_m in (1.2, 1.5, 2.0):
      position = (*(box[:2] + rng.uniform(-0.2, 0.2, 2)), height_m)
      quaternion = helpers._quaternion(*rng.uniform(-0.05, 0.05, 3))
      _, _, objects = _objects_seen_down(env, position, quaternion, rng)
      near = [o for o in objects
              if np.linalg.norm(o.position_xy_m - box[:2]) < 0.1]
      truth_xy = helpers._payload_xy(env)
      for o in objects:
        if np.linalg.norm(o.position_xy_m - truth_xy) < 0.05:
          assert o.payload_shaped, (seed, height_m, o)
      if near and height_m <= 1.5:
        flat_seen += 1
        assert not near[0].payload_shaped, (seed, height_m, near[0])
  assert flat_seen >= 6


@pytest.mark.parametrize('seed', SEEDS)
def test_passage_in_varied_scenes(seed):
  env = _scene(seed)
  world, camera = env.task.world, env.task.calibration.front_camera
  rng = np.random.default_rng(100 + seed)
  position = (world.corridor_x_m - rng.uniform(1.0, 1.4),
              world.corridor_centre_y_m + rng.uniform(-0.1, 0.1),
              rng.uniform(1.3, 1.6))
  quaternion = helpers._quaternion(*rng.uniform(-0.03, 0.03, 3))
  estimates = []
  for _ in range(3):
    image, depth = _noisy_view(env, 'front', position, quaternion, rng,
                               closed=True)
    estimate = perception_passage.detect_passage(
        image, depth, camera, position, quaternion,
        depth_noise_m_per_m2=helpers.DEPTH_NOISE_M_PER_M2)
    if estimate is not None:
      estimates.append(estimate)
  case = (seed, world, estimates)
  assert len(estimates) >= 2, case
  fused, _ = perception_fusion.fuse(
      [(e.width_m, e.centre_y_m) for e in estimates],
      [(e.width_sigma_m, e.centre_sigma_m) for e in estimates], (0.01, 0.01))
  assert abs(fused.value[0] - world.corridor_width_m) <= (
      helpers.WIDTH_TOLERANCE_M), case
  # The camera's true mount is turned by up to 1 degree about each axis;
  # the floor fit takes out what tilts the floor, not the turn about the
  # vertical, which moves the whole view by up to 2.5 cm at 1.4 m. The width
  # does not move with it.
  assert abs(fused.value[1] - world.corridor_centre_y_m) <= (
      helpers.WIDTH_TOLERANCE_M + 0.025), case


@pytest.mark.parametrize('seed', SEEDS)
def test_drop_zone_marker_in_varied_scenes(seed):
  env = _scene(seed)
  camera = env.task.calibration.down_camera
  brief = env.brief[2:]
  truth = env.physics.bind(env.task.arena.drop_zone.geom).xpos[:2].copy()
  error_m = env.task.sensor_data_sheet.drop_zone_brief_error_m
  assert np.linalg.norm(brief - truth) <= error_m + 1e-9
  rng = np.random.default_rng(200 + seed)
  # From beside the brief's centre, carrying the payload (members closed).
  position = (*(brief + (0.0, 0.6 * rng.choice([-1, 1]))), 1.5)
  quaternion = helpers._quaternion(*rng.uniform(-0.03, 0.03, 3))
  image, depth = _noisy_view(env, 'down', position, quaternion, rng,
                             closed=True)
  estimate = perception_marker.detect_marker(
      image, depth, camera, position, quaternion, brief, error_m,
      depth_noise_m_per_m2=helpers.DEPTH_NOISE_M_PER_M2)
  assert estimate is not None, seed
  assert np.linalg.norm(estimate.centre_xy_m - truth) <= (
      helpers.MARKER_TOLERANCE_M), (seed, estimate, truth)
