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
from morph_tasks import judging
from morph_tasks import sensing
from morph_tasks.episode import EpisodeLog
from morph_tasks.episode import RelayProgress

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
  """Carry payloads from their pickup spots through the passages to the zone.

  The arena's openings form passages (their distinct x-ranges, passed in
  order along +x; openings side by side are alternatives). With one
  payload, the mission succeeds when it, lifted by contact alone, has been
  carried through every passage, released, lies at rest inside the drop
  zone and the vehicle has left it, clear and stable (`progress` is an
  `episode.Progress`). With several, each is delivered so in turn (its own
  `Progress` in `payload_progress`), and the mission succeeds when every
  one lies at rest in the zone at once and the vehicle has left them all
  (`progress` is an `episode.RelayProgress`); the vehicle flies back
  through the passages between deliveries. The episode ends there, at
  the time limit, or at the first failure, whose `progress.failure_reason`
  is one of:

  - `physics_error`: the simulation diverged.
  - `crash_tilt`: the vehicle tilted past `max_tilt_rad` (60 degrees).
  - `crash_floor`: the vehicle's frame (not its members) hit the floor.
  - `obstacle_contact`: any part of the vehicle touched an obstacle (a
    crate, a pillar).
  - `bypassed_passage`: the vehicle or the payload was within a passage's
    x-range outside all its openings (beside one in y, above or below it):
    the passage is judged by where they cross, not by x alone.
  - `payload_dropped`: a payload, once lifted, left the cage before it was
    through the last passage: out of contact with the vehicle and on the floor,
    or falling away from the vehicle.

  The observation `mission_brief` is what the pilot is told: each payload's
  nominal pickup (x, y), then the drop zone's centre (x, y); with one
  payload, [x_o, y_o, x_g, y_g].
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
        `drop_zone`, `pickup_pads` and `nominal_pickups_xy_m` (one per
        payload), `current` with `payloads` (each payload's fields),
        `regenerate` and `initialize_scene`; with several barriers also
        `nominal_barrier_entrances_x_m`, told to the pilot).
      vehicle: a `MorphingQuadcopter`, built for these conditions.
      payloads: a sequence of `Payload`s, one for each of the arena's
        pickup pads, delivered in this order.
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
      ValueError: no payload, not one for each of the arena's pickup pads,
        or an arena with no opening.
    """
    payloads = tuple(payloads)
    if not payloads or len(payloads) != len(arena.pickup_pads):
      raise ValueError(f'payloads: {len(payloads)} given; the arena has '
                       f'{len(arena.pickup_pads)} pickup pads, one for each')
    # The openings as built; each episode takes them as its walls stand.
    self._passages = barriers.Passages(arena.openings)
    self._conditions = conditions_lib.resolve(conditions)
    self._drawn_conditions = None
    self._drawn_for_mjcf = False
    self._brief_drop_offset_m = (0.0, 0.0)
    c = self._conditions
    self._arena, self._vehicle = arena, vehicle
    self._payloads, self._payload = payloads, payloads[0]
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
    self._payload_floor_pairs = [None] * len(payloads)
    if c.payload_rolling_friction_m > 0:
      self._payload_floor_pairs = [
          self._arena.mjcf_model.contact.add(
              'pair', geom1=p.geom, geom2=self._arena.floor_geoms[0])
          for p in payloads]
    # The model built now is then the first episode's, if the world is fixed.
    self._fit_payload_to_world()
    self._arena.add_free_entity(self._vehicle)
    for payload in payloads:
      self._arena.add_free_entity(payload)
    self._arena.drop_zone.register_geoms(*(p.geom for p in payloads))
    self._judges = tuple(
        judging.PayloadJudge(
            payload, self._arena.drop_zone, index=k,
            lifted_clearance_m=lifted_clearance_m,
            at_rest_speed_m_s=at_rest_speed_m_s,
            exit_distance_m=exit_distance_m, drop_speed_m_s=drop_speed_m_s)
        for k, payload in enumerate(payloads))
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
        # What the pilot is told: nominal pickups (x, y), drop zone (x, y).
        'mission_brief': observable.Generic(self._brief_observation),
    }
    if len(self._passages.x_ranges_m) > 1:
      # Where there are several barriers, where each stands: their
      # entrances' nominal x, in order (the openings the cameras find).
      entrances = np.array(arena.nominal_barrier_entrances_x_m)
      self._task_observables['barrier_brief'] = observable.Generic(
          lambda physics: entrances.copy())
    if arena.pillar_depth_bound_m is not None:
      # Where pillars may stand on the way, the pilot is told so, and how
      # deep they may be along it; where they stand, the front camera finds.
      pillar_brief = np.array([arena.pillar_depth_bound_m])
      self._task_observables['pillar_brief'] = observable.Generic(
          lambda physics: pillar_brief.copy())
    for obs in self._task_observables.values():
      obs.enabled = True
    self._new_progress()
    self._log = None
    self._brief_array = None

  def _brief_observation(self, physics):
    del physics
    if self._brief_array is None:  # Once per episode: the world is fixed.
      brief = self.mission_brief()
      self._brief_array = np.array(
          sum(brief['pickups_xy_m'], ()) + brief['drop_xy_m'])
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
    """The first payload (the only one of a one-payload task)."""
    return self._payload

  @property
  def payloads(self):
    """Every payload, in the order they are delivered."""
    return self._payloads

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
      {'pickup_xy_m': (x_o, y_o) of the first payload, 'pickups_xy_m': one
      (x_o, y_o) per payload, 'drop_xy_m': (x_g, y_g)}.
    """
    drop_x, drop_y = self._arena.drop_zone.xy_m
    pickups = tuple(tuple(float(v) for v in xy)
                    for xy in self._arena.nominal_pickups_xy_m)
    return dict(
        pickup_xy_m=pickups[0], pickups_xy_m=pickups,
        drop_xy_m=(drop_x + self._brief_drop_offset_m[0],
                   drop_y + self._brief_drop_offset_m[1]))

  @property
  def progress(self):
    """The mission's progress: `episode.Progress` with one payload,
    `episode.RelayProgress` with several."""
    return self._progress

  @property
  def payload_progress(self):
    """Each payload's `episode.Progress`, in delivery order."""
    return tuple(judge.progress for judge in self._judges)

  def _new_progress(self):
    for judge in self._judges:
      judge.initialize_episode(self._arena.openings)
    self._progress = (self._judges[0].progress if len(self._judges) == 1
                      else RelayProgress(self.payload_progress))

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
    """Gives each payload the current world's shape, size, mass, friction."""
    for payload, pair, drawn in zip(self._payloads, self._payload_floor_pairs,
                                    self._arena.current.payloads):
      payload.set_parameters(
          shape=drawn.shape, size_m=drawn.size_m, length_m=drawn.length_m,
          mass_kg=drawn.mass_kg, friction=drawn.friction)
      if pair is not None:
        c, friction = self._conditions, drawn.friction
        # A box lies on a face and cannot roll: its four corner contacts
        # skip the rolling dimensions, which would only cost solver time.
        pair.set_attributes(
            condim=6 if drawn.shape in ROLLING_PAYLOAD_SHAPES else 4,
            friction=(friction, friction, c.payload_torsional_friction_m,
                      c.payload_rolling_friction_m,
                      c.payload_rolling_friction_m))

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
        physics, drawn.stream('scene'), [p.geom for p in self._payloads],
        start_xy_m=VEHICLE_START_XY_M,
        start_radius_m=self._calibration.open_reach_m + 0.3,
        # SPEC: 0.6 m from the pickup; and clear of the open members there.
        pickup_radius_m=max(0.6, self._calibration.open_reach_m + 0.15),
        drop_uncertainty_m=drawn.drop_zone_brief_error_m)
    self._vehicle.set_pose(
        physics, position=(*VEHICLE_START_XY_M, self._standing_height_m),
        quaternion=(1.0, 0.0, 0.0, 0.0))
    self._vehicle.set_velocity(physics, velocity=np.zeros(3),
                               angular_velocity=np.zeros(3))
    physics.bind(self._vehicle.joints).qpos = 0.0
    for payload, pad, fields in zip(self._payloads, self._arena.pickup_pads,
                                    self._arena.current.payloads):
      half_yaw = fields.yaw_rad / 2
      pickup_x, pickup_y = pad.xy_m
      payload.set_pose(
          physics,
          # A hair above the floor, so it settles instead of starting in
          # contact.
          position=(pickup_x, pickup_y, payload.resting_height_m + 1e-3),
          quaternion=(np.cos(half_yaw), 0.0, 0.0, np.sin(half_yaw)))
      payload.set_velocity(physics, velocity=np.zeros(3),
                           angular_velocity=np.zeros(3))
    # This episode's air and rotors, and the true vehicle (not its sheet).
    self._disturbances.initialize_episode(physics, drawn)
    self._calibration_error.initialize_episode(physics, drawn)
    # The openings as the walls stand this episode.
    self._passages = barriers.Passages(self._arena.openings)
    self._new_progress()
    self._log = EpisodeLog()
    self._wall_touching = False
    self._wall_contacts = 0
    self._wall_clearance.min_m = np.inf  # Bound in `after_compile`.

  def after_compile(self, physics, random_state):
    self._bind(physics)

  def _bind(self, physics):
    """Binds what the hooks read, once per compiled model."""
    model = physics.model
    self._vehicle_body = physics.bind(self._vehicle.body)
    self._tip_points = physics.bind(self._vehicle.tip_points)
    self._vehicle_geom_ids = np.array([
        model.name2id(g.full_identifier, 'geom')
        for g in self._vehicle.mjcf_model.find_all('geom')])
    self._hull_geom_ids = np.array([
        model.name2id(g.full_identifier, 'geom')
        for g in self._vehicle.mjcf_model.find_all('geom')
        if not g.name.startswith(('proximal', 'distal', 'tip'))])
    self._wall_geom_ids = np.array([
        model.name2id(w.full_identifier, 'geom')
        for w in self._arena.barrier_walls])
    self._floor_geom_id = model.name2id(
        self._arena.floor_geoms[0].full_identifier, 'geom')
    self._disturbances.bind(
        physics, floor_height_m=float(model.geom_pos[self._floor_geom_id, 2]))
    self._calibration_error.bind(physics)
    # Raw indices, so the hooks read MjData arrays without bindings.
    self._vehicle_body_id = int(self._vehicle_body.element_id)
    self._tip_point_ids = np.array(self._tip_points.element_id)
    payload_ids = [judge.bind(physics, self._vehicle_body_id,
                              self._vehicle_geom_ids, self._floor_geom_id)
                   for judge in self._judges]
    self._mover_geom_ids = np.append(self._vehicle_geom_ids, payload_ids)
    # Sets of geom pairs (both orders): a contact is classified by a set
    # lookup, not np.isin. For the few contacts there are, set operations on
    # Python tuples beat numpy's per-call overhead several times over.
    self._wall_mover_pairs = judging.pair_set(self._wall_geom_ids,
                                              self._mover_geom_ids)
    self._hull_floor_pairs = judging.pair_set(self._hull_geom_ids,
                                              [self._floor_geom_id])
    # The vehicle touching an obstacle (a crate, a pillar) fails the mission.
    self._obstacle_vehicle_pairs = judging.pair_set(
        [model.name2id(g.full_identifier, 'geom')
         for g in self._arena.obstacle_geoms], self._vehicle_geom_ids)
    self._wall_clearance = barriers.WallClearance(
        physics, self._wall_geom_ids, self._mover_geom_ids)
    # Nothing farther than its reach from the barriers can touch them: x
    # alone decides, between the first entrance and the last exit. The
    # vehicle reaches no farther than its open tips, the payload than its
    # bounding sphere; the factor of two is margin.
    x_lo, x_hi = barriers.Passages(self._arena.openings).x_range_m
    vehicle_reach = self._calibration.open_reach_m
    self._wall_zone_vehicle_x = (x_lo - 2 * vehicle_reach,
                                 x_hi + 2 * vehicle_reach)
    self._wall_zones_payload_x = tuple(
        (judge.geom_id, x_lo - 2 * judge.reach_m, x_hi + 2 * judge.reach_m)
        for judge in self._judges)
    self._views = None  # Bound at the first hook (`_views_of`).

  # -- Hooks ----------------------------------------------------------------

  def before_step(self, physics, action, random_state):
    # composer.Task's: the action is the control signal (its
    # `physics.set_control`, through the bound view).
    np.copyto(self._views_of(physics.data.ptr).ctrl, action)
    self._disturbances.before_step(physics)

  def after_substep(self, physics, random_state):
    # Count every onset of wall contact, which a control-rate check could
    # miss. This runs every physics step: far from the barrier it is two
    # comparisons, near it one set operation.
    touching = (self._near_barrier(self._views_of(physics.data.ptr))
                and not self._wall_mover_pairs.isdisjoint(
                    judging.contact_pairs(physics)))
    if touching and not self._wall_touching:
      self._wall_contacts += 1
    self._wall_touching = touching

  def _views_of(self, data):
    """The hooks' `judging.StateViews` of `data`, made once per MjData."""
    if self._views is None or self._views.data is not data:
      self._views = judging.StateViews(data, self._vehicle_body_id)
    return self._views

  def _near_barrier(self, views):
    """Whether the vehicle or a payload is within reach of the barrier."""
    lo, hi = self._wall_zone_vehicle_x
    geom_xpos = views.geom_xpos
    return lo < views.hub[0] < hi or any(
        payload_lo < geom_xpos[geom_id, 0] < payload_hi
        for geom_id, payload_lo, payload_hi in self._wall_zones_payload_x)

  def after_step(self, physics, random_state):
    views = self._views_of(physics.data.ptr)
    com = views.com.copy()
    tilt = math.acos(min(1.0, max(-1.0, float(views.xmat[8]))))
    tips = views.site_xpos[self._tip_point_ids]  # Fancy indexing: a copy.
    contact_pairs = judging.contact_pairs(physics)
    if self._near_barrier(views):
      self._wall_clearance.update(physics)
    columns = {}
    for judge in self._judges:
      columns.update(judge.observe(physics, contact_pairs))
    self._log.append(time_s=float(views.data.time), hub=views.hub.copy(),
                     com=com, tilt=tilt, tips=tips, **columns)
    self._update_progress(physics, views, com, tilt, contact_pairs)

  def _update_progress(self, physics, views, com, tilt, contact_pairs):
    progress = self._progress
    if progress.failed or progress.success_time_s is not None:
      return
    data = views.data
    if not np.isfinite(views.qpos).all() or views.warnings[
        _DIVERGENCE_WARNINGS].any():
      progress.crashed, progress.failure_reason = True, 'physics_error'
      return
    if tilt > self._max_tilt_rad:
      progress.crashed, progress.failure_reason = True, 'crash_tilt'
      return
    if not self._hull_floor_pairs.isdisjoint(contact_pairs):
      progress.crashed, progress.failure_reason = True, 'crash_floor'
      return
    if not self._obstacle_vehicle_pairs.isdisjoint(contact_pairs):
      progress.failure_reason = 'obstacle_contact'
      return
    if self._passages.outside(views.hub):
      progress.failure_reason = 'bypassed_passage'
      return
    stable = (tilt < self._exit_max_tilt_rad
              and com[2] > self._exit_min_altitude_m
              and math.hypot(*views.cvel[3:]) < self._exit_max_speed_m_s)
    for judge in self._judges:
      judge.update(physics, com, stable)
    if (isinstance(progress, RelayProgress) and not progress.failed
        and all(p.exited and p.at_rest_in_zone
                for p in progress.payloads)
        and stable and all(judge.left_by(com) for judge in self._judges)):
      progress.exited = True
      progress.success_time_s = float(data.time)

  # -- dm_env ---------------------------------------------------------------

  def get_reward(self, physics):
    """Stage reached plus progress toward the next one, scaled to [0, 1].

    The progress within a stage is that of the payload being delivered.
    """
    progress = self._progress
    if progress.failed:
      return 0.0
    stage, n_stages = progress.stage, len(progress.flags)
    if stage == n_stages:
      return 1.0
    active = getattr(progress, 'active', 0)
    shaping = self._judges[active].shaping(self._log.last('com'))
    return float((stage + shaping) / n_stages)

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
