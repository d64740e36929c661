"""morph-bench's environment measurement: the composer env beside raw mj_step.

`measure_env_and_raw` steps the env with random actions (cameras off) under
one or more conditions presets and replays the same actions with raw
`mujoco.mj_step`, all taking turns in blocks (bench.py's module docstring
says what the figures mean). `measure_hover` flies every preset on the same
hover flight, so their step times compare like for like.
"""

import copy

import mujoco
import numpy as np
from dm_control import mjcf

from morph_tasks import registry
from morph_tasks.apps import bench_mission

# The hover flight's set points: a new one each second, drawn in this box
# (m) over the paper arena's floor, clear of its barrier.
HOVER_SET_POINT_S = 1.0
HOVER_BOX_M = ((-0.5, -1.0, 0.8), (1.5, 1.0, 1.6))


def _disable_vision(env):
  for obs in env.task.vehicle.observables.vision:
    obs.enabled = False


def measure_env_and_raw(task_name, seed, control_steps, block_steps=50,
                        conditions=('ideal',)):
  """The env with random actions (cameras off) and raw mj_step, interleaved.

  For each of `conditions` (preset names), an env steps the same uniform
  random actions; an episode that ends is reset, and the reset counts. Raw
  replays each env's actions on copies of its compiled model and start
  state, restoring that state where an env episode ended (that copy is not
  timed), so both integrate the same motion. All of them take turns in
  blocks of `block_steps` control steps, so a slow patch of a shared machine
  hits every condition and raw alike: the ratio of two conditions' step
  times is measured in the same seconds. Times are wall clock and this
  process's CPU time (which leaves out time the CPU spent on other
  processes). Returns {condition: figures}.
  """
  runs = {name: _EnvAndRaw(task_name, seed, name) for name in conditions}
  spec = next(iter(runs.values())).env.action_spec()
  actions = np.random.RandomState(seed).uniform(
      spec.minimum, spec.maximum, size=(control_steps,) + spec.shape)
  for block in range(0, control_steps, block_steps):
    for run in runs.values():
      run.block(actions[block:block + block_steps])
  return {name: run.close(control_steps) for name, run in runs.items()}


class _EnvAndRaw:
  """One condition's env and its raw replay, stepped a block at a time."""

  def __init__(self, task_name, seed, conditions):
    self.env = registry.load(task_name, seed=seed, conditions=conditions)
    _disable_vision(self.env)
    self.env.reset()
    self._model = copy.copy(self.env.physics.model.ptr)
    self._start = copy.copy(self.env.physics.data.ptr)
    self._data = copy.copy(self._start)
    self._substeps = self.env.task.physics_steps_per_control_step
    self._env_s, self._raw_s, self._reset_s, self._restore_s = (
        bench_mission.Clock() for _ in range(4))
    self._episode_ends = 0
    # Constraint rows (contacts, limits) summed over control steps: they set
    # much of mj_step's cost, and the env's flight and raw's replay of its
    # actions (without the world's disturbances) part ways.
    self._env_rows = self._raw_rows = 0

  def block(self, block_actions):
    env, ended = self.env, []
    env_rows = 0
    self._env_s.start()
    for i, action in enumerate(block_actions):
      timestep = env.step(action)
      env_rows += env.physics.data.ptr.nefc
      if timestep.last():
        ended.append(i)
        self._reset_s.start()
        env.reset()
        self._reset_s.stop()
    self._env_s.stop()
    self._env_rows += env_rows
    self._episode_ends += len(ended)
    ended = frozenset(ended)
    model, data = self._model, self._data
    raw_rows = 0
    self._raw_s.start()
    for i, action in enumerate(block_actions):
      data.ctrl[:] = action
      for _ in range(self._substeps):
        mujoco.mj_step(model, data)
      raw_rows += data.nefc
      if i in ended:
        self._restore_s.start()
        data = copy.copy(self._start)
        self._restore_s.stop()
    self._raw_s.stop()
    self._raw_rows += raw_rows
    self._data = data

  def close(self, control_steps):
    self.env.close()
    env_s, raw_s, reset_s = self._env_s, self._raw_s, self._reset_s
    # Restoring raw's state is bookkeeping, not stepping.
    raw_s.wall -= self._restore_s.wall
    raw_s.cpu -= self._restore_s.cpu
    physics_steps = control_steps * self._substeps
    return dict(
        physics_steps=physics_steps, timestep_s=float(self._model.opt.timestep),
        episodes_ended=self._episode_ends,
        env_constraint_rows=self._env_rows / control_steps,
        raw_constraint_rows=self._raw_rows / control_steps,
        raw_steps_per_s=physics_steps / raw_s.wall,
        raw_steps_per_cpu_s=physics_steps / raw_s.cpu,
        env_steps_per_s=physics_steps / env_s.wall,
        env_steps_per_cpu_s=physics_steps / env_s.cpu,
        env_steps_per_s_without_resets=(
            physics_steps / (env_s.wall - reset_s.wall)),
        mean_reset_ms=1e3 * reset_s.wall / max(1, self._episode_ends),
        ratio=raw_s.wall / env_s.wall,
        ratio_cpu=raw_s.cpu / env_s.cpu)


def measure_hover(task_name, seed, control_steps, block_steps=50,
                  conditions=('ideal', 'realistic')):
  """Every preset flying the same hover flight (cameras off), interleaved.

  The random flights of `measure_env_and_raw` go different ways under
  different presets (rotor lag, wind and calibration error steer them into
  different contacts), so their step times hold different physics. Here
  each env is flown by the project's flight controller on the simulator's
  true state (a benchmark's pilot, not the agent) to the same set points, a
  new one every `HOVER_SET_POINT_S` drawn from `seed`; the vehicle stays
  clear of the floor and the barrier, so the presets' flights carry about
  the same constraint rows, and their step times differ by what the
  conditions cost. Only `env.step` is timed; blocks of `block_steps`
  control steps take turns as in `measure_env_and_raw`. Returns
  {condition: {steps_per_s, steps_per_cpu_s, constraint_rows,
  episodes_ended}}.
  """
  flights = {name: _Hover(task_name, seed, name) for name in conditions}
  steps_per_set_point = max(1, round(
      HOVER_SET_POINT_S / next(iter(flights.values())).control_timestep_s))
  low, high = HOVER_BOX_M
  set_points = np.random.RandomState(seed).uniform(
      low, high, size=(-(-control_steps // steps_per_set_point), 3))
  targets = np.repeat(set_points, steps_per_set_point, axis=0)[:control_steps]
  for block in range(0, control_steps, block_steps):
    for flight in flights.values():
      flight.block(targets[block:block + block_steps])
  return {name: flight.close(control_steps)
          for name, flight in flights.items()}


class _Hover:
  """One preset's env flown to set points on its true state."""

  def __init__(self, task_name, seed, conditions):
    from agents import control  # pylint: disable=g-import-not-at-top
    self._control = control
    self.env = registry.load(task_name, seed=seed, conditions=conditions)
    _disable_vision(self.env)
    self.env.reset()
    self.control_timestep_s = float(self.env.control_timestep())
    self._controller = control.FlightController(self.env.task.calibration)
    joint = self.env.physics.bind(
        mjcf.get_frame_freejoint(self.env.task.vehicle.mjcf_model))
    self._qpos = slice(int(joint.qposadr), int(joint.qposadr) + 7)
    self._qvel = slice(int(joint.dofadr), int(joint.dofadr) + 6)
    spec = self.env.action_spec()
    self._minimum, self._maximum = spec.minimum, spec.maximum
    self._action = np.zeros(spec.shape)
    self._clock = bench_mission.Clock()
    self._rows = self._episode_ends = 0

  def block(self, targets):
    env, data = self.env, self.env.physics.data.ptr
    for target in targets:
      # A free joint: world position and quaternion; world linear velocity
      # and body-frame angular velocity (the gyro's frame).
      qpos, qvel = data.qpos[self._qpos], data.qvel[self._qvel]
      thrusts_n = self._controller(
          qpos[:3].copy(), qvel[:3].copy(), qpos[3:].copy(), qvel[3:].copy(),
          self._control.Reference(target), self.control_timestep_s)
      self._action[:4] = thrusts_n
      action = np.clip(self._action, self._minimum, self._maximum)
      self._clock.start()
      timestep = env.step(action)
      self._clock.stop()
      self._rows += data.nefc
      if timestep.last():
        self._episode_ends += 1
        env.reset()
        self._controller.reset()
        data = env.physics.data.ptr

  def close(self, control_steps):
    self.env.close()
    physics_steps = control_steps * self.env.task.physics_steps_per_control_step
    return dict(steps_per_s=physics_steps / self._clock.wall,
                steps_per_cpu_s=physics_steps / self._clock.cpu,
                constraint_rows=self._rows / control_steps,
                episodes_ended=self._episode_ends)
