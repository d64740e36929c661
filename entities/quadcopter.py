"""The morphing quadcopter: an X quadrotor with four tendon-driven arm-legs.

The four members are two-link fingers hinged at the hub. Springs on their
joints hold them open against their stops (a wide landing stance); one
position servo winds a single tendon that runs over a pulley on every joint
(a MuJoCo fixed tendon), so one actuator closes all four members together.
Because the tendon is shared, a member that touches the payload stops while
the others keep closing: the cage adapts to the payload's shape, as an
underactuated gripper does.

Units: metres, kilograms, newtons, radians.
"""

import functools

import mujoco
import numpy as np
from dm_control import composer
from dm_control import mjcf

from entities import sensor_observables
from entities.calibration import CameraCalibration
from entities.calibration import VehicleCalibration

# Paper, Table I: u_max, the maximum force of one rotor.
U_MAX_N = 15.0
# Paper, Table I: theta_max, the top of the morphing command range (1.7-2.0).
THETA_MAX_RAD = 1.8

HUB_HALF_SIZE_M = (0.09, 0.09, 0.03)
HUB_MASS_KG = 1.05  # Battery, flight computer, spool motor.
ROTOR_OFFSET_M = 0.12  # Rotor centres at (+-0.12, +-0.12) in the body frame.
ROTOR_RADIUS_M = 0.07
ROTOR_HEIGHT_M = 0.035
ROTOR_MASS_KG = 0.07
ARM_MASS_KG = 0.02
# Yaw reaction torque per newton of thrust (m), as for a 7-inch propeller.
YAW_TORQUE_PER_THRUST_M = 0.016
# Rotor order and spin: front-left, back-left, back-right, front-right; the
# diagonal pairs (0, 2) and (1, 3) spin the same way. +1 is counter-clockwise
# seen from above, whose reaction torque on the frame is clockwise (-z).
ROTOR_XY_SIGNS = ((1, 1), (-1, 1), (-1, -1), (1, -1))
ROTOR_SPIN = (1, -1, 1, -1)

# Members: azimuths 0 (front), 90 (left), 180 (back), 270 (right) degrees.
MEMBER_AZIMUTHS_DEG = (0.0, 90.0, 180.0, 270.0)
HIP_RADIUS_M = 0.09  # Hinge distance from the body axis.
HIP_HEIGHT_M = -0.03  # Hinge height below the hub centre.
PROXIMAL_LENGTH_M = 0.30
DISTAL_LENGTH_M = 0.46
# Open angles of the links from the downward vertical, outward positive.
PROXIMAL_OPEN_ANGLE_RAD = np.deg2rad(50.0)
DISTAL_OPEN_ANGLE_RAD = np.deg2rad(44.0)
PROXIMAL_MASS_KG = 0.05
PROXIMAL_RADIUS_M = 0.012
DISTAL_MASS_KG = 0.035
TIP_RADIUS_M = 0.018
TIP_MASS_KG = 0.01
TIP_FRICTION = 1.0
HIP_RANGE_RAD = (0.0, 0.52)
KNEE_RANGE_RAD = (0.0, 0.56)
# Joint springs: preloaded against the open stop (springref below it) so the
# members stay open against their own weight in flight.
HIP_STIFFNESS_NM_PER_RAD = 1.0
KNEE_STIFFNESS_NM_PER_RAD = 0.8
SPRING_PRELOAD_RAD = 0.5
JOINT_DAMPING_NMS_PER_RAD = 0.15
# Fully closed (both stops) the tips stop about 5 cm from the axis without
# touching each other. The tendon coordinate is the mean over members of
# hip + knee angle, so the morph command theta_m is in radians of curl.
MORPH_SERVO_KP = 100.0
MORPH_SERVO_MAX_FORCE = 14.0

CAMERA_WIDTH_PX = 128
CAMERA_HEIGHT_PX = 96
DOWN_CAMERA_FOVY_DEG = 70.0
FRONT_CAMERA_FOVY_DEG = 70.0
# The front camera looks ahead and down so it sees where the walls meet the
# floor, which gives their distance from one RGB image. At 45 degrees (view
# 10-80 degrees below the horizon) it sees that line from 1.0-1.6 m up and
# 0.8-2.0 m before the barrier, with rows of wall above it.
FRONT_CAMERA_PITCH_DOWN_DEG = 45.0
DOWN_CAMERA_POS_M = (0.0, 0.0, -HUB_HALF_SIZE_M[2] - 0.005)
FRONT_CAMERA_POS_M = (HUB_HALF_SIZE_M[0] + 0.005, 0.0, 0.0)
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
                   actuator_name, samples=19, settle_steps=600):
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
  thetas = np.linspace(0.0, THETA_MAX_RAD, samples)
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
                       + PROXIMAL_RADIUS_M))
  return (tuple(float(t) for t in thetas), tuple(radii), tuple(depths),
          tuple(knees))


def _is_descendant(model, body_id, ancestor_id):
  while body_id > 0:
    body_id = model.body_parentid[body_id]
    if body_id == ancestor_id:
      return True
  return False


class MorphingQuadcopter(composer.Entity):
  """A quadrotor whose four arm-legs are its landing gear and its gripper."""

  def _build(self, name='quadcopter', rotor_time_constant_s=0.0,
             fluid_drag=False):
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
    """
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
    root.default.joint.damping = JOINT_DAMPING_NMS_PER_RAD
    root.default.joint.armature = 0.002
    # Stiff joint stops (time constant of two 4 ms physics steps): the servo
    # pulls the members hard into them when fully closed.
    root.default.joint.solreflimit = (0.008, 1.0)
    # Sites mark sensors and thrust points; group 4 keeps them out of images.
    root.default.site.group = 4

    body = root.worldbody.add('body', name='body')
    self._body = body
    self._hub = body.add(
        'geom', name='hub', type='box', size=HUB_HALF_SIZE_M,
        mass=HUB_MASS_KG, rgba=(0.15, 0.15, 0.18, 1))
    self._thrust_sites = []
    for i, (sx, sy) in enumerate(ROTOR_XY_SIGNS):
      xy = (sx * ROTOR_OFFSET_M, sy * ROTOR_OFFSET_M)
      body.add('geom', name=f'arm_{i}', type='capsule', size=(0.008,),
               fromto=(0, 0, 0.0, xy[0], xy[1], ROTOR_HEIGHT_M - 0.01),
               mass=ARM_MASS_KG, rgba=(0.2, 0.2, 0.2, 1))
      # No fluid drag on the rotor disc: air flows through a spinning
      # propeller, which is no solid plate; its drag is the task's rotor
      # drag model.
      body.add('geom', name=f'rotor_{i}', type='cylinder',
               size=(ROTOR_RADIUS_M, 0.005),
               pos=(xy[0], xy[1], ROTOR_HEIGHT_M), mass=ROTOR_MASS_KG,
               rgba=(0.6, 0.6, 0.65, 0.6),
               **({'fluidshape': 'none'} if fluid_drag else {}))
      self._thrust_sites.append(body.add(
          'site', name=f'thrust_{i}', pos=(xy[0], xy[1], ROTOR_HEIGHT_M),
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
            gear=(0, 0, 1, 0, 0, -ROTOR_SPIN[i] * YAW_TORQUE_PER_THRUST_M),
            ctrllimited=True, ctrlrange=(0.0, U_MAX_N), **lag)
        for i, site in enumerate(self._thrust_sites)]
    # Tension only: a tendon can pull, not push, so the servo's force is
    # one-sided and the springs alone open the members.
    self._morph_actuator = root.actuator.add(
        'position', name='morph', tendon=tendon, kp=MORPH_SERVO_KP,
        ctrllimited=True, ctrlrange=(0.0, THETA_MAX_RAD),
        forcelimited=True, forcerange=(0.0, MORPH_SERVO_MAX_FORCE))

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
        position_in_body_m=DOWN_CAMERA_POS_M,
        rotation_camera_to_body=DOWN_CAMERA_ROTATION)
    front_calibration = CameraCalibration(
        **_pinhole(FRONT_CAMERA_FOVY_DEG, CAMERA_WIDTH_PX, CAMERA_HEIGHT_PX),
        position_in_body_m=FRONT_CAMERA_POS_M,
        rotation_camera_to_body=FRONT_CAMERA_ROTATION)
    self._down_camera = body.add(
        'camera', name='down', pos=DOWN_CAMERA_POS_M,
        quat=_mujoco_camera_quat(DOWN_CAMERA_ROTATION),
        fovy=DOWN_CAMERA_FOVY_DEG)
    self._front_camera = body.add(
        'camera', name='front', pos=FRONT_CAMERA_POS_M,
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
    hip_pos = (HIP_RADIUS_M * np.cos(azimuth_rad),
               HIP_RADIUS_M * np.sin(azimuth_rad), HIP_HEIGHT_M)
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
        range=HIP_RANGE_RAD, limited=True,
        stiffness=HIP_STIFFNESS_NM_PER_RAD, springref=-SPRING_PRELOAD_RAD))
    knee_pos = PROXIMAL_LENGTH_M * np.array(
        [np.sin(PROXIMAL_OPEN_ANGLE_RAD), 0, -np.cos(PROXIMAL_OPEN_ANGLE_RAD)])
    proximal.add('geom', name=f'proximal_{index}', type='capsule',
                 size=(PROXIMAL_RADIUS_M,), fromto=(0, 0, 0, *knee_pos),
                 mass=PROXIMAL_MASS_KG, rgba=link_rgba)
    distal = proximal.add('body', name=f'distal_{index}', pos=knee_pos)
    self._distal_bodies.append(distal)
    self._knees.append(distal.add(
        'joint', name=f'knee_{index}', type='hinge', axis=(0, 1, 0),
        range=KNEE_RANGE_RAD, limited=True,
        stiffness=KNEE_STIFFNESS_NM_PER_RAD, springref=-SPRING_PRELOAD_RAD))
    tip_pos = DISTAL_LENGTH_M * np.array(
        [np.sin(DISTAL_OPEN_ANGLE_RAD), 0, -np.cos(DISTAL_OPEN_ANGLE_RAD)])
    distal.add('geom', name=f'distal_{index}', type='capsule', size=(0.01,),
               fromto=(0, 0, 0, *(tip_pos * 0.95)), mass=DISTAL_MASS_KG,
               rgba=link_rgba)
    distal.add('geom', name=f'tip_{index}', type='sphere',
               size=(TIP_RADIUS_M,), pos=tip_pos, mass=TIP_MASS_KG,
               friction=(TIP_FRICTION, 0.02, 0.001), rgba=(0.1, 0.1, 0.1, 1))
    self._tip_points.append(distal.add(
        'site', name=f'tip_point_{index}', pos=tip_pos, size=(0.005,)))
    # The force pad covers the tip and the inner face of the distal link's
    # lower half, where a closing member meets the payload or the floor.
    pad_centre = tip_pos * 0.8
    pad_half_length = 0.2 * DISTAL_LENGTH_M + TIP_RADIUS_M
    self._tip_sites.append(distal.add(
        'site', name=f'tip_{index}', type='capsule',
        size=(TIP_RADIUS_M + 0.004, pad_half_length),
        pos=pad_centre, zaxis=tip_pos))

  def _build_observables(self):
    return MorphingQuadcopterObservables(self)

  @property
  def mjcf_model(self):
    return self._mjcf_root

  @property
  def actuators(self):
    return tuple(self._thrust_actuators) + (self._morph_actuator,)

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
    thetas, radii, depths, knees = _closing_curve(
        self._mjcf_root.to_xml_string(), self._body.name,
        tuple(s.name for s in self._tip_points),
        tuple(b.name for b in self._distal_bodies), self._morph_actuator.name)
    physics = mjcf.Physics.from_mjcf_model(self._mjcf_root)
    body_id = physics.model.name2id(self._body.full_identifier, 'body')
    mass = float(physics.model.body_subtreemass[body_id])
    inertia = _composite_inertia(physics, body_id)
    down, front = self._calibration_cameras
    return VehicleCalibration(
        mass_kg=mass,
        inertia_kgm2=tuple(float(v) for v in np.diag(inertia)),
        rotor_positions_m=tuple(
            (sx * ROTOR_OFFSET_M, sy * ROTOR_OFFSET_M, ROTOR_HEIGHT_M)
            for sx, sy in ROTOR_XY_SIGNS),
        rotor_spin=ROTOR_SPIN,
        yaw_torque_per_thrust_m=YAW_TORQUE_PER_THRUST_M,
        max_thrust_n=U_MAX_N,
        theta_max_rad=THETA_MAX_RAD,
        tip_friction=TIP_FRICTION,
        hip_radius_m=HIP_RADIUS_M,
        hip_height_m=HIP_HEIGHT_M,
        proximal_length_m=PROXIMAL_LENGTH_M,
        distal_length_m=DISTAL_LENGTH_M,
        proximal_open_angle_rad=float(PROXIMAL_OPEN_ANGLE_RAD),
        distal_open_angle_rad=float(DISTAL_OPEN_ANGLE_RAD),
        tip_radius_m=TIP_RADIUS_M,
        frame_half_width_m=ROTOR_OFFSET_M + ROTOR_RADIUS_M,
        down_camera=down,
        front_camera=front,
        closing_theta_rad=thetas,
        closing_tip_radius_m=radii,
        closing_tip_depth_m=depths,
        closing_knee_radius_m=knees,
        morph_servo_kp=MORPH_SERVO_KP,
        morph_servo_max_force=MORPH_SERVO_MAX_FORCE)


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
