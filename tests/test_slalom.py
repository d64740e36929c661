"""The slalom and cluttered families: their worlds, their checks, missions.

The worlds are built and drawn per seed; a layout that some draw could not
pass is refused before anything is built; the fixed variants are flown end
to end by the scripted agent under ideal conditions.
"""

import dataclasses

import numpy as np
import pytest

import morph_tasks
from agents import ScriptedAgent
from agents import route as route_lib
from arenas.pieces import BARRIER_HEIGHT_M
from arenas.transport import BarrierLayout, ObstacleLayout
from morph_tasks import registry
from morph_tasks import route_checks

FAMILIES = ('slalom_box', 'slalom_any', 'slalom3_any', 'slalom_window_any',
            'slalom_doorway_any', 'cluttered_box', 'cluttered_any',
            'cluttered_tall_any')


def _world(name, seed):
  env = morph_tasks.load(name, seed=seed)
  env.reset()
  return env, env.task.world


@pytest.mark.parametrize('name', FAMILIES)
def test_each_family_builds_and_is_the_same_world_per_seed(name):
  env, world = _world(name, seed=3)
  arena = env.task._arena  # pylint: disable=protected-access
  slalom = name.startswith('slalom')
  assert len(arena.barriers) == (3 if name == 'slalom3_any' else
                                  2 if slalom else 1)
  assert len(arena.obstacles) == (0 if slalom else 4)
  _, again = _world(name, seed=3)
  assert again == world
  _, other = _world(name, seed=4)
  assert (other == world) == name.endswith('_box')


def test_slalom_openings_alternate_and_the_brief_names_the_barriers():
  env = morph_tasks.load('slalom_any', seed=0)
  for _ in range(3):
    timestep = env.reset()
    first, second = env.task._arena.openings  # pylint: disable=protected-access
    offset = second.centre_y_m - first.centre_y_m
    assert 0.5 <= abs(offset) <= 0.9
    # The second barrier stands where the stop before it leaves room.
    assert second.entrance_x_m - first.exit_x_m >= (
        route_checks.SLALOM_TURN_ROOM_M)
    np.testing.assert_allclose(timestep.observation['barrier_brief'],
                               [3.1, 5.85])
  paper = morph_tasks.load('paper_box', seed=0).reset().observation
  assert 'barrier_brief' not in paper


def test_crates_stand_clear_of_the_route_and_below_the_payload():
  layout = registry.layout_for('cluttered_any')
  highest = registry.LIMITS.window_bounds_m(0.24)[0]
  env = morph_tasks.load('cluttered_any', seed=1)
  for _ in range(3):
    env.reset()
    world = env.task.world
    for crate in world.obstacles:
      assert crate.height_m <= highest - route_checks.CRATE_HEIGHT_MARGIN_M
      assert np.hypot(crate.x_m - world.pickup_x_m,
                      crate.y_m - world.pickup_y_m) > (
                          route_checks.CRATE_PICKUP_CLEARANCE_M)
      assert not (world.corridor_x_m - 1.5 < crate.x_m
                  < world.corridor_x_m + world.corridor_length_m + 0.5)
  assert layout.distractor_slots == registry.CLUTTER_DISTRACTOR_SLOTS


@pytest.mark.parametrize('name, kind', [('slalom_window_any', 'window'),
                                         ('slalom_doorway_any', 'doorway')])
def test_the_second_opening_is_a_window_or_doorway_the_vehicle_fits(
    name, kind):
  highest_bottom, lowest_top = registry.LIMITS.window_bounds_m(0.24)
  env = morph_tasks.load(name, seed=2)
  for _ in range(3):
    env.reset()
    first, second = env.task._arena.openings  # pylint: disable=protected-access
    assert (first.kind, second.kind) == ('slit', kind)
    assert (second.bottom_m > 0) == (kind == 'window')
    assert second.bottom_m <= highest_bottom
    assert lowest_top <= second.top_m < BARRIER_HEIGHT_M


def _second(**changes):
  fields = dict(entrance_x_m=5.6, length_m=0.4, offset_y_m=0.7, width_m=0.7)
  fields.update(changes)
  return dataclasses.replace(registry.layout_for('slalom_box'),
                             more_barriers=(BarrierLayout(**fields),))


@pytest.mark.parametrize('layout, message', [
    (_second(entrance_x_m=4.5), 'turn and line up'),
    (_second(offset_y_m=1.4), 'sees the opening'),
    (dataclasses.replace(_second(), corridor_centre_y_m=2.2),
     'wall before the hall side'),
    (_second(width_m=0.3), 'closed frame'),
    (_second(bottom_m=0.2, top_m=1.6), 'cannot always be passed'),
    (_second(bottom_m=0.6, top_m=2.0), 'cannot always be passed'),
    (_second(top_m=BARRIER_HEIGHT_M + 0.1), 'within the barrier'),
    (_second(bottom_m=0.2, top_m=BARRIER_HEIGHT_M), 'must stay below'),
    (dataclasses.replace(_second(), drop_x_m=6.1), 'after the last exit'),
    (dataclasses.replace(_second(), hall_end_x_m=7.5), 'beyond the drop'),
])
def test_a_slalom_that_cannot_be_passed_raises(layout, message):
  with pytest.raises(ValueError, match=message):
    registry.apply_overrides(layout)


def _crate(**changes):
  fields = dict(x_m=1.0, y_m=0.0, half_length_m=0.15, half_width_m=0.2,
                height_m=0.25)
  fields.update(changes)
  return dataclasses.replace(registry.layout_for('cluttered_box'),
                             obstacles=(ObstacleLayout(**fields),))


@pytest.mark.parametrize('layout, message', [
    (_crate(height_m=0.6), 'under the carried payload'),
    (_crate(x_m=2.5, y_m=1.5), 'before and through the barriers'),
    (_crate(x_m=1.4), 'from the pickup'),
    (_crate(x_m=0.5), 'from the start'),
    (_crate(x_m=5.6, y_m=0.5), 'from the drop zone'),
])
def test_a_crate_in_the_way_raises(layout, message):
  with pytest.raises(ValueError, match=message):
    registry.apply_overrides(layout)


def test_the_route_stops_short_of_each_next_barrier():
  route = route_lib.Route((3.0, 5.6))
  assert route.leg_end_x_m(6.9) == pytest.approx(4.1)
  assert route.pass_one() and route.passed == 1
  assert route.leg_end_x_m(6.9) == 6.9
  assert not route.pass_one()
  with pytest.raises(ValueError, match='already passed'):
    route.pass_one()
  assert route_lib.Route().leg_end_x_m(5.0) == 5.0
  with pytest.raises(ValueError, match='must increase'):
    route_lib.Route((5.6, 3.0))


@pytest.mark.parametrize('name', ['slalom_box', 'cluttered_box',
                                  'slalom_window_any'])
def test_the_fixed_variant_mission_succeeds(name):
  env = morph_tasks.load(name, seed=0)
  agent = ScriptedAgent.for_env(env)
  result = morph_tasks.run_episode(env, agent)
  m = result.metrics
  assert m['success'], m['failure_reason']
  assert m['wall_contacts'] == 0
  if name.startswith('slalom'):
    assert agent.planner.route.passed == 2
