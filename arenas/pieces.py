"""Arena pieces: composer entities an arena is assembled from.

Each piece builds its own MJCF and exposes its geoms as properties; an arena
attaches the pieces it needs (`TransportArena` is the floor, the room, the
drop zone and a barrier). A procedural piece keeps its element count fixed
at build time and rewrites sizes and positions in `set_geometry`, called
from the arena's `regenerate`, so a new draw needs no new elements.
"""

import dataclasses
import math

from dm_control import composer
from dm_control import mjcf

# Blue, which the front camera separates from the grey floor by hue.
BARRIER_RGBA = (0.15, 0.3, 0.85, 1.0)
BARRIER_HEIGHT_M = 3.5
FLOOR_RGBA = (0.55, 0.55, 0.55, 1.0)
ROOM_WALL_RGBA = (0.75, 0.75, 0.72, 1.0)
ROOM_WALL_THICKNESS_M = 0.1
CEILING_THICKNESS_M = 0.1
# MuJoCo draws geom and site groups 0-2 by default: group 3 collides (a
# geom) but no camera draws it.
HIDDEN_GROUP = 3
OBSTACLE_RGBA = (0.8, 0.45, 0.15, 1.0)
# The kinds of opening a barrier may have, by what bounds them:
# slit: the walls beside it, floor to the barrier's top; doorway: a lintel
# above, open to the floor; window: a lintel above and a sill below; gap:
# two obstacles of `gap_obstacle_width_m` beside it, open around them.
OPENING_KINDS = ('slit', 'window', 'doorway', 'gap')


class Floor(composer.Entity):
  """A flat plane: the ground everything stands on."""

  def _build(self, half_length_m, half_width_m, centre_x_m=0.0,
             rgba=FLOOR_RGBA, name='floor'):
    self._mjcf_root = mjcf.RootElement(model=name)
    self._geom = self._mjcf_root.worldbody.add(
        'geom', name='floor', type='plane',
        # A 1 m render grid: the floor is one flat colour, and a finer grid
        # only multiplies the triangles every camera frame must draw.
        size=(half_length_m, half_width_m, 1.0), pos=(centre_x_m, 0, 0),
        rgba=rgba)

  @property
  def mjcf_model(self):
    return self._mjcf_root

  @property
  def geoms(self):
    """The geoms that are ground: a body on one of them stands."""
    return (self._geom,)


class Room(composer.Entity):
  """Four walls and a ceiling closing the box x_range_m by +-half_width_m."""

  def _build(self, x_range_m, half_width_m, height_m, rgba=ROOM_WALL_RGBA,
             name='room'):
    self._mjcf_root = mjcf.RootElement(model=name)
    x_lo, x_hi = x_range_m
    half_length = (x_hi - x_lo) / 2
    centre_x = (x_hi + x_lo) / 2
    half_height = height_m / 2
    half_thick = ROOM_WALL_THICKNESS_M / 2
    worldbody = self._mjcf_root.worldbody
    self._walls = tuple(
        worldbody.add('geom', name=name_, type='box', pos=pos, size=size,
                      rgba=rgba)
        for name_, pos, size in (
            ('wall_north', (centre_x, half_width_m + half_thick, half_height),
             (half_length, half_thick, half_height)),
            ('wall_south', (centre_x, -half_width_m - half_thick, half_height),
             (half_length, half_thick, half_height)),
            ('wall_west', (x_lo - half_thick, 0, half_height),
             (half_thick, half_width_m, half_height)),
            ('wall_east', (x_hi + half_thick, 0, half_height),
             (half_thick, half_width_m, half_height))))
    # The overview and the sun see the hall through it: a hidden group.
    self._ceiling = worldbody.add(
        'geom', name='ceiling', type='box',
        pos=(centre_x, 0, height_m + CEILING_THICKNESS_M / 2),
        size=(half_length, half_width_m, CEILING_THICKNESS_M / 2),
        rgba=rgba, group=HIDDEN_GROUP)
    self._x_range_m, self._half_width_m = tuple(x_range_m), half_width_m
    self._height_m = height_m

  @property
  def mjcf_model(self):
    return self._mjcf_root

  @property
  def walls(self):
    """North, south, west and east walls."""
    return self._walls

  @property
  def ceiling(self):
    """The roof at `height_m`; collides, drawn by no camera."""
    return self._ceiling

  @property
  def x_range_m(self):
    return self._x_range_m

  @property
  def half_width_m(self):
    return self._half_width_m

  @property
  def height_m(self):
    return self._height_m


@dataclasses.dataclass(frozen=True)
class Opening:
  """One opening through a barrier, as its walls stand (world frame, m)."""
  kind: str
  entrance_x_m: float
  exit_x_m: float
  centre_y_m: float
  width_m: float
  bottom_m: float  # 0 unless a sill bounds it below.
  top_m: float  # The barrier's height unless a lintel bounds it above.

  @property
  def length_m(self):
    return self.exit_x_m - self.entrance_x_m

  @property
  def y_range_m(self):
    half = self.width_m / 2
    return (self.centre_y_m - half, self.centre_y_m + half)

  def contains(self, point):
    """Whether `point` (x, y, z) lies in the opening's box."""
    y_lo, y_hi = self.y_range_m
    return (self.entrance_x_m <= point[0] <= self.exit_x_m
            and y_lo <= point[1] <= y_hi
            and self.bottom_m <= point[2] <= self.top_m)


class Barrier(composer.Entity):
  """A slab across a room along y, from `entrance_x_m` for `length_m`.

  Its openings, of the kinds given at build time (`OPENING_KINDS`), are
  ordered by y; the solid parts reach from the floor to `height_m` and out
  to the room's side walls (at +-`half_width_m`), except beside a `gap`,
  where two obstacles stand and the rest is open. A barrier with one slit
  is two walls, left and right of it.
  """

  def _build(self, kinds=('slit',), half_width_m=3.0,
             height_m=BARRIER_HEIGHT_M, gap_obstacle_width_m=0.5,
             rgba=BARRIER_RGBA, name='corridor'):
    kinds = tuple(kinds)
    if not kinds or any(kind not in OPENING_KINDS for kind in kinds):
      raise ValueError(f'barrier kinds={kinds!r}: each must be one of '
                       f'{OPENING_KINDS}, at least one')
    if 'gap' in kinds and len(kinds) > 1:
      raise ValueError(f'barrier kinds={kinds!r}: a gap stands alone (its '
                       'obstacles leave the rest open)')
    self._mjcf_root = mjcf.RootElement(model=name)
    worldbody = self._mjcf_root.worldbody
    # A wall each side of every opening: n + 1 of them, from +y to -y. The
    # names of a one-opening barrier's walls are the corridor's.
    if len(kinds) == 1:
      wall_names = ('wall_left', 'wall_right')
    else:
      wall_names = tuple(f'wall_{i}' for i in range(len(kinds) + 1))
    self._walls = [worldbody.add('geom', name=wall_name, type='box',
                                 rgba=rgba) for wall_name in wall_names]
    # Lintels and sills after the walls, so a slit's model is two walls.
    self._lintels, self._sills = {}, {}
    for i, kind in enumerate(kinds):
      if kind in ('window', 'doorway'):
        self._lintels[i] = worldbody.add('geom', name=f'lintel_{i}',
                                         type='box', rgba=rgba)
      if kind == 'window':
        self._sills[i] = worldbody.add('geom', name=f'sill_{i}', type='box',
                                       rgba=rgba)
    self._kinds, self._half_width_m = kinds, half_width_m
    self._height_m, self._gap_obstacle_width_m = height_m, gap_obstacle_width_m
    self._openings = ()

  def set_geometry(self, entrance_x_m, length_m, openings):
    """Rewrites the walls; call from the arena's `regenerate`.

    Args:
      entrance_x_m: x of the barrier's near face.
      length_m: its depth along x.
      openings: one (centre_y_m, width_m, bottom_m, top_m) per kind, in the
        order of the kinds; bottom and top are ignored where the kind has no
        sill or lintel (0 and the barrier's height).

    Raises:
      ValueError: openings that do not fit, overlap or leave no wall.
    """
    if len(openings) != len(self._kinds):
      raise ValueError(f'{len(openings)} openings given for kinds '
                       f'{self._kinds}')
    half_x, centre_x = length_m / 2, entrance_x_m + length_m / 2
    exit_x = entrance_x_m + length_m
    placed = []
    for kind, (centre_y, width, bottom, top) in zip(self._kinds, openings):
      bottom = bottom if kind == 'window' else 0.0
      top = top if kind in ('window', 'doorway') else self._height_m
      if not 0.0 <= bottom < top <= self._height_m:
        raise ValueError(f'{kind} from {bottom} m to {top} m: need 0 <= '
                         f'bottom < top <= {self._height_m} m')
      placed.append(Opening(kind, entrance_x_m, exit_x, centre_y, width,
                            bottom, top))
    edges = [-self._half_width_m]
    for opening in placed:
      edges.extend(opening.y_range_m)
    edges.append(self._half_width_m)
    if any(hi <= lo for lo, hi in zip(edges, edges[1:])):
      raise ValueError(f'openings {openings} overlap, touch or leave the '
                       f'barrier of half width {self._half_width_m} m')
    if self._kinds == ('gap',):
      # The obstacles beside a gap, instead of walls out to the room's.
      obstacle = self._gap_obstacle_width_m
      edges = [edges[1] - obstacle, edges[1], edges[2],
               min(edges[2] + obstacle, edges[3])]
      edges[0] = max(edges[0], -self._half_width_m)
    half_z = self._height_m / 2
    # The walls run from +y to -y (left to right, looking down +x).
    for i, wall in enumerate(reversed(self._walls)):
      lo, hi = edges[2 * i], edges[2 * i + 1]
      wall.size = (half_x, (hi - lo) / 2, half_z)
      wall.pos = (centre_x, (hi + lo) / 2, half_z)
    for i, opening in enumerate(placed):
      half_y = opening.width_m / 2
      if i in self._lintels:
        half_lintel = (self._height_m - opening.top_m) / 2
        self._lintels[i].size = (half_x, half_y, half_lintel)
        self._lintels[i].pos = (centre_x, opening.centre_y_m,
                                opening.top_m + half_lintel)
      if i in self._sills:
        self._sills[i].size = (half_x, half_y, opening.bottom_m / 2)
        self._sills[i].pos = (centre_x, opening.centre_y_m,
                              opening.bottom_m / 2)
    self._openings = tuple(placed)
    self._entrance_x_m, self._length_m = entrance_x_m, length_m

  @property
  def mjcf_model(self):
    return self._mjcf_root

  @property
  def kinds(self):
    return self._kinds

  @property
  def openings(self):
    """The `Opening`s as the walls now stand, in order of y."""
    return self._openings

  @property
  def walls(self):
    """Every solid geom: walls (+y to -y), then lintels, then sills."""
    return (tuple(self._walls) + tuple(self._lintels.values())
            + tuple(self._sills.values()))

  @property
  def height_m(self):
    return self._height_m

  @property
  def entrance_x_m(self):
    return self._entrance_x_m

  @property
  def exit_x_m(self):
    return self._entrance_x_m + self._length_m

  @property
  def length_m(self):
    return self._length_m


class PickupPad(composer.Entity):
  """Where a payload is set down: an unmarked spot, as in the paper's hall.

  A site in a hidden group, so the pad adds nothing a camera or the
  physics sees; it tells the task where to place the payload.
  """

  def _build(self, name='pickup_pad'):
    self._mjcf_root = mjcf.RootElement(model=name)
    self._site = self._mjcf_root.worldbody.add(
        'site', name='spot', type='sphere', size=(0.02,),
        group=HIDDEN_GROUP)
    self._xy_m = (0.0, 0.0)

  def set_position(self, xy_m):
    """Moves the spot; call from the arena's `regenerate`."""
    self._xy_m = (float(xy_m[0]), float(xy_m[1]))
    self._site.pos = (*self._xy_m, 0.0)

  @property
  def mjcf_model(self):
    return self._mjcf_root

  @property
  def xy_m(self):
    """The spot's (x, y) this episode."""
    return self._xy_m


class DropZone(composer.Entity):
  """A flat disc on the floor that detects the geoms registered with it.

  In the spirit of dm_control's `PositionDetector`: it tells, for each
  registered geom, whether the geom's centre lay within `radius_m` of the
  zone's centre horizontally after the last physics step (never before the
  episode's first). The disc has no collisions: a marking, not an
  obstacle. With `centre_radius_m` it is a ring of `rgba` around a centre
  disc of `centre_rgba`, just above it.
  """

  def _build(self, radius_m, rgba, centre_radius_m=None,
             centre_rgba=None, name='drop_zone'):
    self._mjcf_root = mjcf.RootElement(model=name)
    worldbody = self._mjcf_root.worldbody
    self._geom = worldbody.add('geom', name='drop_zone', type='cylinder',
                               size=(radius_m, 0.001), rgba=rgba,
                               contype=0, conaffinity=0)
    self._centre = None
    if centre_radius_m is not None:
      self._centre = worldbody.add(
          'geom', name='drop_zone_centre', type='cylinder',
          size=(centre_radius_m, 0.001), rgba=centre_rgba, contype=0,
          conaffinity=0)
    self._radius_m = radius_m
    self._xy_m = (0.0, 0.0)
    self._detected_geoms = []
    self._detected_ids = []
    self._data = None
    self._episode_start_s = None

  def set_position(self, xy_m):
    """Moves the zone; call from the arena's `regenerate`."""
    self._xy_m = (float(xy_m[0]), float(xy_m[1]))
    self._geom.pos = (*self._xy_m, 0.001)
    if self._centre is not None:  # Just above the ring.
      self._centre.pos = (*self._xy_m, 0.0015)

  def register_geoms(self, *geoms):
    """Geoms whose presence the zone reports (`inside`)."""
    self._detected_geoms.extend(geoms)

  def after_compile(self, physics, random_state):
    self._detected_ids = [int(physics.bind(geom).element_id)
                          for geom in self._detected_geoms]

  def initialize_episode(self, physics, random_state):
    # Read when asked, from the state the last physics step left: the same
    # answer as working it out after every physics step (nothing moves the
    # geoms between steps), without a hook on every one of them.
    self._data = physics.data.ptr
    self._episode_start_s = float(self._data.time)

  def inside(self, geom):
    """Whether `geom`'s centre was in the zone after the last physics step
    (False before the episode's first)."""
    geom_id = self._detected_ids[self._detected_geoms.index(geom)]
    data = self._data
    if data is None or data.time == self._episode_start_s:
      return False
    x, y = self._xy_m
    xpos = data.geom_xpos
    return math.hypot(xpos[geom_id, 0] - x,
                      xpos[geom_id, 1] - y) <= self._radius_m

  @property
  def mjcf_model(self):
    return self._mjcf_root

  @property
  def geom(self):
    """The zone's disc (the ring, with a centre disc)."""
    return self._geom

  @property
  def centre_geom(self):
    """The ring's centre disc, or None for a plain disc."""
    return self._centre

  @property
  def xy_m(self):
    """The zone's centre (x, y) this episode."""
    return self._xy_m

  @property
  def radius_m(self):
    return self._radius_m


class Obstacle(composer.Entity):
  """A box standing on the floor, in the way: a crate, a pillar."""

  def _build(self, rgba=OBSTACLE_RGBA, name='obstacle'):
    self._mjcf_root = mjcf.RootElement(model=name)
    self._geom = self._mjcf_root.worldbody.add('geom', name='box',
                                               type='box', rgba=rgba,
                                               size=(0.1, 0.1, 0.1))

  def set_geometry(self, centre_xy_m, half_size_m):
    """Stands the box on the floor at `centre_xy_m`; half sizes (x, y, z)."""
    if min(half_size_m) <= 0:
      raise ValueError(f'obstacle half_size_m={half_size_m!r} must be > 0')
    self._geom.size = tuple(half_size_m)
    self._geom.pos = (centre_xy_m[0], centre_xy_m[1], half_size_m[2])

  @property
  def mjcf_model(self):
    return self._mjcf_root

  @property
  def geom(self):
    return self._geom
