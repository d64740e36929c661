"""morph-bench: how fast the simulation runs, and where a mission's time goes.

    morph-bench                               # paper_box, 3 repetitions
    morph-bench --task=paper_sphere --repetitions=5 --output=bench.json
    morph-bench --missions=realistic --sweep_trials=0   # a quick look

In one run, the ideal world beside the realistic one (conditions presets,
SPEC.md section 8). Pinned to one CPU it measures:
  raw      `mujoco.mj_step` on copies of the task's compiled MjModel/MjData,
           at the task's physics step: the limit.
  env      the composer environment stepping uniform random actions with the
           perception cameras off (resets included), in physics steps per
           second, and its ratio to raw. Raw replays the same actions from the
           same start, resetting where the environment's episodes ended, so
           both integrate the same kind of motion. Under the ideal
           conditions, then the same under the `realistic` preset (whose raw
           steps the realistic model: fluid drag, rotor lag), the two
           taking turns in blocks of 50 control steps (so a slow patch of the
           machine hits both alike), and the realistic step's time over the
           ideal's. The constraint rows a step (contacts, limits) of each
           flight are shown: they set much of mj_step's cost, and the random
           flights part ways (rotor lag, wind, disturbances), so the ratio
           holds the flights' physics as well as the conditions' Python.
  hover    like for like: the ideal and the realistic env flying the same
           hover flight (the flight controller on the true state, a new set
           point every second, cameras off), their constraint rows about
           equal, taking turns in blocks; the realistic step's time over the
           ideal's.
  missions a full scripted mission with vision under each of --missions
           (`ideal`, `realistic`, and `realistic_cameras_10_5_hz`: realistic
           with the down camera at 10 Hz and the front camera at 5 Hz, four
           times the frames of the presets' 2.5 and 1.25 Hz):
           wall time, real-time factor (simulated s per wall s) and the split
           of wall time between physics, task hooks (the world's
           disturbances among them), observation updates, sensor noise,
           camera rendering, perception, control, the rest of the agent,
           resets and the rest.
  profile  one flight under --profile_conditions in cProfile (CPU time): the
           functions with the most time of their own (--profile_output gets
           the pstats file).
  memory   the process's peak resident set (getrusage ru_maxrss).
  sweep    `morph-sweep --task=random_any --conditions=realistic
           --workers=2` for --sweep_trials trials, on every CPU this process
           was given (not pinned): missions an hour over the whole command,
           start-up included.

Every figure is the median of --repetitions runs, with min and max, by the
wall clock and by this process's CPU time (on a shared machine the CPU also
runs other processes; CPU time leaves those out, wall time does not); the
load average at the start and at the end says how shared the machine was.
The split comes from instrumented flights that take turns with the plain
ones (bench_mission.py).
"""

import contextlib
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time

from absl import app
from absl import flags

from entities import rendering as _rendering  # pylint: disable=unused-import

import mujoco
import numpy as np

from morph_tasks import conditions as conditions_lib
from morph_tasks import registry
from morph_tasks.apps import bench_env
from morph_tasks.apps import bench_mission

# The missions --missions may name: label -> conditions.
MISSION_CONDITIONS = {
    'ideal': 'ideal',
    'realistic': 'realistic',
    'realistic_cameras_10_5_hz': dict(base='realistic', down_camera_hz=10.0,
                                      front_camera_hz=5.0),
}
# Issue 8 and 11's bars, printed beside the figures they judge.
BARS = dict(
    env_to_raw=0.5, realistic_step_to_ideal=1.3, peak_rss_mb=600,
    real_time_factor=dict(realistic=30, realistic_cameras_10_5_hz=15),
    sweep_missions_per_hour=4000)


def _define_flags():
  """The command line's flags.

  Defined when the app starts, not on import, so that importing this module
  (tests, notebooks) cannot clash with another app's flags (--task).
  """
  return dict(
      task=flags.DEFINE_string('task', 'paper_box', 'Task of the missions and '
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
      missions=flags.DEFINE_list(
          'missions', list(MISSION_CONDITIONS),
          f'Missions to fly, any of {", ".join(MISSION_CONDITIONS)} (empty: '
          'none).'),
      mission_max_s=flags.DEFINE_float(
          'mission_max_s', None, 'Stop the missions after this much simulated '
          'time (for quick checks; metrics are then not reported).'),
      profile_conditions=flags.DEFINE_string(
          'profile_conditions', 'realistic', 'Conditions preset of the '
          'profiled flight (empty: no profile).'),
      profile_output=flags.DEFINE_string(
          'profile_output', None, 'Where to write the profile\'s pstats file '
          '(default: none).'),
      sweep_trials=flags.DEFINE_integer(
          'sweep_trials', 20, 'Trials of the sweep measurement (0: none).'),
      sweep_workers=flags.DEFINE_integer('sweep_workers', 2,
                                         'Workers of the sweep.'),
      sweep_repetitions=flags.DEFINE_integer(
          'sweep_repetitions', 1, 'Runs of the sweep measurement.'))


_FLAGS = {}  # Name -> FlagHolder, once the app has started.

MB = 1024 * 1024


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


def summary_dict(values_by_key):
  return {k: summary(v) for k, v in values_by_key.items()}


def peak_rss_mb():
  return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / MB


# -- The env measurement (bench_env.py), as the report shows it ---------------


def _env_section(runs, conditions):
  return dict(
      conditions=conditions,
      physics_steps=runs[0]['physics_steps'],
      episodes_ended=[r['episodes_ended'] for r in runs],
      constraint_rows=summary(r['env_constraint_rows'] for r in runs),
      raw_constraint_rows=summary(r['raw_constraint_rows'] for r in runs),
      raw_steps_per_s=summary(r['raw_steps_per_s'] for r in runs),
      raw_steps_per_cpu_s=summary(r['raw_steps_per_cpu_s'] for r in runs),
      steps_per_s=summary(r['env_steps_per_s'] for r in runs),
      steps_per_cpu_s=summary(r['env_steps_per_cpu_s'] for r in runs),
      steps_per_s_without_resets=summary(
          r['env_steps_per_s_without_resets'] for r in runs),
      mean_reset_ms=summary(r['mean_reset_ms'] for r in runs),
      ratio_to_raw=summary(r['ratio'] for r in runs),
      ratio_to_raw_cpu=summary(r['ratio_cpu'] for r in runs))


# -- Missions ------------------------------------------------------------------


def measure_missions(task_name, seed, labels, repetitions, max_sim_s):
  """{label: the mission section}; plain and instrumented flights alternate.

  Each repetition flies every mission once plain, once instrumented, so a
  slow patch of a shared machine hits all of them alike.
  """
  fly, fly_instrumented = (bench_mission.fly_mission,
                           bench_mission.fly_instrumented)
  # A short flight first, so one-time costs (imports and first calls in the
  # agent's libraries) fall outside the measured ones.
  fly(task_name, seed, MISSION_CONDITIONS[labels[0]], max_sim_s=1.0)
  plain = {label: [] for label in labels}
  instrumented = {label: [] for label in labels}
  for _ in range(repetitions):
    for label in labels:
      conditions = MISSION_CONDITIONS[label]
      plain[label].append(fly(task_name, seed, conditions, max_sim_s))
      instrumented[label].append(
          fly_instrumented(task_name, seed, conditions, max_sim_s))
  sections = {label: _mission_section(task_name, label, plain[label],
                                      instrumented[label], max_sim_s)
              for label in labels}
  if 'ideal' in labels and 'realistic' in labels:
    # The environment's step in the realistic mission over the ideal one's,
    # each repetition's pair.
    pairs = list(zip(plain['ideal'], plain['realistic']))
    sections['realistic']['env_step_to_ideal'] = summary(
        r['env_step_wall_s'] / i['env_step_wall_s'] for i, r in pairs)
    sections['realistic']['env_step_to_ideal_cpu'] = summary(
        r['env_step_cpu_s'] / i['env_step_cpu_s'] for i, r in pairs)
  return sections


def _mission_section(task_name, label, plain, instrumented, max_sim_s):
  components = bench_mission.SPLIT_COMPONENTS
  metrics = plain[0]['metrics']
  return dict(
      task=task_name, conditions=_applied(MISSION_CONDITIONS[label]),
      sim_s=plain[0]['sim_s'], capped_at_s=max_sim_s,
      wall_s=summary(f['wall_s'] for f in plain),
      cpu_s=summary(f['cpu_s'] for f in plain),
      real_time_factor=summary(f['sim_s'] / f['wall_s'] for f in plain),
      real_time_factor_cpu=summary(f['sim_s'] / f['cpu_s'] for f in plain),
      env_step_ms=summary(1e3 * f['env_step_wall_s'] for f in plain),
      env_step_cpu_ms=summary(1e3 * f['env_step_cpu_s'] for f in plain),
      split_s=summary_dict({c: [f['split_s'][c] for f in instrumented]
                            for c in components}),
      split_fraction=summary_dict(
          {c: [f['split_s'][c] / f['wall_s'] for f in instrumented]
           for c in components}),
      instrumented_wall_s=summary(f['wall_s'] for f in instrumented),
      timer_overhead_s=summary(f['timer_overhead_s'] for f in instrumented),
      calls=instrumented[0]['calls'],
      same_metrics_every_run=len({
          json.dumps(f['metrics'], sort_keys=True, default=str)
          for f in plain + instrumented}) == 1,
      metrics=metrics)


def _applied(conditions):
  """A mission's conditions as JSON: the preset and the fields changed."""
  if isinstance(conditions, str):
    return dict(base=conditions)
  return dict(conditions)


# -- The sweep -----------------------------------------------------------------


def measure_sweep(trials, workers, seed, cpus, task='random_any',
                  conditions='realistic', timeout_s=3600):
  """One `morph-sweep` on `cpus`, timed from launch to exit."""
  with tempfile.TemporaryDirectory(prefix='morph_bench_sweep_') as directory:
    output = os.path.join(directory, 'sweep.jsonl')
    command = [sys.executable, '-m', 'morph_tasks.apps.sweep',
               f'--task={task}', f'--conditions={conditions}',
               f'--trials={trials}', f'--workers={workers}', f'--seed={seed}',
               f'--output={output}']
    started = time.perf_counter()
    # This process is pinned to one CPU; the sweep gets the ones it was
    # given.
    completed = subprocess.run(
        command, capture_output=True, text=True, timeout=timeout_s,
        check=False, preexec_fn=lambda: os.sched_setaffinity(0, cpus))
    wall_s = time.perf_counter() - started
    if completed.returncode != 0:
      raise RuntimeError(f'{" ".join(command)} failed '
                         f'({completed.returncode}): '
                         f'{completed.stderr[-2000:]}')
    with open(output) as f:
      rows = [json.loads(line) for line in f]
  trial_wall_s = [row['wall_time_s'] for row in rows
                  if row['wall_time_s'] is not None]
  return dict(
      command=' '.join(command[1:]).replace(output, 'FILE.jsonl'),
      wall_s=wall_s, trials=len(rows),
      successes=sum(bool(row['metrics']['success']) for row in rows),
      errors=sum(row['error'] is not None for row in rows),
      missions_per_hour=3600 * len(rows) / wall_s,
      median_trial_wall_s=float(np.median(trial_wall_s)))


# -- Report --------------------------------------------------------------------


def _versions():
  import dm_control  # pylint: disable=g-import-not-at-top
  return dict(python=platform.python_version(), mujoco=mujoco.__version__,
              dm_control=getattr(dm_control, '__version__', None),
              numpy=np.__version__)


def run(task_name, seed, repetitions, control_steps,
        missions=tuple(MISSION_CONDITIONS), mission_max_s=None, cpu=None,
        profile_conditions='realistic', profile_output=None, sweep_trials=0,
        sweep_workers=2, sweep_repetitions=1, log=print):
  """All measurements; returns the report as a dict."""
  all_cpus = sorted(os.sched_getaffinity(0))
  pinned = pin_to_cpu(cpu)
  log(f'pinned to CPU {pinned}; {repetitions} repetitions of {task_name}')
  report = dict(
      task=task_name, seed=seed, repetitions=repetitions, cpu=pinned,
      machine=dict(platform=platform.platform(), cpus=os.cpu_count(),
                   mujoco_gl=os.environ.get('MUJOCO_GL'), **_versions()),
      command=' '.join(sys.argv), load_average_at_start=os.getloadavg())
  runs, realistic_runs = [], []
  for _ in range(repetitions):  # Ideal and realistic take turns in blocks.
    run_pair = bench_env.measure_env_and_raw(task_name, seed, control_steps,
                                   conditions=('ideal', 'realistic'))
    runs.append(run_pair['ideal'])
    realistic_runs.append(run_pair['realistic'])
  report['raw'] = dict(
      physics_steps=runs[0]['physics_steps'],
      timestep_s=runs[0]['timestep_s'],
      steps_per_s=summary(r['raw_steps_per_s'] for r in runs),
      steps_per_cpu_s=summary(r['raw_steps_per_cpu_s'] for r in runs))
  report['env'] = _env_section(runs, 'ideal')
  # Step time under realistic conditions over the ideal one's, each
  # repetition's pair (the same actions, the same seed). The random flights
  # part ways (rotor lag, calibration error, wind), and a flight's contacts
  # set much of mj_step's cost: raw mj_step replaying the realistic flight,
  # and the env's ratio to it, tell the motion's share from the conditions'.
  report['env_realistic'] = dict(
      _env_section(realistic_runs, 'realistic'),
      step_time_to_ideal=summary(
          ideal['env_steps_per_s'] / realistic['env_steps_per_s']
          for ideal, realistic in zip(runs, realistic_runs)),
      step_time_to_ideal_cpu=summary(
          ideal['env_steps_per_cpu_s'] / realistic['env_steps_per_cpu_s']
          for ideal, realistic in zip(runs, realistic_runs)))
  # Like for like: both presets on the same hover flight, equal contacts.
  hovers = [bench_env.measure_hover(task_name, seed, control_steps)
            for _ in range(repetitions)]
  report['env_hover'] = dict(
      {name: dict(
          steps_per_s=summary(h[name]['steps_per_s'] for h in hovers),
          steps_per_cpu_s=summary(h[name]['steps_per_cpu_s'] for h in hovers),
          constraint_rows=summary(h[name]['constraint_rows'] for h in hovers),
          episodes_ended=[h[name]['episodes_ended'] for h in hovers])
       for name in ('ideal', 'realistic')},
      step_time_to_ideal=summary(
          h['ideal']['steps_per_s'] / h['realistic']['steps_per_s']
          for h in hovers),
      step_time_to_ideal_cpu=summary(
          h['ideal']['steps_per_cpu_s'] / h['realistic']['steps_per_cpu_s']
          for h in hovers))
  report['peak_rss_mb_after_raw_and_env'] = peak_rss_mb()
  if missions:
    log(f'missions: {", ".join(missions)}')
    report['missions'] = measure_missions(task_name, seed, list(missions),
                                          repetitions, mission_max_s)
  if profile_conditions:
    log(f'profile: {profile_conditions}')
    report['profile'] = dict(
        conditions=profile_conditions, output=profile_output,
        **bench_mission.profile_mission(task_name, seed, profile_conditions,
                                        mission_max_s, output=profile_output))
  report['peak_rss_mb'] = peak_rss_mb()
  if sweep_trials:
    log(f'sweep: {sweep_trials} trials, {sweep_workers} workers, CPUs '
        f'{all_cpus}')
    sweeps = [measure_sweep(sweep_trials, sweep_workers, seed, all_cpus)
              for _ in range(sweep_repetitions)]
    report['sweep'] = dict(
        command=sweeps[0]['command'], cpus=all_cpus, runs=sweeps,
        missions_per_hour=summary(s['missions_per_hour'] for s in sweeps),
        successes=[s['successes'] for s in sweeps],
        trials=sweeps[0]['trials'])
  report['load_average_at_end'] = os.getloadavg()
  return report


def format_table(report):
  """A plain-text table of the figures that count, with their bars."""
  lines = []

  def row(label, stats, unit='', digits=0, bar=''):
    fmt = f'{{:,.{digits}f}}'
    lines.append(f'{label:<36} {fmt.format(stats["median"]):>10}'
                 f'  [{fmt.format(stats["min"])} .. '
                 f'{fmt.format(stats["max"])}] {unit}'
                 + (f'   (bar {bar})' if bar else ''))

  lines.append(f'morph-bench: {report["task"]}, CPU {report["cpu"]}, '
               f'{report["repetitions"]} repetitions (median [min .. max])')
  for key in ('env', 'env_realistic'):
    env = report[key]
    lines.append(f'{env["conditions"]}: env, random actions, no cameras')
    row('  raw mj_step', env['raw_steps_per_s'], 'steps/s')
    row('  env', env['steps_per_s'], 'steps/s')
    row('  env without resets', env['steps_per_s_without_resets'], 'steps/s')
    row('  mean reset', env['mean_reset_ms'], 'ms', digits=2)
    row('  constraint rows a step, env', env['constraint_rows'], '', digits=1)
    row('  constraint rows a step, raw', env['raw_constraint_rows'], '',
        digits=1)
    row('  env / raw (wall)', env['ratio_to_raw'], '', digits=3,
        bar=f'>= {BARS["env_to_raw"]}' if key == 'env' else '')
    row('  env / raw (CPU time)', env['ratio_to_raw_cpu'], '', digits=3)
  realistic = report['env_realistic']
  row('step time realistic / ideal (wall)', realistic['step_time_to_ideal'],
      '', digits=3, bar=f'<= {BARS["realistic_step_to_ideal"]}')
  row('  the same in CPU time', realistic['step_time_to_ideal_cpu'], '',
      digits=3)
  hover = report['env_hover']
  lines.append('like for like: env, the same hover flight (flight controller '
               'on the true state), no cameras')
  for name in ('ideal', 'realistic'):
    row(f'  {name} env', hover[name]['steps_per_s'], 'steps/s')
    row(f'  {name} constraint rows a step', hover[name]['constraint_rows'],
        '', digits=1)
  row('  step time realistic / ideal (wall)', hover['step_time_to_ideal'],
      '', digits=3, bar=f'<= {BARS["realistic_step_to_ideal"]}')
  row('  the same in CPU time', hover['step_time_to_ideal_cpu'], '', digits=3)
  for label, mission in report.get('missions', {}).items():
    metrics = mission['metrics'] or {}
    conditions = ', '.join(f'{k}={v}' for k, v in mission['conditions'].items())
    lines.append(f'mission {mission["task"]} [{conditions}]: '
                 f'{mission["sim_s"]:.2f} s simulated, success='
                 f'{metrics.get("success")} '
                 f'({metrics.get("failure_reason")})')
    bar = BARS['real_time_factor'].get(label)
    row('  wall', mission['wall_s'], 's', digits=2)
    row('  real-time factor (wall)', mission['real_time_factor'], 'x',
        digits=1, bar=f'>= {bar}' if bar else '')
    row('  real-time factor (CPU time)', mission['real_time_factor_cpu'], 'x',
        digits=1)
    row('  env step (wall)', mission['env_step_ms'], 'ms', digits=3)
    row('  env step (CPU time)', mission['env_step_cpu_ms'], 'ms', digits=3)
    if 'env_step_to_ideal' in mission:
      row('  env step realistic / ideal (wall)', mission['env_step_to_ideal'],
          '', digits=3, bar=f'<= {BARS["realistic_step_to_ideal"]}')
      row('  the same in CPU time', mission['env_step_to_ideal_cpu'], '',
          digits=3)
    lines.append(
        f'  split of an instrumented flight '
        f'({mission["instrumented_wall_s"]["median"]:.2f} s, of which '
        f'~{mission["timer_overhead_s"]["median"]:.2f} s the timers\' own):')
    for component in bench_mission.SPLIT_COMPONENTS:
      share = mission['split_fraction'][component]['median']
      row(f'    {component} ({100 * share:.0f}%)',
          mission['split_s'][component], 's', digits=3)
  profile = report.get('profile')
  if profile:
    lines.append(f'profile, {profile["conditions"]} mission: '
                 f'{profile["cpu_s"]:.2f} s CPU (under cProfile), '
                 f'{profile["sim_s"]:.2f} s simulated; most own time:')
    for entry in profile['top'][:12]:
      lines.append(f'    {entry["own_s"]:7.3f} s {entry["calls"]:>8} calls  '
                   f'{_short(entry["function"])}')
  lines.append(f'{"peak memory (ru_maxrss)":<36} '
               f'{report["peak_rss_mb"]:>10.0f}  MB   '
               f'(bar <= {BARS["peak_rss_mb"]})')
  sweep = report.get('sweep')
  if sweep:
    lines.append(f'sweep: {sweep["command"]} on CPUs {sweep["cpus"]}, '
                 f'successes {sweep["successes"]} of {sweep["trials"]}')
    row('  missions an hour (launch to exit)', sweep['missions_per_hour'],
        '', bar=f'>= {BARS["sweep_missions_per_hour"]}')
  for key in ('load_average_at_start', 'load_average_at_end'):
    load = ' '.join(f'{v:.2f}' for v in report[key])
    lines.append(f'{key.replace("_", " ")}: {load}')
  return '\n'.join(lines)


def _short(function):
  """A profile entry's file relative to site-packages or the project."""
  for marker in ('site-packages/', os.getcwd() + '/'):
    if marker in function:
      return function.split(marker, 1)[1]
  return function


def main(argv):
  if len(argv) > 1:
    raise app.UsageError(f'unexpected arguments: {argv[1:]}')
  values = {name: holder.value for name, holder in _FLAGS.items()}
  for name in ('repetitions', 'env_control_steps', 'sweep_workers',
               'sweep_repetitions'):
    if values[name] < 1:
      raise app.UsageError(f'--{name}={values[name]} must be >= 1')
  if values['sweep_trials'] < 0:
    raise app.UsageError(f'--sweep_trials={values["sweep_trials"]} must be '
                         '>= 0')
  if values['task'] not in registry.ALL:
    raise app.UsageError(f'--task must be a task name, one of {registry.ALL}')
  unknown = set(values['missions']) - set(MISSION_CONDITIONS)
  if unknown:
    raise app.UsageError(f'--missions: unknown {sorted(unknown)}; allowed: '
                         f'{", ".join(MISSION_CONDITIONS)}')
  profile_conditions = values['profile_conditions']
  if profile_conditions and profile_conditions not in conditions_lib.CONDITIONS:
    raise app.UsageError(
        f'--profile_conditions={profile_conditions!r}: one of '
        f'{", ".join(conditions_lib.CONDITIONS)}, or empty for none')
  report = run(values['task'], values['seed'], values['repetitions'],
               values['env_control_steps'], missions=values['missions'],
               mission_max_s=values['mission_max_s'], cpu=values['cpu'],
               profile_conditions=profile_conditions,
               profile_output=values['profile_output'],
               sweep_trials=values['sweep_trials'],
               sweep_workers=values['sweep_workers'],
               sweep_repetitions=values['sweep_repetitions'])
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
