"""Tests of the entities in a task of their own: the vehicle and two payloads.

The task here is not the project's: it is what a user writes in a few lines
(README, "A task of your own") in dm_control's plain `Floor` arena, which
knows nothing of this project. It must need no more of the entities than
their public interface: `actuators`, `action_spec`, `apply_action`, their
observables and `calibration()`.
"""

import dataclasses

import numpy as np
import pytest
from dm_control import composer
from dm_control.locomotion.arenas import floors

from entities import MorphingQuadcopter
from entities import Payload
from entities import VehicleGeometry
from morph_tasks import registry

GRAVITY_M_S2 = 9.81
CONTROL_TIMESTEP_S = 0.02
PAYLOAD_XY_M = {'box': (1.0, 0.0), 'sphere': (-1.0, 0.5)}


class _FloorTask(composer.Task):
  """The vehicle standing on a plain floor between two payloads."""

  def __init__(self):
    self._arena = floors.Floor()
    self.vehicle = MorphingQuadcopter()
    self.payloads = [Payload(shape=shape) for shape in PAYLOAD_XY_M]
    self._arena.add_free_entity(self.vehicle)
    for payload in self.payloads:
      self._arena.add_free_entity(payload)
    for entity in [self.vehicle] + self.payloads:
      entity.observables.position.enabled = True
    self.vehicle.observables.morph_state.enabled = True
    for payload in self.payloads:
      payload.observables.orientation.enabled = True
      payload.observables.linear_velocity.enabled = True
      payload.observables.angular_velocity.enabled = True
    self.set_timesteps(control_timestep=CONTROL_TIMESTEP_S,
                       physics_timestep=0.004)

  @property
  def root_entity(self):
    return self._arena

  def action_spec(self, physics):
    return self.vehicle.action_spec

  def initialize_episode(self, physics, random_state):
    # A hair above the floor, so the members settle onto it.
    standing_m = self.vehicle.calibration().standing_height_m + 1e-3
    self.vehicle.set_pose(physics, position=(0.0, 0.0, standing_m),
                          quaternion=(1.0, 0.0, 0.0, 0.0))
    for payload in self.payloads:
      x, y = PAYLOAD_XY_M[payload.shape]
      payload.set_pose(physics,
                       position=(x, y, payload.resting_height_m + 1e-3),
                       quaternion=(1.0, 0.0, 0.0, 0.0))

  def before_step(self, physics, action, random_state):
    self.vehicle.apply_action(physics, action, random_state)

  def get_reward(self, physics):
    return 0.0


def _fly(thrust_n, morph_rad, seconds=1.5):
  env = composer.Environment(_FloorTask(), random_state=0,
                             strip_singleton_obs_buffer_dim=True)
  timestep = env.reset()
  start = dict(timestep.observation)
  action = np.array([thrust_n] * 4 + [morph_rad])
  for _ in range(int(round(seconds / CONTROL_TIMESTEP_S))):
    timestep = env.step(action)
  return env, start, timestep.observation


def test_the_floor_task_has_the_vehicles_action():
  env, _, _ = _fly(0.0, 0.0, seconds=0.02)
  spec = env.action_spec()
  vehicle = env.task.vehicle
  assert spec.shape == (5,)
  np.testing.assert_array_equal(spec.minimum, [0.0] * 5)
  np.testing.assert_array_equal(
      spec.maximum, [vehicle.geometry.max_thrust_n] * 4
      + [vehicle.geometry.theta_max_rad])
  np.testing.assert_array_equal(
      env.physics.bind(vehicle.actuators).ctrl, [0.0] * 5)


def test_the_vehicle_lifts_off_with_enough_thrust():
  seconds, thrust_n = 1.5, 6.0
  env, start, end = _fly(thrust_n, morph_rad=0.0, seconds=seconds)
  np.testing.assert_array_equal(env.physics.bind(
      env.task.vehicle.actuators).ctrl, [thrust_n] * 4 + [0.0])
  # Newton's law on the data sheet's mass, from the floor up.
  mass_kg = env.task.vehicle.calibration().mass_kg
  climb_accel_m_s2 = 4 * thrust_n / mass_kg - GRAVITY_M_S2
  climb_m = end['quadcopter/position'][2] - start['quadcopter/position'][2]
  assert climb_m == pytest.approx(0.5 * climb_accel_m_s2 * seconds**2,
                                  rel=0.01)
  np.testing.assert_allclose(end['quadcopter/position'][:2], 0.0, atol=0.01)


def test_the_morph_command_closes_the_members():
  _, start, end = _fly(thrust_n=6.0, morph_rad=1.0)
  assert start['quadcopter/morph_state'][0] == pytest.approx(0.0, abs=0.01)
  assert end['quadcopter/morph_state'][0] == pytest.approx(1.0, abs=0.05)


def test_the_vehicle_stays_down_below_its_weight():
  env, start, end = _fly(thrust_n=2.0, morph_rad=0.0)
  mass_kg = env.task.vehicle.calibration().mass_kg
  assert 4 * 2.0 < 0.6 * mass_kg * GRAVITY_M_S2
  climb_m = end['quadcopter/position'][2] - start['quadcopter/position'][2]
  assert abs(climb_m) < 0.02


@pytest.mark.parametrize('shape', sorted(PAYLOAD_XY_M))
def test_each_payload_reports_its_ground_truth(shape):
  env, _, end = _fly(thrust_n=6.0, morph_rad=1.0)
  payload = next(p for p in env.task.payloads if p.shape == shape)
  prefix = payload.mjcf_model.model
  x, y = PAYLOAD_XY_M[shape]
  # At rest on the floor where it was set, the vehicle's wash aside.
  np.testing.assert_allclose(
      end[f'{prefix}/position'], (x, y, payload.resting_height_m), atol=2e-3)
  np.testing.assert_allclose(
      np.abs(end[f'{prefix}/orientation']), (1.0, 0.0, 0.0, 0.0), atol=1e-3)
  np.testing.assert_allclose(end[f'{prefix}/linear_velocity'], 0.0,
                             atol=1e-3)
  np.testing.assert_allclose(end[f'{prefix}/angular_velocity'], 0.0,
                             atol=1e-2)
  truth = env.physics.bind(payload.geom).xpos
  np.testing.assert_allclose(end[f'{prefix}/position'], truth)


def test_payload_velocity_observables_follow_a_fall():
  env, _, _ = _fly(0.0, 0.0, seconds=0.02)
  payload = env.task.payloads[0]
  payload.set_pose(env.physics, position=(1.0, 0.0, 2.0))
  payload.set_velocity(env.physics, velocity=(0.5, 0.0, 0.0),
                       angular_velocity=(0.0, 0.0, 3.0))
  # The first physics step integrates the accelerations of the state before.
  env.physics.forward()
  observation = env.step(np.zeros(5)).observation
  prefix = payload.mjcf_model.model
  np.testing.assert_allclose(observation[f'{prefix}/linear_velocity'],
                             (0.5, 0.0, -GRAVITY_M_S2 * CONTROL_TIMESTEP_S),
                             atol=1e-9)
  np.testing.assert_allclose(observation[f'{prefix}/angular_velocity'],
                             (0.0, 0.0, 3.0), atol=1e-6)


def test_payload_ground_truth_starts_disabled():
  for shape in PAYLOAD_XY_M:
    observables = Payload(shape=shape).observables
    assert not any(observables.get_observable(name).enabled for name in (
        'position', 'orientation', 'linear_velocity', 'angular_velocity'))


# -- A vehicle of another design --------------------------------------------


def test_longer_members_reach_further_and_change_the_limits():
  default = VehicleGeometry()
  longer = dataclasses.replace(default, proximal_length_m=0.35,
                               distal_length_m=0.55)
  default_sheet = MorphingQuadcopter().calibration()
  longer_sheet = MorphingQuadcopter(geometry=longer).calibration()
  # Measured on the model: the open tips stand where the links point.
  for geometry, sheet in ((default, default_sheet), (longer, longer_sheet)):
    drawn_reach_m = (geometry.hip_radius_m
                     + geometry.proximal_length_m
                     * np.sin(geometry.proximal_open_angle_rad)
                     + geometry.distal_length_m
                     * np.sin(geometry.distal_open_angle_rad)
                     + geometry.tip_radius_m)
    assert sheet.open_reach_m == pytest.approx(drawn_reach_m, abs=0.02)
  assert longer_sheet.open_reach_m > default_sheet.open_reach_m + 0.08
  assert longer_sheet.standing_height_m > default_sheet.standing_height_m
  assert longer_sheet.mass_kg == pytest.approx(default_sheet.mass_kg)

  default_limits = registry.VehicleLimits(default)
  longer_limits = registry.VehicleLimits(longer)
  assert default_limits == registry.LIMITS
  assert longer_limits.open_cage_span_m > default_limits.open_cage_span_m + 0.1
  # Closed around the same payload, the longer members stand further out.
  for extent_m in (0.2, 0.36):
    assert (longer_limits.min_gap_to_barrier_m(extent_m)
            > default_limits.min_gap_to_barrier_m(extent_m) + 0.01)
  assert (longer_limits.closed_frame_width_m
          == default_limits.closed_frame_width_m)
  size_range = longer_limits.override_ranges()['payload_size'][1][0]
  assert size_range.high == round(longer_limits.open_cage_span_m, 3)


def test_a_wider_frame_narrows_the_passages_it_may_be_given():
  wider = VehicleGeometry(rotor_offset_m=0.16)
  limits = registry.VehicleLimits(wider)
  assert limits.closed_frame_width_m == pytest.approx(2 * (0.16 + 0.07))
  width_range = limits.override_ranges()['corridor_width'][1][0]
  assert width_range.low == pytest.approx(0.46)
  assert not width_range.contains(registry.CLOSED_FRAME_WIDTH_M + 0.05)
  calibration = MorphingQuadcopter(geometry=wider).calibration()
  assert calibration.frame_half_width_m == pytest.approx(0.23)
  assert max(x for x, _, _ in calibration.rotor_positions_m) == 0.16


@pytest.mark.parametrize('changes, message', [
    (dict(distal_length_m=0.0), 'distal_length_m=0.0'),
    (dict(hub_half_size_m=(0.09, 0.09)), 'hub_half_size_m'),
    (dict(knee_range_rad=(0.5, 0.2)), 'knee_range_rad'),
    (dict(rotor_radius_m=0.13), 'rotor_radius_m=0.13'),
    (dict(tip_friction=5.0), r'tip_friction=5.0 is out of range'),
])
def test_a_bad_geometry_is_refused_by_name(changes, message):
  with pytest.raises(ValueError, match=message):
    VehicleGeometry(**changes)


def test_the_vehicle_refuses_what_is_not_a_geometry():
  with pytest.raises(ValueError, match='must be a VehicleGeometry'):
    MorphingQuadcopter(geometry=dict(distal_length_m=0.5))
