"""An arena as the figures draw it: its pieces as plain numbers.

`sketch_of(env)` reads the episode's compiled world once (after the episode,
whose reset drew it) through what any transport arena promises: its
`openings`, `barrier_walls`, `drop_zone`, `pickup_pad` (or `pickup_pads`) and
`room`, and its `scenery`'s distractors. Every other geom of the arena that
collides, is drawn and stands above the floor (a crate, a pillar, a gap's
posts) is an obstacle, however the arena names it. The
figures then draw from the sketch alone, and it is written beside the
metrics so a figure can be drawn again from the files.
"""

import dataclasses

import numpy as np

# Geom groups MuJoCo draws by default; the rest (a hidden ceiling, pads'
# sites) is no obstacle to draw.
_DRAWN_GROUPS = (0, 1, 2)


@dataclasses.dataclass(frozen=True)
class Block:
  """A solid part, as its outline from above and its height range (m)."""
  outline_xy_m: tuple  # ((x, y), ...) around its footprint.
  z_range_m: tuple

  @property
  def x_range_m(self):
    xs = [x for x, _ in self.outline_xy_m]
    return (min(xs), max(xs))


@dataclasses.dataclass(frozen=True)
class ArenaSketch:
  """What the X-Z and X-Y figures draw of one episode's arena (m)."""
  x_range_m: tuple
  half_width_m: float
  height_m: float
  # One dict per opening (the fields of `arenas.pieces.Opening`), in the
  # order they are passed.
  openings: tuple
  barrier_blocks: tuple  # `Block`s of the barriers' walls, lintels, sills.
  obstacles: tuple  # `Block`s of everything else in the way.
  distractors: tuple  # `Block`s of the clutter on the floor.
  pickups_xy_m: tuple  # ((x, y), ...), one per pickup spot.
  drop_xy_m: tuple
  drop_radius_m: float

  def as_dict(self):
    return dataclasses.asdict(self)

  @classmethod
  def from_dict(cls, values):
    """The inverse of `as_dict` (as read back from metrics.json)."""
    values = dict(values)
    for key in ('barrier_blocks', 'obstacles', 'distractors'):
      values[key] = tuple(
          Block(tuple(map(tuple, b['outline_xy_m'])), tuple(b['z_range_m']))
          for b in values[key])
    values['openings'] = tuple(dict(o) for o in values['openings'])
    for key in ('x_range_m', 'drop_xy_m'):
      values[key] = tuple(values[key])
    values['pickups_xy_m'] = tuple(map(tuple, values['pickups_xy_m']))
    return cls(**values)


def _block(physics, geom_id):
  """The compiled geom's footprint (a box's corners, else a circle's)."""
  model, data = physics.model, physics.data
  centre = data.geom_xpos[geom_id]
  rotation = data.geom_xmat[geom_id].reshape(3, 3)
  size = model.geom_size[geom_id]
  if model.geom_type[geom_id] == 6:  # mjGEOM_BOX.
    signs = np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)], float)
    corners = [centre + rotation @ (size * np.array([sx, sy, 0.0]))
               for sx, sy in signs]
    half_z = float(np.abs(rotation[2]) @ size)
  else:  # A round body: its radius about its centre.
    angles = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    corners = [centre + size[0] * np.array([np.cos(a), np.sin(a), 0.0])
               for a in angles]
    half_z = float(model.geom_rbound[geom_id])
  outline = tuple((float(c[0]), float(c[1])) for c in corners)
  return Block(outline, (float(centre[2] - half_z),
                         float(centre[2] + half_z)))


def sketch_of(env):
  """The `ArenaSketch` of `env`'s current episode."""
  physics, task = env.physics, env.task
  arena = task.arena
  model = physics.model

  def ids(geoms):
    return {int(physics.bind(g).element_id) for g in geoms}

  barrier_ids = sorted(ids(arena.barrier_walls))
  room = arena.room
  payloads = getattr(task, 'payloads', None) or (task.payload,)
  skipped = (ids(arena.floor_geoms) | ids(room.walls) | {
      int(physics.bind(room.ceiling).element_id)} | set(barrier_ids)
             | ids(task.vehicle.mjcf_model.find_all('geom')))
  for payload in payloads:
    skipped |= ids(payload.mjcf_model.find_all('geom'))
  scenery = getattr(arena, 'scenery', None)
  distractor_ids = ids(scenery.distractors) if scenery is not None else set()
  blocks = {}
  for geom_id in sorted(ids(arena.mjcf_model.find_all('geom')) - skipped):
    collides = model.geom_contype[geom_id] or model.geom_conaffinity[geom_id]
    drawn = (model.geom_group[geom_id] in _DRAWN_GROUPS
             and model.geom_rgba[geom_id, 3] > 0)
    if collides and drawn:
      block = _block(physics, geom_id)
      if block.z_range_m[1] > 0:  # Unused slots wait under the floor.
        blocks[geom_id] = block
  obstacles = tuple(b for i, b in blocks.items() if i not in distractor_ids)
  distractors = tuple(b for i, b in blocks.items() if i in distractor_ids)
  pads = getattr(arena, 'pickup_pads', None) or (arena.pickup_pad,)
  return ArenaSketch(
      x_range_m=tuple(room.x_range_m), half_width_m=float(room.half_width_m),
      height_m=float(room.height_m),
      openings=tuple(dataclasses.asdict(o) for o in arena.openings),
      barrier_blocks=tuple(_block(physics, i) for i in barrier_ids),
      obstacles=obstacles, distractors=distractors,
      pickups_xy_m=tuple(tuple(pad.xy_m) for pad in pads),
      drop_xy_m=tuple(arena.drop_zone.xy_m),
      drop_radius_m=float(arena.drop_zone.radius_m))
