"""Arena pieces, and the transport task handed its parts."""

import dataclasses

import numpy as np
import pytest
from dm_control import composer
from dm_control import mjcf

from arenas import pieces
from arenas.transport import PAPER_LAYOUT
from arenas.transport import TransportArena
from entities.payloads import Payload
from entities.quadcopter import MorphingQuadcopter
import morph_tasks
from morph_tasks import environment
from morph_tasks import registry
from morph_tasks.transport import Transport
from tests import test_judging

HEIGHT_M = 3.5


def _compiled(*entities):
  """A physics of an empty arena with the entities attached."""
  arena = composer.Arena()
  for entity in entities:
    arena.attach(entity)
  return mjcf.Physics.from_mjcf_model(arena.mjcf_model)


def _extents(physics, geoms):
  """(lo, hi) corners of each box geom, world frame."""
  bound = physics.bind(geoms)
  return bound.xpos - bound.size, bound.xpos + bound.size


class TestBarrier:

  def test_a_slit_is_two_walls_out_to_the_room(self):
    barrier = pieces.Barrier(kinds=('slit',), half_width_m=3.0)
    barrier.set_geometry(3.2, 0.8, ((0.2, 0.6, 0.0, HEIGHT_M),))
    lo, hi = _extents(_compiled(barrier), barrier.walls)
    assert len(barrier.walls) == 2
    np.testing.assert_allclose(lo[:, 0], 3.2)
    np.testing.assert_allclose(hi[:, 0], 4.0)
    # Left (+y) from the opening's edge to the room's wall, then right.
    np.testing.assert_allclose([lo[0, 1], hi[0, 1]], [0.5, 3.0])
    np.testing.assert_allclose([lo[1, 1], hi[1, 1]], [-3.0, -0.1])
    np.testing.assert_allclose(hi[:, 2], HEIGHT_M)
    opening, = barrier.openings
    assert (opening.bottom_m, opening.top_m) == (0.0, HEIGHT_M)

  def test_a_window_has_a_sill_and_a_lintel_and_a_doorway_a_lintel(self):
    barrier = pieces.Barrier(kinds=('window', 'doorway'), half_width_m=3.0)
    barrier.set_geometry(3.0, 0.5, ((-1.0, 0.8, 1.0, 2.0),
                                    (1.0, 0.9, 0.7, 2.5)))
    physics = _compiled(barrier)
    window, doorway = barrier.openings
    assert (window.bottom_m, window.top_m) == (1.0, 2.0)
    # A doorway is open to the floor whatever bottom is asked.
    assert (doorway.bottom_m, doorway.top_m) == (0.0, 2.5)
    assert len(barrier.walls) == 3 + 2 + 1  # Walls, lintels, sill.
    lo, hi = _extents(physics, barrier.walls)
    walls_y = sorted(zip(lo[:3, 1], hi[:3, 1]))
    np.testing.assert_allclose(walls_y, [(-3.0, -1.4), (-0.6, 0.55),
                                         (1.45, 3.0)])
    # Lintels from the openings' tops to the barrier's, the sill from the
    # floor to the window's bottom, each over its opening's width.
    np.testing.assert_allclose(lo[3:5, 2], [2.0, 2.5])
    np.testing.assert_allclose(hi[3:5, 2], HEIGHT_M)
    np.testing.assert_allclose([lo[5, 2], hi[5, 2]], [0.0, 1.0])
    np.testing.assert_allclose([lo[5, 1], hi[5, 1]], [-1.4, -0.6])
    assert window.contains((3.2, -1.0, 1.5))
    assert not window.contains((3.2, -1.0, 0.9))  # Under it: the sill.
    assert not window.contains((3.2, -1.0, 2.1))  # Over it: the lintel.
    assert not window.contains((2.9, -1.0, 1.5))  # Before the barrier.

  def test_a_gap_stands_between_two_obstacles(self):
    barrier = pieces.Barrier(kinds=('gap',), half_width_m=3.0,
                             gap_obstacle_width_m=0.5)
    barrier.set_geometry(3.0, 0.4, ((2.4, 0.6, 0.0, HEIGHT_M),))
    lo, hi = _extents(_compiled(barrier), barrier.walls)
    # The +y obstacle stops at the room's wall; the rest is open.
    np.testing.assert_allclose([lo[0, 1], hi[0, 1]], [2.7, 3.0])
    np.testing.assert_allclose([lo[1, 1], hi[1, 1]], [1.6, 2.1])

  @pytest.mark.parametrize('kinds, openings, message', [
      (('arch',), ((0.0, 0.6, 0.0, 3.5),), 'must be one of'),
      (('gap', 'slit'), ((0.0, 0.6, 0.0, 3.5),) * 2, 'stands alone'),
      (('slit', 'slit'), ((0.0, 0.6, 0.0, 3.5), (0.5, 0.6, 0.0, 3.5)),
       'overlap'),
      (('slit',), ((2.8, 0.6, 0.0, 3.5),), 'overlap'),
      (('window',), ((0.0, 0.6, 2.0, 1.0),), 'bottom < top'),
      (('slit',), ((0.0, 0.6, 0.0, 3.5),) * 2, '2 openings given'),
  ])
  def test_bad_openings_raise(self, kinds, openings, message):
    with pytest.raises(ValueError, match=message):
      pieces.Barrier(kinds=kinds).set_geometry(3.0, 0.5, openings)


def test_room_encloses_and_obstacle_stands_on_the_floor():
  room, obstacle = pieces.Room((-1.0, 2.0), 1.5, 3.0), pieces.Obstacle()
  obstacle.set_geometry((0.5, -0.2), (0.1, 0.2, 0.3))
  physics = _compiled(room, obstacle)
  lo, hi = _extents(physics, room.walls)
  assert hi[1, 1] == pytest.approx(-1.5) and lo[0, 1] == pytest.approx(1.5)
  assert hi[2, 0] == pytest.approx(-1.0) and lo[3, 0] == pytest.approx(2.0)
  assert physics.bind(room.ceiling).xpos[2] == pytest.approx(3.05)
  lo, hi = _extents(physics, [obstacle.geom])
  np.testing.assert_allclose(lo[0], (0.4, -0.4, 0.0))
  with pytest.raises(ValueError, match='half_size_m'):
    obstacle.set_geometry((0.0, 0.0), (0.1, 0.0, 0.1))


class _TwoBarriers(TransportArena):
  """The paper's hall with a second one-slit barrier after the first."""

  def _build(self, **kwargs):
    super()._build(**kwargs)
    self._second = pieces.Barrier(half_width_m=3.0, name='second_barrier')
    self._second.set_geometry(4.4, 0.3, ((0.0, 0.7, 0.0, HEIGHT_M),))
    self.attach(self._second)

  @property
  def openings(self):
    return self._barrier.openings + self._second.openings

  @property
  def barrier_walls(self):
    return self._barrier.walls + self._second.walls


def _env_of_parts(arena):
  task = Transport(arena, MorphingQuadcopter(), [Payload(shape='box')])
  return environment.Environment(task, time_limit=task.time_limit_s,
                                 random_state=0,
                                 recompile_mjcf_every_episode=False)


class TestTaskOfParts:

  def test_one_payload_only(self):
    with pytest.raises(ValueError, match='2 given'):
      Transport(TransportArena(), MorphingQuadcopter(),
                [Payload(shape='box'), Payload(shape='sphere')])

  def test_the_zone_detects_the_payload_and_forgets_it_each_episode(self):
    env = _env_of_parts(TransportArena(layout=PAPER_LAYOUT))
    env.reset()
    task, zone = env.task, env.task.arena.drop_zone
    hover = test_judging._action(env, 0.0)
    env.step(hover)
    assert not zone.inside(task.payload.geom)
    task.payload.set_pose(env.physics, position=(*zone.xy_m, 0.2))
    env.step(hover)
    assert zone.inside(task.payload.geom)
    env.reset()
    assert not zone.inside(task.payload.geom)

  def test_two_passages_are_passed_in_order(self):
    env = _env_of_parts(_TwoBarriers(layout=PAPER_LAYOUT))
    above = test_judging._grasp_and_lift(env)
    closed = env.task.calibration.theta_max_rad
    z = test_judging.FLIGHT_HEIGHT_M
    test_judging._drive(env, [above, (2.6, 0.0, z), (4.2, 0.0, z)], closed)
    progress = env.task.progress
    assert progress.in_passage and not progress.through_passage
    timestep = test_judging._drive(env, [(4.2, 0.0, z), (5.1, 0.0, z)],
                                   closed)
    assert not timestep.last() and progress.failure_reason is None
    assert env.task.progress.through_passage

  def test_around_the_second_barrier_is_no_passage(self):
    env = _env_of_parts(_TwoBarriers(layout=PAPER_LAYOUT))
    test_judging._disable_collisions(env, list(env.task.arena.barrier_walls))
    above = test_judging._grasp_and_lift(env)
    closed = env.task.calibration.theta_max_rad
    z = test_judging.FLIGHT_HEIGHT_M
    timestep = test_judging._drive(
        env, [above, (2.6, 0.0, z), (4.2, 0.0, z), (4.2, 1.2, z),
              (5.1, 1.2, z)], closed)
    assert timestep.last()
    assert env.task.progress.failure_reason == 'bypassed_passage'
    assert not env.task.progress.through_passage


class TestWindow:

  def test_the_window_world_has_a_sill_and_a_lintel(self):
    env = morph_tasks.load('window_box', seed=0)
    env.reset()
    arena = env.task.arena
    opening, = arena.openings
    assert (opening.kind, opening.bottom_m, opening.top_m) == (
        'window', 0.3, 1.85)
    lo, hi = _extents(env.physics, arena.barrier_walls)
    lintel, sill = 2, 3
    np.testing.assert_allclose([lo[lintel, 2], hi[lintel, 2]],
                               [1.85, arena.barrier.height_m])
    np.testing.assert_allclose([lo[sill, 2], hi[sill, 2]], [0.0, 0.3])
    np.testing.assert_allclose(
        [lo[sill, 1], hi[sill, 1]], opening.y_range_m)

  def test_procedural_windows_are_drawn_within_their_ranges(self):
    env = morph_tasks.load('window_any', seed=3)
    tops = set()
    for _ in range(3):
      env.reset()
      opening, = env.task.arena.openings
      assert 0.1 <= opening.bottom_m <= 0.3 and 1.8 <= opening.top_m <= 2.3
      tops.add(opening.top_m)
    assert len(tops) == 3

  @pytest.mark.parametrize('change', [dict(window_bottom_m=0.5),
                                      dict(window_top_m=1.6)])
  def test_a_window_too_small_to_pass_is_refused(self, change):
    layout = dataclasses.replace(registry.layout_for('window_box'), **change)
    with pytest.raises(ValueError, match='cannot always be passed'):
      registry.apply_overrides(layout)

  def test_a_window_needs_both_heights(self):
    layout = dataclasses.replace(PAPER_LAYOUT, window_top_m=2.0)
    with pytest.raises(ValueError, match='give both'):
      TransportArena(layout=layout)
