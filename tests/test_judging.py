"""What the transport task judges: the passage, the grip, a dropped payload.

The vehicle's free joint is driven kinematically here (its pose and velocity
set every control step) so that paths no agent would fly, over or around the
barrier, can be judged; the payload is never moved by hand: it rides in the
closed cage by contact alone.
"""

import types

import mujoco
import numpy as np
import pytest

import morph_tasks
from morph_tasks import runner

CONTROL_TIMESTEP_S = 0.02
PATH_SPEED_M_S = 0.5
FLIGHT_HEIGHT_M = 1.5
# Closed on the payload for this long before it is lifted.
GRASP_HOLD_S = 1.5
# The planner's grasp height: the tips meet the payload this far up its side.
CONTACT_HEIGHT_FRACTION = 0.35


def _weight_n(env):
  """m g of the vehicle, m from its data sheet."""
  return env.task.calibration.mass_kg * -env.physics.model.opt.gravity[2]


def _action(env, morph_rad):
  """Hover thrust for vehicle and payload together.

  The vehicle's velocity is reset every step and the payload's is not, so a
  carry that sagged within a step would turn the sag into slip in the cage.
  """
  gravity = -env.physics.model.opt.gravity[2]
  weight_n = _weight_n(env) + env.task.payload.mass_kg * gravity
  return np.array([weight_n / 4] * 4 + [morph_rad])


def _set_motion(env, position, velocity):
  env.task.vehicle.set_pose(env.physics, position=position,
                            quaternion=(1.0, 0.0, 0.0, 0.0))
  env.task.vehicle.set_velocity(env.physics, velocity=np.asarray(velocity),
                                angular_velocity=np.zeros(3))


def _drive(env, waypoints, morph_rad, speed_m_s=PATH_SPEED_M_S):
  """Moves the hub along straight legs between waypoints; stops at LAST.

  Returns the last time step.
  """
  action = _action(env, morph_rad)
  timestep = None
  for start, end in zip(waypoints[:-1], waypoints[1:]):
    start, end = np.asarray(start, float), np.asarray(end, float)
    n = max(1, int(np.ceil(np.linalg.norm(end - start)
                           / (speed_m_s * CONTROL_TIMESTEP_S))))
    velocity = (end - start) / (n * CONTROL_TIMESTEP_S)
    for i in range(n):
      _set_motion(env, start + (end - start) * i / n, velocity)
      timestep = env.step(action)
      if timestep.last():
        return timestep
  return timestep


def _still(env, position, morph_rad, seconds):
  """Holds the hub still at `position`; stops at LAST. Returns the time step."""
  action = _action(env, morph_rad)
  timestep = None
  for _ in range(int(round(seconds / CONTROL_TIMESTEP_S))):
    _set_motion(env, position, np.zeros(3))
    timestep = env.step(action)
    if timestep.last():
      break
  return timestep


def _grasp_and_lift(env):
  """Resets, closes the cage on the payload and lifts it to flight height.

  Returns the hub's position, above the pickup at flight height.
  """
  env.reset()
  task = env.task
  calibration, world = task.calibration, task.world
  contact_radius_m = world.payload_size_m / 2 + calibration.tip_radius_m
  grasp_height_m = (
      calibration.tip_depth_at(calibration.theta_for_tip_radius(
          contact_radius_m))
      + CONTACT_HEIGHT_FRACTION * world.payload_size_m)
  grasp = np.array([world.pickup_x_m, world.pickup_y_m, grasp_height_m])
  closed = calibration.theta_max_rad
  _still(env, grasp, closed, GRASP_HOLD_S)
  above = np.array([grasp[0], grasp[1], FLIGHT_HEIGHT_M])
  _drive(env, [grasp, above], closed)
  assert task.progress.lifted
  assert task.log.last('payload_held')
  return above


def _disable_collisions(env, geoms):
  ids = np.atleast_1d(env.physics.bind(geoms).element_id)
  env.physics.model.geom_contype[ids] = 0
  env.physics.model.geom_conaffinity[ids] = 0


@pytest.fixture
def env():
  """A fresh paper_box environment: some tests change its model.

  Ideal conditions: the pose sensor is the truth, which the RMS test needs.
  """
  environment = morph_tasks.load('paper_box', seed=0, conditions='ideal')
  yield environment
  environment.close()


# -- The passage --------------------------------------------------------------


class TestPassage:

  def test_the_ceiling_stops_a_climb_and_no_camera_draws_it(self, env):
    env.reset()
    ceiling = env.task.arena.ceiling
    _set_motion(env, (0.0, 0.0, 3.0), np.zeros(3))
    full = np.array([env.physics.model.actuator_ctrlrange[0, 1]] * 4 + [0.0])
    heights = []
    for _ in range(50):
      timestep = env.step(full)
      heights.append(float(env.physics.bind(env.task.vehicle.body).xpos[2]))
      if timestep.last():
        break
    assert max(heights) < env.task.arena.barrier.height_m
    assert max(heights) > 3.3  # It did reach the roof.
    group = int(env.physics.bind(ceiling).group)
    assert mujoco.MjvOption().geomgroup[group] == 0

  def test_through_the_opening_is_a_passage(self, env):
    above = _grasp_and_lift(env)
    corridor = env.task.arena.openings[0]
    y, z = corridor.centre_y_m, FLIGHT_HEIGHT_M
    timestep = _drive(env, [above, (corridor.entrance_x_m - 0.6, y, z),
                            (corridor.exit_x_m + 0.5, y, z)],
                      env.task.calibration.theta_max_rad)
    progress = env.task.progress
    assert not timestep.last()
    assert progress.failure_reason is None
    assert progress.in_passage and progress.through_passage

  @pytest.mark.parametrize('route', ['over', 'around'])
  def test_over_or_around_the_barrier_is_no_passage(self, env, route):
    arena = env.task.arena
    corridor = arena.openings[0]
    # The kinematic path needs the way cleared that the room blocks.
    _disable_collisions(env, [arena.ceiling, *arena.barrier_walls])
    above = _grasp_and_lift(env)
    if route == 'over':  # Payload and hub above the walls' top.
      y, z = corridor.centre_y_m, corridor.top_m + 1.0
    else:  # At flight height, beside the opening.
      y, z = corridor.centre_y_m + corridor.width_m / 2 + 0.8, FLIGHT_HEIGHT_M
    before, after = corridor.entrance_x_m - 0.6, corridor.exit_x_m + 0.5
    timestep = _drive(env, [above, (above[0], y, z), (before, y, z),
                            (after, y, z)],
                      env.task.calibration.theta_max_rad)
    progress = env.task.progress
    assert timestep.last()
    assert timestep.discount == 0.0
    assert progress.failure_reason == 'bypassed_passage'
    assert not progress.in_passage and not progress.through_passage
    # Judged as the payload reached the barrier, not after.
    payload_x = env.task.log.last('payload')[0]
    assert corridor.entrance_x_m <= payload_x <= corridor.entrance_x_m + 0.05


# -- The payload leaving the cage ----------------------------------------------


def test_opening_the_cage_in_flight_drops_the_payload(env):
  above = _grasp_and_lift(env)
  on_the_way = above + (0.5, 0.0, 0.0)
  closed = env.task.calibration.theta_max_rad
  _drive(env, [above, on_the_way], closed)
  assert env.task.progress.failure_reason is None
  timestep = _still(env, on_the_way, 0.0, 2.0)
  progress = env.task.progress
  assert timestep.last()
  assert timestep.discount == 0.0
  assert progress.failure_reason == 'payload_dropped'
  # Noticed as it fell, before it reached the floor.
  assert env.task.log.last('payload')[2] > 0.5


# -- The grip force -----------------------------------------------------------


def _vehicle_on_payload(physics, task):
  """(sum of normal forces, total force on the payload in world axes)."""
  data = physics.data.ptr
  payload_id = int(physics.bind(task.payload.geom).element_id)
  vehicle_ids = set(np.atleast_1d(physics.bind(
      task.vehicle.mjcf_model.find_all('geom')).element_id).tolist())
  wrench, normal_n, total = np.zeros(6), 0.0, np.zeros(3)
  for i in range(data.ncon):
    geom1, geom2 = (int(g) for g in data.contact.geom[i])
    if payload_id not in (geom1, geom2) or not (
        {geom1, geom2} - {payload_id}) <= vehicle_ids:
      continue
    mujoco.mj_contactForce(physics.model.ptr, data, i, wrench)
    # The contact frame's rows are its axes; the force acts on geom2.
    force = data.contact.frame[i].reshape(3, 3).T @ wrench[:3]
    normal_n += wrench[0]
    total += force if geom2 == payload_id else -force
  return normal_n, total


def test_grip_force_at_rest_in_the_cage_carries_the_weight(env):
  above = _grasp_and_lift(env)
  task, physics = env.task, env.physics
  start = len(task.log)
  _still(env, above, task.calibration.theta_max_rad, 1.0)
  grip_n = task.log.array('grip_force_n')[start:]
  assert np.all(grip_n > 0.0)
  # The logged force is that of a full, consistent forward pass.
  mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
  normal_n, total_n = _vehicle_on_payload(physics, task)
  assert task.log.last('grip_force_n') == pytest.approx(normal_n, rel=1e-9)
  weight_n = task.payload.mass_kg * -physics.model.opt.gravity[2]
  assert total_n[2] == pytest.approx(weight_n, rel=0.05)
  assert np.hypot(*total_n[:2]) < 0.05 * weight_n
  # Friction carries the weight: mu times the normal force covers it.
  assert grip_n.min() * task.payload.friction >= weight_n


def test_grip_force_solve_leaves_the_trajectory_unchanged():
  """The extra constraint solve for the grip force changes no state bit."""

  def trajectory(solve_grip):
    environment = morph_tasks.load('paper_box', seed=0, conditions='ideal')
    if not solve_grip:
      environment.task._grip_force_n = lambda physics, contact_pairs: 0.0
    _grasp_and_lift(environment)
    random_state = np.random.RandomState(0)
    hover = _action(environment, environment.task.calibration.theta_max_rad)
    qpos = []
    for _ in range(100):  # Free flight, the payload in the cage.
      jitter = np.append(random_state.uniform(-0.2, 0.2, 4), 0.0)
      environment.step(hover + jitter)
      qpos.append(environment.physics.data.qpos.copy())
    held = environment.task.log.array('payload_held')
    environment.close()
    return np.array(qpos), held

  with_solve, held = trajectory(True)
  without_solve, _ = trajectory(False)
  assert held[-100:].all()  # The solve ran on every one of these steps.
  np.testing.assert_array_equal(with_solve, without_solve)


# -- Reference and position at the same instant -------------------------------


class _WhereItIsAgent:
  """Commands, as its reference, the position its pose sensor reads now.

  A test device: with the ideal pose (the truth, no delay) and reference and
  position compared at the same instant, its RMS error is zero; paired one
  control step apart it would be the distance flown in one step.
  """

  def __init__(self, env, steps):
    self._thrust_n = 1.2 * _weight_n(env) / 4
    self._steps_left = steps
    self.reference = None
    self.done = False
    self.abort_reason = None

  def step(self, timestep):
    position = timestep.observation['quadcopter/position'].copy()
    self.reference = types.SimpleNamespace(position=position)
    self._steps_left -= 1
    if self._steps_left <= 0:
      self.done, self.abort_reason = True, 'test_over'
    return np.array([self._thrust_n] * 4 + [0.0])


def test_rms_compares_reference_and_position_at_the_same_instant(env):
  result = runner.run_episode(env, _WhereItIsAgent(env, steps=40))
  m = result.metrics
  z = np.asarray(result.trace['z_m'])
  assert z[-1] - z[0] > 0.05  # It climbed: one step's lag would show.
  assert m['rms_position_error_m'] < 1e-9
  assert m['max_z_overshoot_m'] < 1e-9


class _PayloadWatcher:
  """A test agent: stays on the floor and reports the payload's true xy at
  one step (a test harness may read the simulator; an agent may not)."""

  def __init__(self, env, report_at_step, steps):
    self._env, self._report_at, self._steps = env, report_at_step, steps
    self._count = 0
    self.estimates = {}
    self.done = False

  def step(self, timestep):
    del timestep
    self._count += 1
    if self._count == self._report_at:
      payload = self._env.physics.bind(self._env.task.payload.geom).xpos
      self.estimates = dict(payload_position_xy_m=tuple(
          float(v) for v in payload[:2]))
    self.done = self._count >= self._steps
    self.abort_reason = 'test_over' if self.done else None
    return np.zeros(5)


def test_payload_estimate_is_judged_where_the_payload_was_when_formed():
  # A ball rolls away in a 5 m/s wind; the estimate was right when made.
  env = morph_tasks.load('paper_sphere', seed=0, conditions=dict(
      base='ideal', air_density_kg_m3=1.204, wind_mean_speed_m_s=5.0,
      payload_rolling_friction_m=0.001))
  agent = _PayloadWatcher(env, report_at_step=100, steps=250)
  result = runner.run_episode(env, agent)
  rolled_m = np.hypot(*(np.array(result.trace['payload_x_m'][-1:]
                                 + result.trace['payload_y_m'][-1:])
                        - (result.trace['payload_x_m'][0],
                           result.trace['payload_y_m'][0])))
  assert rolled_m > 0.1  # It did roll, before and after the estimate.
  assert result.metrics['payload_position_error_m'] < 1e-6
