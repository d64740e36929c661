"""Calibration error: the true vehicle of an episode against its data sheet.

The agent holds the vehicle's published calibration (`task.calibration`,
the nominal model); the vehicle that flies differs from it as a real one
does (SPEC.md section 5). Each episode draws, from its own streams:

- mass: the hub (battery, wiring) heavier or lighter, so the whole vehicle
  weighs `1 + e` times its data sheet, e within +-`mass_error_frac`;
- inertia: mass moved between the hub and the members (total mass kept), so
  the vehicle's inertia is `1 + e` times its data sheet about every axis, e
  within +-`inertia_error_frac` (the data sheet's inertia is a CAD estimate;
  where the mass sits is what it gets wrong);
- centre of mass: the hub's centre of mass moved so the vehicle's moves by
  up to +-`com_offset_m` along each axis;
- camera mounting: the down and front cameras turned by up to
  +-`camera_mount_angle_error_deg` about each axis and moved by up to
  +-`camera_mount_offset_m` along each.

All of it is written into the compiled model in `initialize_episode`, from
the nominal values read once per compiled model.
"""

import mujoco
import numpy as np


class CalibrationError:
  """Makes the compiled vehicle the episode's true one."""

  def __init__(self, vehicle, calibration):
    self._vehicle = vehicle
    self._calibration = calibration
    self._bound_model = None

  def bind(self, physics):
    """Reads ids and nominal values once per compiled model."""
    model = physics.model.ptr
    if model is self._bound_model:
      return  # The same model, maybe varied already: keep its nominals.
    self._bound_model = model
    self._hub_id = int(physics.bind(self._vehicle.body).element_id)
    self._member_ids = np.array([
        int(physics.bind(b).element_id)
        for b in self._vehicle.mjcf_model.find_all('body')
        if int(physics.bind(b).element_id) != self._hub_id])
    ids = np.append(self._hub_id, self._member_ids)
    self._nominal = {name: getattr(model, name)[ids].copy() for name in (
        'body_mass', 'body_inertia', 'body_ipos')}
    self._body_ids = ids
    self._camera_ids = np.array(physics.bind(
        [self._vehicle.down_camera, self._vehicle.front_camera]).element_id)
    self._nominal_cam_pos = model.cam_pos[self._camera_ids].copy()
    self._nominal_cam_quat = model.cam_quat[self._camera_ids].copy()
    # The members' share of the data sheet's inertia (about the vehicle's
    # centre, which the hub's is close to): what moving mass into them moves.
    hub_mass, hub_inertia = (self._nominal['body_mass'][0],
                             self._nominal['body_inertia'][0].sum())
    total_inertia = float(np.sum(self._calibration.inertia_kgm2))
    members_mass = self._calibration.mass_kg - hub_mass
    self._inertia_per_member_scale = (
        total_inertia - hub_inertia - members_mass / hub_mass * hub_inertia)

  def initialize_episode(self, physics, drawn):
    model = physics.model.ptr
    mass, inertia, ipos = (self._nominal[k].copy() for k in (
        'body_mass', 'body_inertia', 'body_ipos'))
    total_mass = self._calibration.mass_kg
    hub_mass = mass[0]

    # Inertia: the members' masses and inertias scaled by 1 + s, the hub's by
    # what keeps the total mass; s chosen so the inertia's trace moves by e.
    error = _uniform(drawn, 'inertia_error', drawn.inertia_error_frac)
    scale = error * float(np.sum(self._calibration.inertia_kgm2)) / (
        self._inertia_per_member_scale)
    members_mass = mass[1:].sum()
    hub_factor = 1.0 - scale * members_mass / hub_mass
    mass[1:] *= 1.0 + scale
    inertia[1:] *= 1.0 + scale
    mass[0] *= hub_factor
    inertia[0] *= hub_factor

    # Mass: the hub carries the difference.
    extra_kg = _uniform(drawn, 'mass_error', drawn.mass_error_frac) * (
        total_mass)
    inertia[0] *= (mass[0] + extra_kg) / mass[0]
    mass[0] += extra_kg

    # Centre of mass: the hub's moves M / m_hub as far as the vehicle's.
    offset_m = drawn.stream('com_offset').uniform(
        -drawn.com_offset_m, drawn.com_offset_m, 3)
    ipos[0] += offset_m * mass.sum() / mass[0]

    model.body_mass[self._body_ids] = mass
    model.body_inertia[self._body_ids] = inertia
    model.body_ipos[self._body_ids] = ipos
    _update_subtree_masses(model)
    self._mount_cameras(model, drawn)

  def _mount_cameras(self, model, drawn):
    cameras = len(self._camera_ids)
    offsets_m = drawn.stream('camera_mount_offset').uniform(
        -drawn.camera_mount_offset_m, drawn.camera_mount_offset_m,
        (cameras, 3))
    angle_rad = np.deg2rad(drawn.camera_mount_angle_error_deg)
    turns_rad = drawn.stream('camera_mount_angle').uniform(
        -angle_rad, angle_rad, (cameras, 3))
    model.cam_pos[self._camera_ids] = self._nominal_cam_pos + offsets_m
    for row, camera_id in enumerate(self._camera_ids):
      quat = self._nominal_cam_quat[row].copy()
      if angle_rad > 0:
        # A small turn about the body's axes, after the nominal mounting.
        turn = np.array([1.0, 0.0, 0.0, 0.0])
        mujoco.mju_quatIntegrate(turn, turns_rad[row], 1.0)
        mujoco.mju_mulQuat(quat, turn, self._nominal_cam_quat[row])
      model.cam_quat[camera_id] = quat


def _update_subtree_masses(model):
  """`body_subtreemass` after a change of `body_mass`, as compiling sets it.

  MuJoCo divides by it for every subtree's centre of mass (`subtree_com`,
  which the task's metrics read), so it must follow the masses. A body's
  children come after it, so one pass from the last body back adds each
  subtree into its parent.
  """
  subtree = model.body_mass.copy()
  for body in range(model.nbody - 1, 0, -1):
    subtree[model.body_parentid[body]] += subtree[body]
  model.body_subtreemass[:] = subtree


def _uniform(drawn, name, half_width):
  """One number uniform in +-half_width from the episode's stream `name`."""
  return float(drawn.stream(name).uniform(-half_width, half_width))
