"""The task registry: names, tags, and `load(name, seed, conditions, **overrides)`.

Each task is a small factory of its world layout, registered with its tags
by `@add(...)` as dm_control's `TaggedTasks` does; its name is the
factory's. `load` puts the parts together (`transport_task`). Overrides and
conditions are checked before anything is built; a bad one raises a
ValueError that names it and its allowed range.
"""

import dataclasses
import functools
import numbers

import numpy as np
from dm_control import composer
from dm_control.composer.variation import distributions
from dm_control.utils import containers

from arenas.pieces import BARRIER_HEIGHT_M
from arenas.transport import BarrierLayout, ObstacleLayout
from arenas.transport import PAPER_LAYOUT, TransportArena, random_layout
from arenas.transport import PILLAR_MIN_HEIGHT_M, PayloadLayout
from arenas.transport import value_bounds
from entities import quadcopter
from entities.payloads import PAYLOAD_SHAPES
from entities.payloads import Payload
from entities.vehicle_geometry import VehicleGeometry
from morph_tasks import conditions as conditions_lib
from morph_tasks import environment
from morph_tasks import route_checks
from morph_tasks.transport import TIME_LIMIT_S, Transport

# Paper, Table II: the narrowest corridor passed, per payload.
PAPER_CORRIDOR_WIDTH_M = {'box': 0.60, 'cylinder': 0.60, 'sphere': 0.69}


@dataclasses.dataclass(frozen=True)
class _Range:
  low: float
  high: float
  low_inclusive: bool = True
  unit: str = ''

  def contains(self, value):
    above = value >= self.low if self.low_inclusive else value > self.low
    return above and value <= self.high

  def __str__(self):
    bracket = '[' if self.low_inclusive else '('
    return f'{bracket}{self.low:g}, {self.high:g}]{self.unit}'


# Near the barrier the vehicle hovers over the pickup and the zone with its
# members closed part way, just around the payload: its tips this far
# outside the payload's longest side (a grasp's envelope margin), and all of
# it this far from the barrier (its position error and the smallest
# scouting circle, 0.1 m and 0.05 m).
GRASP_ENVELOPE_MARGIN_M = 0.03
BARRIER_CLEARANCE_M = 0.15
# Paper, Table I: the nominal flight height, at which a window is passed.
FLIGHT_HEIGHT_M = 1.5
# A window clears the carrying vehicle by this much above and below: the
# paper's altitude overshoot (Table II: 0.09 m at most) and tilt, with room.
WINDOW_CLEARANCE_M = 0.15
# The open tips, going down around one payload, keep this far from another.
PAD_CLEARANCE_M = 0.1
# Relay worlds: a zone wide enough for the payloads side by side this far
# apart across it, each with this much room around it (the settle check's
# tolerance); 0.55 m for two.
RELAY_PAYLOAD_SPACING_M = 0.6
RELAY_PAYLOAD_ROOM_M = 0.25


@functools.lru_cache(maxsize=4)
def _calibration(geometry):
  """The data sheet of a vehicle built to `geometry`, measured once."""
  return quadcopter.MorphingQuadcopter(geometry=geometry).calibration()


@dataclasses.dataclass(frozen=True)
class VehicleLimits:
  """What a vehicle built to `geometry` allows of a world."""
  geometry: VehicleGeometry = dataclasses.field(
      default_factory=VehicleGeometry)

  @property
  def closed_frame_width_m(self):
    """The rotor frame cannot fold: no corridor may be narrower (m)."""
    return self.geometry.closed_frame_width_m

  @property
  def open_cage_span_m(self):
    """The largest payload the open members can surround (m)."""
    return self.geometry.open_cage_span_m

  def min_gap_to_barrier_m(self, payload_extent_m):
    """How far the pickup and the zone's centre must lie from the barrier (m).

    The vehicle's reach with its members closed just around a payload whose
    longest side is `payload_extent_m` (from its data sheet's closing
    curve), plus the clearance.
    """
    calibration = _calibration(self.geometry)
    theta = calibration.theta_for_tip_radius(
        payload_extent_m / 2 + GRASP_ENVELOPE_MARGIN_M
        + calibration.tip_radius_m)
    return calibration.reach_at(theta) + BARRIER_CLEARANCE_M

  def min_pad_separation_m(self, payload_extent_m):
    """How far apart two pickup pads must lie (m): going down around one
    payload, the open tips (at the vehicle's open reach) stay clear of
    another whose longest side is `payload_extent_m`."""
    return (_calibration(self.geometry).open_reach_m + payload_extent_m / 2
            + PAD_CLEARANCE_M)

  def window_bounds_m(self, payload_height_m):
    """(highest bottom, lowest top) of a window passed at flight height (m).

    Below the hub hang the members, at most their deepest on the closing
    curve, and under them at worst the whole payload (`payload_height_m`
    as it lies: a box's edge, a lying cylinder's or a sphere's diameter,
    the size); above it stand the
    rotors, a rotor's radius over their plane at worst (tilted).
    """
    calibration, geometry = _calibration(self.geometry), self.geometry
    below = (float(np.max(calibration.closing_tip_depth_m))
             + calibration.tip_radius_m + payload_height_m)
    above = geometry.rotor_height_m + geometry.rotor_radius_m
    return (FLIGHT_HEIGHT_M - below - WINDOW_CLEARANCE_M,
            FLIGHT_HEIGHT_M + above + WINDOW_CLEARANCE_M)

  def override_ranges(self):
    """Override name -> (layout fields, allowed range of each component)."""
    return {
        'payload_size': (('payload_size_m',),
                         (_Range(0.05, round(self.open_cage_span_m, 3),
                                 unit=' m'),)),
        'payload_length': (('payload_length_m',),
                           (_Range(0.05, 0.8, unit=' m'),)),
        'payload_mass': (('payload_mass_kg',),
                         (_Range(0.0, 2.0, low_inclusive=False, unit=' kg'),)),
        'payload_friction': (('payload_friction',), (_Range(0.05, 2.0),)),
        'pickup_xy': (('pickup_x_m', 'pickup_y_m'),
                      (_Range(1.0, 3.0, unit=' m'),
                       _Range(-2.5, 2.5, unit=' m'))),
        'drop_xy': (('drop_x_m', 'drop_y_m'),
                    (_Range(3.5, 7.0, unit=' m'),
                     _Range(-2.5, 2.5, unit=' m'))),
        'corridor_width': (('corridor_width_m',),
                           (_Range(round(self.closed_frame_width_m, 3), 2.5,
                                   low_inclusive=False, unit=' m'),)),
        'corridor_length': (('corridor_length_m',),
                            (_Range(0.1, 2.0, unit=' m'),)),
        'corridor_x': (('corridor_x_m',), (_Range(2.5, 4.5, unit=' m'),)),
        # Beyond SPEC's list: the payload's heading, for sweeps of alignment.
        'payload_yaw': (('payload_yaw_rad',),
                        (_Range(-np.pi / 2, np.pi / 2, unit=' rad'),)),
    }


# The registered tasks fly the paper's vehicle.
LIMITS = VehicleLimits()
CLOSED_FRAME_WIDTH_M = LIMITS.closed_frame_width_m
OPEN_CAGE_SPAN_M = LIMITS.open_cage_span_m
OVERRIDES = LIMITS.override_ranges()


def min_gap_to_barrier_m(payload_extent_m):
  """`VehicleLimits.min_gap_to_barrier_m` of the registered tasks' vehicle."""
  return LIMITS.min_gap_to_barrier_m(payload_extent_m)


def payload_extent_bound_m(layout):
  """The longest side any payload of the layout can have (m)."""
  return max(_extent_bound_m(p) for p in layout.payloads)


def _extent_bound_m(payload):
  """The longest side a `PayloadLayout`'s payload can have (m)."""
  size_hi = value_bounds(payload.size_m)[1]
  shape = payload.shape
  if shape == 'cylinder' or callable(shape):  # A drawn shape may be one.
    return max(size_hi, value_bounds(payload.length_m)[1])
  return size_hi


def parse_overrides(items):
  """['corridor_width=0.7', 'pickup_xy=2,0.1'] -> {...}: command-line text.

  Only the syntax is checked here; `load` and `layout_for` check the values.
  """
  overrides = {}
  for item in items:
    name, sep, text = item.partition('=')
    if not sep or not name:
      raise ValueError(f'override {item!r} must look like NAME=VALUE')
    overrides[name] = parse_number_or_pair(text, f'override {item!r}')
  return overrides


def parse_number_or_pair(text, what):
  """'0.7' -> 0.7, '2,0.1' -> (2.0, 0.1); ValueError naming `what`."""
  try:
    values = tuple(float(v) for v in text.split(','))
  except ValueError:
    raise ValueError(f'{what}: {text!r} is not a number or a comma-separated '
                     'pair of numbers') from None
  return values[0] if len(values) == 1 else values


def _check_number(name, value, allowed):
  if isinstance(value, bool) or not isinstance(value, numbers.Real):
    raise ValueError(f'override {name}={value!r} must be a number in {allowed}')
  if not allowed.contains(float(value)):
    raise ValueError(f'override {name}={value!r} is out of range: allowed '
                     f'{allowed}')
  return float(value)


def apply_overrides(layout, **overrides):
  """The layout with the overrides in place; raises ValueError on bad ones."""
  changes = {}
  for name, value in overrides.items():
    if name not in OVERRIDES:
      raise ValueError(f'unknown override {name!r}; known: '
                       f'{", ".join(sorted(OVERRIDES))}')
    fields, ranges = OVERRIDES[name]
    if len(fields) == 1:
      changes[fields[0]] = _check_number(name, value, ranges[0])
      continue
    try:
      components = tuple(value)
    except TypeError:
      components = ()
    if len(components) != len(fields):
      raise ValueError(f'override {name}={value!r} must be a pair (x, y) with '
                       f'x in {ranges[0]} and y in {ranges[1]}')
    for field, component, allowed in zip(fields, components, ranges):
      changes[field] = _check_number(f'{name}[{fields.index(field)}]',
                                     component, allowed)
  layout = dataclasses.replace(layout, **changes)
  _check_consistent(layout)
  return layout


def _check_consistent(layout):
  """Cross-checks: pickup before the barrier, drop zone after it, and a
  window (if any) that every draw lets the carrying vehicle through; then
  the slalom's barriers and the crates (`route_checks`)."""
  route_checks.check_window(layout, LIMITS)
  route_checks.check_barriers(layout, LIMITS,
                              payload_extent_bound_m(layout))
  route_checks.check_obstacles(layout, LIMITS)
  route_checks.check_pads(layout, LIMITS, payload_extent_bound_m(layout))
  pickup_hi = max(value_bounds(p.pickup_x_m)[1] for p in layout.payloads)
  entrance_lo, entrance_hi = value_bounds(layout.corridor_x_m)
  exit_hi = entrance_hi + value_bounds(layout.corridor_length_m)[1]
  drop_lo = value_bounds(layout.drop_x_m)[0]
  gap = min_gap_to_barrier_m(payload_extent_bound_m(layout))
  if pickup_hi + gap > entrance_lo:
    raise ValueError(
        f'the pickup spot (x up to {pickup_hi:.2f} m) must '
        f'lie at least {gap:.3f} m before the corridor entrance '
        f'(x from {entrance_lo:.2f} m)')
  if exit_hi + gap > drop_lo:
    raise ValueError(
        f'the drop zone (x from {drop_lo:.2f} m) must lie at least '
        f'{gap:.3f} m after the corridor exit (x up to {exit_hi:.2f} m)')


_TASKS = containers.TaggedTasks()
add = _TASKS.add


def _paper_layout(shape):
  return dataclasses.replace(
      PAPER_LAYOUT, payload_shape=shape,
      corridor_width_m=PAPER_CORRIDOR_WIDTH_M[shape])


@add('paper', 'box')
def paper_box():
  return _paper_layout('box')


@add('paper', 'cylinder')
def paper_cylinder():
  return _paper_layout('cylinder')


@add('paper', 'sphere')
def paper_sphere():
  return _paper_layout('sphere')


@add('procedural', 'box')
def random_box():
  return random_layout('box')


@add('procedural', 'cylinder')
def random_cylinder():
  return random_layout('cylinder')


@add('procedural', 'sphere')
def random_sphere():
  return random_layout('sphere')


@add('procedural', 'any')
def random_any():
  return random_layout(None)


@add('window')
def window_box():
  """The paper's box world with a window: a sill and a lintel (fixed)."""
  return dataclasses.replace(_paper_layout('box'), window_bottom_m=0.3,
                             window_top_m=1.85)


@add('window')
def window_any():
  """A procedural world whose opening is a window of drawn heights."""
  u = distributions.Uniform
  return dataclasses.replace(random_layout(None),
                             window_bottom_m=u(0.1, 0.3),
                             window_top_m=u(1.8, 2.3))


# A slalom's barriers after the first: their time, beyond the paper's
# mission (a look, a line-up and a passage each).
TIME_PER_MORE_BARRIER_S = 25.0
# The crates' world keeps distractors on the floor under every preset.
CLUTTER_DISTRACTOR_SLOTS = 6


def _slalom_layout(layout, more_barriers, side, drop_x_m, hall_end_x_m):
  return dataclasses.replace(layout, more_barriers=tuple(more_barriers),
                             slalom_side=side, drop_x_m=drop_x_m,
                             hall_end_x_m=hall_end_x_m)


@add('slalom')
def slalom_box():
  """The paper's box through two slits, the second 0.7 m to the side (fixed)."""
  return _slalom_layout(
      dataclasses.replace(_paper_layout('box'), corridor_x_m=3.0,
                          corridor_length_m=0.4, corridor_centre_y_m=0.35,
                          corridor_width_m=0.7),
      [BarrierLayout(entrance_x_m=5.6, length_m=0.4, offset_y_m=0.7,
                     width_m=0.7)],
      side=-1.0, drop_x_m=6.9, hall_end_x_m=9.0)


def _slalom_any(entrances_x_m, drop_x_m, hall_end_x_m, heights=()):
  """Any payload through openings at drawn entrances after the first, each
  offset from the one before, the first to a drawn side (procedural).

  `heights`: (bottom_m, top_m) of each further opening; slits without.
  """
  u = distributions.Uniform
  first = dataclasses.replace(random_layout(None), corridor_x_m=u(3.0, 3.2),
                              corridor_length_m=u(0.3, 0.5),
                              corridor_centre_y_m=u(-0.3, 0.3))
  heights = heights or ((0.0, BARRIER_HEIGHT_M),) * len(entrances_x_m)
  return _slalom_layout(
      first, [BarrierLayout(entrance_x_m=u(*x), length_m=u(0.3, 0.5),
                            offset_y_m=u(0.5, 0.9), width_m=u(0.62, 0.9),
                            bottom_m=bottom, top_m=top)
              for x, (bottom, top) in zip(entrances_x_m, heights)],
      side=u(-1.0, 1.0), drop_x_m=u(*drop_x_m), hall_end_x_m=hall_end_x_m)


@add('slalom')
def slalom_any():
  """Any payload through two slits, the second offset to a drawn side."""
  return _slalom_any([(5.75, 5.95)], (6.95, 7.2), hall_end_x_m=9.0)


@add('slalom')
def slalom3_any():
  """Any payload through three slits, offset to alternating sides."""
  return _slalom_any([(5.75, 5.95), (8.5, 8.7)], (9.7, 9.95),
                     hall_end_x_m=11.0)


@add('slalom', 'window')
def slalom_window_any():
  """`slalom_any` whose second opening is a window of drawn heights."""
  u = distributions.Uniform
  return _slalom_any([(5.75, 5.95)], (6.95, 7.2), hall_end_x_m=9.0,
                     heights=[(u(0.1, 0.3), u(1.8, 2.3))])


@add('slalom')
def slalom_doorway_any():
  """`slalom_any` whose second opening is a doorway (a drawn lintel)."""
  return _slalom_any([(5.75, 5.95)], (6.95, 7.2), hall_end_x_m=9.0,
                     heights=[(0.0, distributions.Uniform(1.8, 2.3))])


@add('cluttered')
def cluttered_box():
  """The paper's box world with crates on the way and distractors (fixed)."""
  crates = (
      # Under the approach from the start to the pickup.
      ObstacleLayout(x_m=1.0, y_m=0.0, half_length_m=0.15, half_width_m=0.2,
                     height_m=0.25),
      # Beside the start, the pickup and the drop zone.
      ObstacleLayout(x_m=0.4, y_m=-1.4, half_length_m=0.15,
                     half_width_m=0.225, height_m=0.2),
      ObstacleLayout(x_m=1.2, y_m=1.9, half_length_m=0.225, half_width_m=0.15,
                     height_m=0.25),
      ObstacleLayout(x_m=5.6, y_m=-1.4, half_length_m=0.2, half_width_m=0.2,
                     height_m=0.25))
  return dataclasses.replace(_paper_layout('box'), obstacles=crates,
                             distractor_slots=CLUTTER_DISTRACTOR_SLOTS)


@add('cluttered')
def cluttered_any():
  """A procedural world with crates of drawn places and sizes, distractors."""
  u = distributions.Uniform

  def crate(x_m, y_m):
    return ObstacleLayout(x_m=x_m, y_m=y_m, half_length_m=u(0.08, 0.15),
                          half_width_m=u(0.1, 0.25), height_m=u(0.1, 0.22))

  crates = (
      # Under the approach from the start to the pickup.
      crate(u(0.97, 1.0), u(-0.3, 0.3)),
      # Beside the start and the pickup, and beside the drop zone.
      crate(u(0.0, 0.8), u(-2.2, -1.3)), crate(u(0.0, 0.8), u(1.3, 2.2)),
      crate(u(4.9, 6.0), u(1.5, 2.3)))
  # The pickup no nearer the start than 2 m: room for the crate between.
  return dataclasses.replace(random_layout(None), pickup_x_m=u(2.0, 2.55),
                             obstacles=crates,
                             distractor_slots=CLUTTER_DISTRACTOR_SLOTS)


# A pillar on the way: the look at it, and the flight around it.
TIME_PER_PILLAR_S = 10.0


@add('cluttered')
def cluttered_tall_any():
  """`cluttered_any` with a pillar in the way to the pickup, flown around."""
  u = distributions.Uniform
  low = cluttered_any().obstacles[1:3] + (ObstacleLayout(
      x_m=u(5.65, 6.4), y_m=u(1.5, 2.3), half_length_m=u(0.08, 0.15),
      half_width_m=u(0.1, 0.25), height_m=u(0.1, 0.22)),)
  pillar = ObstacleLayout(x_m=u(1.12, 1.23), y_m=u(-0.3, 0.3),
                          half_length_m=u(0.08, 0.12),
                          half_width_m=u(0.1, 0.2), height_m=u(2.2, 2.6))
  # Pickup, barrier, zone farther than `random_any`'s: room for the pillar.
  return dataclasses.replace(
      random_layout(None), pickup_x_m=u(2.85, 3.1), corridor_x_m=u(3.85, 4.05),
      drop_x_m=u(5.4, 5.9), obstacles=(pillar,) + low,
      distractor_slots=CLUTTER_DISTRACTOR_SLOTS)


def _relay_layout(first, *more):
  """A world with payloads on pads side by side across the hall (`first`
  and `more` give each one's fields), and a zone wide enough for all."""
  return dataclasses.replace(
      first, more_payloads=tuple(more),
      drop_zone_radius_m=(RELAY_PAYLOAD_SPACING_M * len(more) / 2
                          + RELAY_PAYLOAD_ROOM_M))


@add('relay')
def relay_mixed():
  """The paper's world with a box and then a sphere, on pads 1.2 m apart."""
  first = dataclasses.replace(_paper_layout('sphere'), payload_shape='box',
                              pickup_y_m=-0.6)
  return _relay_layout(first, PayloadLayout(shape='sphere', pickup_y_m=0.6))


@add('relay')
def relay_trio():
  """The paper's world with a box, a cylinder and a sphere, in that order,
  on pads at least 1.0 m apart: the middle one 0.6 m nearer the start."""
  first = dataclasses.replace(_paper_layout('sphere'), payload_shape='box',
                              pickup_x_m=2.2, pickup_y_m=-0.8)
  return _relay_layout(
      first, PayloadLayout(shape='cylinder', pickup_x_m=1.6, pickup_y_m=0.0),
      PayloadLayout(shape='sphere', pickup_x_m=2.2, pickup_y_m=0.8))


@add('relay')
def relay_any():
  """A procedural world with two payloads of drawn shapes on drawn pads."""
  u = distributions.Uniform
  first = dataclasses.replace(random_layout(None),
                              pickup_y_m=u(-0.9, -0.5))
  second = PayloadLayout(
      shape=distributions.UniformChoice(PAYLOAD_SHAPES),
      size_m=first.payload_size_m, length_m=first.payload_length_m,
      mass_kg=first.payload_mass_kg, friction=first.payload_friction,
      yaw_rad=first.payload_yaw_rad, pickup_x_m=first.pickup_x_m,
      pickup_y_m=u(0.5, 0.9))
  return _relay_layout(first, second)


ALL = tuple(_TASKS)
TAGS = tuple(sorted(_TASKS.tags()))


def names_for(name_or_tag):
  """Task names for a task name or a tag; raises ValueError if neither."""
  if name_or_tag in _TASKS:
    return (name_or_tag,)
  tagged = _TASKS.tagged(name_or_tag)
  names = tuple(name for name in ALL if name in tagged)
  if not names:
    raise ValueError(f'no task or tag named {name_or_tag!r}; tasks: '
                     f'{", ".join(ALL)}; tags: {", ".join(TAGS)}')
  return names


def layout_for(name, **overrides):
  """The world layout of a task with the overrides applied (validated)."""
  if name not in _TASKS:
    raise ValueError(f'unknown task {name!r}; known tasks: {", ".join(ALL)}')
  return apply_overrides(_TASKS[name](), **overrides)


def transport_task(layout, conditions):
  """The `Transport` task of a layout, its parts built for the conditions.

  The vehicle is built with the data sheet's rotor lag (each episode sets
  its own) and, like the payload, with fluid drag when the air has any.
  """
  fluid_drag = conditions.air_density_kg_m3 > 0 or (
      conditions.air_viscosity_pa_s > 0)
  arena = TransportArena(
      layout=layout, scene_variety=conditions.scene_variety,
      max_distractors=max(conditions.max_distractors,
                          int(layout.distractor_slots)),
      ring_marker=conditions.drop_zone_ring_marker)
  vehicle = quadcopter.MorphingQuadcopter(
      rotor_time_constant_s=conditions.data_sheet().rotor_time_constant_s,
      fluid_drag=fluid_drag)
  payloads = [
      Payload(shape=drawn.shape,
              torsional_friction_m=conditions.payload_torsional_friction_m,
              fluid_drag=fluid_drag, name=f'payload{k}' if k else None)
      for k, drawn in enumerate(arena.current.payloads)]
  pillars = sum(value_bounds(o.height_m)[0]
                >= PILLAR_MIN_HEIGHT_M for o in layout.obstacles)
  return Transport(arena, vehicle, payloads, conditions=conditions,
                   time_limit_s=TIME_LIMIT_S * len(payloads)
                   + TIME_PER_MORE_BARRIER_S * len(layout.more_barriers)
                   + TIME_PER_PILLAR_S * pillars)


def load(name, seed=None, conditions='ideal', **overrides):
  """Builds the environment of a registered task.

  Args:
    name: one of `ALL`.
    seed: seed of the environment's random state (None: fresh entropy).
    conditions: a preset name of `morph_tasks.CONDITIONS` ('ideal',
      'realistic', 'harsh'), a dict with `base=` (a preset name) and fields
      to change, or a `morph_tasks.conditions.Conditions`.
    **overrides: world parameters to fix, see `OVERRIDES`.

  Returns:
    A `composer.Environment` (`environment.Environment`, whose physics
    steps with less overhead).
  """
  conditions = conditions_lib.resolve(conditions)
  layout = layout_for(name, **overrides)
  task = transport_task(layout, conditions)
  return environment.Environment(
      task, time_limit=task.time_limit_s, random_state=seed,
      raise_exception_on_physics_error=False,
      strip_singleton_obs_buffer_dim=True,
      # A delayed reading holds the first one until it arrives, not zeros.
      delayed_observation_padding=composer.ObservationPadding.INITIAL_VALUE,
      # A fixed world compiles to the same model every episode: compile it
      # once (on the first reset) instead of on every reset. Drawing a fixed
      # layout takes nothing from the random state, so episodes are the same.
      recompile_mjcf_every_episode=not layout.is_fixed)
