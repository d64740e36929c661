"""Payloads: box, cylinder lying on its side, sphere, as free bodies.

Each is one geom of a colour that stands out from the floor and the walls, so
the downward camera can segment it. Nothing but contact and gravity acts on
it: the task adds it with a free joint and never touches it again.

Like dm_control's `props.Primitive`, it carries position, orientation and
velocity sensors, whose observables (the ground truth) start disabled: the
scripted agent finds the payload with its camera.
"""

import math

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
DEFAULT_TORSIONAL_FRICTION_M = 0.01
# MuJoCo's ellipsoid fluid model puts a blunt coefficient C on the ellipsoid's
# projected area (drag = C rho A v^2, i.e. C = Cd / 2 on that area). Chosen so
# the drag matches measured drag coefficients on the real frontal area
# (Hoerner, Fluid-Dynamic Drag, 1965, at Re 1e4-1e5): a sphere Cd 0.47; a cube
# face-on Cd 1.05 over a^2, whose inscribed ellipsoid shows pi a^2 / 4; a
# cylinder side-on, L/D 1.5, Cd 0.8 over D L, its ellipsoid pi D L / 4.
FLUID_BLUNT_DRAG_COEF = {'sphere': 0.47 / 2,
                         'box': 1.05 / 2 * 4 / math.pi,
                         'cylinder': 0.8 / 2 * 4 / math.pi}
# MuJoCo's defaults of the other coefficients: slender drag, angular drag,
# Kutta lift, Magnus lift.
_MUJOCO_FLUIDCOEF_AFTER_BLUNT = (0.25, 1.5, 1.0, 1.0)


class Payload(composer.Entity):
  """A free payload; `size_m` is the box edge, or the cylinder or sphere diameter."""

  def _build(self, shape, size_m=DEFAULT_SIZE_M, mass_kg=None,
             friction=DEFAULT_FRICTION, length_m=DEFAULT_CYLINDER_LENGTH_M,
             name=None, torsional_friction_m=DEFAULT_TORSIONAL_FRICTION_M,
             fluid_drag=False):
    """Builds the payload.

    Args:
      shape, size_m, mass_kg, friction, length_m: see `set_parameters`.
      name: the model's name.
      torsional_friction_m: spin resistance of its contacts (m).
      fluid_drag: it feels MuJoCo's ellipsoid fluid model, with the drag
        coefficient of its shape (`FLUID_BLUNT_DRAG_COEF`).
    """
    if not 0.0 <= torsional_friction_m <= 0.1:
      raise ValueError(f'payload torsional_friction_m={torsional_friction_m!r}'
                       ' must be in [0, 0.1] m')
    self._mjcf_root = mjcf.RootElement(model=name or f'payload_{shape}')
    self._torsional_friction_m = torsional_friction_m
    self._fluid_drag = fluid_drag
    self._geom = self._mjcf_root.worldbody.add(
        'geom', name='geom', rgba=PAYLOAD_RGBA,
        # Priority makes this geom's friction the one every contact uses, so
        # the payload_friction parameter means what it says.
        priority=1, condim=4)
    self._length_m = length_m
    self.set_parameters(shape=shape, size_m=size_m, length_m=length_m,
                        mass_kg=DEFAULT_MASS_KG[shape] if mass_kg is None
                        else mass_kg, friction=friction)
    sensor = self._mjcf_root.sensor
    self._position = sensor.add(
        'framepos', name='position', objtype='geom', objname=self._geom)
    self._orientation = sensor.add(
        'framequat', name='orientation', objtype='geom', objname=self._geom)
    self._linear_velocity = sensor.add(
        'framelinvel', name='linear_velocity', objtype='geom',
        objname=self._geom)
    self._angular_velocity = sensor.add(
        'frameangvel', name='angular_velocity', objtype='geom',
        objname=self._geom)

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
    # Rolling friction (unused at condim 4) as before; a task that wants it
    # on the floor adds a contact pair (`Transport`).
    geom.friction = (friction, self._torsional_friction_m, 0.001)
    if self._fluid_drag:
      geom.fluidshape = 'ellipsoid'
      geom.fluidcoef = (FLUID_BLUNT_DRAG_COEF[shape],
                        *_MUJOCO_FLUIDCOEF_AFTER_BLUNT)
    self._size_m, self._mass_kg, self._friction = size_m, mass_kg, friction

  def _build_observables(self):
    return PayloadObservables(self)

  @property
  def mjcf_model(self):
    """The payload's MJCF model: one geom and its sensors."""
    return self._mjcf_root

  @property
  def geom(self):
    """The payload's one geom."""
    return self._geom

  @property
  def shape(self):
    """'box', 'cylinder' or 'sphere' (`PAYLOAD_SHAPES`)."""
    return self._shape

  @property
  def size_m(self):
    """The box's edge, or the cylinder's or the sphere's diameter (m)."""
    return self._size_m

  @property
  def length_m(self):
    """The cylinder's length; None for the other shapes."""
    return self._length_m if self._shape == 'cylinder' else None

  @property
  def mass_kg(self):
    """The payload's mass (kg)."""
    return self._mass_kg

  @property
  def friction(self):
    """Sliding friction of its contacts (its geom's, by priority)."""
    return self._friction

  @property
  def resting_height_m(self):
    """Height of the centre above the floor when it lies at rest."""
    return self._size_m / 2

  @property
  def position(self):
    """Sensor of the geom's position in the world frame (m)."""
    return self._position

  @property
  def orientation(self):
    """Sensor of the geom's orientation quaternion (a cylinder's z: axis)."""
    return self._orientation

  @property
  def linear_velocity(self):
    """Sensor of the geom's linear velocity in the world frame (m/s)."""
    return self._linear_velocity

  @property
  def angular_velocity(self):
    """Sensor of the geom's angular velocity in the world frame (rad/s)."""
    return self._angular_velocity


class PayloadObservables(composer.Observables,
                         composer.FreePropObservableMixin):
  """Ground truth of the payload, for learning agents and logs.

  Disabled by default: the scripted agent finds the payload with its camera.
  """

  @composer.observable
  def position(self):
    return observable.MJCFFeature('sensordata', self._entity.position)

  @composer.observable
  def orientation(self):
    return observable.MJCFFeature('sensordata', self._entity.orientation)

  @composer.observable
  def linear_velocity(self):
    return observable.MJCFFeature('sensordata', self._entity.linear_velocity)

  @composer.observable
  def angular_velocity(self):
    return observable.MJCFFeature('sensordata', self._entity.angular_velocity)
