"""Visual variety: the scene's colours, textures, lights and clutter.

What can vary is built into the MJCF once: a few grey textures and the
materials that carry them, and a slot for each distractor object. Each
episode then draws a `SceneDraw` (plain numbers) and writes it onto the
compiled model: geom colours (which tint a material's texture), geom
materials, distractor positions, the light's direction and intensity and
the headlight's ambient. Nothing is recompiled, as composer's physics
variations do it.

The payload's colour is any hue that stands apart from the floor's; the
drop zone's marker is the same in every scene (it is designed to be seen).
"""

import colorsys
import dataclasses

import mujoco
import numpy as np

# Textures are grey, so a geom's colour tints them; 'flat' is no texture.
FLOOR_FINISHES = ('flat', 'checker', 'speckle', 'grid')
WALL_FINISHES = ('flat', 'speckle', 'grid')
PAYLOAD_FINISHES = ('matte', 'glossy')
# Distractor slots: (MJCF geom type, size, height of the centre above the
# floor when it lies there), cycled over the slots.
DISTRACTOR_KINDS = (
    ('box', (0.09, 0.06, 0.04), 0.04),
    ('cylinder', (0.07, 0.05), 0.05),
    ('sphere', (0.07,), 0.07),
    ('capsule', (0.04, 0.08), 0.04),
)
# Hidden slots wait this far below the floor, where no camera sees them.
_HIDDEN_Z_M = -2.0
_PLACEMENT_TRIES = 200
_QUARTER_TURN_ABOUT_Y = np.array([np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0])


@dataclasses.dataclass(frozen=True)
class KeepClear:
  """Where no distractor may lie: discs and a band across the hall.

  `discs` are ((x, y), radius_m); `band_x_m` is (low, high), a strip across
  the whole hall (the barrier and its approaches).
  """
  discs: tuple
  band_x_m: tuple
  area_x_m: tuple  # Where distractors may lie at all.
  area_y_m: tuple


@dataclasses.dataclass(frozen=True)
class SceneLook:
  """One episode's colours, finishes and lights, as plain numbers."""
  floor_rgba: tuple
  floor_finish: str
  side_wall_rgba: tuple
  side_wall_finish: str
  barrier_rgba: tuple
  barrier_finish: str
  payload_rgba: tuple
  payload_finish: str
  light_dir: tuple
  light_diffuse: float
  ambient: float
  headlight_diffuse: float


@dataclasses.dataclass(frozen=True)
class SceneDraw:
  """One episode's scene: its look (None: the fixed one) and clutter."""
  look: object
  distractor_xy_m: tuple  # One (x, y) per shown slot, in slot order.
  distractor_yaw_rad: tuple
  distractor_rgba: tuple


def _hsv(hue, saturation, value):
  return (*colorsys.hsv_to_rgb(hue % 1.0, saturation, value), 1.0)


class Scenery:
  """The variable look of the arena: assets, distractor slots, draws."""

  def __init__(self, mjcf_root, max_distractors, vary_look=True):
    """Builds the assets (if `vary_look`) and the distractor slots."""
    self._vary_look = vary_look
    self._materials = {}
    self._distractors = []
    for i in range(max_distractors):
      kind, size, _ = DISTRACTOR_KINDS[i % len(DISTRACTOR_KINDS)]
      # Static geoms of the world body: they never touch the floor (one
      # body) but stop what runs into them, as clutter does.
      self._distractors.append(mjcf_root.worldbody.add(
          'geom', name=f'distractor_{i}', type=kind, size=size,
          pos=(0.0, 0.0, _HIDDEN_Z_M), rgba=(0.5, 0.5, 0.5, 1)))
    if vary_look:
      self._build_materials(mjcf_root.asset)

  def _build_materials(self, asset):
    textures = dict(
        checker=asset.add('texture', name='checker', type='2d',
                          builtin='checker', rgb1=(1, 1, 1),
                          rgb2=(0.7, 0.7, 0.7), width=64, height=64),
        speckle=asset.add('texture', name='speckle', type='2d',
                          builtin='flat', rgb1=(1, 1, 1), mark='random',
                          markrgb=(0.6, 0.6, 0.6), random=0.15, width=128,
                          height=128),
        grid=asset.add('texture', name='grid', type='2d', builtin='checker',
                       mark='edge', rgb1=(1, 1, 1), rgb2=(1, 1, 1),
                       markrgb=(0.45, 0.45, 0.45), width=64, height=64))
    for finish, texture in textures.items():
      # Uniform texture scale: a 0.5 m tile (checker, grid) or speckle.
      self._materials[finish] = asset.add(
          'material', name=f'{finish}_material', texture=texture,
          texuniform=True, texrepeat=(2, 2), specular=0.1, shininess=0.1)
    self._materials['matte'] = asset.add(
        'material', name='matte_material', specular=0.05, shininess=0.05)
    self._materials['glossy'] = asset.add(
        'material', name='glossy_material', specular=0.8, shininess=0.7)

  @property
  def distractors(self):
    return tuple(self._distractors)

  @staticmethod
  def distractor_radius_m(slot):
    """Horizontal radius of the floor patch a slot's object covers."""
    kind, size, _ = DISTRACTOR_KINDS[slot % len(DISTRACTOR_KINDS)]
    if kind == 'box':
      return float(np.hypot(size[0], size[1]))
    if kind == 'capsule':  # Lying down: half length plus its cap.
      return size[0] + size[1]
    return float(size[0])

  def draw(self, random_state, keep_clear):
    """A `SceneDraw` from `random_state`, distractors clear of `keep_clear`."""
    rs = random_state
    look = self._draw_look(rs) if self._vary_look else None
    count = rs.randint(0, len(self._distractors) + 1)
    placed = []
    for slot in range(count):
      radius_m = self.distractor_radius_m(slot)
      xy = self._place(rs, radius_m, keep_clear, placed)
      if xy is None:
        break
      placed.append((xy, radius_m))
    return SceneDraw(
        look=look,
        distractor_xy_m=tuple(xy for xy, _ in placed),
        distractor_yaw_rad=tuple(float(rs.uniform(0, np.pi))
                                 for _ in placed),
        # Any colour, the payload's included: clutter need not be polite.
        distractor_rgba=tuple(_hsv(rs.uniform(), rs.uniform(0.0, 1.0),
                                   rs.uniform(0.2, 1.0)) for _ in placed))

  @staticmethod
  def _draw_look(rs):
    floor_hue = rs.uniform()
    floor = _hsv(floor_hue, rs.uniform(0.0, 0.35), rs.uniform(0.3, 0.7))
    # The payload: a saturated colour of any hue at least 0.15 of the hue
    # circle (54 degrees) from the floor's, and bright enough to stand out.
    hue = floor_hue + rs.uniform(0.15, 0.85)
    payload = _hsv(hue, rs.uniform(0.6, 1.0), rs.uniform(0.6, 1.0))
    elevation = np.deg2rad(rs.uniform(40.0, 90.0))
    azimuth = rs.uniform(0.0, 2 * np.pi)
    return SceneLook(
        floor_rgba=floor,
        floor_finish=FLOOR_FINISHES[rs.randint(len(FLOOR_FINISHES))],
        side_wall_rgba=_hsv(rs.uniform(), rs.uniform(0.0, 0.5),
                            rs.uniform(0.4, 0.9)),
        side_wall_finish=WALL_FINISHES[rs.randint(len(WALL_FINISHES))],
        barrier_rgba=_hsv(rs.uniform(), rs.uniform(0.2, 0.9),
                          rs.uniform(0.3, 0.9)),
        barrier_finish=WALL_FINISHES[rs.randint(len(WALL_FINISHES))],
        payload_rgba=payload,
        payload_finish=PAYLOAD_FINISHES[rs.randint(len(PAYLOAD_FINISHES))],
        light_dir=(float(np.cos(elevation) * np.cos(azimuth)),
                   float(np.cos(elevation) * np.sin(azimuth)),
                   float(-np.sin(elevation))),
        light_diffuse=float(rs.uniform(0.3, 0.8)),
        ambient=float(rs.uniform(0.2, 0.5)),
        headlight_diffuse=float(rs.uniform(0.3, 0.6)))

  @staticmethod
  def _place(rs, radius_m, keep_clear, placed):
    for _ in range(_PLACEMENT_TRIES):
      x = rs.uniform(keep_clear.area_x_m[0] + radius_m,
                     keep_clear.area_x_m[1] - radius_m)
      y = rs.uniform(keep_clear.area_y_m[0] + radius_m,
                     keep_clear.area_y_m[1] - radius_m)
      band_lo, band_hi = keep_clear.band_x_m
      if band_lo - radius_m <= x <= band_hi + radius_m:
        continue
      discs = list(keep_clear.discs) + [
          (xy, r + 0.1) for xy, r in placed]  # 0.1 m between objects.
      if all(np.hypot(x - cx, y - cy) >= r + radius_m
             for (cx, cy), r in discs):
        return (float(x), float(y))
    return None

  def apply(self, physics, draw, floor, side_walls, barrier_walls,
            payload_geoms, light):
    """Writes `draw` onto the compiled model (the payloads look alike)."""
    if draw.look is not None:
      self._apply_look(physics, draw.look, floor, side_walls, barrier_walls,
                       payload_geoms, light)
    for slot, geom in enumerate(self._distractors):
      bound = physics.bind(geom)
      kind, _, height_m = DISTRACTOR_KINDS[slot % len(DISTRACTOR_KINDS)]
      if slot >= len(draw.distractor_xy_m):
        bound.pos = (0.0, 0.0, _HIDDEN_Z_M)
        continue
      half_yaw = draw.distractor_yaw_rad[slot] / 2
      quat = np.array([np.cos(half_yaw), 0.0, 0.0, np.sin(half_yaw)])
      if kind == 'capsule':  # Lying on its side: its axis horizontal.
        mujoco.mju_mulQuat(quat, quat.copy(), _QUARTER_TURN_ABOUT_Y)
      bound.pos = (*draw.distractor_xy_m[slot], height_m)
      bound.quat = quat
      bound.rgba = draw.distractor_rgba[slot]

  def _apply_look(self, physics, look, floor, side_walls, barrier_walls,
                  payload_geoms, light):

    def paint(geoms, rgba, finish):
      bound = physics.bind(list(geoms))
      bound.rgba = rgba
      material = self._materials.get(finish)
      bound.matid = (-1 if material is None
                     else physics.bind(material).element_id)

    paint([floor], look.floor_rgba, look.floor_finish)
    paint(side_walls, look.side_wall_rgba, look.side_wall_finish)
    paint(barrier_walls, look.barrier_rgba, look.barrier_finish)
    paint(payload_geoms, look.payload_rgba, look.payload_finish)
    bound_light = physics.bind(light)
    bound_light.dir = look.light_dir
    bound_light.diffuse = (look.light_diffuse,) * 3
    headlight = physics.model.vis.headlight
    headlight.ambient[:] = look.ambient
    headlight.diffuse[:] = look.headlight_diffuse
