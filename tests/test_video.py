"""The --video camera keeps the vehicle in view through the passage.

The vehicle is placed (kinematically, no flight) inside the paper's passage
near its entrance, in the middle and near its exit, and at the drop zone
behind it; the segmentation of the video's main view must hold about as
much of the vehicle there as in the open, where a fixed view from the side
sees only the barrier.
"""

import mujoco
import numpy as np
import pytest
from dm_control.mujoco import engine

from morph_tasks import registry
from morph_tasks.apps import video

FLIGHT_HEIGHT_M = 1.5
# Of the vehicle's pixels in the open, this many must be seen in the
# passage (a clear view), and fewer than this many are a hidden vehicle.
IN_VIEW_FRACTION = 0.9
HIDDEN_FRACTION = 0.1
# Inside the passage by this much (its length is 0.8 m): nearer its ends a
# view from the side still sees the vehicle through the open end.
INSIDE_M = 0.25


@pytest.fixture(scope='module')
def env():
  env = registry.load('paper_box', seed=0)
  env.reset()
  yield env
  env.close()


def _place(env, x_m):
  """The vehicle at (x_m, 0, flight height), members closed as to pass."""
  vehicle, physics = env.task.vehicle, env.physics
  vehicle.set_pose(physics, position=(x_m, 0.0, FLIGHT_HEIGHT_M))
  joints = physics.bind(vehicle.joints)
  joints.qpos = joints.range[:, 1]
  physics.forward()
  tips_y = physics.bind(vehicle.tip_points).xpos[:, 1]
  assert np.all(np.abs(tips_y) < env.task.arena.openings[0].width_m / 2)
  return physics.bind(vehicle.body).xpos.copy()


def _vehicle_pixels(segmentation, vehicle_geom_ids):
  ids, types = segmentation[..., 0], segmentation[..., 1]
  return int(np.count_nonzero(np.isin(ids, list(vehicle_geom_ids))
                              & (types == int(mujoco.mjtObj.mjOBJ_GEOM))))


def _side_view(env, hub):
  """The video's main view as it is away from the barrier: from the side."""
  camera = engine.MovableCamera(env.physics, 360, 480)
  camera.set_pose(hub - (0.0, 0.0, video.LOOKAT_DROP_M), video.DISTANCE_M,
                  video.SIDE_ANGLES_DEG[0], video.ELEVATION_DEG)
  return camera.render(segmentation=True)


@pytest.fixture(scope='module')
def open_view_pixels(env):
  """Vehicle pixels of the video's view far from the barrier: the norm."""
  hub = _place(env, env.task.world.pickup_x_m)
  camera = video.MissionVideo(env)
  seen = camera.render_main(hub, np.zeros(3), 0.0, segmentation=True)
  assert camera.azimuth_deg == video.SIDE_ANGLES_DEG[0]  # From the side.
  return _vehicle_pixels(seen, camera.vehicle_geom_ids)


@pytest.mark.parametrize('where', ['entrance', 'middle', 'exit', 'drop'])
def test_the_vehicle_is_in_view_through_the_passage(env, open_view_pixels,
                                                    where):
  corridor = env.task.arena.barrier
  x_m = dict(entrance=corridor.entrance_x_m + INSIDE_M,
             middle=(corridor.entrance_x_m + corridor.exit_x_m) / 2,
             exit=corridor.exit_x_m - INSIDE_M,
             drop=env.task.world.drop_x_m)[where]
  hub = _place(env, x_m)
  camera = video.MissionVideo(env)
  seen = camera.render_main(hub, np.zeros(3), 0.0, segmentation=True)
  assert (_vehicle_pixels(seen, camera.vehicle_geom_ids)
          >= IN_VIEW_FRACTION * open_view_pixels)
  if where in ('middle', 'exit'):
    # The check can fail: a fixed view from the side sees the barrier.
    hidden = _side_view(env, hub)
    assert (_vehicle_pixels(hidden, camera.vehicle_geom_ids)
            < HIDDEN_FRACTION * open_view_pixels)


def test_frames_carry_the_inset_and_the_overlay(env):
  hub = _place(env, env.task.world.pickup_x_m)
  camera = video.MissionVideo(env)
  frame = camera.frame(phase='approach')
  assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8
  plain = camera.render_main(hub, np.zeros(3), 0.0)
  height, width = camera.inset_size
  inset = (slice(video.INSET_MARGIN_PX, video.INSET_MARGIN_PX + height),
           slice(480 - video.INSET_MARGIN_PX - width,
                 480 - video.INSET_MARGIN_PX))
  assert not np.array_equal(frame[inset], plain[inset])
  text = (slice(0, 40), slice(0, 200))
  assert not np.array_equal(frame[text], plain[text])
