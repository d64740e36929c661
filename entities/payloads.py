"""Payloads: box, cylinder lying on its side, sphere, as free bodies.

Each is one geom of a colour that stands out from the floor and the walls, so
the downward camera can segment it. Nothing but contact and gravity acts on
it: the task adds it with a free joint and never touches it again.
"""

from dm_control import composer
from dm_control import mjcf
from dm_control.composer.observation import observable

PAYLOAD_SHAPES = ('box', 'cylinder', 'sphere')
# Saturated red: far from the grey floor, the blue walls and the green zone.
PAYLOAD_RGBA = (0.85, 0.1, 0.1, 1.0)
DEFAULT_SIZE_M = 0.2
DEFAULT_CYLINDER_LENGTH_M = 0.3
DEFAULT_MASS_KG = {'box': 0.4, 'cylinder': 0.35, 'sphere': 0.3}
DEFAULT_FRICTION = 0.9


class Payload(composer.Entity):
  """A free payload; `size_m` is the box edge, or the cylinder or sphere diameter."""

  def _build(self, shape, size_m=DEFAULT_SIZE_M, mass_kg=None,
             friction=DEFAULT_FRICTION, length_m=DEFAULT_CYLINDER_LENGTH_M,
             name=None):
    self._mjcf_root = mjcf.RootElement(model=name or f'payload_{shape}')
    self._geom = self._mjcf_root.worldbody.add(
        'geom', name='geom', rgba=PAYLOAD_RGBA,
        # Priority makes this geom's friction the one every contact uses, so
        # the payload_friction parameter means what it says.
        priority=1, condim=4)
    self._length_m = length_m
    self.set_parameters(shape=shape, size_m=size_m, length_m=length_m,
                        mass_kg=DEFAULT_MASS_KG[shape] if mass_kg is None
                        else mass_kg, friction=friction)
    self._position = self._mjcf_root.sensor.add(
        'framepos', name='position', objtype='geom', objname=self._geom)

  def set_parameters(self, shape, size_m, mass_kg, friction, length_m=None):
    """Rewrites the geometry; call from `initialize_episode_mjcf`."""
    if shape not in PAYLOAD_SHAPES:
      raise ValueError(f'payload shape {shape!r} is not one of {PAYLOAD_SHAPES}')
    self._shape = shape
    geom = self._geom
    geom.quat = None
    half = size_m / 2
    if self._shape == 'box':
      geom.set_attributes(type='box', size=(half, half, half))
    elif self._shape == 'cylinder':
      length_m = self._length_m if length_m is None else length_m
      # Lying on its side: the axis along the body x, so it can roll in y.
      geom.set_attributes(type='cylinder', size=(half, length_m / 2),
                          quat=(0.7071067811865476, 0, 0.7071067811865476, 0))
      self._length_m = length_m
    else:
      geom.set_attributes(type='sphere', size=(half,))
    geom.mass = mass_kg
    geom.friction = (friction, 0.01, 0.001)
    self._size_m, self._mass_kg, self._friction = size_m, mass_kg, friction

  def _build_observables(self):
    return PayloadObservables(self)

  @property
  def mjcf_model(self):
    return self._mjcf_root

  @property
  def geom(self):
    return self._geom

  @property
  def shape(self):
    return self._shape

  @property
  def size_m(self):
    return self._size_m

  @property
  def length_m(self):
    """The cylinder's length; None for the other shapes."""
    return self._length_m if self._shape == 'cylinder' else None

  @property
  def mass_kg(self):
    return self._mass_kg

  @property
  def friction(self):
    return self._friction

  @property
  def resting_height_m(self):
    """Height of the centre above the floor when it lies at rest."""
    return self._size_m / 2

  @property
  def position_sensor(self):
    return self._position


class PayloadObservables(composer.Observables):
  """Ground truth of the payload, for learning agents and logs.

  Disabled by default: the scripted agent finds the payload with its camera.
  """

  @composer.observable
  def position(self):
    return observable.MJCFFeature('sensordata', self._entity.position_sensor)
