"""Whole missions of the grasp's failure handling, under ideal conditions.

A grip that cannot hold is found at lift-off and refused with a safe landing
instead of flying the mission empty; a payload that rolls out of the zone is
placed again or refused; pickups and zones at the registry's minimum gap
from the barrier are flown without touching it.
"""

import numpy as np
import pytest

import morph_tasks
from agents import ScriptedAgent
from morph_tasks import registry


def _fly(name, after_step=None, **overrides):
  """Flies a mission; `after_step(env, agent)` runs after each agent step."""
  env = morph_tasks.load(name, seed=0, conditions='ideal', **overrides)
  agent = ScriptedAgent.for_env(env)
  phases = []

  class _Watched:
    """The agent, with the phases it entered recorded."""

    def __getattr__(self, name):
      return getattr(agent, name)

    def step(self, timestep):
      action = agent.step(timestep)
      if not phases or phases[-1] != agent.phase:
        phases.append(agent.phase)
      if after_step is not None:
        after_step(env, agent)
      return action

  result = morph_tasks.run_episode(env, _Watched())
  return env, agent, phases, result.metrics


def _assert_landed_safely(env, agent):
  assert agent.phase == 'landed'
  assert not env.task.progress.crashed
  assert env.task.log.last('tilt') < np.deg2rad(5)


@pytest.mark.parametrize('override', [dict(payload_mass=1.5),
                                      dict(payload_friction=0.1)])
def test_a_grip_beyond_the_rating_is_retried_then_refused(override):
  env, agent, phases, m = _fly('paper_box', **override)
  # Tried again as often as allowed, or as the time limit leaves room for
  # another grasp and the rest of the mission.
  assert m['failure_reason'] in ('aborted_payload_slipped',
                                 'aborted_no_time_to_grasp_again')
  _assert_landed_safely(env, agent)
  attempts = agent.planner.grasp_attempts
  assert 2 <= attempts <= agent.planner.parameters.max_grasp_attempts
  assert phases.count('lift') == attempts
  # Found at the trial lift each time: the payload never left the floor
  # with it, and the vehicle never set off for the passage empty.
  assert not env.task.progress.lifted
  assert 'transport' not in phases


def _kick_after_release(speed_m_s, direction=(0.0, 1.0)):
  """As if released drifting: the payload rolls off sideways, once the
  vehicle has risen clear of it to look."""
  kicked = []

  def after_step(env, agent):
    if agent.phase != 'settle' or kicked or env.task.log.last('hub')[2] < 1.0:
      return
    env.task.payload.set_velocity(
        env.physics, velocity=[speed_m_s * direction[0],
                               speed_m_s * direction[1], 0.0])
    kicked.append(True)

  return after_step


def test_a_box_pushed_out_of_the_zone_is_picked_up_again_within_the_time():
  # Along a diagonal: between two members, seen at the first look. Placing
  # it again takes about 18 s, and begins here with 21 s left: it ends in
  # the exit about 0.2 s before the 60 s limit when flown to the end, so
  # the time budget (`agents/budget.py`) may refuse it while its landing
  # still fits.
  env, agent, phases, m = _fly('paper_box', after_step=_kick_after_release(
      3.5, direction=(np.sqrt(0.5), np.sqrt(0.5))),
                               pickup_xy=(1.4, 0.0), drop_xy=(4.5, 0.0))
  assert phases.count('passage') == 1
  # Picked up again after the settle look saw it out of the zone.
  assert phases.count('grasp') == 2
  assert phases.index('settle') < len(phases) - 1 - phases[::-1].index('grasp')
  if m['success']:
    assert agent.planner.placements == 2
  else:
    assert m['failure_reason'] == 'aborted_no_time_to_deliver'
    _assert_landed_safely(env, agent)
    assert m['mission_time_s'] < env.task.time_limit_s


def test_a_sphere_rolling_out_of_the_zone_is_placed_again_or_refused():
  env, agent, phases, m = _fly('paper_sphere',
                               after_step=_kick_after_release(0.6))
  if not m['success']:
    assert m['failure_reason'] in ('aborted_payload_not_at_rest_in_zone',
                                   'aborted_payload_outside_zone')
    _assert_landed_safely(env, agent)
  assert 'settle' in phases


@pytest.mark.parametrize('shape', ['box', 'cylinder', 'sphere'])
def test_pickup_and_zone_at_the_minimum_gap(shape):
  layout = registry.layout_for(f'paper_{shape}')
  gap = registry.min_gap_to_barrier_m(registry.payload_extent_bound_m(layout))
  entrance = layout.corridor_x_m
  exit_x = entrance + layout.corridor_length_m
  scouting_fractions = []

  def after_step(env, agent):
    del env
    if agent.phase == 'scouting':
      scouting_fractions.append(agent.planner.grasp.open_fraction)

  _, _, _, m = _fly(f'paper_{shape}', after_step=after_step,
                    pickup_xy=(entrance - gap, 0.0),
                    drop_xy=(exit_x + gap, 0.25))
  assert gap < 0.45  # Open, the members reach 0.66 m.
  assert m['success'], m['failure_reason']
  assert m['wall_contacts'] == 0
  # Near the barrier the members were closed part way while scouting.
  assert min(scouting_fractions) > 0.0
