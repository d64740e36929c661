"""morph-bench's missions: flights, the split of their time, a profile.

A flight is one scripted mission with vision, timed over `run_episode`
(reset included, building the environment not). The split comes from
instrumented flights: timers are wrapped around the functions from outside
(classes and modules patched for the flight, restored after), so the
product code carries no instrumentation and the plain flights that give the
wall time carry none.
"""

import contextlib
import cProfile
import functools
import io
import pstats
import time

import numpy as np
from dm_control.composer.observation.observable import base as observable_base
from dm_control.composer.observation.observable import mjcf as observable_mjcf

from entities import sensor_observables
from morph_tasks import registry
from morph_tasks import runner

# Components of the mission split, in table order. `sensor_noise` is the
# world's noise models (the observables' corruptors), `task_hooks` includes
# the world's disturbances (applied in the task's hooks); `estimation` is
# the agent's state estimator, `agent_other` the rest of its step (planner,
# grasp, bookkeeping).
SPLIT_COMPONENTS = (
    'physics', 'task_hooks', 'observations', 'sensor_noise', 'camera_render',
    'perception', 'estimation', 'control', 'agent_other', 'reset',
    'composer_other', 'runner_other')


class Clock:
  """Accumulates wall and process CPU time over start/stop intervals."""

  def __init__(self):
    self.wall = self.cpu = 0.0

  def start(self):
    self._wall0, self._cpu0 = time.perf_counter(), time.process_time()

  def stop(self):
    self.wall += time.perf_counter() - self._wall0
    self.cpu += time.process_time() - self._cpu0


class _StopMission(Exception):
  pass


def fly_mission(task_name, seed, conditions='ideal', max_sim_s=None,
                instrument=None):
  """One scripted mission: {wall_s, cpu_s, sim_s, metrics (None if capped),
  env_step_wall_s, env_step_cpu_s, env_steps}.

  The clock runs over `run_episode` (reset included), not over building the
  environment; a second one over each `env.step` (all the environment does
  in a control step: physics, hooks, observations, noise, rendering).
  `instrument(env)`, if given, returns a context manager that the mission
  runs in.
  """
  from agents.scripted import ScriptedAgent  # pylint: disable=g-import-not-at-top
  env = registry.load(task_name, seed=seed, conditions=conditions)
  agent = ScriptedAgent.for_env(env)
  step_clock, env_steps = Clock(), [0]
  environment_class = type(env)

  def timed_step(action):
    step_clock.start()
    try:
      # Looked up at each call, so an instrumented class's step is timed.
      return environment_class.step(env, action)
    finally:
      step_clock.stop()
      env_steps[0] += 1

  env.step = timed_step
  context = instrument(env) if instrument else contextlib.nullcontext()
  last = {}

  def on_step(timestep, agent):
    del agent
    last['time_s'] = float(np.asarray(
        timestep.observation['mission_time']).ravel()[0])
    if max_sim_s is not None and last['time_s'] >= max_sim_s:
      raise _StopMission()

  clock = Clock()
  with context:
    clock.start()
    try:
      metrics = runner.run_episode(env, agent, on_step=on_step).metrics
    except _StopMission:
      metrics = None
    clock.stop()
  env.close()
  return dict(wall_s=clock.wall, cpu_s=clock.cpu, sim_s=last['time_s'],
              metrics=metrics, env_step_wall_s=step_clock.wall / env_steps[0],
              env_step_cpu_s=step_clock.cpu / env_steps[0],
              env_steps=env_steps[0])


class SplitTimer:
  """Exclusive wall time per component of nested, wrapped calls."""

  def __init__(self):
    self.exclusive_s = {}
    self.calls = {}
    self._stack = []  # [start, time spent in wrapped children]

  def wrap(self, component, function):
    stack, exclusive, calls = self._stack, self.exclusive_s, self.calls
    exclusive.setdefault(component, 0.0)
    calls.setdefault(component, 0)
    clock = time.perf_counter

    @functools.wraps(function)
    def timed(*args, **kwargs):
      frame = [clock(), 0.0]
      stack.append(frame)
      try:
        return function(*args, **kwargs)
      finally:
        elapsed = clock() - frame[0]
        stack.pop()
        exclusive[component] += elapsed - frame[1]
        calls[component] += 1
        if stack:
          stack[-1][1] += elapsed

    return timed


@contextlib.contextmanager
def patched(patches):
  """Sets (owner, name) -> value for the block; restores what was there."""
  saved = []
  try:
    for (owner, name), value in patches.items():
      saved.append((owner, name, owner.__dict__.get(name, _MISSING)))
      setattr(owner, name, value)
    yield
  finally:
    for owner, name, value in reversed(saved):
      if value is _MISSING:
        delattr(owner, name)
      else:
        setattr(owner, name, value)


_MISSING = object()


def _instrumentation(timer, env):
  """What to wrap in `env`'s mission, as (owner, name) -> wrapper."""
  from agents import control  # pylint: disable=g-import-not-at-top
  from agents import estimation  # pylint: disable=g-import-not-at-top
  from agents import perception_marker  # pylint: disable=g-import-not-at-top
  from agents import perception_passage  # pylint: disable=g-import-not-at-top
  from agents import perception_payload  # pylint: disable=g-import-not-at-top
  from agents import scripted  # pylint: disable=g-import-not-at-top

  patches = {}

  def wrap(owner, name, component):
    # The attribute as an instance sees it, i.e. resolved through the MRO.
    patches[(owner, name)] = timer.wrap(component, getattr(owner, name))

  # On the classes the env uses (a weakref proxy forwards __class__).
  wrap(env.physics.__class__, 'step', 'physics')
  for hook in ('before_step', 'before_substep', 'after_substep', 'after_step',
               'get_reward', 'get_discount', 'should_terminate_episode'):
    wrap(type(env.task), hook, 'task_hooks')
  updater_class = type(env._observation_updater)  # pylint: disable=protected-access
  for method in ('prepare_for_next_control_step', 'update', 'get_observation'):
    wrap(updater_class, method, 'observations')

  def observation_callable(self, physics, random_state=None):
    # Observable.observation_callable, with the reading and the corruptor
    # timed apart.
    component = ('camera_render' if isinstance(
        self, observable_mjcf.MJCFCamera) else 'observations')
    raw_callable = timer.wrap(component, self._callable(physics))  # pylint: disable=protected-access
    corruptor = self._corruptor  # pylint: disable=protected-access
    if not corruptor:
      return raw_callable
    corruptor = timer.wrap('sensor_noise', corruptor)
    return lambda: corruptor(raw_callable(), random_state=random_state)

  patches[(observable_base.Observable, 'observation_callable')] = (
      observation_callable)

  sensor_callable = sensor_observables.SensorReading.observation_callable

  def sensor_observation_callable(self, physics, random_state=None):
    # SensorReading's own, which hands a noise model the sensors to read in
    # place (`SensorModel.reader`): a corrupted reading is timed whole as
    # sensor noise, its read of a view being next to nothing.
    reading = sensor_callable(self, physics, random_state)
    return timer.wrap('sensor_noise' if self.corruptor else 'observations',
                      reading)

  patches[(sensor_observables.SensorReading, 'observation_callable')] = (
      sensor_observation_callable)
  for module in (perception_payload, perception_passage, perception_marker):
    for name in dir(module):
      if name.startswith('detect_') and callable(getattr(module, name)):
        wrap(module, name, 'perception')
  wrap(estimation.StateEstimator, 'step', 'estimation')
  wrap(control.FlightController, '__call__', 'control')
  wrap(scripted.ScriptedAgent, 'step', 'agent_other')
  wrap(type(env), 'reset', 'reset')
  wrap(type(env), 'step', 'composer_other')
  return patches


def fly_instrumented(task_name, seed, conditions='ideal', max_sim_s=None):
  """A mission with timers around its parts; adds split_s and calls."""
  timer = SplitTimer()
  flight = fly_mission(
      task_name, seed, conditions, max_sim_s,
      instrument=lambda env: patched(_instrumentation(timer, env)))
  split = {c: timer.exclusive_s.get(c, 0.0) for c in SPLIT_COMPONENTS}
  # What no wrapper claimed is the runner's own work (trace, metrics).
  split['runner_other'] = flight['wall_s'] - sum(
      v for c, v in split.items() if c != 'runner_other')
  flight['split_s'] = split
  flight['calls'] = {c: timer.calls.get(c, 0) for c in SPLIT_COMPONENTS
                     if c != 'runner_other'}
  # The timers' own cost, charged mostly to the callers of the timed parts.
  flight['timer_overhead_s'] = (sum(flight['calls'].values())
                                * _timer_overhead_per_call_s())
  return flight


@functools.lru_cache(maxsize=1)
def _timer_overhead_per_call_s(calls=100_000):
  """What wrapping one call adds, measured on an empty function."""
  def empty():
    pass
  timed = SplitTimer().wrap('empty', empty)
  costs = []
  for function in (empty, timed, empty, timed):
    started = time.perf_counter()
    for _ in range(calls):
      function()
    costs.append((time.perf_counter() - started) / calls)
  return max(0.0, (costs[1] + costs[3] - costs[0] - costs[2]) / 2)


def profile_mission(task_name, seed, conditions, max_sim_s=None, top=25,
                    output=None):
  """A flight under cProfile (CPU time): its top functions by own time.

  Returns {cpu_s, sim_s, top: [{function, calls, own_s, cumulative_s}],
  table: pstats' text}. `output`, if given, gets the raw pstats file.
  """
  profiler = cProfile.Profile(time.process_time)
  flight = fly_mission(
      task_name, seed, conditions, max_sim_s,
      instrument=lambda env: _profiling(profiler))
  stats = pstats.Stats(profiler)
  if output:
    stats.dump_stats(output)
  stats.sort_stats('tottime')
  rows = []
  for function in stats.fcn_list[:top]:
    _, calls, own_s, cumulative_s, _ = stats.stats[function]
    filename, line, name = function
    rows.append(dict(function=f'{filename}:{line}({name})', calls=calls,
                     own_s=own_s, cumulative_s=cumulative_s))
  text = io.StringIO()
  pstats.Stats(profiler, stream=text).sort_stats('tottime').print_stats(top)
  return dict(cpu_s=flight['cpu_s'], sim_s=flight['sim_s'], top=rows,
              table=text.getvalue())


@contextlib.contextmanager
def _profiling(profiler):
  profiler.enable()
  try:
    yield
  finally:
    profiler.disable()

