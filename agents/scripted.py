"""The scripted agent: IMU and pose -> estimator; cameras -> perception ->
planner -> PID -> rotors.

It sees the world only through the time step's observations, its own
calibration (the vehicle's data sheet), its sensors' data sheet and the
mission brief (SPEC.md section 5). Control and perception read the state
estimator's belief, never a raw pose observation. It runs in any dm_env
loop:

    agent = ScriptedAgent.for_env(env)
    timestep = env.reset()
    while not timestep.last():
      timestep = env.step(agent.step(timestep))
"""

import numpy as np

from agents import control
from agents import estimation
from agents import perception
from agents import perception_marker
from agents import perception_passage
from agents import perception_payload
from agents import planner as planner_lib

_OBS = 'quadcopter/'
GRAVITY_M_S2 = 9.81
# From the last frames that place the passage to the crossing of its
# middle: about 1 s of waiting and 3 s of flight (the paper's barrier, seen
# from 1.2 m). The pose source's bias drifts meanwhile, and the passage,
# placed by the pose of then, moves with it.
_SIGHTING_TO_CROSSING_S = 4.0


class ScriptedAgent:
  """The paper's system: vision, phase-wise planner, force-checked grasp, PID."""

  def __init__(self, calibration, data_sheet, control_timestep_s,
               planner_parameters=planner_lib.PlannerParameters(),
               gains=control.FlightGains(),
               estimator_tuning=estimation.EstimatorTuning(),
               time_limit_s=np.inf):
    self._calibration = calibration
    self._data_sheet = data_sheet
    # The mission's length, which the pilot is told with the brief.
    self._time_limit_s = float(time_limit_s)
    self._dt_s = control_timestep_s
    self._camera_latency_s = float(data_sheet.camera_latency_s)
    self._planner_parameters = planner_parameters
    self.planner = planner_lib.MissionPlanner(calibration, planner_parameters)
    # Slower rotors than the gains were made for get slower loops.
    self.controller = control.FlightController(
        calibration, gains.for_rotor_lag(data_sheet.rotor_time_constant_s))
    self.estimator = estimation.StateEstimator(
        calibration, data_sheet, control_timestep_s, estimator_tuning)
    self.height_bias = estimation.FloorHeightBias(data_sheet)
    self.tracking = control.TrackingMonitor()
    self.gusts = control.GustMonitor()
    self._drift_sigma_m = _bias_drift_sigma_m(data_sheet,
                                              _SIGHTING_TO_CROSSING_S)
    self.reset()

  @classmethod
  def for_env(cls, env, **kwargs):
    """An agent for a morph_tasks environment, with the vehicle's calibration
    and its sensors' data sheet.

    The mission brief arrives with the first time step of each episode;
    the task's time limit goes with it.
    """
    return cls(env.task.calibration, env.task.sensor_data_sheet,
               env.control_timestep(), time_limit_s=env.task.time_limit_s,
               **kwargs)

  def reset(self):
    self.planner.reset()
    self.controller.reset()
    self.estimator.reset()
    self.height_bias.reset()
    self.tracking.reset()
    self.gusts.reset()
    self.state = None  # The estimator's `VehicleState`.
    self._rotor_forces_n = np.zeros(4)  # Commanded at the last step.
    # The external acceleration fed forward: held while the members touch
    # something other than a payload they carry, whose push is no wind.
    self._disturbance_m_s2 = np.zeros(3)
    self._started = False
    self._last_frames = {}  # Each camera's last new frame and its time.
    self.reference = None
    self.morph_command_rad = 0.0
    self.payload_mass_estimate_kg = None
    self._integral_before_grasp = None
    self._grasp_touched = False  # A pad has touched since the grasp began.

  # -- What the runner may log ---------------------------------------------

  @property
  def phase(self):
    return self.planner.phase

  @property
  def done(self):
    return self.planner.done

  @property
  def abort_reason(self):
    return self.planner.abort_reason

  @property
  def estimates(self):
    """The agent's beliefs, for comparison with the truth by the runner."""
    return self._estimates_of(self.planner)

  def _estimates_of(self, planner):
    payload, passage = planner.payload, planner.passage
    return dict(
        payload_position_xy_m=None if payload is None
        else tuple(float(v) for v in payload.position_xy_m),
        payload_width_m=None if payload is None else payload.width_m,
        shape=None if payload is None else payload.shape,
        passage_width_m=None if passage is None else passage.width_m,
        passage_centre_y_m=None if passage is None else passage.centre_y_m,
        payload_mass_kg=self.payload_mass_estimate_kg)

  # -- The control step ----------------------------------------------------

  def step(self, timestep):
    obs = timestep.observation
    time_s = float(np.asarray(obs['mission_time']).ravel()[0])
    if timestep.first() or not self._started:
      self.reset()
    state = self._on_floor_heights(
        self.estimator.step(obs, self._rotor_forces_n))
    self.state = state
    if not self._started:
      self._start(time_s, state.position, obs)
      self._started = True
    # The cameras' frames are older than the state: look from where the
    # vehicle was when they were taken.
    pose_seen_from = self.estimator.past_state(self._camera_latency_s)
    seen_from = self._on_floor_heights(pose_seen_from)
    position, quaternion = seen_from.position, seen_from.quaternion

    payload_estimate, passage_estimate, marker_estimate, placement = (
        self._look(obs, position, quaternion, _pose_sigma_m(seen_from),
                   pose_seen_from, time_s))
    tip_forces = np.asarray(obs[_OBS + 'tip_forces'], float)
    phase_before, grasp_before = self.planner.phase, self.planner.grasp.status
    self.planner.lateral_hold_sigma_m = float(np.hypot(
        self.tracking.rms_m, self._drift_sigma_m))
    if grasp_before == 'holding' and self._integral_before_grasp is not None:
      self.planner.observe_load(self._carried_mass_kg())
    self.morph_command_rad = self.planner.step(
        time_s, payload_estimate, passage_estimate, tip_forces,
        marker_estimate, placement)
    self.reference = self.planner.reference(time_s)
    self._handle_load_change(phase_before, grasp_before, tip_forces)

    if self.planner.phase == 'landed':
      # Rotors off; the members stay as they landed (open, or as far closed
      # as the landing site's room asked).
      self._rotor_forces_n = np.zeros(4)
      return np.append(self._rotor_forces_n, self.morph_command_rad)
    reference = self.reference
    # In the air, a gusty day stiffens the lateral hold; touching the floor
    # or a payload it stays as designed, so the closing members can push the
    # vehicle onto the payload's centre (held stiffly, three grasps in five
    # that lifted their box tipped it out instead).
    self.controller.lateral_stiffening = 1.0
    if self._free_of_contact(tip_forces):
      self._disturbance_m_s2 = state.external_accel_m_s2
      self.tracking.update(reference.position, state.position, self._dt_s)
      self.gusts.update(state.external_accel_m_s2, self._dt_s)
      self.planner.observe_disturbance(state.external_accel_m_s2, self._dt_s)
      self.controller.lateral_stiffening = (
          self.controller.gains.gust_stiffening(self.gusts.sd_m_s2))
    thrusts = self.controller(
        state.position, state.velocity, state.quaternion, state.body_rates,
        control.Reference(position=reference.position,
                          velocity=reference.velocity,
                          acceleration=reference.acceleration,
                          yaw_rad=reference.yaw_rad),
        self._dt_s, external_accel_m_s2=self._disturbance_m_s2)
    self._rotor_forces_n = thrusts
    return np.append(thrusts, self.morph_command_rad)

  def _on_floor_heights(self, state):
    """The state with its height above the floor instead of the pose
    source's, whose bias the down camera's floor fits have measured."""
    if not self.height_bias.active:
      return state
    return state.with_position(state.position - np.array(
        [0.0, 0.0, self.height_bias.bias_m]))

  def _start(self, time_s, position, obs):
    """Starts the mission from where the vehicle stands, with the brief."""
    self.planner.start(time_s, position,
                       planner_lib.MissionBrief.from_observation(
                           obs['mission_brief'],
                           self._data_sheet.drop_zone_brief_error_m,
                           barriers=obs.get('barrier_brief', ()),
                           pillars=obs.get('pillar_brief'),
                           time_limit_s=self._time_limit_s))

  def _free_of_contact(self, tip_forces):
    """Whether what pushes the vehicle now is the air and its own load.

    A carried payload is part of the vehicle; the floor, or a payload being
    grasped, lifted off the floor or set down (released, or put back before
    a landing), is not. A grasp is in the air until its first pad touches:
    up to then the wind's feed-forward and the gust-stiffened hold go on
    (held from the descent's end, the hub strayed 4-5 cm in the second
    before the tips met a realistic sphere, and the grasp failed).
    """
    threshold = self.planner.grasp.parameters.contact_threshold_n
    # np.max(tip_forces) > threshold on floats: a NaN makes the max NaN.
    forces = tip_forces.tolist()
    touching = (not any(f != f for f in forces)
                and any(f > threshold for f in forces))
    if self.planner.phase == 'grasp':
      self._grasp_touched = self._grasp_touched or touching
      return not self._grasp_touched
    self._grasp_touched = False
    if self.planner.phase in ('lift', 'release', 'landing'):
      return False
    if self.planner.grasp.status == 'holding':
      return True
    return not touching

  def _handle_load_change(self, phase_before, grasp_before, tip_forces):
    """Keeps the altitude loop from leaping when the payload is let go.

    While the payload hangs from the members the altitude integrator holds
    its weight; the jump in the integrator since the grasp, times the mass,
    is the agent's estimate of the payload's weight, taken as the release
    begins. Once the opening members no longer touch it, that share of
    thrust is dropped at once, back to what it held before the grasp (not
    while it still hangs from them: the vehicle would sink with it).
    """
    grasp_now = self.planner.grasp.status
    if self.planner.phase == 'grasp' and phase_before != 'grasp':
      self._integral_before_grasp = self.controller.altitude_integral
    if self._integral_before_grasp is None or grasp_now != 'open':
      return
    if grasp_before == 'holding' and phase_before == 'release':
      self.payload_mass_estimate_kg = self._carried_mass_kg()
    contact_n = self.planner.grasp.parameters.contact_threshold_n
    if np.all(tip_forces <= contact_n):
      self.controller.altitude_integral = self._integral_before_grasp
      self._integral_before_grasp = None

  def _carried_mass_kg(self):
    """The payload's mass, from the weight the altitude integrator took on."""
    carried = self.controller.altitude_integral - self._integral_before_grasp
    return float(carried * self.controller.gains.ki_z
                 * self._calibration.mass_kg / GRAVITY_M_S2)

  def _look(self, obs, position, quaternion, pose_sigma_m, pose_seen_from,
            time_s):
    """What new camera frames show that the planner wants to know.

    Every new down-camera frame, wanted or not, also measures the pose
    source's height bias against the floor (from `pose_seen_from`, the
    uncorrected state the frame was taken from), so the bias is followed
    through the grasp and the carry too; the frame is then placed at the
    corrected height, as the next steps fly.

    Returns the payload, passage and drop-zone marker estimates and the
    carried payload's offset from the marker (None where no new frame, or
    nothing, was seen).
    """
    sheet, brief = self._data_sheet, self.planner.brief
    noise = dict(depth_noise_m_per_m2=sheet.depth_noise_m_per_m2,
                 pose_sigma_m=pose_sigma_m)
    payload = passage = marker = placement = None
    wants_down = self.planner.wants_down_camera()
    if wants_down or self.height_bias.active:
      image = obs[_OBS + 'down_camera']
      if self._is_new_frame(image, 'down', time_s):
        depth = obs[_OBS + 'down_camera_depth']
        camera = self._calibration.down_camera
        self._measure_height_bias(depth, camera, pose_seen_from, time_s)
        if wants_down and self.planner.wants_placement_frames():
          placement = perception_marker.detect_placement_error(
              image, depth, camera, position, quaternion,
              self.planner.drop_target_xy_m,
              self.planner.parameters.placement_search_m,
              self.planner.payload.width_m, sheet.depth_noise_m_per_m2)
        elif wants_down and self.planner.phase == 'release':
          marker = perception_marker.detect_marker(
              image, depth, camera, position, quaternion, brief.drop_xy_m,
              brief.drop_error_m, **noise)
        elif wants_down:
          payload = perception_payload.detect_payload(
              image, depth, camera, position, quaternion,
              self.planner.payload_search_xy_m,
              image_noise_levels=sheet.camera_noise_sigma_levels,
              like=self.planner.payload_like,
              floor_map=self.planner.floor_map, **noise)
    if self.planner.wants_obstacle_frames():
      image = obs[_OBS + 'front_camera']
      if self._is_new_frame(image, 'front', time_s):
        self.planner.avoidance.observe(
            obs[_OBS + 'front_camera_depth'], self._calibration.front_camera,
            position, quaternion, sheet.depth_noise_m_per_m2)
    elif self.planner.wants_front_camera():
      image = obs[_OBS + 'front_camera']
      if self._is_new_frame(image, 'front', time_s):
        passage = perception_passage.detect_passage(
            image, obs[_OBS + 'front_camera_depth'],
            self._calibration.front_camera, position, quaternion, **noise)
    return payload, passage, marker, placement

  def _measure_height_bias(self, depth, camera, pose_seen_from, time_s):
    if not self.height_bias.active:
      return
    frame = perception.see_floor(
        depth, camera, pose_seen_from.position, pose_seen_from.quaternion,
        self._data_sheet.depth_noise_m_per_m2)
    if frame is None:
      return
    centre, _ = perception.camera_pose(camera, pose_seen_from.position,
                                       pose_seen_from.quaternion)
    self.height_bias.observe(time_s - self._camera_latency_s, centre[2],
                             frame.centre_m[2])

  def _is_new_frame(self, frame, camera, time_s):
    """Cameras refresh slower than control; run perception on new frames only.

    A frame of `camera` ('down' or 'front') is new when it differs from the
    last. A noiseless camera (by its data sheet) hovering over a still world
    takes the same image frame after frame, and each is a look all the
    same: its frame is new also once a period of the camera has passed since
    the last new one (relay_any 3323995209 ideal: over a box in plain view
    no frame counted for 2 s, and the alignment surveyed for it until it
    refused). A noisy camera's same image is the same frame.
    """
    previous, previous_s = self._last_frames.get(camera, (None, -np.inf))
    current = _frame_contents(frame)
    if previous is not None and _same_contents(previous, current):
      sheet = self._data_sheet
      period_s = 1.0 / getattr(sheet, f'{camera}_camera_hz')
      if (sheet.camera_noise_sigma_levels > 0
          or time_s - previous_s < period_s - self._dt_s / 2):
        return False
    self._last_frames[camera] = (current, time_s)
    return True


def _frame_contents(frame):
  """A frame as `_same_contents` compares it: an integer image (a camera's
  8-bit colours) as its shape, type and bytes, anything else as a copy."""
  frame = np.asarray(frame)
  if frame.dtype.kind in 'iu':
    return frame.shape, frame.dtype, frame.tobytes()
  return np.array(frame, copy=True)


def _same_contents(a, b):
  """np.array_equal of two frames' contents. Integer images of one type
  are equal exactly when their shapes and bytes are, compared at a third
  of array_equal's cost."""
  if isinstance(a, tuple) and isinstance(b, tuple) and a[1] == b[1]:
    return a[0] == b[0] and a[2] == b[2]
  a, b = (np.frombuffer(c[2], c[1]).reshape(c[0]) if isinstance(c, tuple)
          else c for c in (a, b))
  return np.array_equal(a, b)


def _bias_drift_sigma_m(data_sheet, interval_s):
  """How far the pose source's Gauss-Markov bias moves in `interval_s`
  (one sigma, per axis): sigma sqrt(2 (1 - exp(-interval / tau)))."""
  sigma_m = data_sheet.position_bias_m
  tau_s = data_sheet.position_bias_time_constant_s
  if not sigma_m or not tau_s:
    return 0.0
  return float(sigma_m * np.sqrt(2.0 * (1.0 - np.exp(-interval_s / tau_s))))


def _pose_sigma_m(state):
  """How far the estimated pose a frame is placed with may be off.

  The horizontal position's sigma, and the yaw's turning the view about the
  camera (the floor fit takes out roll and pitch, not yaw) over the half
  metre from the camera's foot where things are seen.
  """
  sx, sy, _ = state.position_std_m.tolist()
  # np.max's pick of the two (a NaN wins), on floats: its sign of zero
  # aside, which the hypotenuse drops.
  worst = sx if sx >= sy or sx != sx else sy
  return float(np.hypot(worst, state.attitude_std_rad[2] * 0.5))
