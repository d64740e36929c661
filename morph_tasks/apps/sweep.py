"""morph-sweep: fly many missions in parallel, one JSON line per trial.

    morph-sweep --task=random_any --trials=30 --workers=2 \
        --output=runs/any.jsonl
    morph-sweep --task=random_box --trials=40 --range=corridor_width=0.62:0.9
    morph-sweep --task=paper --trials=5 --override=payload_mass=0.4
    morph-sweep --task=random_any --trials=100 --conditions=realistic \
        --condition_range=wind_mean_speed_m_s=0:4
    morph-sweep --task=random_any --trials=200 --backend=ray \
        --ray_address=HEAD:6379
    morph-sweep --summarize=runs/any.jsonl

(or `python -m morph_tasks.apps.sweep` with the same flags).

Trial i of a task flies with the seed `trial_seed(--seed, i)` (recorded in
its row) and, for each `--range=NAME=LOW:HIGH`, a value drawn uniformly from
that seed; `--override=NAME=VALUE` fixes a parameter for every trial.
`--conditions=PRESET` picks the conditions (morph_tasks.CONDITIONS),
`--condition=FIELD=VALUE` changes one of its fields and
`--condition_range=FIELD=LOW:HIGH` draws one per trial from its seed; the
applied conditions are in every row. With a
tag for `--task`, every task of the tag gets `--trials` trials. One row is
reproduced alone by `morph-run --task=TASK --seed=SEED` with the row's
overrides and conditions.

The output is JSON Lines, one object per finished trial, appended and
fsync'd by this (the parent) process as trials finish:

    {"task", "seed", "trial", "base_seed",
     "overrides": {name: value, ...}   (applied: fixed and drawn),
     "ranges": {name: [low, high], ...},
     "conditions": {"base": preset, field: value, ...}  (applied),
     "condition_ranges": {field: [low, high], ...},
     "world": {...}    (the drawn world parameters; null if the trial raised),
     "metrics": {...}  (every key of SPEC.md section 7),
     "error": null | "Type: message", "traceback": null | "...",
     "wall_time_s"}

Rerunning the same command skips the (task, seed) pairs already in the file;
a torn last line (a killed sweep) is dropped first. A trial that raises, or
kills its worker, is kept, with `success` false and `failure_reason`
'error'. At the end, and with `--summarize=FILE`, the summary goes next to
FILE: <stem>_summary.md, <stem>_summary.json and
<stem>_success_vs_<factor>.png.

Backends: `process` (a pool of spawned worker processes) and `ray` (a local
Ray runtime on loopback, or an existing cluster with `--ray_address`; every
node needs this package installed). Both give the same rows for the same
seeds, wall time aside.
"""

import json
import os
import sys

from absl import app
from absl import flags
from absl import logging
import tqdm

from morph_tasks import conditions as conditions_lib
from morph_tasks import registry
from morph_tasks.apps import files
from morph_tasks.apps import results_file
from morph_tasks.apps import sweep_backends
from morph_tasks.apps import sweep_stats
from morph_tasks.apps import sweep_trials

FLAGS = flags.FLAGS
INTERRUPTED_EXIT_CODE = 130  # As a shell reports SIGINT.


def define_flags():
  """The command line's flags.

  Defined when the app starts, not on import, so that importing this module
  (tests, notebooks, the other apps) clashes with no other app's flags.
  """
  flags.DEFINE_string('task', 'random_any', 'A task name or a tag.')
  flags.DEFINE_integer('trials', 10, 'Trials per task.')
  flags.DEFINE_integer(
      'seed', 0, "The sweep's base seed; trial i flies with a seed derived "
      'from it and i.')
  flags.DEFINE_integer(
      'workers', None, 'Trials in flight at once (default: the CPUs here, or '
      "the Ray cluster's CPUs with --ray_address).")
  flags.DEFINE_enum('backend', 'process', list(sweep_backends.BACKENDS),
                    'Where trials run.')
  flags.DEFINE_string(
      'ray_address', None, 'Join this Ray cluster (HOST:PORT, ray://HOST:PORT '
      'or auto); default: start a local Ray runtime.')
  flags.DEFINE_float(
      'ray_timeout_s', 20.0, 'Give up reaching a Ray cluster after this long.')
  flags.DEFINE_string('output', 'runs/sweep.jsonl',
                      'Results, JSON Lines (appended, resumable).')
  flags.DEFINE_multi_string(
      'override', [], 'Fixed world override NAME=VALUE (as morph-run), e.g. '
      'payload_mass=0.4 or pickup_xy=2.1,0.1; repeatable.')
  flags.DEFINE_multi_string(
      'range', [], 'Swept world override NAME=LOW:HIGH, uniform per trial '
      'from its seed, e.g. corridor_width=0.62:0.9 or '
      'drop_xy=4.8,-0.3:5.3,0.3; repeatable.')
  flags.DEFINE_enum('conditions', 'ideal', list(conditions_lib.CONDITIONS),
                    'Conditions preset of every trial.')
  flags.DEFINE_multi_string(
      'condition', [], 'Change one field of the preset, FIELD=VALUE (a range '
      'field also LOW:HIGH, drawn per episode), e.g. wind_mean_speed_m_s=3; '
      'repeatable.')
  flags.DEFINE_multi_string(
      'condition_range', [], 'Swept conditions field FIELD=LOW:HIGH, uniform '
      'per trial from its seed, e.g. position_noise_m=0:0.05; repeatable.')
  flags.DEFINE_string(
      'summarize', None, 'Only summarize this results file (no trials).')


# -- The sweep -----------------------------------------------------------------


def sweep(task, trials, output, seed=0, workers=None, backend='process',
          ray_address=None, ray_timeout_s=20.0, overrides=None, ranges=None,
          conditions=None, condition_ranges=None, trial_fn=None,
          summary=True):
  """Runs (or resumes) a sweep and returns every row in `output`.

  Args:
    task: a task name or a tag.
    trials: trials per task, > 0.
    output: the JSON Lines file (appended; rows already there are kept and
      their (task, seed) skipped).
    seed: the base seed, >= 0.
    workers: trials in flight, > 0 (None: the CPUs here, or the cluster's).
    backend: 'process' or 'ray'.
    ray_address: with 'ray', an existing cluster to join.
    ray_timeout_s: how long to wait for a Ray cluster to answer.
    overrides: fixed world overrides {name: value}.
    ranges: swept overrides {name: (low, high)}, uniform per trial.
    conditions: the conditions of every trial, {'base': preset, field:
      value, ...} (None: ideal).
    condition_ranges: swept conditions fields {field: (low, high)}, uniform
      per trial.
    trial_fn: `(task, seed, overrides, conditions) -> (metrics, world)`,
      picklable (a module-level function); None flies the scripted agent.
    summary: also write the summary files next to `output`.

  Raises:
    ValueError: bad input, before any trial runs and before `output` is
      touched.
  """
  run = Sweep.prepare(task, trials, output, seed=seed, workers=workers,
                      backend=backend, ray_address=ray_address,
                      ray_timeout_s=ray_timeout_s, overrides=overrides,
                      ranges=ranges, conditions=conditions,
                      condition_ranges=condition_ranges, trial_fn=trial_fn)
  rows = run.run()
  if summary:
    write_summary(output, rows)
  return rows


class Sweep:
  """A sweep checked and ready: backend up, results file locked and read.

  `prepare` does everything that can fail on bad input (raising ValueError
  before any trial runs); `run` flies the trials still missing.
  """

  def __init__(self, specs, names, engine, results, rows, trial_fn,
               backend):
    self._specs, self._names = specs, names
    self._engine, self._results = engine, results
    self._rows, self._trial_fn, self._backend = rows, trial_fn, backend

  @classmethod
  def prepare(cls, task, trials, output, seed=0, workers=None,
              backend='process', ray_address=None, ray_timeout_s=20.0,
              overrides=None, ranges=None, conditions=None,
              condition_ranges=None, trial_fn=None):
    """Checks everything, starts the backend, locks the file: a `Sweep`."""
    overrides, ranges = dict(overrides or {}), dict(ranges or {})
    names = registry.names_for(task)
    for value, name in ((trials, 'trials'), (workers, 'workers')):
      if value is not None and (isinstance(value, bool)
                                or not isinstance(value, int) or value <= 0):
        raise ValueError(f'--{name}={value!r} must be an integer >= 1')
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
      raise ValueError(f'--seed={seed!r} must be an integer >= 0')
    if not output:
      raise ValueError('--output must name a file')
    sweep_trials.check_ranges(names, overrides, ranges)
    conditions = dict(conditions or {'base': 'ideal'})
    condition_ranges = dict(condition_ranges or {})
    for end in (0, 1):  # The fixed fields and both ends of each range.
      conditions_lib.resolve(dict(
          conditions, **{n: e[end] for n, e in condition_ranges.items()}))
    if trial_fn is None:
      _check_agent_imports()
    specs = sweep_trials.make_specs(names, trials, seed, overrides, ranges,
                                    conditions, condition_ranges)
    before = (results_file.read_rows(output)[0] if os.path.exists(output)
              else [])
    _check_same_config(output, before, specs[0])
    engine = sweep_backends.make_backend(backend, workers, ray_address,
                                         ray_timeout_s)
    keys = {sweep_trials.row_key(s) for s in specs}
    missing = keys - {sweep_trials.row_key(r) for r in before}
    if missing:  # Else nothing to fly: no need to start Ray.
      engine.start()
    results = results_file.ResultsFile(output)
    try:
      rows = results.open()
      if not missing and keys - {sweep_trials.row_key(r) for r in rows}:
        engine.start()  # The file lost rows since it was read.
    except BaseException:
      results.close()
      engine.close()
      raise
    return cls(specs, names, engine, results, rows, trial_fn, backend)

  def run(self):
    """Flies the missing trials, appending each row as it comes: all rows."""
    rows, results, engine = self._rows, self._results, self._engine
    done = {sweep_trials.row_key(r) for r in rows}
    wanted = {sweep_trials.row_key(s) for s in self._specs}
    todo = [s for s in self._specs if sweep_trials.row_key(s) not in done]
    already = [r for r in rows if sweep_trials.row_key(r) in wanted]
    successes = sum(bool(r['metrics'].get('success')) for r in already)
    logging.info('sweep: %d trial(s) of %s into %s: %d already there, %d '
                 'to fly on %d %s worker(s)', len(self._specs),
                 ', '.join(self._names), results.path, len(already),
                 len(todo), engine.workers, self._backend)
    bar = tqdm.tqdm(total=len(self._specs), initial=len(already),
                    unit='trial', desc='sweep', dynamic_ncols=True,
                    disable=not todo)
    try:

      def on_row(row):
        nonlocal successes
        key = sweep_trials.row_key(row)
        if key in done:  # Never twice.
          return
        done.add(key)
        results.append(row)
        rows.append(row)
        successes += bool(row['metrics']['success'])
        bar.update()
        bar.set_postfix_str(f'success {successes}/{bar.n}')
        if row.get('error'):
          bar.write(f'sweep: {key[0]} seed {key[1]}: {row["error"]}',
                    file=sys.stderr)

      bar.set_postfix_str(f'success {successes}/{bar.n}')
      if todo:
        engine.run(todo, self._trial_fn, on_row)
    finally:
      bar.close()
      results.close()
      engine.close()
    return rows


def _check_agent_imports():
  """Every trial would fail the same way: say so before flying any."""
  try:
    import agents.scripted  # pylint: disable=g-import-not-at-top,unused-import
  except Exception as e:  # pylint: disable=broad-except
    raise ValueError(f'the scripted agent does not import ({type(e).__name__}: '
                     f'{e}); no trial could fly') from e


def _config(row):
  ranges = row.get('ranges') or {}
  fixed = {k: v for k, v in (row.get('overrides') or {}).items()
           if k not in ranges}
  condition_ranges = row.get('condition_ranges') or {}
  conditions = {k: v for k, v in (row.get('conditions')
                                  or {'base': 'ideal'}).items()
                if k not in condition_ranges}
  return json.dumps(dict(overrides=fixed, ranges=ranges,
                         conditions=conditions,
                         condition_ranges=condition_ranges), sort_keys=True)


def _check_same_config(path, rows, spec):
  others = {_config(r) for r in rows} - {_config(spec)}
  if others:
    raise ValueError(
        f'{path} holds trials of another sweep configuration ({others.pop()}; '
        f'this one: {_config(spec)}): use another --output')


# -- Summary -------------------------------------------------------------------


def summary_paths(path):
  stem = os.path.splitext(path)[0]
  return dict(markdown=f'{stem}_summary.md', json=f'{stem}_summary.json',
              **{f'success_vs_{factor}': f'{stem}_success_vs_{factor}.png'
                 for factor in sweep_stats.FACTORS})


def summary_title(path):
  return f'Sweep summary: {os.path.basename(path)}'


def write_summary(path, rows):
  """Writes the summary files next to `path`; returns (summary, written)."""
  from morph_tasks.apps import figures  # pylint: disable=g-import-not-at-top
  summary = sweep_stats.summarize(rows)
  paths = summary_paths(path)
  markdown = sweep_stats.summary_markdown(summary, title=summary_title(path))
  files.write_text(paths['markdown'], markdown)
  files.write_text(paths['json'], json.dumps(summary, indent=2) + '\n')
  written = [paths['markdown'], paths['json']]
  for factor, bins in summary['success_vs'].items():
    if any(b['trials'] for b in bins):
      target = paths[f'success_vs_{factor}']
      figures.plot_success_vs(factor, bins, target)
      written.append(target)
  return summary, written


def summarize_file(path):
  """Summary of a results file (read only; a torn tail is ignored)."""
  if not os.path.isfile(path):
    raise ValueError(f'--summarize={path!r}: no such file')
  rows, bad, torn = results_file.read_rows(path)
  if bad or torn:
    logging.warning('%s: ignoring %d unreadable line(s)%s', path, len(bad),
                    ' and a torn last line' if torn else '')
  return write_summary(path, rows)


# -- Command line --------------------------------------------------------------


def main(argv):
  if len(argv) > 1:
    raise app.UsageError(f'unexpected arguments: {argv[1:]}')
  try:  # Bad input: a usage error, before any trial flies.
    if FLAGS.summarize:
      run = None
      summary, written = summarize_file(FLAGS.summarize)
    else:
      run = Sweep.prepare(
          FLAGS.task, FLAGS.trials, FLAGS.output, seed=FLAGS.seed,
          workers=FLAGS.workers, backend=FLAGS.backend,
          ray_address=FLAGS.ray_address, ray_timeout_s=FLAGS.ray_timeout_s,
          overrides=registry.parse_overrides(FLAGS.override),
          ranges=sweep_trials.parse_ranges(FLAGS.range),
          **dict(zip(('conditions', 'condition_ranges'),
                     sweep_trials.parse_conditions(
                         FLAGS.conditions, FLAGS.condition,
                         FLAGS.condition_range))))
  except ValueError as e:
    raise app.UsageError(str(e)) from e
  path = FLAGS.summarize or FLAGS.output
  if run is not None:
    try:
      rows = run.run()
    except KeyboardInterrupt:
      logging.warning('sweep: interrupted; the finished trials are in %s, and '
                      'the same command resumes', path)
      sys.exit(INTERRUPTED_EXIT_CODE)
    summary, written = write_summary(path, rows)
  print(sweep_stats.summary_markdown(summary, title=summary_title(path)),
        end='')
  for path in written:
    logging.info('wrote %s', os.path.abspath(path))


def run_main():
  define_flags()
  app.run(main)


if __name__ == '__main__':
  run_main()
