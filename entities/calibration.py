"""The vehicle's data sheet: its calibration as published, all the agent knows.

`MorphingQuadcopter.calibration()` measures it on the nominal model; the
vehicle that flies an episode may differ from it (calibration error under
the task's conditions), the data sheet never does.
"""

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class CameraCalibration:
  """A pinhole camera's intrinsics and its mounting on the body."""
  width_px: int
  height_px: int
  fx_px: float
  fy_px: float
  cx_px: float
  cy_px: float
  position_in_body_m: tuple
  # Columns are the camera's right, down and forward axes in the body frame
  # (the OpenCV convention), so body = rotation @ camera.
  rotation_camera_to_body: tuple

  @property
  def rotation(self):
    return np.asarray(self.rotation_camera_to_body, dtype=float)


@dataclasses.dataclass(frozen=True)
class VehicleCalibration:
  """What the vehicle's own data sheet says: all the agent may know of it."""
  mass_kg: float
  inertia_kgm2: tuple
  rotor_positions_m: tuple
  rotor_spin: tuple
  yaw_torque_per_thrust_m: float
  max_thrust_n: float
  theta_max_rad: float
  tip_friction: float
  hip_radius_m: float
  hip_height_m: float
  proximal_length_m: float
  distal_length_m: float
  proximal_open_angle_rad: float
  distal_open_angle_rad: float
  tip_radius_m: float
  frame_half_width_m: float
  down_camera: CameraCalibration
  front_camera: CameraCalibration
  # Bench measurement of the members closing in free air: for each morph
  # command, the steady tip radius about the body axis and the tips' depth
  # below the hub centre (m).
  closing_theta_rad: tuple
  closing_tip_radius_m: tuple
  closing_tip_depth_m: tuple
  # How far out the knees stand at each command (m, to the link's surface):
  # closed, they and not the tips set the vehicle's width.
  closing_knee_radius_m: tuple
  morph_servo_kp: float
  morph_servo_max_force: float

  @property
  def standing_height_m(self):
    """Hub height at which the open members just touch a flat floor."""
    return (-self.hip_height_m
            + self.proximal_length_m * np.cos(self.proximal_open_angle_rad)
            + self.distal_length_m * np.cos(self.distal_open_angle_rad)
            + self.tip_radius_m)

  @property
  def open_reach_m(self):
    """How far the open members reach from the body axis (to the tips' rim)."""
    return self.closing_tip_radius_m[0] + self.tip_radius_m

  def tip_radius_at(self, theta_rad):
    return float(np.interp(theta_rad, self.closing_theta_rad,
                           self.closing_tip_radius_m))

  def tip_depth_at(self, theta_rad):
    return float(np.interp(theta_rad, self.closing_theta_rad,
                           self.closing_tip_depth_m))

  def knee_radius_at(self, theta_rad):
    return float(np.interp(theta_rad, self.closing_theta_rad,
                           self.closing_knee_radius_m))

  def reach_at(self, theta_rad):
    """How far the vehicle reaches from its axis at a morph command (m).

    The farthest of the tips' rims, the knees and the rotor discs (their
    frame's corners, not its sides).
    """
    centres = [np.hypot(x, y) for x, y, _ in self.rotor_positions_m]
    rotor_reach = max(centres) + self.frame_half_width_m - max(
        abs(x) for x, _, _ in self.rotor_positions_m)
    return max(self.tip_radius_at(theta_rad) + self.tip_radius_m,
               self.knee_radius_at(theta_rad), rotor_reach)

  def theta_for_reach(self, reach_m):
    """The least-closed command whose reach is at most `reach_m`, or None.

    0 when the open members fit; None when not even closed they do.
    """
    thetas = np.linspace(0.0, self.theta_max_rad, 181)
    fits = [theta for theta in thetas if self.reach_at(theta) <= reach_m]
    return float(fits[0]) if fits else None

  def theta_for_tip_radius(self, radius_m):
    """The command whose free-air tip radius is `radius_m` (monotone curve)."""
    radii = np.asarray(self.closing_tip_radius_m)
    thetas = np.asarray(self.closing_theta_rad)
    # np.interp needs increasing x; the radius falls as theta grows.
    return float(np.interp(radius_m, radii[::-1], thetas[::-1]))
