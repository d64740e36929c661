"""The --video camera keeps the vehicle in view through every passage.

The vehicle is placed (kinematically, no flight) inside each opening of
every registered task's world (seed 0) and of a hall with two barriers,
near its entrance, in the middle and near its exit, and at the drop zone;
the segmentation of the video's main view must hold about as much of the
vehicle there as in the open, and its colour frame must not be the
barrier's blue, where the same view with the barriers drawn whole sees
only the barrier.
"""

import mujoco
import numpy as np
import pytest
from dm_control import composer

from arenas import pieces
from entities import MorphingQuadcopter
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
# A frame is the barrier's when more than this share of it is barrier blue.
WALL_DOMINATED_FRACTION = 0.5


def _load(name):
  env = registry.load(name, seed=0)
  env.reset()
  return env


@pytest.fixture(scope='module')
def env():
  env = _load('paper_box')
  yield env
  env.close()


def _place(env, x_m, y_m=0.0, z_m=FLIGHT_HEIGHT_M):
  """The vehicle at (x_m, y_m, z_m), members closed as to pass."""
  vehicle, physics = env.task.vehicle, env.physics
  vehicle.set_pose(physics, position=(x_m, y_m, z_m))
  joints = physics.bind(vehicle.joints)
  joints.qpos = joints.range[:, 1]
  physics.forward()
  return physics.bind(vehicle.body).xpos.copy()


def _vehicle_pixels(segmentation, vehicle_geom_ids):
  ids, types = segmentation[..., 0], segmentation[..., 1]
  return int(np.count_nonzero(np.isin(ids, list(vehicle_geom_ids))
                              & (types == int(mujoco.mjtObj.mjOBJ_GEOM))))


def _wall_blue_fraction(image):
  """Share of pixels of the barrier's blue (pieces.BARRIER_RGBA, lit)."""
  r, g, b = (image[..., i].astype(float) for i in range(3))
  return float(np.mean((b > 100) & (b > 1.8 * r) & (b > 1.5 * g)))


def _passage_points(env):
  """(label, hub x, y, z) inside each opening, and at the drop zone."""
  points = []
  for i, opening in enumerate(env.task.arena.openings):
    z_m = min(max(FLIGHT_HEIGHT_M, opening.bottom_m + 0.7),
              opening.top_m - 0.3)
    for where, x_m in (
        ('entrance', opening.entrance_x_m + INSIDE_M),
        ('middle', (opening.entrance_x_m + opening.exit_x_m) / 2),
        ('exit', opening.exit_x_m - INSIDE_M)):
      points.append((f'opening {i} {where}', x_m, opening.centre_y_m, z_m))
  drop_x_m, drop_y_m = env.task.arena.drop_zone.xy_m
  points.append(('drop', drop_x_m, drop_y_m, FLIGHT_HEIGHT_M))
  return points


class _TwoBarrierArena(composer.Arena):
  """A hall with two barriers: a slit, then a window offset from it."""

  def _build(self, name='two_barriers'):
    super()._build(name=name)
    x_range_m, half_width_m, height_m = (-1.5, 8.0), 3.0, 3.5
    self._room = pieces.Room(x_range_m, half_width_m, height_m)
    self._barriers = (
        pieces.Barrier(kinds=('slit',), half_width_m=half_width_m,
                       height_m=height_m, name='barrier_0'),
        pieces.Barrier(kinds=('window',), half_width_m=half_width_m,
                       height_m=height_m, name='barrier_1'))
    self._barriers[0].set_geometry(3.0, 0.5, ((-0.8, 0.65, 0.0, height_m),))
    self._barriers[1].set_geometry(5.0, 0.6, ((0.7, 0.7, 0.5, 2.1),))
    self._drop_zone = pieces.DropZone(0.3, (0.1, 0.7, 0.2, 1.0))
    self._drop_zone.set_position((6.8, 0.0))
    self._pickup_pad = pieces.PickupPad()
    self._pickup_pad.set_position((1.5, 0.0))
    for piece in (pieces.Floor(half_length_m=4.75, half_width_m=half_width_m,
                               centre_x_m=3.25), self._room,
                  *self._barriers, self._drop_zone, self._pickup_pad):
      self.attach(piece)

  @property
  def room(self):
    return self._room

  @property
  def openings(self):
    return sum((b.openings for b in self._barriers), ())

  @property
  def barrier_walls(self):
    return sum((b.walls for b in self._barriers), ())

  @property
  def drop_zone(self):
    return self._drop_zone

  @property
  def pickup_pad(self):
    return self._pickup_pad


class _TwoBarrierScene(composer.Task):
  """The vehicle in the two-barrier hall: enough for the video's camera."""

  def __init__(self):
    self.arena = _TwoBarrierArena()
    self.vehicle = MorphingQuadcopter()
    self.arena.add_free_entity(self.vehicle)

  @property
  def root_entity(self):
    return self.arena

  def get_reward(self, physics):
    return 0.0


def _check_in_view_through_every_passage(env, name):
  camera = video.MissionVideo(env, shadows=False)
  pickup_x_m, pickup_y_m = env.task.arena.pickup_pad.xy_m
  in_open = _vehicle_pixels(
      camera.render_main(_place(env, pickup_x_m, pickup_y_m),
                         segmentation=True), camera.vehicle_geom_ids)
  assert in_open > 1000
  for label, x_m, y_m, z_m in _passage_points(env):
    hub = _place(env, x_m, y_m, z_m)
    seen = _vehicle_pixels(camera.render_main(hub, segmentation=True),
                           camera.vehicle_geom_ids)
    assert seen >= IN_VIEW_FRACTION * in_open, (name, label, seen, in_open)
    if 'middle' in label:
      frame = camera.render_main(hub).copy()
      assert _wall_blue_fraction(frame) < WALL_DOMINATED_FRACTION, (
          name, label)


@pytest.mark.parametrize('name', registry.ALL)
def test_the_vehicle_is_in_view_through_every_passage(name):
  """Every registered task, its world of seed 0."""
  env = _load(name)
  _check_in_view_through_every_passage(env, name)
  env.close()


def test_the_vehicle_is_in_view_through_two_barriers_in_a_row():
  env = composer.Environment(_TwoBarrierScene(), random_state=0)
  env.reset()
  assert len(env.task.arena.openings) == 2
  _check_in_view_through_every_passage(env, 'two barriers')
  env.close()


def test_the_checks_can_fail_with_the_barrier_drawn_whole(env):
  """Uncut, the same view sees only the barrier in the passage."""
  camera = video.MissionVideo(env, shadows=False)
  in_open = _vehicle_pixels(
      camera.render_main(_place(env, env.task.world.pickup_x_m),
                         segmentation=True), camera.vehicle_geom_ids)
  opening = env.task.arena.openings[0]
  for x_m in ((opening.entrance_x_m + opening.exit_x_m) / 2,
              opening.exit_x_m - INSIDE_M):
    hub = _place(env, x_m)
    hidden = camera.render_main(hub, segmentation=True, cut=False)
    assert (_vehicle_pixels(hidden, camera.vehicle_geom_ids)
            < HIDDEN_FRACTION * in_open)
    whole = camera.render_main(hub, cut=False)
    assert _wall_blue_fraction(whole) > WALL_DOMINATED_FRACTION


def test_frames_carry_the_inset_and_the_overlay(env):
  hub = _place(env, env.task.world.pickup_x_m)
  camera = video.MissionVideo(env, shadows=False)
  frame = camera.frame(phase='approach')
  assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8
  plain = camera.render_main(hub)
  height, width = camera.inset_size
  inset = (slice(video.INSET_MARGIN_PX, video.INSET_MARGIN_PX + height),
           slice(480 - video.INSET_MARGIN_PX - width,
                 480 - video.INSET_MARGIN_PX))
  assert not np.array_equal(frame[inset], plain[inset])
  text = (slice(0, 40), slice(0, 200))
  assert not np.array_equal(frame[text], plain[text])


def test_the_stage_frame_is_taken_past_the_middle_of_an_opening(env):
  camera = video.MissionVideo(env, shadows=False)
  opening = env.task.arena.openings[0]
  middle_x_m = (opening.entrance_x_m + opening.exit_x_m) / 2
  for x_m, inside in ((env.task.world.pickup_x_m, False),
                      (opening.entrance_x_m + 0.05, False),
                      (middle_x_m + 0.05, True), (opening.exit_x_m + 0.05,
                                                  False)):
    _place(env, x_m)
    assert camera.in_opening_middle() == inside, x_m
