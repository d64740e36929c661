"""The transport arena: floor, pickup spot, passage barriers, drop zone.

The arena holds its layout as plain numbers or `composer.variation`
distributions and redraws them in `regenerate(random_state)`, which the task
calls from `initialize_episode_mjcf`: the same random state gives the same
world, bit for bit.
"""

import dataclasses
import zlib

import numpy as np
from dm_control import composer
from dm_control.composer import variation
from dm_control.composer.variation import distributions

from arenas import pieces
from arenas.pieces import BARRIER_HEIGHT_M
from arenas.scenery import KeepClear
from arenas.scenery import Scenery
from entities.payloads import DEFAULT_MASS_KG
from entities.payloads import PAYLOAD_SHAPES

# Paper, Table I: pickup location x_o and drop-zone location x_g.
X_O_M = 2.0
X_G_M = 5.0
ARENA_X_RANGE_M = (-1.5, 7.5)
ARENA_HALF_WIDTH_M = 3.0
# The room is closed by a ceiling at the barrier's top, so nothing can pass
# over the barrier.
ARENA_WALL_HEIGHT_M = BARRIER_HEIGHT_M
DROP_ZONE_RADIUS_M = 0.3
DROP_ZONE_RGBA = (0.1, 0.7, 0.2, 1.0)
# The drop zone as a marker to be seen: a white ring from this radius out to
# the zone's edge around a black centre disc, the same in every scene.
DROP_MARKER_INNER_RADIUS_M = 0.22
DROP_MARKER_RING_RGBA = (1.0, 1.0, 1.0, 1.0)
DROP_MARKER_CENTRE_RGBA = (0.02, 0.02, 0.02, 1.0)
# Distractors keep off the barrier and its approaches (m before the
# entrance, after the exit), the start and the drop zone (m beyond what
# the brief's error leaves uncertain).
DISTRACTOR_BARRIER_MARGIN_M = (0.7, 0.5)
DISTRACTOR_DROP_MARGIN_M = 0.2
DISTRACTOR_WALL_MARGIN_M = 0.1
# An obstacle at least this tall is a pillar: it stands higher than anything
# flies (the flight height, 1.5 m, and the paper's overshoot, with room), so
# the vehicle goes around it, never over (`morph_tasks.route_checks`).
PILLAR_MIN_HEIGHT_M = 2.0


@dataclasses.dataclass(frozen=True)
class PayloadLayout:
  """One payload's parameters and pickup spot; numbers or variations.

  The first payload's are `WorldLayout`'s own payload and pickup fields;
  those of any more are `WorldLayout.more_payloads`.
  """
  shape: object = 'box'
  size_m: object = 0.2
  length_m: object = 0.3
  mass_kg: object = None  # None: the default mass of the shape drawn.
  friction: object = 0.9
  yaw_rad: object = 0.0
  pickup_x_m: object = X_O_M
  pickup_y_m: object = 0.0

  def draw(self, base_seed, prefix):
    """Every field evaluated once, each from a stream of its own (as
    `WorldLayout.draw`), named `prefix` and the field's name."""
    values = {}
    for field in dataclasses.fields(self):
      field_state = None if base_seed is None else np.random.RandomState(
          [base_seed, zlib.crc32(f'{prefix}{field.name}'.encode())])
      value = variation.evaluate(getattr(self, field.name),
                                 random_state=field_state)
      values[field.name] = (str(value) if field.name == 'shape'
                            else None if value is None else float(value))
    if values['mass_kg'] is None:
      values['mass_kg'] = DEFAULT_MASS_KG[values['shape']]
    return PayloadLayout(**values)

  @property
  def is_fixed(self):
    return not any(callable(getattr(self, field.name))
                   for field in dataclasses.fields(self))


@dataclasses.dataclass(frozen=True)
class WorldLayout:
  """One world's parameters; fields may be numbers or variations.

  `more_payloads`: `PayloadLayout`s of payloads beyond the first, each on a
  pickup pad of its own, delivered after it in this order.
  `drop_zone_radius_m` is a number: the zone is built to it.
  """
  payload_shape: object = 'box'
  corridor_width_m: object = 0.60
  corridor_length_m: object = 0.80
  corridor_x_m: object = 3.2  # The entrance.
  corridor_centre_y_m: object = 0.0
  pickup_x_m: object = X_O_M
  pickup_y_m: object = 0.0
  drop_x_m: object = X_G_M
  drop_y_m: object = 0.0
  payload_size_m: object = 0.2
  payload_length_m: object = 0.3
  payload_mass_kg: object = None  # None: the default mass of the shape drawn.
  payload_friction: object = 0.9
  payload_yaw_rad: object = 0.0
  # A window instead of a slit: the heights of its bottom (a sill's top)
  # and its top (a lintel's underside); both None for a slit.
  window_bottom_m: object = None
  window_top_m: object = None
  # More barriers after the first, in order along +x (`BarrierLayout`s):
  # each opening's centre is offset from the one before, to the side of
  # `slalom_side`'s sign (+: +y) first, then alternately (a slalom).
  more_barriers: tuple = ()
  slalom_side: object = 1.0
  # Crates standing on the floor (`ObstacleLayout`s), and the hall's far
  # end wall (a fixed number: the room is built once).
  obstacles: tuple = ()
  hall_end_x_m: float = ARENA_X_RANGE_M[1]
  # Slots for distractors on the floor at least (the conditions may ask
  # for more); each episode shows from none to all of them.
  distractor_slots: int = 0
  more_payloads: tuple = ()
  drop_zone_radius_m: float = DROP_ZONE_RADIUS_M

  def draw(self, random_state):
    """Every field evaluated once, each from a stream of its own.

    One number is taken from `random_state`; each field then draws from a
    stream seeded by that number and the field's name. Fixing one field (an
    override, a swept factor) so leaves every other field of the same seed
    as it was.
    """
    # Without a random state only deterministic variations can be drawn.
    base_seed = None if random_state is None else random_state.randint(2 ** 31)
    values = {}
    for field in dataclasses.fields(self):
      if field.name == 'more_payloads':
        values[field.name] = tuple(
            p.draw(base_seed, f'more_payloads.{i}.')
            for i, p in enumerate(self.more_payloads))
        continue
      field_state = None if base_seed is None else np.random.RandomState(
          [base_seed, zlib.crc32(field.name.encode())])
      value = getattr(self, field.name)
      if field.name in _PIECE_FIELDS:  # Each piece from its own stream.
        values[field.name] = tuple(
            piece.draw(None if field_state is None else np.random.RandomState(
                [base_seed, zlib.crc32(field.name.encode()), i]))
            for i, piece in enumerate(value))
        continue
      values[field.name] = variation.evaluate(value,
                                              random_state=field_state)
      if field.name == 'payload_shape':
        values[field.name] = str(values[field.name])
      elif values[field.name] is not None:
        values[field.name] = float(values[field.name])
    if values['payload_mass_kg'] is None:
      values['payload_mass_kg'] = DEFAULT_MASS_KG[values['payload_shape']]
    return WorldLayout(**values)

  def as_dict(self):
    return dataclasses.asdict(self)

  @property
  def is_fixed(self):
    """True when no field is a variation: every draw gives the same world."""
    # `variation.evaluate` calls whatever is callable, so that is the test.
    return not any(
        callable(getattr(self, field.name))
        for field in dataclasses.fields(self)
        if field.name not in _PIECE_FIELDS) and all(
            piece.is_fixed for name in _PIECE_FIELDS + ('more_payloads',)
            for piece in getattr(self, name))

  @property
  def payloads(self):
    """Every payload's `PayloadLayout`, the first from this layout's own
    payload and pickup fields."""
    first = PayloadLayout(
        shape=self.payload_shape, size_m=self.payload_size_m,
        length_m=self.payload_length_m, mass_kg=self.payload_mass_kg,
        friction=self.payload_friction, yaw_rad=self.payload_yaw_rad,
        pickup_x_m=self.pickup_x_m, pickup_y_m=self.pickup_y_m)
    return (first, *self.more_payloads)


class _PieceLayout:
  """A piece's fields, numbers or variations, drawn from one stream."""

  def draw(self, random_state):
    """The piece with every field evaluated from `random_state`, as floats."""
    return type(self)(**{
        field.name: float(variation.evaluate(getattr(self, field.name),
                                             random_state=random_state))
        for field in dataclasses.fields(self)})

  @property
  def is_fixed(self):
    return not any(callable(getattr(self, field.name))
                   for field in dataclasses.fields(self))


@dataclasses.dataclass(frozen=True)
class BarrierLayout(_PieceLayout):
  """A barrier after the first: numbers or variations (m).

  `offset_y_m` is how far its opening's centre lies from the previous
  opening's, sideways (the side is the layout's `slalom_side`, alternating).
  `bottom_m` and `top_m` bound the opening: a slit by default (floor to
  ceiling), a window with a sill (`bottom_m` above 0), a doorway with a
  lintel only (`top_m` below the barrier's height); see `opening_kind`.
  """
  entrance_x_m: object
  length_m: object
  offset_y_m: object
  width_m: object
  # Last: fixed numbers draw nothing, so a slalom of slits draws as before.
  bottom_m: object = 0.0
  top_m: object = BARRIER_HEIGHT_M

  @property
  def kind(self):
    """'window', 'doorway' or 'slit', whatever the draw (`opening_kind`)."""
    return opening_kind(self.bottom_m, self.top_m)


def opening_kind(bottom_m, top_m):
  """The kind of an opening whose bottom and top are these (numbers or
  distributions): a window if any draw has a sill, else a doorway if any
  has a lintel, else a slit."""
  if value_bounds(bottom_m)[1] > 0.0:
    return 'window'
  return 'doorway' if value_bounds(top_m)[0] < BARRIER_HEIGHT_M else 'slit'


@dataclasses.dataclass(frozen=True)
class ObstacleLayout(_PieceLayout):
  """A crate on the floor: its centre (x, y) and half sizes (m)."""
  x_m: object
  y_m: object
  half_length_m: object
  half_width_m: object
  height_m: object


_PIECE_FIELDS = ('more_barriers', 'obstacles')


def value_bounds(value):
  """(low, high) of a layout field: a uniform distribution's, or a number's."""
  if isinstance(value, distributions.Uniform):
    return float(value.low), float(value.high)
  return float(value), float(value)


def nominal_value(value):
  """A fixed number as it is; a uniform distribution's centre."""
  low, high = value_bounds(value)
  return (low + high) / 2


# Paper, Table I and II: payload at x_o, drop zone at x_g, a 0.60 m passage
# for box and cylinder and 0.69 m for the sphere (set by the task).
PAPER_LAYOUT = WorldLayout()


def random_layout(shape):
  """Distributions for the procedural tasks; `shape` None draws it too."""
  u = distributions.Uniform
  return WorldLayout(
      payload_shape=(distributions.UniformChoice(PAYLOAD_SHAPES)
                     if shape is None else shape),
      corridor_width_m=u(0.62, 0.90),
      corridor_length_m=u(0.4, 0.8),
      corridor_x_m=u(3.0, 3.3),
      corridor_centre_y_m=u(-0.4, 0.4),
      # Up to 0.45 m from the barrier: the vehicle closes its members part
      # way near it (the registry checks the gap it needs, about 0.40 m for
      # the longest payload here).
      pickup_x_m=u(X_O_M - 0.25, X_O_M + 0.55),
      pickup_y_m=u(-0.25, 0.25),
      drop_x_m=u(X_G_M - 0.45, X_G_M + 0.3),
      drop_y_m=u(-0.3, 0.3),
      payload_size_m=u(0.15, 0.24),
      payload_length_m=u(0.24, 0.36),
      payload_mass_kg=u(0.2, 0.5),
      payload_friction=u(0.6, 1.0),
      payload_yaw_rad=u(-0.5, 0.5))


def opening_centres_y_m(drawn):
  """Each barrier's opening centre (y) in a drawn layout, first to last.

  After the first, each lies `offset_y_m` from the one before, to the side
  of `slalom_side` for the second, then alternately.
  """
  centres = [drawn.corridor_centre_y_m]
  side = 1.0 if drawn.slalom_side >= 0 else -1.0
  for more in drawn.more_barriers:
    centres.append(centres[-1] + side * more.offset_y_m)
    side = -side
  return tuple(centres)


class TransportArena(composer.Arena):
  """A closed hall cut by a barrier with one opening through it, or more.

  The opening is a slit (floor to ceiling) or, if the layout gives its
  heights, a window. A slalom's further barriers (`more_barriers`) have a
  slit, a window or a doorway each, offset sideways from the one before;
  crates and pillars (`obstacles`) stand on the floor.

  Assembled from pieces (`arenas.pieces`): a floor, the room's walls and
  ceiling, the drop zone, the barrier and a pickup pad per payload. What a
  task may rely on is what any transport arena promises: `floor_geoms`,
  `barrier_walls`, `openings` (in the order they are to be passed),
  `drop_zone`, `pickup_pads` and `nominal_pickups_xy_m` (one per payload;
  `pickup_pad` and `nominal_pickup_xy_m` are the first's).
  """

  def _build(self, layout=PAPER_LAYOUT, scene_variety=False,
             max_distractors=0, ring_marker=False, name='transport_arena'):
    """The hall; the scene options leave the plain paper world by default.

    Args:
      layout: a `WorldLayout`.
      scene_variety: vary the look per episode (`Scenery`: textures,
        colours, lights).
      max_distractors: slots for up to this many distractor objects.
      ring_marker: mark the drop zone as a white ring around a black disc
        instead of the plain green disc.
      name: the MJCF model's name.
    """
    super()._build(name=name)
    if not isinstance(layout.drop_zone_radius_m, (int, float)) or not (
        0.1 <= layout.drop_zone_radius_m <= 1.5):
      raise ValueError(f'drop_zone_radius_m={layout.drop_zone_radius_m!r} '
                       'must be a number in [0.1, 1.5] m')
    if (layout.window_bottom_m is None) != (layout.window_top_m is None):
      raise ValueError(
          f'window_bottom_m={layout.window_bottom_m!r} and window_top_m='
          f'{layout.window_top_m!r}: give both (a window) or neither (a slit)')
    self._layout = layout
    root = self._mjcf_root
    root.visual.headlight.ambient = (0.4, 0.4, 0.4)
    root.visual.headlight.diffuse = (0.5, 0.5, 0.5)
    root.visual.map.znear = 0.01
    # Coarser round shapes: 16 facets are smooth at the cameras' sizes and
    # cut software rendering time by a fifth.
    root.visual.quality.numslices = 16
    # Only the video's cameras draw shadows (the perception cameras turn
    # them off), and a rendering context allocates the map whatever draws:
    # at MuJoCo's default 4096 that costs about 30 ms a context, one per
    # compiled model, so every procedural episode.
    root.visual.quality.shadowsize = 2048
    self._light = root.worldbody.add('light', name='sun', directional=True,
                       pos=(2.5, 0, 6), dir=(0.2, 0.1, -1),
                       diffuse=(0.5, 0.5, 0.5), castshadow=True)
    if callable(layout.hall_end_x_m) or not (
        layout.hall_end_x_m >= ARENA_X_RANGE_M[1]):
      raise ValueError(f'hall_end_x_m={layout.hall_end_x_m!r} must be a '
                       f'number of at least {ARENA_X_RANGE_M[1]} m')
    x_lo, x_hi = self._x_range_m = (ARENA_X_RANGE_M[0],
                                    float(layout.hall_end_x_m))
    self._floor = pieces.Floor(half_length_m=(x_hi - x_lo) / 2,
                               half_width_m=ARENA_HALF_WIDTH_M,
                               centre_x_m=(x_hi + x_lo) / 2)
    self._room = pieces.Room(self._x_range_m, ARENA_HALF_WIDTH_M,
                             ARENA_WALL_HEIGHT_M)
    if ring_marker:
      self._drop_zone = pieces.DropZone(
          layout.drop_zone_radius_m, DROP_MARKER_RING_RGBA,
          centre_radius_m=DROP_MARKER_INNER_RADIUS_M,
          centre_rgba=DROP_MARKER_CENTRE_RGBA)
    else:
      self._drop_zone = pieces.DropZone(layout.drop_zone_radius_m,
                                        DROP_ZONE_RGBA)
    for piece in (self._floor, self._room, self._drop_zone):
      self.attach(piece)
    self._scenery = self._scene = None
    if scene_variety or max_distractors:
      self._scenery = Scenery(root, max_distractors, vary_look=scene_variety)
    # Overview for figures: from above the start, looking down the hall.
    root.worldbody.add('camera', name='overview', pos=(-1.3, -2.7, 3.0),
                       xyaxes=(0.555, -0.832, 0, 0.372, 0.248, 0.895),
                       fovy=60)
    kind = 'slit' if layout.window_top_m is None else 'window'
    self._barrier = pieces.Barrier(kinds=(kind,),
                                   half_width_m=ARENA_HALF_WIDTH_M,
                                   height_m=BARRIER_HEIGHT_M)
    self._pickup_pad = pieces.PickupPad()
    for piece in (self._barrier, self._pickup_pad):
      self.attach(piece)
    # A slalom's further barriers and the crates, only where the layout
    # has them: a one-barrier world's model is as it was.
    self._more_barriers = tuple(
        pieces.Barrier(kinds=(more.kind,), half_width_m=ARENA_HALF_WIDTH_M,
                       height_m=BARRIER_HEIGHT_M, name=f'corridor_{i + 2}')
        for i, more in enumerate(layout.more_barriers))
    self._obstacles = tuple(pieces.Obstacle(name=f'obstacle_{i}')
                            for i in range(len(layout.obstacles)))
    for piece in self._more_barriers + self._obstacles:
      self.attach(piece)
    self._pickup_pads = (self._pickup_pad, *(
        pieces.PickupPad(name=f'pickup_pad_{k}')
        for k in range(1, 1 + len(layout.more_payloads))))
    for pad in self._pickup_pads[1:]:
      self.attach(pad)
    self._current = None
    self.apply(layout.draw(np.random.RandomState(0)))

  def regenerate(self, random_state):
    """Draws a new world from the layout and rewrites the geometry."""
    self.apply(self._layout.draw(random_state))

  def apply(self, drawn):
    """Rewrites the geometry for a layout of plain numbers."""
    self._barrier.set_geometry(
        drawn.corridor_x_m, drawn.corridor_length_m,
        ((drawn.corridor_centre_y_m, drawn.corridor_width_m,
          drawn.window_bottom_m or 0.0,
          drawn.window_top_m or BARRIER_HEIGHT_M),))
    for barrier, more, centre_y in zip(self._more_barriers,
                                       drawn.more_barriers,
                                       opening_centres_y_m(drawn)[1:]):
      barrier.set_geometry(more.entrance_x_m, more.length_m,
                           ((centre_y, more.width_m, more.bottom_m,
                             more.top_m),))
    for obstacle, crate in zip(self._obstacles, drawn.obstacles):
      obstacle.set_geometry((crate.x_m, crate.y_m),
                            (crate.half_length_m, crate.half_width_m,
                             crate.height_m / 2))
    self._drop_zone.set_position((drawn.drop_x_m, drawn.drop_y_m))
    for pad, payload in zip(self._pickup_pads, drawn.payloads):
      pad.set_position((payload.pickup_x_m, payload.pickup_y_m))
    self._current = drawn

  @property
  def current(self):
    """The world drawn for this episode, as plain numbers."""
    return self._current

  @property
  def layout(self):
    return self._layout

  @property
  def barrier(self):
    """The first `pieces.Barrier` across the hall."""
    return self._barrier

  @property
  def barriers(self):
    """Every `pieces.Barrier`, in the order they are passed (along +x)."""
    return (self._barrier,) + self._more_barriers

  @property
  def obstacles(self):
    """The crates on the floor (`pieces.Obstacle`)."""
    return self._obstacles

  @property
  def pillar_depth_bound_m(self):
    """What the pilot is told of pillars: None if none may stand on the way,
    else how deep along x (m) any may be, the most its draw allows."""
    depths = [2 * value_bounds(o.half_length_m)[1]
              for o in self._layout.obstacles
              if value_bounds(o.height_m)[0] >= PILLAR_MIN_HEIGHT_M]
    return max(depths) if depths else None

  @property
  def openings(self):
    """The barriers' `pieces.Opening`s, in the order they are passed."""
    return tuple(o for barrier in self.barriers for o in barrier.openings)

  @property
  def barrier_walls(self):
    """The barriers' solid geoms: touching one is a wall contact."""
    return tuple(wall for barrier in self.barriers for wall in barrier.walls)

  @property
  def obstacle_geoms(self):
    """The crates' geoms."""
    return tuple(obstacle.geom for obstacle in self._obstacles)

  @property
  def nominal_barrier_entrances_x_m(self):
    """Where each barrier is said to stand: its entrance's nominal x."""
    return (nominal_value(self._layout.corridor_x_m),) + tuple(
        nominal_value(more.entrance_x_m)
        for more in self._layout.more_barriers)

  @property
  def x_range_m(self):
    """The hall's extent along x, inside its end walls."""
    return self._x_range_m

  @property
  def floor_geoms(self):
    """The geoms that are ground."""
    return self._floor.geoms

  @property
  def room(self):
    """The hall's walls and ceiling (`pieces.Room`)."""
    return self._room

  @property
  def ceiling(self):
    """The roof over the hall, at the barrier's top; drawn by no camera."""
    return self._room.ceiling

  @property
  def drop_zone(self):
    """The `pieces.DropZone`: where the payload is to be left."""
    return self._drop_zone

  @property
  def pickup_pad(self):
    """The first `pieces.PickupPad`: where the first payload lies."""
    return self._pickup_pad

  @property
  def pickup_pads(self):
    """A `pieces.PickupPad` per payload: where each lies at the start."""
    return self._pickup_pads

  @property
  def nominal_pickup_xy_m(self):
    """Where the first payload is said to be: the centre of its range."""
    return self.nominal_pickups_xy_m[0]

  @property
  def nominal_pickups_xy_m(self):
    """Where each payload is said to be: the centres of their ranges."""
    return tuple((nominal_value(p.pickup_x_m), nominal_value(p.pickup_y_m))
                 for p in self._layout.payloads)

  @property
  def scenery(self):
    """The `Scenery` that varies the look per episode, or None (fixed)."""
    return self._scenery

  def keep_clear(self, start_xy_m, start_radius_m, pickup_radius_m,
                 drop_uncertainty_m):
    """Where distractors may not lie in the current world (`KeepClear`).

    Clear of the start and the pickup (discs of the radii given), the drop
    zone with the brief's uncertainty, the barrier and its approaches, and
    the walls.
    """
    world = self._current
    before, after = DISTRACTOR_BARRIER_MARGIN_M
    x_lo, x_hi = self._x_range_m
    margin = DISTRACTOR_WALL_MARGIN_M
    crates = tuple(((c.x_m, c.y_m), float(np.hypot(c.half_length_m,
                                                   c.half_width_m)))
                   for c in world.obstacles)
    pickups = tuple(((p.pickup_x_m, p.pickup_y_m), pickup_radius_m)
                    for p in world.payloads)
    return KeepClear(
        discs=pickups[:1] + (
            (tuple(start_xy_m), start_radius_m),
            ((world.drop_x_m, world.drop_y_m),
             world.drop_zone_radius_m + drop_uncertainty_m
             + DISTRACTOR_DROP_MARGIN_M)) + crates + pickups[1:],
        band_x_m=(self._barrier.entrance_x_m - before,
                  self.barriers[-1].exit_x_m + after),
        area_x_m=(x_lo + margin, x_hi - margin),
        area_y_m=(-ARENA_HALF_WIDTH_M + margin, ARENA_HALF_WIDTH_M - margin))

  def initialize_scene(self, physics, random_state, payload_geoms,
                       **keep_clear):
    """Draws this episode's look and clutter onto the compiled model.

    Does nothing for a fixed scene (no `scenery`). `keep_clear` are the
    arguments of `keep_clear`.
    """
    if self._scenery is None:
      return
    self._scene = self._scenery.draw(random_state,
                                     self.keep_clear(**keep_clear))
    self._scenery.apply(physics, self._scene, floor=self._floor.geoms[0],
                        side_walls=self._room.walls,
                        barrier_walls=self._barrier.walls,
                        payload_geoms=payload_geoms, light=self._light)

  @property
  def scene(self):
    """This episode's `SceneDraw`; None for a fixed scene."""
    return self._scene
