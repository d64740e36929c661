"""Pillars on the way: drawn in the way and passable, seen, flown around.

The world's pillar stands in the lane from the start to the pickup in every
draw; a pillar some draw could not pass by is refused; the agent that looks
flies around it, one that does not look touches it and fails.
"""

import dataclasses

import numpy as np
import pytest

import morph_tasks
from agents import ScriptedAgent
from agents import avoidance as avoidance_lib
from agents import trajectory
from arenas.transport import ObstacleLayout
from morph_tasks import registry
from morph_tasks import route_checks

# The open members' reach (m), which the lane around the start-to-pickup
# line is as wide as on each side.
OPEN_REACH_M = 0.66


def _lane_distance_m(point_xy, a_xy, b_xy):
  """How far a point lies from the segment a-b (m)."""
  a, b, p = (np.asarray(v, float) for v in (a_xy, b_xy, point_xy))
  t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
  return float(np.linalg.norm(p - (a + t * (b - a))))


def test_the_pillar_stands_in_the_way_and_the_brief_says_only_its_depth():
  env = morph_tasks.load('cluttered_tall_any', seed=5)
  for _ in range(3):
    timestep = env.reset()
    world = env.task.world
    pillar = world.obstacles[0]
    assert pillar.height_m >= route_checks.PILLAR_MIN_HEIGHT_M
    assert all(o.height_m < 0.3 for o in world.obstacles[1:])
    # Within the open members' reach of the straight line to the pickup.
    assert _lane_distance_m((pillar.x_m, pillar.y_m), (0.0, 0.0),
                            (world.pickup_x_m, world.pickup_y_m)) < (
                                OPEN_REACH_M)
    np.testing.assert_allclose(timestep.observation['pillar_brief'], [0.24])
  paper = morph_tasks.load('cluttered_any', seed=0).reset().observation
  assert 'pillar_brief' not in paper


def _pillar(**changes):
  fields = dict(x_m=1.2, y_m=0.0, half_length_m=0.1, half_width_m=0.15,
                height_m=2.4)
  fields.update(changes)
  return dataclasses.replace(registry.layout_for('cluttered_tall_any'),
                             obstacles=(ObstacleLayout(**fields),))


@pytest.mark.parametrize('layout, message', [
    (_pillar(height_m=1.0), 'or at least 2.0 m'),
    (_pillar(x_m=1.6), 'from the pickup'),
    (_pillar(x_m=0.9), 'from the start'),
    (_pillar(half_width_m=2.5), 'to pass beside it'),
])
def test_a_pillar_that_cannot_be_passed_raises(layout, message):
  with pytest.raises(ValueError, match=message):
    registry.apply_overrides(layout)


def _move(start, goal, time_s):
  return trajectory.Quintic(start, goal, time_s, 2.0)


def test_the_leg_keeps_clear_of_every_point_seen_in_the_way():
  avoidance = avoidance_lib.Avoidance()
  avoidance.reset(pillar_depth_m=0.3)
  # A pillar's front face and one side, as a camera over the start sees
  # them, and a wall far to the side.
  face = np.stack([np.full(60, 1.1), np.linspace(-0.35, 0.05, 60)], -1)
  side = np.stack([np.linspace(1.1, 1.2, 15), np.full(15, 0.05)], -1)
  wall = np.stack([np.linspace(0.5, 3.0, 300), np.full(300, -3.0)], -1)
  # And a lone pixel of depth noise, which is no obstacle.
  noise = np.array([[1.8, -0.1]])
  avoidance._points_xy_m = [face, side, wall, noise]  # pylint: disable=protected-access
  start = trajectory.rest((0.0, 0.0, 1.5))
  leg = avoidance.leg(start, np.array([2.4, -0.1, 1.5]), 0.0, _move)
  samples = np.array([leg.sample(t).position[:2]
                      for t in np.linspace(0.0, leg.end_time_s, 400)])
  seen = np.concatenate([face, side])
  # The back is unseen: the brief's depth stands for it.
  hidden = np.stack([np.full(60, 1.4), np.linspace(-0.35, 0.05, 60)], -1)
  for points in (seen, hidden):
    gaps = np.linalg.norm(samples[:, None] - points[None], axis=-1)
    assert gaps.min() >= avoidance_lib.AvoidanceParameters().clearance_m - 1e-6
  # Around the nearer side (+y here), no farther than the pillar asks (not
  # around the noise), and on to the goal.
  assert 0.8 < samples[:, 1].max() < 1.0
  np.testing.assert_allclose(leg.goal.position, [2.4, -0.1, 1.5])


def test_nothing_solid_in_the_way_leaves_the_leg_straight():
  avoidance = avoidance_lib.Avoidance()
  avoidance.reset(pillar_depth_m=0.3)
  beside = np.stack([np.full(40, 1.0), np.linspace(2.0, 2.4, 40)], -1)
  lone = np.array([[1.2, 0.0], [1.9, 0.05]])  # Noise on the line itself.
  avoidance._points_xy_m = [beside, lone]  # pylint: disable=protected-access
  leg = avoidance.leg(trajectory.rest((0.0, 0.0, 1.5)),
                      np.array([2.4, 0.0, 1.5]), 0.0, _move)
  assert isinstance(leg, trajectory.Quintic) and not avoidance.detours


def _fly(look):
  env = morph_tasks.load('cluttered_tall_any', seed=0)
  agent = ScriptedAgent.for_env(env)
  if not look:  # As if the brief had said nothing of pillars.
    reset = agent.planner.avoidance.reset
    agent.planner.avoidance.reset = lambda depth: reset(None)
  return agent, morph_tasks.run_episode(env, agent).metrics


def test_the_pillar_is_seen_and_flown_around():
  agent, m = _fly(look=True)
  assert m['success'], m['failure_reason']
  # Once, on the way from the start to the pickup: two waypoints aside.
  detours = agent.planner.avoidance.detours
  assert len(detours) == 1 and len(detours[0]) == 2


def test_a_vehicle_that_does_not_look_touches_the_pillar_and_fails():
  _, m = _fly(look=False)
  assert not m['success'] and m['failure_reason'] == 'obstacle_contact'
