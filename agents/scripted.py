"""The scripted agent: cameras -> perception -> planner -> PID -> rotors.

It sees the world only through the time step's observations, its own
calibration (the vehicle's data sheet) and the mission brief (SPEC.md
section 5). It runs in any dm_env loop:

    agent = ScriptedAgent.for_env(env)
    timestep = env.reset()
    while not timestep.last():
      timestep = env.step(agent.step(timestep))
"""

import numpy as np

from agents import control
from agents import perception
from agents import planner as planner_lib

_OBS = 'quadcopter/'
GRAVITY_M_S2 = 9.81


class ScriptedAgent:
  """The paper's system: vision, phase-wise planner, force-checked grasp, PID."""

  def __init__(self, calibration, control_timestep_s,
               planner_parameters=planner_lib.PlannerParameters(),
               gains=control.FlightGains()):
    self._calibration = calibration
    self._dt_s = control_timestep_s
    self.planner = planner_lib.MissionPlanner(calibration, planner_parameters)
    self.controller = control.FlightController(calibration, gains)
    self.reset()

  @classmethod
  def for_env(cls, env, **kwargs):
    """An agent for a morph_tasks environment, with the vehicle's calibration.

    The mission brief arrives with the first time step of each episode.
    """
    return cls(env.task.calibration, env.control_timestep(), **kwargs)

  def reset(self):
    self.planner.reset()
    self.controller.reset()
    self._started = False
    self._last_down_frame = None
    self._last_front_frame = None
    self.reference = None
    self.morph_command_rad = 0.0
    self.payload_mass_estimate_kg = None
    self._integral_before_grasp = None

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
    payload, passage = self.planner.payload, self.planner.passage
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
    position = np.asarray(obs[_OBS + 'position'], float)
    quaternion = np.asarray(obs[_OBS + 'orientation'], float)
    if timestep.first() or not self._started:
      self.reset()
      self.planner.start(time_s, position,
                         planner_lib.MissionBrief.from_observation(
                             obs['mission_brief']))
      self._started = True

    payload_estimate = passage_estimate = None
    if self.planner.wants_down_camera():
      frame = obs[_OBS + 'down_camera']
      if self._is_new_frame(frame, '_last_down_frame'):
        payload_estimate = perception.detect_payload(
            frame, self._calibration.down_camera, position, quaternion)
    if self.planner.wants_front_camera():
      frame = obs[_OBS + 'front_camera']
      if self._is_new_frame(frame, '_last_front_frame'):
        passage_estimate = perception.detect_passage(
            frame, self._calibration.front_camera, position, quaternion)

    tip_forces = np.asarray(obs[_OBS + 'tip_forces'], float)
    phase_before, grasp_before = self.planner.phase, self.planner.grasp.status
    self.morph_command_rad = self.planner.step(
        time_s, payload_estimate, passage_estimate, tip_forces)
    state = self.planner.reference(time_s)
    self.reference = state
    self._handle_load_change(phase_before, grasp_before)

    if self.planner.phase == 'landed':
      return np.zeros(5)
    thrusts = self.controller(
        position, np.asarray(obs[_OBS + 'linear_velocity'], float), quaternion,
        np.asarray(obs[_OBS + 'gyro'], float),
        control.Reference(position=state.position, velocity=state.velocity,
                          acceleration=state.acceleration,
                          yaw_rad=state.yaw_rad),
        self._dt_s)
    return np.append(thrusts, self.morph_command_rad)

  def _handle_load_change(self, phase_before, grasp_before):
    """Keeps the altitude loop from leaping when the payload is let go.

    While the payload hangs from the members the altitude integrator holds
    its weight. When the members open, that share is dropped at once, back
    to what it held before the grasp; the jump in the integrator, times the
    mass, is the agent's estimate of the payload's weight.
    """
    grasp_now = self.planner.grasp.status
    if self.planner.phase == 'grasp' and phase_before != 'grasp':
      self._integral_before_grasp = self.controller.altitude_integral
    if grasp_before == 'holding' and grasp_now == 'open' and (
        self._integral_before_grasp is not None):
      carried = self.controller.altitude_integral - self._integral_before_grasp
      self.payload_mass_estimate_kg = float(
          carried * self.controller.gains.ki_z * self._calibration.mass_kg
          / GRAVITY_M_S2)
      self.controller.altitude_integral = self._integral_before_grasp
      self._integral_before_grasp = None

  def _is_new_frame(self, frame, attribute):
    """Cameras refresh slower than control; run perception on new frames only."""
    previous = getattr(self, attribute)
    if previous is not None and np.array_equal(previous, frame):
      return False
    setattr(self, attribute, np.array(frame, copy=True))
    return True
