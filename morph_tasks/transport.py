"""The transport task: pick a payload up, carry it through the passage, drop it.

Everything this task judges comes from the simulator's ground truth: the
vehicle's centre of mass, its tips, the payload and their contacts. The
agent's beliefs never enter here (SPEC.md section 5).
"""

import math

import mujoco
import numpy as np
from dm_control import composer
from dm_control.composer.observation import observable

from morph_tasks import barriers
from morph_tasks import calibration_error as calibration_error_lib
from morph_tasks import conditions as conditions_lib
from morph_tasks import disturbances as disturbances_lib
from morph_tasks import sensing
from morph_tasks.episode import EpisodeLog
from morph_tasks.episode import Progress

PHYSICS_TIMESTEP_S = 0.004
CONTROL_TIMESTEP_S = 0.02
TIME_LIMIT_S = 60.0
# Paper, Table I: the mission should finish within 45 s.
PAPER_MISSION_DURATION_S = 45.0
MAX_TILT_RAD = np.deg2rad(60.0)
LIFTED_CLEARANCE_M = 0.05  # Payload this far above its resting height.
AT_REST_SPEED_M_S = 0.05
EXIT_DISTANCE_M = 0.6  # Vehicle this far (horizontally) from the dropped payload.
EXIT_MAX_TILT_RAD = np.deg2rad(20.0)
EXIT_MIN_ALTITUDE_M = 0.3
EXIT_MAX_SPEED_M_S = 1.0
# A payload out of contact falling this much faster than the vehicle has
# left the cage (m/s): 0.1 s of free fall, far more than a rattle in it.
DROP_SPEED_M_S = 1.0
VEHICLE_START_XY_M = (0.0, 0.0)
# The payloads that roll on the floor, and so feel rolling friction.
ROLLING_PAYLOAD_SHAPES = ('sphere', 'cylinder')
_DIVERGENCE_WARNINGS = np.array([int(mujoco.mjtWarning.mjWARN_BADQACC),
                                 int(mujoco.mjtWarning.mjWARN_BADQPOS)])


class Transport(composer.Task):
  """Carry a payload from the pickup spot through the passages to the zone.

  The arena's openings form passages (their distinct x-ranges, passed in
  order along +x; openings side by side are alternatives). The mission
  succeeds when the payload, lifted by contact alone, has been carried
  through every passage, released, lies at rest inside the drop zone
  and the vehicle has left it, clear and stable. The episode ends there, at
  the time limit, or at the first failure, whose `progress.failure_reason`
  is one of:

  - `physics_error`: the simulation diverged.
  - `crash_tilt`: the vehicle tilted past `max_tilt_rad` (60 degrees).
  - `crash_floor`: the vehicle's frame (not its members) hit the floor.
  - `bypassed_passage`: the vehicle or the payload was within a passage's
    x-range outside all its openings (beside one in y, above or below it):
    the passage is judged by where they cross, not by x alone.
  - `payload_dropped`: the payload, once lifted, left the cage before it was
    through the last passage: out of contact with the vehicle and on the floor,
    or falling away from the vehicle.
  """

  def __init__(self, arena, vehicle, payloads,
               conditions=conditions_lib.IDEAL,
               time_limit_s=TIME_LIMIT_S,
               physics_timestep_s=PHYSICS_TIMESTEP_S,
               control_timestep_s=CONTROL_TIMESTEP_S,
               max_tilt_rad=MAX_TILT_RAD,
               lifted_clearance_m=LIFTED_CLEARANCE_M,
               at_rest_speed_m_s=AT_REST_SPEED_M_S,
               exit_distance_m=EXIT_DISTANCE_M,
               exit_max_tilt_rad=EXIT_MAX_TILT_RAD,
               exit_min_altitude_m=EXIT_MIN_ALTITUDE_M,
               exit_max_speed_m_s=EXIT_MAX_SPEED_M_S,
               drop_speed_m_s=DROP_SPEED_M_S):
    """The task of carrying `payloads` through `arena` with `vehicle`.

    Args:
      arena: a transport arena (`arenas.TransportArena` or any arena with
        its promises: `floor_geoms`, `barrier_walls`, `openings`,
        `drop_zone`, `pickup_pad`, `nominal_pickup_xy_m`, `current` with the
        payload's fields, `regenerate` and `initialize_scene`; with several
        barriers also `nominal_barrier_entrances_x_m`, told to the pilot).
      vehicle: a `MorphingQuadcopter`, built for these conditions.
      payloads: a sequence of one `Payload` (one payload is delivered).
      conditions: a `Conditions` preset or what `conditions.resolve` takes.
      time_limit_s: episode length (s).
      physics_timestep_s: MuJoCo's step (s).
      control_timestep_s: the agent's step (s).
      max_tilt_rad: a tilt beyond this is a crash (default 60 degrees).
      lifted_clearance_m: the payload this far above its resting height,
        off the floor, is airborne (default 0.05 m).
      at_rest_speed_m_s: a payload slower than this is at rest (0.05 m/s).
      exit_distance_m: the vehicle has left the payload this far away
        horizontally (default 0.6 m).
      exit_max_tilt_rad: it leaves stable below this tilt (20 degrees),
      exit_min_altitude_m: above this height (0.3 m),
      exit_max_speed_m_s: and below this speed (1.0 m/s).
      drop_speed_m_s: a payload out of contact falling this much faster
        than the vehicle has left the cage (default 1.0 m/s).

    Raises:
      ValueError: not exactly one payload, or an arena with no opening.
    """
    payloads = tuple(payloads)
    if len(payloads) != 1:
      raise ValueError(f'payloads: {len(payloads)} given; this task delivers '
                       'exactly one')
    # The openings as built; each episode takes them as its walls stand.
    self._passages = barriers.Passages(arena.openings)
    self._conditions = conditions_lib.resolve(conditions)
    self._drawn_conditions = None
    self._drawn_for_mjcf = False
    self._brief_drop_offset_m = (0.0, 0.0)
    c = self._conditions
    self._arena, self._vehicle, self._payload = arena, vehicle, payloads[0]
    self._max_tilt_rad = max_tilt_rad
    self._lifted_clearance_m = lifted_clearance_m
    self._at_rest_speed_m_s = at_rest_speed_m_s
    self._exit_distance_m = exit_distance_m
    self._exit_max_tilt_rad = exit_max_tilt_rad
    self._exit_min_altitude_m = exit_min_altitude_m
    self._exit_max_speed_m_s = exit_max_speed_m_s
    self._drop_speed_m_s = drop_speed_m_s
    # Rolling friction where a payload rolls, on the floor: an explicit pair
    # with MuJoCo's rolling friction (condim 6) replaces that pair's dynamic
    # contact; the grasp's contacts keep condim 4, cheaper to solve.
    self._payload_floor_pair = None
    if c.payload_rolling_friction_m > 0:
      self._payload_floor_pair = self._arena.mjcf_model.contact.add(
          'pair', geom1=self._payload.geom, geom2=self._arena.floor_geoms[0])
    # The model built now is then the first episode's, if the world is fixed.
    self._fit_payload_to_world()
    self._arena.add_free_entity(self._vehicle)
    self._arena.add_free_entity(self._payload)
    self._arena.drop_zone.register_geoms(self._payload.geom)
    self._time_limit_s = time_limit_s
    self.set_timesteps(control_timestep=control_timestep_s,
                       physics_timestep=physics_timestep_s)
    self._calibration = self._vehicle.calibration()
    self._disturbances = disturbances_lib.WorldDisturbances(
        self._vehicle, rotor_radius_m=self._vehicle.geometry.rotor_radius_m,
        control_timestep_s=control_timestep_s)
    self._calibration_error = calibration_error_lib.CalibrationError(
        self._vehicle, self._calibration)
    # A hair above the floor, so the members settle onto it.
    self._standing_height_m = self._calibration.standing_height_m + 1e-3

    self._sensors = sensing.VehicleSensors(
        self._vehicle.observables, self._conditions, physics_timestep_s,
        control_timestep_s)
    self._task_observables = {
        'mission_time': observable.Generic(lambda physics: np.array(
            [physics.data.time])),
        # What the pilot is told: nominal pickup (x, y), drop zone (x, y).
        'mission_brief': observable.Generic(self._brief_observation),
    }
    if len(self._passages.x_ranges_m) > 1:
      # Where there are several barriers, where each stands: their
      # entrances' nominal x, in order (the openings the cameras find).
      entrances = np.array(arena.nominal_barrier_entrances_x_m)
      self._task_observables['barrier_brief'] = observable.Generic(
          lambda physics: entrances.copy())
    for obs in self._task_observables.values():
      obs.enabled = True
    self._progress = Progress()
    self._log = None
    self._brief_array = None

  def _brief_observation(self, physics):
    del physics
    if self._brief_array is None:  # Once per episode: the world is fixed.
      brief = self.mission_brief()
      self._brief_array = np.array(brief['pickup_xy_m'] + brief['drop_xy_m'])
    return self._brief_array.copy()

  # -- Composition ----------------------------------------------------------

  @property
  def root_entity(self):
    return self._arena

  @property
  def arena(self):
    return self._arena

  @property
  def vehicle(self):
    return self._vehicle

  @property
  def payload(self):
    return self._payload

  @property
  def calibration(self):
    return self._calibration

  @property
  def conditions(self):
    """The conditions preset this task runs under (`Conditions`)."""
    return self._conditions

  @property
  def drawn_conditions(self):
    """This episode's draw of the conditions: the world's, not the agent's."""
    return self._drawn_conditions

  @property
  def sensor_data_sheet(self):
    """The sensors' published data sheet: what the agent may know of them."""
    return self._conditions.data_sheet()

  @property
  def sensors(self):
    """The vehicle's sensors as these conditions configure them."""
    return self._sensors

  @property
  def time_limit_s(self):
    return self._time_limit_s

  @property
  def task_observables(self):
    return self._task_observables

  @property
  def world(self):
    """This episode's world parameters, as plain numbers."""
    return self._arena.current

  def mission_brief(self):
    """What a pilot is told before the flight: all the agent knows of the task.

    The pickup is nominal: where the payload was said to be (the centre of
    the range a procedural world draws it from), not where it lies. The drop
    zone's centre is given to within the conditions'
    `drop_zone_brief_error_m` (an offset drawn uniformly in a disc of that
    radius; exact under ideal): the marker on the floor shows where it is.
    The metrics measure against the true centre.

    Returns:
      {'pickup_xy_m': (x_o, y_o), 'drop_xy_m': (x_g, y_g)}.
    """
    drop_x, drop_y = self._arena.drop_zone.xy_m
    return dict(
        pickup_xy_m=tuple(self._arena.nominal_pickup_xy_m),
        drop_xy_m=(drop_x + self._brief_drop_offset_m[0],
                   drop_y + self._brief_drop_offset_m[1]))

  @property
  def progress(self):
    return self._progress

  @property
  def log(self):
    """Per-control-step ground truth of the episode so far."""
    return self._log

  # -- Episode --------------------------------------------------------------

  def initialize_episode_mjcf(self, random_state):
    self._arena.regenerate(random_state)
    # After the world, so a seed's world is the same under every preset.
    self._drawn_conditions = self._conditions.draw(random_state)
    self._drawn_for_mjcf = True
    self._fit_payload_to_world()

  def _fit_payload_to_world(self):
    """Gives the payload the current world's shape, size, mass, friction."""
    world = self._arena.current
    self._payload.set_parameters(
        shape=world.payload_shape, size_m=world.payload_size_m, length_m=world.payload_length_m,
        mass_kg=world.payload_mass_kg,
        friction=world.payload_friction)
    if self._payload_floor_pair is not None:
      c, friction = self._conditions, world.payload_friction
      # A box lies on a face and cannot roll: its four corner contacts skip
      # the rolling dimensions, which would only cost solver time.
      self._payload_floor_pair.set_attributes(
          condim=6 if world.payload_shape in ROLLING_PAYLOAD_SHAPES else 4,
          friction=(friction, friction, c.payload_torsional_friction_m,
                    c.payload_rolling_friction_m, c.payload_rolling_friction_m))

  def initialize_episode(self, physics, random_state):
    # A fixed world is compiled once and skips `initialize_episode_mjcf`
    # after its first episode: its later episodes draw their conditions here.
    if not self._drawn_for_mjcf:
      self._drawn_conditions = self._conditions.draw(random_state)
    self._drawn_for_mjcf = False
    self._brief_array = None
    drawn = self._drawn_conditions
    self._sensors.initialize_episode(drawn)
    self._brief_drop_offset_m = sensing.brief_drop_offset_m(drawn)
    self._arena.initialize_scene(
        physics, drawn.stream('scene'), self._payload.geom,
        start_xy_m=VEHICLE_START_XY_M,
        start_radius_m=self._calibration.open_reach_m + 0.3,
        # SPEC: 0.6 m from the pickup; and clear of the open members there.
        pickup_radius_m=max(0.6, self._calibration.open_reach_m + 0.15),
        drop_uncertainty_m=drawn.drop_zone_brief_error_m)
    world = self._arena.current
    self._vehicle.set_pose(
        physics, position=(*VEHICLE_START_XY_M, self._standing_height_m),
        quaternion=(1.0, 0.0, 0.0, 0.0))
    self._vehicle.set_velocity(physics, velocity=np.zeros(3),
                               angular_velocity=np.zeros(3))
    physics.bind(self._vehicle.joints).qpos = 0.0
    half_yaw = world.payload_yaw_rad / 2
    pickup_x, pickup_y = self._arena.pickup_pad.xy_m
    self._payload.set_pose(
        physics,
        # A hair above the floor, so it settles instead of starting in contact.
        position=(pickup_x, pickup_y,
                  self._payload.resting_height_m + 1e-3),
        quaternion=(np.cos(half_yaw), 0.0, 0.0, np.sin(half_yaw)))
    self._payload.set_velocity(physics, velocity=np.zeros(3),
                               angular_velocity=np.zeros(3))
    # This episode's air and rotors, and the true vehicle (not its sheet).
    self._disturbances.initialize_episode(physics, drawn)
    self._calibration_error.initialize_episode(physics, drawn)
    self._progress = Progress()
    self._log = EpisodeLog()
    self._wall_touching = False
    self._wall_contacts = 0
    self._wall_clearance.min_m = np.inf  # Bound in `after_compile`.
    # The openings as the walls stand this episode.
    self._passages = barriers.Passages(self._arena.openings)

  def after_compile(self, physics, random_state):
    self._bind(physics)

  def _bind(self, physics):
    """Binds what the hooks read, once per compiled model."""
    model = physics.model
    self._vehicle_body = physics.bind(self._vehicle.body)
    self._tip_points = physics.bind(self._vehicle.tip_points)
    self._payload_geom = physics.bind(self._payload.geom)
    self._vehicle_geom_ids = np.array([
        model.name2id(g.full_identifier, 'geom')
        for g in self._vehicle.mjcf_model.find_all('geom')])
    self._hull_geom_ids = np.array([
        model.name2id(g.full_identifier, 'geom')
        for g in self._vehicle.mjcf_model.find_all('geom')
        if not g.name.startswith(('proximal', 'distal', 'tip'))])
    self._payload_geom_id = int(self._payload_geom.element_id)
    self._wall_geom_ids = np.array([
        model.name2id(w.full_identifier, 'geom')
        for w in self._arena.barrier_walls])
    self._floor_geom_id = model.name2id(
        self._arena.floor_geoms[0].full_identifier, 'geom')
    self._disturbances.bind(
        physics, floor_height_m=float(model.geom_pos[self._floor_geom_id, 2]))
    self._calibration_error.bind(physics)
    self._mover_geom_ids = np.append(self._vehicle_geom_ids,
                                     self._payload_geom_id)
    self._contact_wrench = np.zeros(6)
    # Raw indices, so the hooks read MjData arrays without bindings.
    self._vehicle_body_id = int(self._vehicle_body.element_id)
    self._tip_point_ids = np.array(self._tip_points.element_id)
    # Sets of geom pairs (both orders): a contact is classified by a set
    # lookup, not np.isin. For the few contacts there are, set operations on
    # Python tuples beat numpy's per-call overhead several times over.
    floor, payload = [self._floor_geom_id], [self._payload_geom_id]
    self._wall_mover_pairs = _pair_set(self._wall_geom_ids,
                                       self._mover_geom_ids)
    self._payload_floor_pairs = _pair_set(payload, floor)
    self._payload_vehicle_pairs = _pair_set(payload, self._vehicle_geom_ids)
    self._hull_floor_pairs = _pair_set(self._hull_geom_ids, floor)
    self._wall_clearance = barriers.WallClearance(
        physics, self._wall_geom_ids, self._mover_geom_ids)
    # Nothing farther than its reach from the barriers can touch them: x
    # alone decides, between the first entrance and the last exit. The
    # vehicle reaches no farther than its open tips, the payload than its
    # bounding sphere; the factor of two is margin.
    x_lo, x_hi = barriers.Passages(self._arena.openings).x_range_m
    vehicle_reach = self._calibration.open_reach_m
    payload_reach = float(physics.model.geom_rbound[self._payload_geom_id])
    self._wall_zone_vehicle_x = (x_lo - 2 * vehicle_reach,
                                 x_hi + 2 * vehicle_reach)
    self._wall_zone_payload_x = (x_lo - 2 * payload_reach,
                                 x_hi + 2 * payload_reach)

  # -- Hooks ----------------------------------------------------------------

  def before_step(self, physics, action, random_state):
    super().before_step(physics, action, random_state)
    self._disturbances.before_step(physics)

  def after_substep(self, physics, random_state):
    # Count every onset of wall contact, which a control-rate check could
    # miss. This runs every physics step: far from the barrier it is two
    # comparisons, near it one set operation.
    touching = (self._near_barrier(physics.data.ptr)
                and not self._wall_mover_pairs.isdisjoint(
                    _contact_pairs(physics)))
    if touching and not self._wall_touching:
      self._wall_contacts += 1
    self._wall_touching = touching

  def _near_barrier(self, data):
    """Whether the vehicle or the payload is within reach of the barrier."""
    lo, hi = self._wall_zone_vehicle_x
    payload_lo, payload_hi = self._wall_zone_payload_x
    return (lo < data.xpos[self._vehicle_body_id, 0] < hi
            or payload_lo < data.geom_xpos[self._payload_geom_id, 0]
            < payload_hi)

  def after_step(self, physics, random_state):
    data = physics.data.ptr
    body = self._vehicle_body_id
    com = data.subtree_com[body].copy()
    tilt = math.acos(min(1.0, max(-1.0, float(data.xmat[body, 8]))))
    tips = data.site_xpos[self._tip_point_ids]  # Fancy indexing: a copy.
    payload_pos = data.geom_xpos[self._payload_geom_id].copy()
    contact_pairs = _contact_pairs(physics)
    contacts = self._contact_summary(contact_pairs)
    if self._near_barrier(data):
      self._wall_clearance.update(physics)
    airborne = (payload_pos[2] > self._payload.resting_height_m
                + self._lifted_clearance_m and not contacts['payload_floor'])
    grip_force_n = (self._grip_force_n(physics, contact_pairs)
                    if contacts['payload_vehicle'] else 0.0)
    self._log.append(time_s=float(data.time), hub=data.xpos[body].copy(),
                     com=com, tilt=tilt, tips=tips, payload=payload_pos,
                     payload_held=contacts['payload_vehicle'],
                     payload_airborne=airborne, grip_force_n=grip_force_n)
    self._update_progress(physics, com, tilt, payload_pos, contacts)

  def _payload_velocity(self, physics):
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(physics.model.ptr, physics.data.ptr,
                             mujoco.mjtObj.mjOBJ_GEOM, self._payload_geom_id,
                             vel, 0)
    return vel[3:]

  def _grip_force_n(self, physics, contact_pairs):
    """Sum of the normal forces between the payload and the vehicle.

    After the legacy step (mj_step2, then mj_step1) `data.contact` lists this
    state's contacts but `efc_force` still holds the forces solved for the
    previous state's, so the two do not match. Solving the constraints for
    this state makes them agree. The next mj_step2 recomputes every field
    this solve writes (with the new controls), warm-started from
    `qacc_warmstart`, which it leaves alone, so the trajectory stays bit for
    bit the same (tests/test_judging.py). Only while the payload touches the
    vehicle: once a control step, not every physics step.
    """
    model, data = physics.model.ptr, physics.data.ptr
    mujoco.mj_fwdActuation(model, data)
    mujoco.mj_fwdAcceleration(model, data)
    mujoco.mj_fwdConstraint(model, data)
    total = 0.0
    for i, pair in enumerate(contact_pairs):
      if pair not in self._payload_vehicle_pairs:
        continue
      mujoco.mj_contactForce(model, data, int(i), self._contact_wrench)
      total += self._contact_wrench[0]
    return float(total)

  def _contact_summary(self, contact_pairs):
    return dict(
        payload_floor=not self._payload_floor_pairs.isdisjoint(contact_pairs),
        payload_vehicle=not self._payload_vehicle_pairs.isdisjoint(
            contact_pairs),
        hull_floor=not self._hull_floor_pairs.isdisjoint(contact_pairs))

  def _update_progress(self, physics, com, tilt, payload_pos, contacts):
    progress = self._progress
    time_s = float(physics.data.ptr.time)
    if progress.failed or progress.success_time_s is not None:
      return
    data = physics.data.ptr
    if not np.isfinite(data.qpos).all() or data.warning.number[
        _DIVERGENCE_WARNINGS].any():
      progress.crashed, progress.failure_reason = True, 'physics_error'
      return
    if tilt > self._max_tilt_rad:
      progress.crashed, progress.failure_reason = True, 'crash_tilt'
      return
    if contacts['hull_floor']:
      progress.crashed, progress.failure_reason = True, 'crash_floor'
      return
    if (self._passages.outside(data.xpos[self._vehicle_body_id])
        or self._passages.outside(payload_pos)):
      progress.failure_reason = 'bypassed_passage'
      return

    airborne = self._log.last('payload_airborne')
    if airborne and contacts['payload_vehicle']:
      progress.lifted = True
    if (progress.lifted and not progress.through_passage
        and not contacts['payload_vehicle']
        and self._left_the_cage(physics, airborne, contacts)):
      progress.failure_reason = 'payload_dropped'
      return
    if progress.lifted and not progress.through_passage:
      self._passages.advance(progress, payload_pos[0], airborne)
    if progress.through_passage and not contacts['payload_vehicle']:
      progress.released = True
    in_zone = self._arena.drop_zone.inside(self._payload.geom)
    at_rest = (progress.released and contacts['payload_floor']
               and not contacts['payload_vehicle']
               and math.hypot(*self._payload_velocity(physics))
               < self._at_rest_speed_m_s)
    progress.at_rest_in_zone = bool(progress.released and in_zone and at_rest)
    if progress.at_rest_in_zone:
      away = math.hypot(com[0] - payload_pos[0],
                        com[1] - payload_pos[1]) > self._exit_distance_m
      stable = (tilt < self._exit_max_tilt_rad
                and com[2] > self._exit_min_altitude_m
                and math.hypot(*data.cvel[self._vehicle_body_id, 3:])
                < self._exit_max_speed_m_s)
      if away and stable:
        progress.exited = True
        progress.success_time_s = time_s

  def _left_the_cage(self, physics, airborne, contacts):
    """Whether a payload out of contact with the vehicle is down or falling."""
    if contacts['payload_floor'] or not airborne:
      return True
    vehicle_vz = physics.data.ptr.cvel[self._vehicle_body_id, 5]
    return (self._payload_velocity(physics)[2]
            < vehicle_vz - self._drop_speed_m_s)

  # -- dm_env ---------------------------------------------------------------

  def get_reward(self, physics):
    """Stage reached plus progress toward the next one, scaled to [0, 1]."""
    progress = self._progress
    if progress.failed:
      return 0.0
    stage, n_stages = progress.stage, len(progress.flags)
    if stage == n_stages:
      return 1.0
    return float((stage + self._shaping(stage)) / n_stages)

  def _shaping(self, stage):
    """Progress in [0, 1) within a stage, from distances in the world."""
    log = self._log
    drop_x, drop_y = self._arena.drop_zone.xy_m
    com, payload = log.last('com'), log.last('payload')
    apart = math.hypot(com[0] - payload[0], com[1] - payload[1])
    if stage == 0:  # Bring the vehicle over the payload.
      return 0.9 * math.exp(-apart)
    if stage in (1, 2):  # Carry it toward and through the passages.
      target = self._passages.last_exit_x_m
      return 0.9 * math.exp(-max(0.0, target - payload[0]))
    if stage in (3, 4):  # Put it into the zone.
      return 0.9 * math.exp(-math.hypot(payload[0] - drop_x,
                                        payload[1] - drop_y))
    return 0.9 * min(1.0, apart / self._exit_distance_m)

  def should_terminate_episode(self, physics):
    return self._progress.failed or self._progress.exited

  def get_discount(self, physics):
    return 0.0 if self._progress.failed else 1.0

  # -- Ground truth for the metrics ----------------------------------------

  @property
  def wall_contacts(self):
    return self._wall_contacts

  @property
  def min_wall_clearance_m(self):
    clearance = self._wall_clearance.min_m
    return None if not np.isfinite(clearance) else float(clearance)


def _pair_set(a_ids, b_ids):
  """Every (geom, geom) pair with one in a and the other in b, both orders."""
  pairs = {(int(a), int(b)) for a in a_ids for b in b_ids}
  return frozenset(pairs | {(b, a) for a, b in pairs})


def _contact_pairs(physics):
  """The (geom1, geom2) of each active contact, as a list of tuples."""
  return list(map(tuple, physics.data.ptr.contact.geom.tolist()))
