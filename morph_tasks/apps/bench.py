"""morph-bench: how fast the simulation runs, and where a mission's time goes.

    morph-bench                               # paper_box, 3 repetitions
    morph-bench --task=paper_sphere --repetitions=5 --output=bench.json

In one process pinned to one CPU it measures:
  raw      `mujoco.mj_step` on copies of the task's compiled MjModel/MjData,
           at the task's physics step: the limit.
  env      the composer environment stepping uniform random actions with the
           perception cameras off (resets included), in physics steps per
           second, and its ratio to raw. Raw replays the same actions from the
           same start, resetting where the environment's episodes ended, so
           both integrate the same kind of motion. Under the ideal
           conditions, then the same under the `realistic` preset, taking
           turns each repetition, and the realistic step's time over the
           ideal's.
  mission  a full scripted mission with vision: wall time, real-time factor
           (simulated s per wall s) and the split of wall time between
           physics, task hooks, observation updates, camera rendering,
           perception, control, the rest of the agent, resets and the rest.
  memory   the process's peak resident set (getrusage ru_maxrss).

Every figure is the median of --repetitions runs, with min and max, by the
wall clock and by this process's CPU time (on a shared machine the CPU also
runs other processes; CPU time leaves those out, wall time does not). The
split comes from instrumented flights that take turns with the plain ones:
timers are wrapped around the functions from outside (classes and modules
patched for the flight, restored after), so the product code carries no
instrumentation and the plain flights that give the wall time carry none.
"""

import contextlib
import copy
import functools
import json
import os
import platform
import resource
import sys
import time

from absl import app
from absl import flags

from entities import rendering as _rendering  # pylint: disable=unused-import

import mujoco
import numpy as np
from dm_control.composer.observation import updater as updater_lib
from dm_control.composer.observation.observable import base as observable_base
from dm_control.composer.observation.observable import mjcf as observable_mjcf

from morph_tasks import registry
from morph_tasks import runner


def _define_flags():
  """The command line's flags.

  Defined when the app starts, not on import, so that importing this module
  (tests, notebooks) cannot clash with another app's flags (--task).
  """
  return dict(
      task=flags.DEFINE_string('task', 'paper_box', 'Task of the mission and '
                               'of the raw and env measurements.'),
      seed=flags.DEFINE_integer('seed', 0, 'Seed of the environments.'),
      repetitions=flags.DEFINE_integer('repetitions', 3,
                                       'Runs of each measurement.'),
      output=flags.DEFINE_string('output', 'bench.json',
                                 'Where to write JSON.'),
      cpu=flags.DEFINE_integer('cpu', None, 'CPU to pin to (default: the '
                               'highest one this process may use).'),
      env_control_steps=flags.DEFINE_integer(
          'env_control_steps', 2000, 'Control steps of the env measurement '
          '(each is physics_steps_per_control_step physics steps).'),
      mission=flags.DEFINE_bool('mission', True, 'Fly the scripted mission.'),
      mission_max_s=flags.DEFINE_float(
          'mission_max_s', None, 'Stop the mission after this much simulated '
          'time (for quick checks; metrics are then not reported).'))


_FLAGS = {}  # Name -> FlagHolder, once the app has started.

MB = 1024 * 1024
# Components of the mission split, in table order.
SPLIT_COMPONENTS = (
    'physics', 'task_hooks', 'observations', 'camera_render', 'perception',
    'control', 'agent_other', 'reset', 'composer_other', 'runner_other')


# -- Pinning, statistics, memory ----------------------------------------------


def pin_to_cpu(cpu=None):
  """Pins every thread of this process (and those it starts) to one CPU."""
  allowed = sorted(os.sched_getaffinity(0))
  cpu = allowed[-1] if cpu is None else cpu
  if cpu not in allowed:
    raise app.UsageError(f'--cpu={cpu} is not one of the allowed CPUs '
                         f'{allowed}')
  # sched_setaffinity(0) pins only the calling thread; threads that exist
  # already (BLAS pools) need their own call. New threads inherit it.
  for tid in os.listdir('/proc/self/task'):
    with contextlib.suppress(OSError):
      os.sched_setaffinity(int(tid), {cpu})
  os.sched_setaffinity(0, {cpu})
  return cpu


def summary(values):
  values = [float(v) for v in values]
  return dict(median=float(np.median(values)), min=min(values),
              max=max(values), runs=values)


def peak_rss_mb():
  return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / MB


# -- raw mj_step and the composer environment ----------------------------------


def _disable_vision(env):
  for obs in env.task.vehicle.observables.vision:
    obs.enabled = False


def measure_env_and_raw(task_name, seed, control_steps, block_steps=100,
                        conditions='ideal'):
  """The env with random actions (cameras off) and raw mj_step, interleaved.

  The env steps uniform random actions; an episode that ends is reset, and
  the reset counts. Raw replays the same actions on copies of the env's
  compiled model and start state, restoring that state where an env episode
  ended (that copy is not timed), so both integrate the same motion. They
  take turns in blocks of `block_steps` control steps, so a slow patch of a
  shared machine hits both alike. Times are wall clock and this process's
  CPU time (which leaves out time the CPU spent on other processes).
  """
  env = registry.load(task_name, seed=seed, conditions=conditions)
  _disable_vision(env)
  spec = env.action_spec()
  actions = np.random.RandomState(seed).uniform(
      spec.minimum, spec.maximum, size=(control_steps,) + spec.shape)
  env.reset()
  model, start = copy.copy(env.physics.model.ptr), copy.copy(env.physics.data.ptr)
  data = copy.copy(start)
  substeps = env.task.physics_steps_per_control_step
  env_s, raw_s, reset_s, restore_s = _Clock(), _Clock(), _Clock(), _Clock()
  episode_ends = 0
  for block in range(0, control_steps, block_steps):
    block_actions = actions[block:block + block_steps]
    ended = []
    env_s.start()
    for i, action in enumerate(block_actions):
      if env.step(action).last():
        ended.append(i)
        reset_s.start()
        env.reset()
        reset_s.stop()
    env_s.stop()
    episode_ends += len(ended)
    ended = frozenset(ended)
    raw_s.start()
    for i, action in enumerate(block_actions):
      data.ctrl[:] = action
      for _ in range(substeps):
        mujoco.mj_step(model, data)
      if i in ended:
        restore_s.start()
        data = copy.copy(start)
        restore_s.stop()
    raw_s.stop()
  env.close()
  # Restoring raw's state is bookkeeping, not stepping.
  raw_s.wall -= restore_s.wall
  raw_s.cpu -= restore_s.cpu
  physics_steps = control_steps * substeps
  return dict(
      physics_steps=physics_steps, timestep_s=float(model.opt.timestep),
      episodes_ended=episode_ends,
      raw_steps_per_s=physics_steps / raw_s.wall,
      raw_steps_per_cpu_s=physics_steps / raw_s.cpu,
      env_steps_per_s=physics_steps / env_s.wall,
      env_steps_per_cpu_s=physics_steps / env_s.cpu,
      env_steps_per_s_without_resets=physics_steps / (env_s.wall - reset_s.wall),
      mean_reset_ms=1e3 * reset_s.wall / max(1, episode_ends),
      ratio=raw_s.wall / env_s.wall,
      ratio_cpu=raw_s.cpu / env_s.cpu)


class _Clock:
  """Accumulates wall and process CPU time over start/stop intervals."""

  def __init__(self):
    self.wall = self.cpu = 0.0

  def start(self):
    self._wall0, self._cpu0 = time.perf_counter(), time.process_time()

  def stop(self):
    self.wall += time.perf_counter() - self._wall0
    self.cpu += time.process_time() - self._cpu0


# -- The mission ---------------------------------------------------------------


class _StopMission(Exception):
  pass


def fly_mission(task_name, seed, max_sim_s=None, instrument=None):
  """One scripted mission: {wall_s, cpu_s, sim_s, metrics (None if capped)}.

  The clock runs over `run_episode` (reset included), not over building the
  environment. `instrument(env)`, if given, returns a context manager that
  the mission runs in.
  """
  from agents.scripted import ScriptedAgent  # pylint: disable=g-import-not-at-top
  env = registry.load(task_name, seed=seed)
  agent = ScriptedAgent.for_env(env)
  context = instrument(env) if instrument else contextlib.nullcontext()
  last = {}

  def on_step(timestep, agent):
    del agent
    last['time_s'] = float(np.asarray(
        timestep.observation['mission_time']).ravel()[0])
    if max_sim_s is not None and last['time_s'] >= max_sim_s:
      raise _StopMission()

  clock = _Clock()
  with context:
    clock.start()
    try:
      metrics = runner.run_episode(env, agent, on_step=on_step).metrics
    except _StopMission:
      metrics = None
    clock.stop()
  env.close()
  return dict(wall_s=clock.wall, cpu_s=clock.cpu, sim_s=last['time_s'],
              metrics=metrics)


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
def _patched(patches):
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
  for method in ('prepare_for_next_control_step', 'update', 'get_observation'):
    wrap(updater_lib.Updater, method, 'observations')

  original_callable = observable_base.Observable.observation_callable

  def observation_callable(self, physics, random_state=None):
    function = original_callable(self, physics, random_state)
    component = ('camera_render' if isinstance(
        self, observable_mjcf.MJCFCamera) else 'observations')
    return timer.wrap(component, function)

  patches[(observable_base.Observable, 'observation_callable')] = (
      observation_callable)
  for module in (perception_payload, perception_passage, perception_marker):
    for name in dir(module):
      if name.startswith('detect_') and callable(getattr(module, name)):
        wrap(module, name, 'perception')
  wrap(control.FlightController, '__call__', 'control')
  wrap(scripted.ScriptedAgent, 'step', 'agent_other')
  wrap(type(env), 'reset', 'reset')
  wrap(type(env), 'step', 'composer_other')
  return patches


def fly_instrumented(task_name, seed, max_sim_s=None):
  """A mission with timers around its parts; adds split_s and calls."""
  timer = SplitTimer()
  flight = fly_mission(
      task_name, seed, max_sim_s,
      instrument=lambda env: _patched(_instrumentation(timer, env)))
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


# -- Report --------------------------------------------------------------------


def _versions():
  import dm_control  # pylint: disable=g-import-not-at-top
  return dict(python=platform.python_version(), mujoco=mujoco.__version__,
              dm_control=getattr(dm_control, '__version__', None),
              numpy=np.__version__)


def run(task_name, seed, repetitions, control_steps, mission=True,
        mission_max_s=None, cpu=None, log=print):
  """All measurements; returns the report as a dict."""
  pinned = pin_to_cpu(cpu)
  log(f'pinned to CPU {pinned}; {repetitions} repetitions of {task_name}')
  report = dict(
      task=task_name, seed=seed, repetitions=repetitions, cpu=pinned,
      machine=dict(platform=platform.platform(), cpus=os.cpu_count(),
                   mujoco_gl=os.environ.get('MUJOCO_GL'), **_versions()),
      command=' '.join(sys.argv), load_average_at_start=os.getloadavg())
  runs, realistic_runs = [], []
  for _ in range(repetitions):  # Ideal and realistic take turns.
    runs.append(measure_env_and_raw(task_name, seed, control_steps))
    realistic_runs.append(measure_env_and_raw(
        task_name, seed, control_steps, conditions='realistic'))
  report['raw'] = dict(
      physics_steps=runs[0]['physics_steps'],
      timestep_s=runs[0]['timestep_s'],
      steps_per_s=summary(r['raw_steps_per_s'] for r in runs),
      steps_per_cpu_s=summary(r['raw_steps_per_cpu_s'] for r in runs))
  report['env'] = dict(
      physics_steps=runs[0]['physics_steps'],
      episodes_ended=[r['episodes_ended'] for r in runs],
      steps_per_s=summary(r['env_steps_per_s'] for r in runs),
      steps_per_cpu_s=summary(r['env_steps_per_cpu_s'] for r in runs),
      steps_per_s_without_resets=summary(
          r['env_steps_per_s_without_resets'] for r in runs),
      mean_reset_ms=summary(r['mean_reset_ms'] for r in runs),
      ratio_to_raw=summary(r['ratio'] for r in runs),
      ratio_to_raw_cpu=summary(r['ratio_cpu'] for r in runs))
  # Step time under realistic conditions over the ideal one's, each
  # repetition's pair (the same actions, the same seed). The random flights
  # part ways (rotor lag, calibration error, wind), and a flight's contacts
  # set much of mj_step's cost: raw mj_step replaying the realistic flight,
  # and the env's ratio to it, tell the motion's share from the conditions'.
  report['env_realistic'] = dict(
      conditions='realistic',
      episodes_ended=[r['episodes_ended'] for r in realistic_runs],
      raw_steps_per_s=summary(r['raw_steps_per_s'] for r in realistic_runs),
      ratio_to_raw=summary(r['ratio'] for r in realistic_runs),
      ratio_to_raw_cpu=summary(r['ratio_cpu'] for r in realistic_runs),
      steps_per_s=summary(r['env_steps_per_s'] for r in realistic_runs),
      steps_per_cpu_s=summary(
          r['env_steps_per_cpu_s'] for r in realistic_runs),
      steps_per_s_without_resets=summary(
          r['env_steps_per_s_without_resets'] for r in realistic_runs),
      step_time_to_ideal=summary(
          ideal['env_steps_per_s'] / realistic['env_steps_per_s']
          for ideal, realistic in zip(runs, realistic_runs)),
      step_time_to_ideal_cpu=summary(
          ideal['env_steps_per_cpu_s'] / realistic['env_steps_per_cpu_s']
          for ideal, realistic in zip(runs, realistic_runs)))
  report['peak_rss_mb_after_raw_and_env'] = peak_rss_mb()

  if mission:
    # A short flight first, so one-time costs (imports and first calls in
    # the agent's libraries) fall outside the measured ones.
    fly_mission(task_name, seed, max_sim_s=1.0)
    # Plain and instrumented flights take turns, as raw and env do.
    plain, instrumented = [], []
    for _ in range(repetitions):
      plain.append(fly_mission(task_name, seed, mission_max_s))
      instrumented.append(fly_instrumented(task_name, seed, mission_max_s))
    metrics = plain[0]['metrics']
    report['mission'] = dict(
        task=task_name, sim_s=plain[0]['sim_s'], capped_at_s=mission_max_s,
        wall_s=summary(f['wall_s'] for f in plain),
        cpu_s=summary(f['cpu_s'] for f in plain),
        real_time_factor=summary(f['sim_s'] / f['wall_s'] for f in plain),
        real_time_factor_cpu=summary(f['sim_s'] / f['cpu_s'] for f in plain),
        split_s=summary_dict({c: [f['split_s'][c] for f in instrumented]
                              for c in SPLIT_COMPONENTS}),
        split_fraction=summary_dict(
            {c: [f['split_s'][c] / f['wall_s'] for f in instrumented]
             for c in SPLIT_COMPONENTS}),
        instrumented_wall_s=summary(f['wall_s'] for f in instrumented),
        timer_overhead_s=summary(f['timer_overhead_s'] for f in instrumented),
        calls=instrumented[0]['calls'],
        same_metrics_every_run=len({
            json.dumps(f['metrics'], sort_keys=True, default=str)
            for f in plain + instrumented}) == 1,
        metrics=metrics)
  report['peak_rss_mb'] = peak_rss_mb()
  report['load_average_at_end'] = os.getloadavg()
  return report


def summary_dict(values_by_key):
  return {k: summary(v) for k, v in values_by_key.items()}


def format_table(report):
  """A short plain-text table of the figures that count."""
  lines = []

  def row(label, stats, unit='', scale=1.0, digits=0):
    fmt = f'{{:,.{digits}f}}'
    lines.append(f'{label:<34} {fmt.format(stats["median"] * scale):>12}'
                 f'  [{fmt.format(stats["min"] * scale)} .. '
                 f'{fmt.format(stats["max"] * scale)}] {unit}')

  lines.append(f'morph-bench: {report["task"]}, CPU {report["cpu"]}, '
               f'{report["repetitions"]} repetitions (median [min .. max])')
  row('raw mj_step', report['raw']['steps_per_s'], 'steps/s')
  env = report['env']
  row('env, random actions, no cameras', env['steps_per_s'], 'steps/s')
  row('  without resets', env['steps_per_s_without_resets'], 'steps/s')
  row('  mean reset', env['mean_reset_ms'], 'ms', digits=2)
  row('  env / raw (wall)', env['ratio_to_raw'], '', digits=3)
  row('  env / raw (CPU time)', env['ratio_to_raw_cpu'], '', digits=3)
  realistic = report['env_realistic']
  row('env, realistic conditions', realistic['steps_per_s'], 'steps/s')
  row('  step time realistic / ideal', realistic['step_time_to_ideal'], '',
      digits=3)
  row('  the same in CPU time', realistic['step_time_to_ideal_cpu'], '',
      digits=3)
  row('  raw mj_step, realistic flight', realistic['raw_steps_per_s'],
      'steps/s')
  row('  env / raw (CPU time)', realistic['ratio_to_raw_cpu'], '', digits=3)
  mission = report.get('mission')
  if mission:
    metrics = mission['metrics'] or {}
    lines.append(f'mission {mission["task"]}: {mission["sim_s"]:.2f} s '
                 f'simulated, success={metrics.get("success")}')
    row('  wall', mission['wall_s'], 's', digits=2)
    row('  real-time factor (wall)', mission['real_time_factor'], 'x',
        digits=1)
    row('  real-time factor (CPU time)', mission['real_time_factor_cpu'], 'x',
        digits=1)
    lines.append(
        f'  split of an instrumented flight '
        f'({mission["instrumented_wall_s"]["median"]:.2f} s, of which '
        f'~{mission["timer_overhead_s"]["median"]:.2f} s the timers\' own):')
    for component in SPLIT_COMPONENTS:
      share = mission['split_fraction'][component]['median']
      row(f'    {component} ({100 * share:.0f}%)',
          mission['split_s'][component], 's', digits=3)
  lines.append(f'{"peak memory (ru_maxrss)":<34} '
               f'{report["peak_rss_mb"]:>12.0f}  MB')
  load = ' '.join(f'{v:.2f}' for v in report['load_average_at_start'])
  lines.append(f'load average at start: {load}')
  return '\n'.join(lines)


def main(argv):
  if len(argv) > 1:
    raise app.UsageError(f'unexpected arguments: {argv[1:]}')
  values = {name: holder.value for name, holder in _FLAGS.items()}
  if values['repetitions'] < 1 or values['env_control_steps'] < 1:
    raise app.UsageError('--repetitions and --env_control_steps must be >= 1')
  if values['task'] not in registry.ALL:
    raise app.UsageError(f'--task must be a task name, one of {registry.ALL}')
  report = run(values['task'], values['seed'], values['repetitions'],
               values['env_control_steps'], mission=values['mission'],
               mission_max_s=values['mission_max_s'], cpu=values['cpu'])
  output = values['output']
  directory = os.path.dirname(os.path.abspath(output))
  os.makedirs(directory, exist_ok=True)
  with open(output + '.part', 'w') as f:
    json.dump(report, f, indent=2)
    f.write('\n')
  os.replace(output + '.part', output)
  print(format_table(report))
  print(f'wrote {os.path.abspath(output)}')


def run_main():
  if not _FLAGS:
    _FLAGS.update(_define_flags())
  app.run(main)


if __name__ == '__main__':
  run_main()
