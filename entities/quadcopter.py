"""The morphing quadcopter: an X quadrotor with four tendon-driven arm-legs.

The four members are two-link fingers hinged at the hub. Springs on their
joints hold them open against their stops (a wide landing stance); one
position servo winds a single tendon that runs over a pulley on every joint
(a MuJoCo fixed tendon), so one actuator closes all four members together.
Because the tendon is shared, a member that touches the payload stops while
the others keep closing: the cage adapts to the payload's shape, as an
underactuated gripper does.

Its dimensions, masses, joints and drives are a `VehicleGeometry`
(`entities/vehicle_geometry.py`); the defaults are the paper's vehicle.

Units: metres, kilograms, newtons, radians.
"""

import functools

import mujoco
import numpy as np
from dm_control import composer
from dm_control import mjcf
from dm_env import specs

from entities import sensor_observables
from entities.calibration import CameraCalibration
from entities.calibration import VehicleCalibration
from entities.vehicle_geometry import MEMBER_AZIMUTHS_DEG
from entities.vehicle_geometry import ROTOR_SPIN
from entities.vehicle_geometry import ROTOR_XY_SIGNS
from entities.vehicle_geometry import VehicleGeometry

CAMERA_WIDTH_PX = 128
CAMERA_HEIGHT_PX = 96
DOWN_CAMERA_FOVY_DEG = 70.0
FRONT_CAMERA_FOVY_DEG = 70.0
# The front camera looks ahead and down so it sees where the walls meet the
# floor, which gives their distance from one RGB image. At 45 degrees (view
# 10-80 degrees below the horizon) it sees that line from 1.0-1.6 m up and
# 0.8-2.0 m before the barrier, with rows of wall above it.
FRONT_CAMERA_PITCH_DOWN_DEG = 45.0


def _pinhole(fovy_deg, width_px, height_px):
  fy = 0.5 * height_px / np.tan(np.deg2rad(fovy_deg) / 2)
  return dict(width_px=width_px, height_px=height_px, fx_px=fy, fy_px=fy,
              cx_px=(width_px - 1) / 2, cy_px=(height_px - 1) / 2)


def _mujoco_camera_quat(rotation_camera_to_body):
  """MJCF quaternion of a camera whose OpenCV axes are the given columns.

  A MuJoCo camera looks along its -z with +y up, i.e. its axes are
  (right, -down, -forward) in OpenCV terms.
  """
  r = np.asarray(rotation_camera_to_body, dtype=float)
  mj_axes = np.stack([r[:, 0], -r[:, 1], -r[:, 2]], axis=1)
  quat = np.zeros(4)
  mujoco.mju_mat2Quat(quat, mj_axes.ravel())
  return tuple(quat)


# Downward camera: image right = body -y, image down = body -x, looking -z.
DOWN_CAMERA_ROTATION = ((0.0, -1.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, -1.0))


def _front_camera_rotation():
  p = np.deg2rad(FRONT_CAMERA_PITCH_DOWN_DEG)
  forward = np.array([np.cos(p), 0.0, -np.sin(p)])
  right = np.array([0.0, -1.0, 0.0])
  down = np.cross(forward, right)
  return tuple(map(tuple, np.stack([right, down, forward], axis=1)))


FRONT_CAMERA_ROTATION = _front_camera_rotation()


def _composite_inertia(physics, root_body_id):
  """Inertia tensor of a body's subtree about its centre of mass (open pose)."""
  model, data = physics.model, physics.data
  ids = [i for i in range(model.nbody)
         if i == root_body_id or _is_descendant(model, i, root_body_id)]
  masses = model.body_mass[ids]
  com = (masses[:, None] * data.xipos[ids]).sum(0) / masses.sum()
  total = np.zeros((3, 3))
  for i, m in zip(ids, masses):
    rot = data.ximat[i].reshape(3, 3)
    d = data.xipos[i] - com
    total += rot @ np.diag(model.body_inertia[i]) @ rot.T
    total += m * (d @ d * np.eye(3) - np.outer(d, d))
  return total


@functools.lru_cache(maxsize=4)
def _closing_curve(xml, body_name, tip_site_names, knee_body_names,
                   actuator_name, theta_max_rad, knee_link_radius_m,
                   samples=19, settle_steps=600):
  """Steps the bare vehicle (hub fixed in space) through morph commands."""
  model = mujoco.MjModel.from_xml_string(xml)
  data = mujoco.MjData(model)
  body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name)
  tip_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, n)
             for n in tip_site_names]
  knee_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)
              for n in knee_body_names]
  actuator_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR,
                                  actuator_name)
  thetas = np.linspace(0.0, theta_max_rad, samples)
  radii, depths, knees = [], [], []
  for theta in thetas:
    data.ctrl[actuator_id] = theta
    for _ in range(settle_steps):
      mujoco.mj_step(model, data)
    offsets = data.site_xpos[tip_ids] - data.xpos[body_id]
    radii.append(float(np.linalg.norm(offsets[:, :2], axis=1).mean()))
    depths.append(float(-offsets[:, 2].mean()))
    knee_offsets = data.xpos[knee_ids] - data.xpos[body_id]
    knees.append(float(np.linalg.norm(knee_offsets[:, :2], axis=1).max()
                       + knee_link_radius_m))
  return (tuple(float(t) for t in thetas), tuple(radii), tuple(depths),
          tuple(knees))


def _is_descendant(model, body_id, ancestor_id):
  while body_id > 0:
    body_id = model.body_parentid[body_id]
    if body_id == ancestor_id:
      return True
  return False


class MorphingQuadcopter(composer.Robot):
  """A quadrotor whose four arm-legs are its landing gear and its gripper.

  Its action is the five actuators' controls (`actuators`, `action_spec`):
  four rotor thrusts (N, in `ROTOR_XY_SIGNS` order) and the morph command
  theta_m (rad of curl, 0 open); a task hands it its part of the action with
  `apply_action`.
  """

  def _build(self, name='quadcopter', rotor_time_constant_s=0.0,
             fluid_drag=False, geometry=None):
    """Builds the vehicle.

    Args:
      name: the model's name.
      rotor_time_constant_s: 0 for rotors whose thrust follows the command
        at once; above 0, each rotor's thrust lags its command as a first
        order system with this time constant (MuJoCo actuator dynamics,
        `actuator_dynprm[:, 0]`, which a task may change per episode).
      fluid_drag: every geom but the rotor discs feels MuJoCo's ellipsoid
        fluid model (it acts when the model's air density or viscosity is
        above 0).
      geometry: its design, a `VehicleGeometry` (None: the paper's vehicle).
    """
    geometry = VehicleGeometry() if geometry is None else geometry
    if not isinstance(geometry, VehicleGeometry):
      raise ValueError(f'geometry={geometry!r} must be a VehicleGeometry')
    self._geometry = geometry
    g = geometry
    if rotor_time_constant_s < 0:
      raise ValueError(f'rotor_time_constant_s={rotor_time_constant_s!r} '
                       'must be >= 0 s')
    root = mjcf.RootElement(model=name)
    self._mjcf_root = root
    # Radians, as composer's arenas use: attaching does not convert angles.
    root.compiler.angle = 'radian'
    root.default.geom.contype = 1
    root.default.geom.conaffinity = 1
    if fluid_drag:
      root.default.geom.fluidshape = 'ellipsoid'
    root.default.joint.damping = g.joint_damping_nms_per_rad
    root.default.joint.armature = 0.002
    # Stiff joint stops (time constant of two 4 ms physics steps): the servo
    # pulls the members hard into them when fully closed.
    root.default.joint.solreflimit = (0.008, 1.0)
    # Sites mark sensors and thrust points; group 4 keeps them out of images.
    root.default.site.group = 4

    body = root.worldbody.add('body', name='body')
    self._body = body
    self._hub = body.add(
        'geom', name='hub', type='box', size=g.hub_half_size_m,
        mass=g.hub_mass_kg, rgba=(0.15, 0.15, 0.18, 1))
    self._thrust_sites = []
    for i, (sx, sy) in enumerate(ROTOR_XY_SIGNS):
      xy = (sx * g.rotor_offset_m, sy * g.rotor_offset_m)
      body.add('geom', name=f'arm_{i}', type='capsule',
               size=(g.rotor_arm_radius_m,),
               fromto=(0, 0, 0.0, xy[0], xy[1], g.rotor_height_m - 0.01),
               mass=g.rotor_arm_mass_kg, rgba=(0.2, 0.2, 0.2, 1))
      # No fluid drag on the rotor disc: air flows through a spinning
      # propeller, which is no solid plate; its drag is the task's rotor
      # drag model.
      body.add('geom', name=f'rotor_{i}', type='cylinder',
               size=(g.rotor_radius_m, 0.005),
               pos=(xy[0], xy[1], g.rotor_height_m), mass=g.rotor_mass_kg,
               rgba=(0.6, 0.6, 0.65, 0.6),
               **({'fluidshape': 'none'} if fluid_drag else {}))
      self._thrust_sites.append(body.add(
          'site', name=f'thrust_{i}', pos=(xy[0], xy[1], g.rotor_height_m),
          size=(0.01,)))
    self._imu_site = body.add('site', name='imu', size=(0.01,))

    self._hips, self._knees, self._tip_sites, self._tip_points = [], [], [], []
    self._distal_bodies = []
    for i, azimuth in enumerate(MEMBER_AZIMUTHS_DEG):
      self._add_member(body, i, np.deg2rad(azimuth))

    tendon = root.tendon.add('fixed', name='morph')
    for hip, knee in zip(self._hips, self._knees):
      tendon.add('joint', joint=hip, coef=0.25)
      tendon.add('joint', joint=knee, coef=0.25)
    self._tendon = tendon

    # A lagging rotor is a first-order filter on its command, integrated
    # exactly; actearly makes the thrust of a step the filter's output at
    # its end, so the lag is the time constant and not one step more.
    lag = (dict(dyntype='filterexact', dynprm=(rotor_time_constant_s,),
                actearly=True) if rotor_time_constant_s > 0 else {})
    self._thrust_actuators = [
        root.actuator.add(
            'general' if lag else 'motor', name=f'thrust_{i}', site=site,
            gear=(0, 0, 1, 0, 0, -ROTOR_SPIN[i] * g.yaw_torque_per_thrust_m),
            ctrllimited=True, ctrlrange=(0.0, g.max_thrust_n), **lag)
        for i, site in enumerate(self._thrust_sites)]
    # Tension only: a tendon can pull, not push, so the servo's force is
    # one-sided and the springs alone open the members.
    self._morph_actuator = root.actuator.add(
        'position', name='morph', tendon=tendon, kp=g.morph_servo_kp,
        ctrllimited=True, ctrlrange=(0.0, g.theta_max_rad),
        forcelimited=True, forcerange=(0.0, g.morph_servo_max_force))

    sensor = root.sensor
    self._gyro = sensor.add('gyro', name='gyro', site=self._imu_site)
    self._accelerometer = sensor.add(
        'accelerometer', name='accelerometer', site=self._imu_site)
    self._position = sensor.add(
        'framepos', name='position', objtype='site', objname=self._imu_site)
    self._orientation = sensor.add(
        'framequat', name='orientation', objtype='site',
        objname=self._imu_site)
    self._linear_velocity = sensor.add(
        'framelinvel', name='linear_velocity', objtype='site',
        objname=self._imu_site)
    self._angular_velocity = sensor.add(
        'frameangvel', name='angular_velocity', objtype='site',
        objname=self._imu_site)
    self._tip_touch = [
        sensor.add('touch', name=f'tip_force_{i}', site=site)
        for i, site in enumerate(self._tip_sites)]
    self._morph_state = sensor.add(
        'tendonpos', name='morph_state', tendon=tendon)

    down_calibration = CameraCalibration(
        **_pinhole(DOWN_CAMERA_FOVY_DEG, CAMERA_WIDTH_PX, CAMERA_HEIGHT_PX),
        position_in_body_m=g.down_camera_position_m,
        rotation_camera_to_body=DOWN_CAMERA_ROTATION)
    front_calibration = CameraCalibration(
        **_pinhole(FRONT_CAMERA_FOVY_DEG, CAMERA_WIDTH_PX, CAMERA_HEIGHT_PX),
        position_in_body_m=g.front_camera_position_m,
        rotation_camera_to_body=FRONT_CAMERA_ROTATION)
    self._down_camera = body.add(
        'camera', name='down', pos=g.down_camera_position_m,
        quat=_mujoco_camera_quat(DOWN_CAMERA_ROTATION),
        fovy=DOWN_CAMERA_FOVY_DEG)
    self._front_camera = body.add(
        'camera', name='front', pos=g.front_camera_position_m,
        quat=_mujoco_camera_quat(FRONT_CAMERA_ROTATION),
        fovy=FRONT_CAMERA_FOVY_DEG)
    # A chase camera for figures and videos, not for the agent.
    self._chase_camera = body.add(
        'camera', name='chase', mode='trackcom', pos=(-1.6, -1.6, 1.1),
        xyaxes=(0.7071, -0.7071, 0, 0.33, 0.33, 0.88), fovy=50)
    self._calibration_cameras = (down_calibration, front_calibration)
    # Measured on the bare model, before it is attached anywhere.
    self._calibration = self._measure_calibration()

  def _add_member(self, parent, index, azimuth_rad):
    """One two-link finger; its local x points outward, z up."""
    g = self._geometry
    hip_pos = (g.hip_radius_m * np.cos(azimuth_rad),
               g.hip_radius_m * np.sin(azimuth_rad), g.hip_height_m)
    quat = (np.cos(azimuth_rad / 2), 0.0, 0.0, np.sin(azimuth_rad / 2))
    link_rgba = (0.95, 0.55, 0.1, 1)
    proximal = parent.add('body', name=f'proximal_{index}', pos=hip_pos,
                          quat=quat)
    # The hinge sits at the hub's rim. MuJoCo skips parent-child contacts
    # only for moving parents; say it outright so a welded test body agrees.
    self._mjcf_root.contact.add('exclude', body1=parent, body2=proximal)
    # Positive rotation about local +y swings the link inward and under.
    self._hips.append(proximal.add(
        'joint', name=f'hip_{index}', type='hinge', axis=(0, 1, 0),
        range=g.hip_range_rad, limited=True,
        stiffness=g.hip_stiffness_nm_per_rad,
        springref=-g.spring_preload_rad))
    knee_pos = g.proximal_length_m * np.array(
        [np.sin(g.proximal_open_angle_rad), 0,
         -np.cos(g.proximal_open_angle_rad)])
    proximal.add('geom', name=f'proximal_{index}', type='capsule',
                 size=(g.proximal_radius_m,), fromto=(0, 0, 0, *knee_pos),
                 mass=g.proximal_mass_kg, rgba=link_rgba)
    distal = proximal.add('body', name=f'distal_{index}', pos=knee_pos)
    self._distal_bodies.append(distal)
    self._knees.append(distal.add(
        'joint', name=f'knee_{index}', type='hinge', axis=(0, 1, 0),
        range=g.knee_range_rad, limited=True,
        stiffness=g.knee_stiffness_nm_per_rad,
        springref=-g.spring_preload_rad))
    tip_pos = g.distal_length_m * np.array(
        [np.sin(g.distal_open_angle_rad), 0,
         -np.cos(g.distal_open_angle_rad)])
    distal.add('geom', name=f'distal_{index}', type='capsule',
               size=(g.distal_radius_m,),
               fromto=(0, 0, 0, *(tip_pos * 0.95)), mass=g.distal_mass_kg,
               rgba=link_rgba)
    distal.add('geom', name=f'tip_{index}', type='sphere',
               size=(g.tip_radius_m,), pos=tip_pos, mass=g.tip_mass_kg,
               friction=(g.tip_friction, 0.02, 0.001),
               rgba=(0.1, 0.1, 0.1, 1))
    self._tip_points.append(distal.add(
        'site', name=f'tip_point_{index}', pos=tip_pos, size=(0.005,)))
    # The force pad covers the tip and the inner face of the distal link's
    # lower half, where a closing member meets the payload or the floor.
    pad_centre = tip_pos * 0.8
    pad_half_length = 0.2 * g.distal_length_m + g.tip_radius_m
    self._tip_sites.append(distal.add(
        'site', name=f'tip_{index}', type='capsule',
        size=(g.tip_radius_m + 0.004, pad_half_length),
        pos=pad_centre, zaxis=tip_pos))

  def _build_observables(self):
    return MorphingQuadcopterObservables(self)

  @property
  def mjcf_model(self):
    return self._mjcf_root

  @property
  def geometry(self):
    """The design it was built to (`VehicleGeometry`)."""
    return self._geometry

  @property
  def actuators(self):
    """The four rotor thrusts, then the morph servo: the action's order."""
    return tuple(self._thrust_actuators) + (self._morph_actuator,)

  @property
  def action_spec(self):
    """Bounds of the action: four thrusts (N), then theta_m (rad)."""
    minimum, maximum = zip(*[a.ctrlrange for a in self.actuators])
    return specs.BoundedArray(
        shape=(len(self.actuators),), dtype=float, minimum=minimum,
        maximum=maximum, name='\t'.join(a.name for a in self.actuators))

  def apply_action(self, physics, action, random_state):
    """Sets the five actuators' controls to `action` (see `action_spec`)."""
    del random_state  # The vehicle adds no noise of its own.
    physics.bind(self.actuators).ctrl = action

  @property
  def thrust_actuators(self):
    return tuple(self._thrust_actuators)

  @property
  def morph_actuator(self):
    return self._morph_actuator

  @property
  def morph_tendon(self):
    return self._tendon

  @property
  def body(self):
    return self._body

  @property
  def thrust_sites(self):
    """The rotors' centres, where their thrust acts (one site each)."""
    return tuple(self._thrust_sites)

  @property
  def tip_sites(self):
    """The force pads' sites, one per member (touch sensors)."""
    return tuple(self._tip_sites)

  @property
  def tip_points(self):
    """Sites at the tips' centres, where the arm radius is measured."""
    return tuple(self._tip_points)

  @property
  def joints(self):
    return tuple(self._hips) + tuple(self._knees)

  @property
  def down_camera(self):
    return self._down_camera

  @property
  def front_camera(self):
    return self._front_camera

  @property
  def chase_camera(self):
    return self._chase_camera

  @property
  def sensors(self):
    return dict(
        gyro=self._gyro, accelerometer=self._accelerometer,
        position=self._position, orientation=self._orientation,
        linear_velocity=self._linear_velocity,
        angular_velocity=self._angular_velocity,
        tip_forces=tuple(self._tip_touch), morph_state=self._morph_state)

  def calibration(self):
    """The data sheet: mass, inertia, rotors, member geometry, cameras."""
    return self._calibration

  def _measure_calibration(self):
    g = self._geometry
    thetas, radii, depths, knees = _closing_curve(
        self._mjcf_root.to_xml_string(), self._body.name,
        tuple(s.name for s in self._tip_points),
        tuple(b.name for b in self._distal_bodies), self._morph_actuator.name,
        g.theta_max_rad, g.proximal_radius_m)
    physics = mjcf.Physics.from_mjcf_model(self._mjcf_root)
    body_id = physics.model.name2id(self._body.full_identifier, 'body')
    mass = float(physics.model.body_subtreemass[body_id])
    inertia = _composite_inertia(physics, body_id)
    down, front = self._calibration_cameras
    return VehicleCalibration(
        mass_kg=mass,
        inertia_kgm2=tuple(float(v) for v in np.diag(inertia)),
        rotor_positions_m=g.rotor_positions_m,
        rotor_spin=ROTOR_SPIN,
        yaw_torque_per_thrust_m=g.yaw_torque_per_thrust_m,
        max_thrust_n=g.max_thrust_n,
        theta_max_rad=g.theta_max_rad,
        tip_friction=g.tip_friction,
        hip_radius_m=g.hip_radius_m,
        hip_height_m=g.hip_height_m,
        proximal_length_m=g.proximal_length_m,
        distal_length_m=g.distal_length_m,
        proximal_open_angle_rad=float(g.proximal_open_angle_rad),
        distal_open_angle_rad=float(g.distal_open_angle_rad),
        tip_radius_m=g.tip_radius_m,
        frame_half_width_m=g.frame_half_width_m,
        down_camera=down,
        front_camera=front,
        closing_theta_rad=thetas,
        closing_tip_radius_m=radii,
        closing_tip_depth_m=depths,
        closing_knee_radius_m=knees,
        morph_servo_kp=g.morph_servo_kp,
        morph_servo_max_force=g.morph_servo_max_force)


class MorphingQuadcopterObservables(composer.Observables):
  """State-estimator, IMU, tip-force, morph-state and camera observables."""

  def _sensor(self, name):
    return sensor_observables.SensorReading(self._entity.sensors[name])

  @composer.observable
  def position(self):
    return self._sensor('position')

  @composer.observable
  def orientation(self):
    return self._sensor('orientation')

  @composer.observable
  def linear_velocity(self):
    return self._sensor('linear_velocity')

  @composer.observable
  def angular_velocity(self):
    return self._sensor('angular_velocity')

  @composer.observable
  def gyro(self):
    return self._sensor('gyro')

  @composer.observable
  def accelerometer(self):
    return self._sensor('accelerometer')

  @composer.observable
  def tip_forces(self):
    return self._sensor('tip_forces')

  @composer.observable
  def morph_state(self):
    return self._sensor('morph_state')

  def _camera(self, element, depth):
    # A camera's colour and depth observables share one render a frame.
    frames = vars(self).setdefault('_camera_frames', {})
    if element.name not in frames:
      frames[element.name] = sensor_observables.CameraFrames(
          element, height=CAMERA_HEIGHT_PX, width=CAMERA_WIDTH_PX,
          # No shadows or reflections, which cost a render pass each.
          render_flag_overrides={'shadow': False, 'reflection': False,
                                 'skybox': False})
    # The task sets the rate (`update_interval`) and the latency (`delay`).
    return sensor_observables.PerceptionCamera(
        frames[element.name], element, depth=depth,
        height=CAMERA_HEIGHT_PX, width=CAMERA_WIDTH_PX)

  @composer.observable
  def down_camera(self):
    return self._camera(self._entity.down_camera, depth=False)

  @composer.observable
  def front_camera(self):
    return self._camera(self._entity.front_camera, depth=False)

  @composer.observable
  def down_camera_depth(self):
    """Z-depth (m, float32, (h, w, 1)) of the down camera's frame."""
    return self._camera(self._entity.down_camera, depth=True)

  @composer.observable
  def front_camera_depth(self):
    """Z-depth (m, float32, (h, w, 1)) of the front camera's frame."""
    return self._camera(self._entity.front_camera, depth=True)

  @property
  def proprioception(self):
    return [self.position, self.orientation, self.linear_velocity,
            self.angular_velocity, self.gyro, self.accelerometer,
            self.tip_forces, self.morph_state]

  @property
  def cameras(self):
    """{'down' | 'front': (colour observable, depth observable)}."""
    return {'down': (self.down_camera, self.down_camera_depth),
            'front': (self.front_camera, self.front_camera_depth)}

  @property
  def vision(self):
    """Every camera observable, colour and depth."""
    return [obs for pair in self.cameras.values() for obs in pair]
