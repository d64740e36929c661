"""The transport task with several payloads, and one payload as before."""

import dataclasses
import os

import numpy as np
import pytest
from dm_control import composer

import agents
import morph_tasks
from agents import placement
from agents.perception_passage import PassageEstimate
from agents.perception_payload import PayloadEstimate
from agents import planner as planner_lib
from agents import relay
from agents import trajectory
from arenas.transport import PayloadLayout
from arenas.transport import TransportArena
from entities import quadcopter
from entities.payloads import Payload
from morph_tasks import conditions as conditions_lib
from morph_tasks import environment
from morph_tasks import episode
from morph_tasks import metrics as metrics_lib
from morph_tasks import registry
from morph_tasks import runner
from morph_tasks import transport
from tests.data.record_episodes import EPISODES
from tests.data.record_episodes import replay

RECORDED = os.path.join(os.path.dirname(__file__), 'data',
                        'one_payload_episodes.npz')


@pytest.mark.parametrize('name,seed', EPISODES)
def test_one_payload_episodes_are_those_of_main(name, seed):
  """Bit for bit what main's task (b2a95ea) made of the same actions."""
  recorded = np.load(RECORDED)
  key = f'{name}_{seed}'
  env = morph_tasks.load(name, seed=seed, conditions='ideal')
  qpos, obs, rewards, flags = replay(env, recorded[f'{key}_actions'])
  assert qpos == str(recorded[f'{key}_qpos_sha1'])
  assert obs == str(recorded[f'{key}_obs_sha1'])
  np.testing.assert_array_equal(rewards, recorded[f'{key}_rewards'])
  np.testing.assert_array_equal(flags, recorded[f'{key}_flags'])


@pytest.fixture(scope='module')
def relay_mission():
  """relay_mixed flown once under ideal conditions by the relay agent."""
  env = morph_tasks.load('relay_mixed', seed=0, conditions='ideal')
  agent = agents.agent_for(env)
  result = runner.run_episode(env, agent)
  return env, agent, result


def test_relay_world_has_a_pad_per_payload_apart():
  env = morph_tasks.load('relay_mixed', seed=0)
  timestep = env.reset()
  task = env.task
  assert [p.shape for p in task.payloads] == ['box', 'sphere']
  pads = np.array([pad.xy_m for pad in task.arena.pickup_pads])
  assert np.linalg.norm(pads[0] - pads[1]) >= (
      registry.LIMITS.min_pad_separation_m(0.2))
  for payload, pad in zip(task.payloads, pads):
    np.testing.assert_allclose(
        env.physics.bind(payload.geom).xpos[:2], pad, atol=1e-6)
  # Each payload's nominal pickup, then the zone's centre.
  np.testing.assert_allclose(timestep.observation['mission_brief'],
                             [2.0, -0.6, 2.0, 0.6, 5.0, 0.0])
  assert task.time_limit_s == 2 * transport.TIME_LIMIT_S
  one = morph_tasks.load('paper_box', seed=0).reset()
  assert one.observation['mission_brief'].shape == (4,)


def test_relay_trio_has_three_pads_and_a_zone_for_three():
  layout = registry.layout_for('relay_trio')
  assert [p.shape for p in layout.payloads] == ['box', 'cylinder', 'sphere']
  arena = TransportArena(layout=layout)
  assert len(arena.pickup_pads) == 3
  # Slots 0.6 m apart across the zone, 0.25 m of room around the outer ones.
  assert arena.drop_zone.radius_m == pytest.approx(0.85)


@pytest.mark.parametrize('seed', [0, 5])
def test_relay_any_is_the_same_world_and_episode_per_seed(seed):
  def first_steps():
    env = morph_tasks.load('relay_any', seed=seed, conditions='realistic')
    env.reset()
    for _ in range(25):
      timestep = env.step(np.full(5, 4.0))
    return env.task.world, env.physics.data.qpos.copy(), timestep.reward

  (world_a, qpos_a, reward_a), (world_b, qpos_b, reward_b) = (
      first_steps(), first_steps())
  assert world_a == world_b
  np.testing.assert_array_equal(qpos_a, qpos_b)
  assert reward_a == reward_b
  other = morph_tasks.load('relay_any', seed=seed + 1)
  other.reset()
  assert other.task.world.payloads != world_a.payloads


def test_relay_any_draws_pads_the_registry_allows():
  layout = registry.layout_for('relay_any')
  separation = registry.LIMITS.min_pad_separation_m(
      registry.payload_extent_bound_m(layout))
  for seed in range(20):
    drawn = layout.draw(np.random.RandomState(seed))
    (a, b) = [(p.pickup_x_m, p.pickup_y_m) for p in drawn.payloads]
    assert np.hypot(a[0] - b[0], a[1] - b[1]) >= separation


def test_pads_too_close_are_refused():
  first = dataclasses.replace(registry.paper_box(), pickup_y_m=-0.2)
  close = dataclasses.replace(
      first, more_payloads=(PayloadLayout(pickup_y_m=0.2),))
  with pytest.raises(ValueError, match='pickup pads 0 and 1 may lie 0.40 m'):
    registry.apply_overrides(close)


def test_task_wants_a_payload_per_pad():
  layout = registry.layout_for('relay_mixed')
  arena = TransportArena(layout=layout)
  with pytest.raises(ValueError, match='1 given; the arena has 2 pickup pads'):
    transport.Transport(arena, quadcopter.MorphingQuadcopter(),
                        [Payload('box')])


def test_fixed_relay_mission_delivers_both_payloads(relay_mission):
  env, agent, result = relay_mission
  metrics = result.metrics
  assert metrics['success'], metrics['failure_reason']
  assert metrics['wall_contacts'] == 0
  progress = env.task.progress
  assert progress.exited and all(p.exited for p in progress.payloads)
  assert metrics['mission_time_s'] <= env.task.time_limit_s
  # Flown there, back and there again through the one opening.
  (opening,) = metrics['openings']
  assert (opening['crossings_forward'], opening['crossings_back']) == (2, 1)
  # The task ends the episode as the vehicle leaves, on the last leg: the
  # box's (the survey saw a sphere that may roll, and a box that does not).
  assert agent.payload_index == 0 and agent.abort_reason is None


def test_relay_metrics_per_payload(relay_mission):
  env, _, result = relay_mission
  metrics = result.metrics
  payloads = metrics['payloads']
  assert [p['shape_true'] for p in payloads] == ['box', 'sphere']
  assert metrics['shape_true'] == 'box+sphere'
  box, sphere = payloads
  assert box['delivered'] and sphere['delivered']
  # The sphere first, the box last.
  assert sphere['delivered_time_s'] < box['delivered_time_s']
  assert box['delivered_time_s'] == pytest.approx(metrics['mission_time_s'],
                                                 abs=1e-3)
  for payload, truth in zip(payloads, env.task.payloads):
    assert payload['zone_margin_m'] > 0
    assert payload['shape_estimate'] == payload['shape_true']
    assert payload['grasp_force_margin_n'] > 0
    assert payload['payload_position_error_m'] <= 0.03
    assert payload['payload_size_error_pct'] <= 15
    # Each payload's drop error is its own, to the zone's centre.
    rest = env.physics.bind(truth.geom).xpos
    zone = np.array([*env.task.arena.drop_zone.xy_m,
                     truth.resting_height_m])
    assert payload['final_drop_error_m'] == pytest.approx(
        np.linalg.norm(rest - zone))
  assert metrics['final_drop_error_m'] == max(
      p['final_drop_error_m'] for p in payloads)
  assert metrics['grasp_force_margin_n'] == min(
      p['grasp_force_margin_n'] for p in payloads)


def test_relay_progress_names_the_stage_not_reached():
  first, second = episode.Progress(), episode.Progress()
  progress = episode.RelayProgress([first, second])
  assert progress.stage_names[progress.stage] == 'lifted_0'
  first.lifted = first.in_passage = first.through_passage = True
  first.released = first.exited = True
  assert progress.stage_names[progress.stage] == 'lifted_1'
  assert progress.active == 1
  second.failure_reason = 'payload_dropped'
  assert progress.failed and progress.failure_reason == 'payload_dropped'
  progress.failure_reason = 'crash_tilt'
  assert progress.failure_reason == 'crash_tilt'


def test_crossings_count_each_way():
  path = [0.0, 1.0, 3.5, 4.5, 5.0, 3.8, 2.0, 3.9, 4.2]
  assert metrics_lib.crossings(path, 3.2, 4.0) == (2, 1)
  assert metrics_lib.crossings([0.0, 3.5, 2.0], 3.2, 4.0) == (0, 0)


def test_the_trace_holds_every_payloads_path(relay_mission):
  """Each payload's path, from its pad into the zone (for the figures)."""
  env, _, result = relay_mission
  zone = env.task.arena.drop_zone
  pads = env.task.arena.pickup_pads
  assert len(pads) == 2
  for stem, pad in zip(('payload', 'payload_1'), pads):
    x_m, y_m = result.trace[f'{stem}_x_m'], result.trace[f'{stem}_y_m']
    assert len(x_m) == len(result.trace['time_s'])
    assert (x_m[0], y_m[0]) == pytest.approx(pad.xy_m, abs=0.01)
    assert np.hypot(x_m[-1] - zone.xy_m[0],
                    y_m[-1] - zone.xy_m[1]) <= zone.radius_m


def test_the_flight_back_passes_every_opening_last_first():
  openings = [relay.OpeningFlown(centre_y_m=0.35, before_x_m=1.8,
                                 beyond_x_m=4.1, entrance_x_m=3.0,
                                 width_m=0.7, width_sigma_m=0.002),
              relay.OpeningFlown(centre_y_m=-0.35, before_x_m=4.4,
                                 beyond_x_m=6.9, entrance_x_m=5.6,
                                 width_m=0.7, width_sigma_m=0.002)]
  waypoints = relay.return_waypoints_m(openings, height_m=1.5)
  np.testing.assert_allclose(waypoints, [[6.9, -0.35, 1.5], [4.4, -0.35, 1.5],
                                         [4.1, 0.35, 1.5], [1.8, 0.35, 1.5]])
  with pytest.raises(ValueError, match='openings'):
    relay.return_waypoints_m([], height_m=1.5)


def test_a_relay_across_a_slalom_flies_back_through_both_openings():
  """slalom_box's two slits with a box and a sphere: each leg's way there and
  the one flight back go through each opening, touching no wall."""
  layout = dataclasses.replace(
      registry.layout_for('slalom_box'), pickup_y_m=-0.6,
      more_payloads=(PayloadLayout(shape='sphere', pickup_y_m=0.6),),
      drop_zone_radius_m=(registry.RELAY_PAYLOAD_SPACING_M / 2
                          + registry.RELAY_PAYLOAD_ROOM_M))
  task = registry.transport_task(layout, conditions_lib.resolve('ideal'))
  env = environment.Environment(
      task, time_limit=task.time_limit_s, random_state=0,
      raise_exception_on_physics_error=False,
      strip_singleton_obs_buffer_dim=True,
      delayed_observation_padding=composer.ObservationPadding.INITIAL_VALUE)
  metrics = runner.run_episode(env, agents.agent_for(env)).metrics
  assert metrics['success'], metrics['failure_reason']
  assert metrics['wall_contacts'] == 0
  assert [(o['crossings_forward'], o['crossings_back'])
          for o in metrics['openings']] == [(2, 1), (2, 1)]


def test_the_wind_over_the_hovers_names_a_direction_once_known():
  wind = relay.HoverWind()
  wind.add([0.0, 0.4, -0.2], 1.0)
  assert wind.direction_rad(min_hover_s=2.0, min_accel_m_s2=0.15) is None
  wind.add([0.0, 0.0, 0.0], 1.0)  # A mean of 0.2 m/s^2 along +y.
  assert wind.direction_rad(2.0, 0.15) == pytest.approx(np.pi / 2)
  assert wind.direction_rad(2.0, 0.25) is None  # Too weak to tell.


@pytest.mark.parametrize('wind_deg,axis_in_body_deg,yaw_now_deg,yaw_deg', [
    (80.0, 0.0, 0.0, 80.0),
    (100.0, 0.0, 0.0, -80.0),  # The axis either way round: the nearer turn.
    (10.0, 90.0, 0.0, -80.0),
    (10.0, 90.0, 170.0, 100.0),
])
def test_a_cylinder_is_turned_with_its_axis_along_the_wind(
    wind_deg, axis_in_body_deg, yaw_now_deg, yaw_deg):
  yaw = placement.yaw_for_axis_along_rad(np.radians(wind_deg),
                                         np.radians(axis_in_body_deg),
                                         np.radians(yaw_now_deg))
  assert np.degrees(yaw) == pytest.approx(yaw_deg)
  assert abs(yaw - np.radians(yaw_now_deg)) <= np.pi / 2


def _second_of_two_legs(last, **brief):
  """The leg of the second of two payloads (`last` or not), started at the
  origin for a pickup at (2.0, 0.6) and a zone at (5.0, 0.0)."""
  calibration = quadcopter.MorphingQuadcopter().calibration()
  parameters = planner_lib.PlannerParameters()
  leg = relay.RelayLeg(calibration, parameters, relay.ZoneSlots(2, 0.6), 1,
                       last=last)
  leg.start(0.0, np.array([0.0, 0.0, 0.3]), planner_lib.MissionBrief(
      pickup_xy_m=(2.0, 0.6), drop_xy_m=(5.0, 0.0), **brief))
  return leg, parameters


@pytest.mark.parametrize('last', [True, False])
def test_only_the_last_leg_exits_beyond_the_zone(last):
  leg, parameters = _second_of_two_legs(last)
  over_zone = np.array([5.0, 0.3, parameters.alignment_height_m])
  leg._segment = trajectory.Hold(trajectory.rest(over_zone), 50.0)
  goal = leg._exit_move(50.0).goal.position
  # Before a flight back, straight up: the flight back leaves from there.
  np.testing.assert_allclose(goal, [
      5.0 + (parameters.exit_distance_m if last else 0.0), 0.3,
      parameters.flight_height_m])


def test_a_cylinder_released_in_no_known_wind_lies_along_the_slots_line():
  calibration = quadcopter.MorphingQuadcopter().calibration()
  leg = relay.RelayLeg(calibration, planner_lib.PlannerParameters(),
                       relay.ZoneSlots(2, 0.6), 0)
  leg.start(0.0, np.array([0.0, 0.0, 0.3]), planner_lib.MissionBrief(
      pickup_xy_m=(2.0, 0.6), drop_xy_m=(5.0, 0.0)))
  leg._segment = trajectory.Hold(trajectory.rest([5.0, -0.3, 1.5]), 40.0)
  leg.axis_in_body_rad = 0.0  # Grasped with its axis along the body's x.
  assert leg.wind.direction_rad(2.0, 0.15) is None
  # Its axis along y: a creep across it runs along x, the zone's depth.
  assert abs(leg._release_yaw_rad()) == pytest.approx(np.pi / 2)
  leg.axis_in_body_rad = None  # Not a cylinder: the yaw is kept.
  assert leg._release_yaw_rad() is None


@pytest.mark.parametrize('axis_deg,line_deg', [
    (90.0, 90.0), (-90.0, 90.0),  # Along y, as in no wind.
    (70.0, 70.0), (250.0, 70.0),  # Within the turn allowed: along it.
    (0.0, 60.0), (180.0, 60.0), (10.0, 60.0),  # Along x: 30 degrees short.
    (170.0, 120.0),
])
def test_the_slots_line_turns_towards_a_cylinders_axis(axis_deg, line_deg):
  # Two slots 0.6 m apart: the outer 0.3 m out, at most 0.15 m along x.
  line = relay.slot_line_rad(np.radians(axis_deg), 2, 0.6, 0.15)
  assert np.degrees(line) == pytest.approx(line_deg)
  offsets = np.array(relay.slot_offsets_m(2, 0.6, line))
  assert np.max(np.abs(offsets[:, 0])) <= 0.15 + 1e-9
  np.testing.assert_allclose(np.linalg.norm(offsets, axis=1), 0.3)


def test_slots_lie_along_y_until_the_first_release_fixes_their_line():
  slots = relay.ZoneSlots(3, 0.6)
  assert slots.offsets_m == ((0.0, -0.6), (0.0, 0.0), (0.0, 0.6))
  slots.fix(None)
  assert slots.offsets_m == ((0.0, -0.6), (0.0, 0.0), (0.0, 0.6))
  slots.fix(0.0)
  np.testing.assert_allclose(slots.offsets_m, [(-0.6, 0), (0, 0), (0.6, 0)],
                             atol=1e-12)


def _cylinder_leg(slots, slot, wind_xy_m_s2):
  calibration = quadcopter.MorphingQuadcopter().calibration()
  wind = relay.HoverWind()
  wind.add([*wind_xy_m_s2, 0.0], 3.0)
  leg = relay.RelayLeg(calibration, planner_lib.PlannerParameters(), slots,
                       slot, wind=wind, last=slot == 1)
  leg.start(0.0, np.array([0.0, 0.0, 0.3]), planner_lib.MissionBrief(
      pickup_xy_m=(2.0, 0.6), drop_xy_m=(5.0, 0.0)))
  leg._segment = trajectory.Hold(trajectory.rest([5.0, 0.0, 1.5]), 40.0)
  leg.axis_in_body_rad = 0.0
  return leg


def test_the_first_cylinder_fixes_the_slots_along_the_wind_for_every_leg():
  slots = relay.ZoneSlots(2, 0.6)
  line = np.radians(70.0)
  along = 0.3 * np.array([np.cos(line), np.sin(line)])
  first = _cylinder_leg(slots, 0, 0.3 * np.array([np.cos(line),
                                                  np.sin(line)]))
  first._release_over(40.0, (5.0, 0.0), 'brief')
  np.testing.assert_allclose(first.drop_target_xy_m, np.array([5.0, 0.0])
                             - along)
  np.testing.assert_allclose(first.zone_centre_xy_m, (5.0, 0.0), atol=1e-12)
  # The next leg's wind has turned; its slot stays on the line.
  second = _cylinder_leg(slots, 1, (0.0, 0.3))
  second._release_over(70.0, (5.0, 0.0), 'brief')
  np.testing.assert_allclose(second.drop_target_xy_m, np.array([5.0, 0.0])
                             + along)


def test_slots_stay_along_y_for_a_first_payload_that_does_not_roll_so():
  slots = relay.ZoneSlots(2, 0.6)
  leg = _cylinder_leg(slots, 0, (0.3, 0.0))
  leg.axis_in_body_rad = None  # Not a cylinder.
  leg._release_over(40.0, (5.0, 0.0), 'brief')
  np.testing.assert_allclose(leg.drop_target_xy_m, [5.0, -0.3])
  assert slots.offsets_m == ((0.0, -0.3), (0.0, 0.3))


def test_a_light_wind_the_hovers_measured_turns_a_cylinder_along_it():
  # relay_any 532367487 realistic: a mean wind of 0.6 m/s at 18 degrees
  # read 0.125 m/s^2 at 13 degrees over 10 s of hovers. A cylinder laid
  # across it (along y) rolled 1 m out of the zone in its gusts.
  slots = relay.ZoneSlots(2, 0.6)
  wind_rad = np.radians(13.0)
  leg = _cylinder_leg(slots, 0, 0.125 * np.array([np.cos(wind_rad),
                                                  np.sin(wind_rad)]))
  assert leg._slot_line_rad() is not None
  # Its axis along the wind, either way round.
  assert abs(np.cos(leg._release_yaw_rad() - wind_rad)) == pytest.approx(
      1.0)


def _leg_after(openings_before):
  calibration = quadcopter.MorphingQuadcopter().calibration()
  return relay.RelayLeg(calibration, planner_lib.PlannerParameters(),
                        relay.ZoneSlots(2, 0.6), 1,
                        openings_before=openings_before)


def test_an_opening_flown_before_is_judged_by_the_width_it_was_flown_with():
  # relay_any 662953893 realistic: from the pickup the second leg saw the
  # slit 0.50 m wide; the first had measured 0.66 m and flown through.
  compact_m = _leg_after(()).compact_width_m()
  seen = PassageEstimate(width_m=compact_m, centre_y_m=0.04,
                         entrance_x_m=3.01, width_sigma_m=0.006)
  flown = relay.OpeningFlown(centre_y_m=0.0, before_x_m=2.0, beyond_x_m=4.0,
                             entrance_x_m=3.0, width_m=compact_m + 0.3,
                             width_sigma_m=0.002)
  assert not _leg_after(())._passage_feasible(seen)
  assert _leg_after([flown])._passage_feasible(seen)
  # Another barrier's opening, or another opening of this one, says nothing.
  for other in (dataclasses.replace(flown, entrance_x_m=4.2),
                dataclasses.replace(flown, centre_y_m=-0.5)):
    assert relay.opening_flown_at([other], seen) is None
    assert not _leg_after([other])._passage_feasible(seen)


@pytest.mark.parametrize('last', [True, False])
def test_only_the_last_leg_counts_on_its_release_to_end_the_mission(last):
  # Near the time limit, a release that ends the mission may go on; one
  # with payloads still to fetch is refused while the landing fits.
  leg, parameters = _second_of_two_legs(last, time_limit_s=120.0)
  leg.payload = PayloadEstimate(
      position_xy_m=np.array([2.0, 0.6]), width_m=0.2, length_m=0.2,
      height_m=0.2, shape='box', yaw_rad=0.0, pixel_area=300.0)
  leg.phase = 'release'
  over_zone = np.array([5.0, 0.3, parameters.flight_height_m])
  leg._segment = trajectory.Hold(trajectory.rest(over_zone), 100.0)
  assert np.isfinite(leg.finish_time_s(100.0)) == last
