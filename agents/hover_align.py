"""Hover-and-align over the payload: a Gymnasium sub-task for learning agents.

The learner steers; the project's PID flight controller flies. Each action is
a horizontal position set point, relative to where the vehicle says it is,
that `control.FlightController` holds at a fixed height for a few control
steps; the members stay open. What the learner sees are the environment's
observations only (SPEC.md section 5): its own pose sensors, the mission
brief and, in the camera variant, the down camera's picture. The reward is
the task's and comes from the simulator's ground truth: how far the
vehicle's centre of mass is, horizontally, from the payload.

Needs the `learning` extra (gymnasium; stable-baselines3 to train).
"""

import cv2
import gymnasium
import numpy as np
from gymnasium import spaces

import morph_tasks
from agents import control

_OBS = 'quadcopter/'
# Episodes end no later than this (s): 2 m to the paper's pickup at about
# 0.8 m/s (the PID's pace for a 0.5 m set point), with time to settle.
EPISODE_S = 8.0
HOVER_HEIGHT_M = 1.0  # Above the grasp height: the members clear the payload.
MAX_SETPOINT_OFFSET_M = 0.5  # Within the PID's 0.6 m error clip.
ACTION_REPEAT = 5  # Control steps per action: 10 Hz at the 50 Hz control step.
IMAGE_SHAPE = (48, 64, 3)  # The down camera's 96 x 128 picture, halved.
CRASH_PENALTY = 10.0
# Layout of the 'state' vector.
STATE_FIELDS = ('pickup_offset_x_m', 'pickup_offset_y_m', 'height_m',
                'velocity_x_m_s', 'velocity_y_m_s', 'velocity_z_m_s',
                'quat_w', 'quat_x', 'quat_y', 'quat_z',
                'gyro_x_rad_s', 'gyro_y_rad_s', 'gyro_z_rad_s')


class HoverAlignEnv(gymnasium.Env):
  """Fly from the start to hover over the payload, steering a PID's set point.

  Action: Box(-1, 1, (2,)), the horizontal set point relative to the
  vehicle's measured position, in units of `max_setpoint_offset_m`. The set
  point's height is `hover_height_m` and its yaw zero; the PID holds it for
  `action_repeat` control steps (one action is 0.1 s by default).

  Observation: with `camera=False`, Box of `STATE_FIELDS`: the nominal
  pickup of the mission brief relative to the measured position (x, y), the
  measured height, the velocity, the orientation quaternion and the gyro's
  rates. With `camera=True`, a Dict of that vector ('state') and the down
  camera's picture at `IMAGE_SHAPE` ('image', uint8, refreshed at the
  camera's own rate).

  Reward: minus the true horizontal distance (m) between the vehicle's
  centre of mass and the payload after each action; a crash (the task's
  tilt or floor-contact failure) ends the episode with -`CRASH_PENALTY`.

  Episode end: terminated on a crash; truncated after `episode_s`. `info`
  carries 'distance_m' after each action.

  Args:
    task: a name of `morph_tasks.ALL` (the paper's box by default).
    camera: whether the observation holds the down camera's picture.
    seed: seed of the world's draws (None: fresh entropy); `reset(seed=)`
      reseeds.
    episode_s, hover_height_m, max_setpoint_offset_m, action_repeat: see the
      module's constants.
    **overrides: world overrides, as `morph_tasks.load` takes them.

  Version: v0, the first.
  """

  metadata = {'render_modes': []}

  def __init__(self, task='paper_box', camera=False, seed=None,
               episode_s=EPISODE_S, hover_height_m=HOVER_HEIGHT_M,
               max_setpoint_offset_m=MAX_SETPOINT_OFFSET_M,
               action_repeat=ACTION_REPEAT, **overrides):
    _check_positive('episode_s', episode_s, 600.0)
    _check_positive('hover_height_m', hover_height_m, 3.0)
    _check_positive('max_setpoint_offset_m', max_setpoint_offset_m, 0.6)
    if not isinstance(action_repeat, int) or not 1 <= action_repeat <= 50:
      raise ValueError(f'action_repeat={action_repeat!r} must be an integer '
                       'in [1, 50]')
    self._env = morph_tasks.load(task, seed=seed, **overrides)
    vehicle = self._env.task.vehicle
    # Pictures nobody looks at cost most of a step: render only the one used.
    for obs in vehicle.observables.vision:
      obs.enabled = False
    vehicle.observables.down_camera.enabled = camera
    self._camera = camera
    self._controller = control.FlightController(self._env.task.calibration)
    self._control_dt_s = self._env.control_timestep()
    self._hover_height_m = float(hover_height_m)
    self._max_offset_m = float(max_setpoint_offset_m)
    self._action_repeat = action_repeat
    self._max_actions = int(round(
        episode_s / (action_repeat * self._control_dt_s)))
    self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
    state = spaces.Box(-np.inf, np.inf, (len(STATE_FIELDS),), np.float32)
    self.observation_space = (spaces.Dict(
        {'state': state,
         'image': spaces.Box(0, 255, IMAGE_SHAPE, np.uint8)})
                              if camera else state)
    self._timestep = None
    self._actions_taken = 0

  @property
  def composer_env(self):
    """The wrapped `composer.Environment`."""
    return self._env

  def reset(self, *, seed=None, options=None):
    super().reset(seed=seed)
    if seed is not None:
      self._env.random_state.seed(seed)
    self._controller.reset()
    self._timestep = self._env.reset()
    self._actions_taken = 0
    return self._observation(), {}

  def step(self, action):
    if self._timestep is None:
      raise RuntimeError('call reset() before step()')
    offset_m = np.clip(np.asarray(action, float).reshape(2), -1.0, 1.0) * (
        self._max_offset_m)
    obs = self._timestep.observation
    setpoint = np.append(obs[_OBS + 'position'][:2] + offset_m,
                         self._hover_height_m)
    reference = control.Reference(position=setpoint)
    for _ in range(self._action_repeat):
      obs = self._timestep.observation
      thrusts = self._controller(
          obs[_OBS + 'position'], obs[_OBS + 'linear_velocity'],
          obs[_OBS + 'orientation'], obs[_OBS + 'gyro'], reference,
          self._control_dt_s)
      self._timestep = self._env.step(np.append(thrusts, 0.0))
      if self._timestep.last():
        break
    self._actions_taken += 1
    task = self._env.task
    com, payload = task.log.last('com'), task.log.last('payload')
    distance_m = float(np.hypot(*(com[:2] - payload[:2])))
    crashed = task.progress.crashed
    reward = -CRASH_PENALTY if crashed else -distance_m
    truncated = not crashed and (self._actions_taken >= self._max_actions
                                 or self._timestep.last())
    return (self._observation(), reward, crashed, truncated,
            {'distance_m': distance_m})

  def _observation(self):
    obs = self._timestep.observation
    position = obs[_OBS + 'position']
    pickup_xy = obs['mission_brief'][:2]
    state = np.concatenate([
        pickup_xy - position[:2], position[2:3], obs[_OBS + 'linear_velocity'],
        obs[_OBS + 'orientation'], obs[_OBS + 'gyro']]).astype(np.float32)
    if not self._camera:
      return state
    height, width, _ = IMAGE_SHAPE
    image = cv2.resize(obs[_OBS + 'down_camera'], (width, height),
                       interpolation=cv2.INTER_AREA)
    return {'state': state, 'image': image}


def _check_positive(name, value, high):
  if not 0.0 < value <= high:
    raise ValueError(f'{name}={value!r} is out of range: allowed (0, {high}]')
