"""The narrow passage: a barrier across the arena with one corridor through it."""

from dm_control import composer
from dm_control import mjcf

# Blue, which the front camera separates from the grey floor by hue.
WALL_RGBA = (0.15, 0.3, 0.85, 1.0)
BARRIER_HEIGHT_M = 3.5


class Corridor(composer.Entity):
  """Two wall blocks spanning the arena's width, leaving a gap of `width_m`.

  The corridor runs along +x from `entrance_x_m` for `length_m`, centred on
  `centre_y_m`. Its walls reach from the floor to the arena's ceiling
  (`height_m`) and across to the arena's side walls, so the corridor is the
  only way from the pickup side to the drop side.
  """

  def _build(self, width_m, length_m, entrance_x_m, centre_y_m=0.0,
             arena_half_width_m=3.0, name='corridor'):
    self._mjcf_root = mjcf.RootElement(model=name)
    self._walls = [
        self._mjcf_root.worldbody.add('geom', name=f'wall_{side}', type='box',
                                      rgba=WALL_RGBA)
        for side in ('left', 'right')]
    self._arena_half_width_m = arena_half_width_m
    self.set_geometry(width_m, length_m, entrance_x_m, centre_y_m)

  def set_geometry(self, width_m, length_m, entrance_x_m, centre_y_m=0.0):
    """Rewrites the walls; call from `initialize_episode_mjcf`."""
    half_x = length_m / 2
    centre_x = entrance_x_m + half_x
    left_inner, right_inner = centre_y_m + width_m / 2, centre_y_m - width_m / 2
    outer = self._arena_half_width_m
    for wall, (lo, hi) in zip(self._walls, ((left_inner, outer),
                                            (-outer, right_inner))):
      wall.size = (half_x, (hi - lo) / 2, BARRIER_HEIGHT_M / 2)
      wall.pos = (centre_x, (hi + lo) / 2, BARRIER_HEIGHT_M / 2)
    self._width_m, self._length_m = width_m, length_m
    self._entrance_x_m, self._centre_y_m = entrance_x_m, centre_y_m

  @property
  def mjcf_model(self):
    return self._mjcf_root

  @property
  def walls(self):
    return tuple(self._walls)

  @property
  def height_m(self):
    """Height of the walls, and so the top of the opening between them."""
    return BARRIER_HEIGHT_M

  @property
  def width_m(self):
    return self._width_m

  @property
  def length_m(self):
    return self._length_m

  @property
  def entrance_x_m(self):
    return self._entrance_x_m

  @property
  def exit_x_m(self):
    return self._entrance_x_m + self._length_m

  @property
  def centre_y_m(self):
    return self._centre_y_m
