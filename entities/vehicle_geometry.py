"""The morphing quadcopter's design: its dimensions, masses, joints and drives.

`MorphingQuadcopter(geometry=VehicleGeometry(...))` builds a vehicle to it;
its data sheet (`VehicleCalibration`) is measured on the model so built, and
the limits a world must respect (the frame's width, the open cage's span)
follow from it. The defaults are the vehicle of the paper's experiments.

Every field's metadata carries its unit and the values it may take; a value
outside them raises a ValueError naming it.

    VehicleGeometry(distal_length_m=0.55)  # Longer fingers, a wider reach.
"""

import dataclasses

import numpy as np

# Paper, Table I: u_max, the maximum force of one rotor.
U_MAX_N = 15.0
# Paper, Table I: theta_max, the top of the morphing command range (1.7-2.0).
THETA_MAX_RAD = 1.8

# Rotor order and spin: front-left, back-left, back-right, front-right; the
# diagonal pairs (0, 2) and (1, 3) spin the same way. +1 is counter-clockwise
# seen from above, whose reaction torque on the frame is clockwise (-z).
ROTOR_XY_SIGNS = ((1, 1), (-1, 1), (-1, -1), (1, -1))
ROTOR_SPIN = (1, -1, 1, -1)
# Members: azimuths 0 (front), 90 (left), 180 (back), 270 (right) degrees.
MEMBER_AZIMUTHS_DEG = (0.0, 90.0, 180.0, 270.0)
# The cameras sit this far outside the hub's faces (bottom, front).
CAMERA_STANDOFF_M = 0.005


def _field(default, allowed, unit, why):
  return dataclasses.field(default=default, metadata=dict(
      allowed=allowed, unit=unit, why=why))


_LENGTH = (1e-3, 2.0)
_MASS = (1e-4, 20.0)
_JOINT_RANGE = (0.0, np.pi / 2)


@dataclasses.dataclass(frozen=True)
class VehicleGeometry:
  """The vehicle's design; the defaults are the paper's vehicle."""

  # -- Frame and rotors ------------------------------------------------------
  hub_half_size_m: tuple = _field(
      (0.09, 0.09, 0.03), (0.01, 0.5), 'm',
      'half extents of the central box: battery, flight computer, spool')
  hub_mass_kg: float = _field(
      1.05, _MASS, 'kg', 'battery, flight computer, spool motor')
  rotor_offset_m: float = _field(
      0.12, (0.02, 1.0), 'm', 'rotor centres at (+-offset, +-offset)')
  rotor_radius_m: float = _field(0.07, (0.01, 0.5), 'm', 'propeller radius')
  rotor_height_m: float = _field(
      0.035, (0.0, 0.3), 'm', 'rotor plane above the hub centre')
  rotor_mass_kg: float = _field(0.07, _MASS, 'kg', 'motor and propeller')
  rotor_arm_radius_m: float = _field(
      0.008, (1e-3, 0.05), 'm', 'the tubes from the hub to the rotors')
  rotor_arm_mass_kg: float = _field(0.02, _MASS, 'kg', 'one rotor tube')
  yaw_torque_per_thrust_m: float = _field(
      0.016, (0.0, 0.1), 'm',
      'yaw reaction torque per newton of thrust, as for a 7-inch propeller')
  max_thrust_n: float = _field(
      U_MAX_N, (1.0, 100.0), 'N', 'one rotor\'s thrust limit (paper: u_max)')

  # -- Members: two-link fingers hinged under the hub ------------------------
  hip_radius_m: float = _field(
      0.09, (0.0, 1.0), 'm', 'hinge distance from the body axis')
  hip_height_m: float = _field(
      -0.03, (-0.5, 0.5), 'm', 'hinge height above the hub centre')
  proximal_length_m: float = _field(0.30, _LENGTH, 'm', 'hip to knee')
  distal_length_m: float = _field(0.46, _LENGTH, 'm', 'knee to tip centre')
  proximal_open_angle_rad: float = _field(
      float(np.deg2rad(50.0)), (0.0, np.pi / 2), 'rad',
      'open proximal link from the downward vertical, outward positive')
  distal_open_angle_rad: float = _field(
      float(np.deg2rad(44.0)), (0.0, np.pi / 2), 'rad',
      'open distal link from the downward vertical, outward positive')
  proximal_radius_m: float = _field(0.012, (1e-3, 0.1), 'm', 'link tube')
  distal_radius_m: float = _field(0.01, (1e-3, 0.1), 'm', 'link tube')
  proximal_mass_kg: float = _field(0.05, _MASS, 'kg', 'one proximal link')
  distal_mass_kg: float = _field(0.035, _MASS, 'kg', 'one distal link')
  tip_radius_m: float = _field(
      0.018, (1e-3, 0.1), 'm', 'the ball at the tip, its force pad inside')
  tip_mass_kg: float = _field(0.01, _MASS, 'kg', 'one tip ball')
  tip_friction: float = _field(
      1.0, (0.05, 2.0), '1', 'sliding friction of the tips\' rubber')

  # -- Joints and the morph drive --------------------------------------------
  # Fully closed (both stops) the default members' tips stop about 5 cm from
  # the axis without touching each other.
  hip_range_rad: tuple = _field(
      (0.0, 0.52), _JOINT_RANGE, 'rad', 'hip curl from open to its stop')
  knee_range_rad: tuple = _field(
      (0.0, 0.56), _JOINT_RANGE, 'rad', 'knee curl from open to its stop')
  hip_stiffness_nm_per_rad: float = _field(
      1.0, (0.0, 50.0), 'N m/rad', 'opening spring of a hip')
  knee_stiffness_nm_per_rad: float = _field(
      0.8, (0.0, 50.0), 'N m/rad', 'opening spring of a knee')
  spring_preload_rad: float = _field(
      0.5, (0.0, np.pi), 'rad',
      'spring rest angle beyond the open stop, so the members stay open '
      'against their own weight in flight')
  joint_damping_nms_per_rad: float = _field(
      0.15, (0.0, 10.0), 'N m s/rad', 'damping of every member joint')
  theta_max_rad: float = _field(
      THETA_MAX_RAD, (0.1, np.pi), 'rad',
      'top of the morph command (paper: theta_max), the tendon coordinate '
      'being the mean over members of hip + knee curl')
  morph_servo_kp: float = _field(
      100.0, (1.0, 1e4), 'N/rad', 'the tendon servo\'s gain')
  morph_servo_max_force: float = _field(
      14.0, (0.1, 500.0), 'N', 'the tendon servo\'s pull limit')

  def __post_init__(self):
    for field in dataclasses.fields(self):
      value = getattr(self, field.name)
      low, high = field.metadata['allowed']
      parts = value if isinstance(value, tuple) else (value,)
      for part in parts:
        if isinstance(part, bool) or not low <= part <= high:
          raise ValueError(
              f'VehicleGeometry {field.name}={value!r} is out of range: '
              f'each value must be in [{low:g}, {high:g}] '
              f'{field.metadata["unit"]}')
    if len(self.hub_half_size_m) != 3:
      raise ValueError(f'VehicleGeometry hub_half_size_m='
                       f'{self.hub_half_size_m!r} must be (x, y, z) half sizes')
    for name in ('hip_range_rad', 'knee_range_rad'):
      value = getattr(self, name)
      if len(value) != 2 or not value[0] < value[1]:
        raise ValueError(f'VehicleGeometry {name}={value!r} must be a pair '
                         '(open stop, closed stop) with open < closed')
    # Neighbouring rotor centres are 2 offsets apart: the discs must not
    # overlap.
    if self.rotor_radius_m >= self.rotor_offset_m:
      raise ValueError(
          f'VehicleGeometry rotor_radius_m={self.rotor_radius_m!r} must be '
          f'below rotor_offset_m={self.rotor_offset_m!r}: the discs overlap')

  @property
  def rotor_positions_m(self):
    """The rotors' centres in the body frame, in `ROTOR_XY_SIGNS` order (m)."""
    return tuple((sx * self.rotor_offset_m, sy * self.rotor_offset_m,
                  self.rotor_height_m) for sx, sy in ROTOR_XY_SIGNS)

  @property
  def frame_half_width_m(self):
    """Half the rotor frame's width along x or y: it does not fold (m)."""
    return self.rotor_offset_m + self.rotor_radius_m

  @property
  def closed_frame_width_m(self):
    """The frame's width: no passage narrower than this can be flown (m)."""
    return 2 * self.frame_half_width_m

  @property
  def open_cage_span_m(self):
    """Inner span of the open cage: the largest payload it surrounds (m)."""
    return 2 * (self.hip_radius_m
                + self.proximal_length_m * np.sin(self.proximal_open_angle_rad)
                + self.distal_length_m * np.sin(self.distal_open_angle_rad)
                - self.tip_radius_m)

  @property
  def down_camera_position_m(self):
    """The down camera under the hub's bottom face, in the body frame (m)."""
    return (0.0, 0.0, -self.hub_half_size_m[2] - CAMERA_STANDOFF_M)

  @property
  def front_camera_position_m(self):
    """The front camera before the hub's front face, in the body frame (m)."""
    return (self.hub_half_size_m[0] + CAMERA_STANDOFF_M, 0.0, 0.0)
