"""A sweep's trials: their seeds, drawn overrides, specs and rows.

A spec is a plain dict that names one trial (task, seed, trial, base_seed,
overrides, ranges, conditions, condition_ranges); its row is the spec with what the trial gave (world,
metrics, error, traceback, wall_time_s). Workers run `execute_trial`, so
this module imports what a trial needs and nothing of the sweep's plumbing.
"""

import math
import time
import traceback
import zlib

# Must come before dm_control is imported, here and in every worker process
# (workers import this module to run a trial).
from entities import rendering as _rendering  # pylint: disable=unused-import

import numpy as np

from morph_tasks import conditions as conditions_lib
from morph_tasks import metrics as metrics_lib
from morph_tasks import registry

METRIC_KEYS = metrics_lib.METRIC_KEYS  # SPEC.md section 7.
ERROR_REASON = 'error'


def trial_seed(base_seed, trial):
  """The seed of trial `trial` of a sweep with `base_seed` (stable, 32 bits)."""
  state = np.random.SeedSequence([base_seed, trial]).generate_state(1)
  return int(state[0])


def draw_range(seed, name, low, high):
  """A value uniform in [low, high] (componentwise for pairs) from `seed`.

  Each name has its own stream, so adding a range leaves the others' draws
  as they were.
  """
  rng = np.random.default_rng([seed, zlib.crc32(name.encode())])
  if isinstance(low, (tuple, list)):
    return [float(rng.uniform(lo, hi)) for lo, hi in zip(low, high)]
  return float(rng.uniform(low, high))


def parse_ranges(items):
  """['corridor_width=0.6:0.9'] -> {'corridor_width': (0.6, 0.9)}."""
  ranges = {}
  for item in items:
    name, sep, text = item.partition('=')
    low, colon, high = text.partition(':')
    if not sep or not name or not colon:
      raise ValueError(f'range {item!r} must look like NAME=LOW:HIGH')
    ranges[name] = (registry.parse_number_or_pair(low, f'range {item!r}'),
                    registry.parse_number_or_pair(high, f'range {item!r}'))
  return ranges


def parse_conditions(preset, items, range_items):
  """--conditions, --condition=F=V and --condition_range=F=LOW:HIGH, checked.

  Returns:
    (conditions, condition_ranges): the fixed conditions as a dict
    {'base': preset, field: value, ...} and {field: (low, high)}.

  Raises:
    ValueError: an unknown field, a value that is no number, a field given
      twice, a range with low above high (the message names it).
  """
  conditions = dict(base=preset, **conditions_lib.parse_changes(items))
  condition_ranges = {}
  for item in range_items:
    name, sep, text = item.partition('=')
    low, colon, high = text.partition(':')
    if not sep or not name or not colon:
      raise ValueError(f'condition range {item!r} must look like '
                       'FIELD=LOW:HIGH')
    if name in conditions:
      raise ValueError(f'{name!r} is given both as a condition and a '
                       'condition range')
    ends = tuple(conditions_lib.parse_value(name, end) for end in (low, high))
    if any(isinstance(end, (bool, tuple)) for end in ends):
      raise ValueError(f'condition range {item!r}: each end must be one '
                       f'number ({conditions_lib.describe(name)})')
    if ends[0] > ends[1]:
      raise ValueError(f'condition range {item!r}: low is above high '
                       f'({conditions_lib.describe(name)})')
    condition_ranges[name] = ends
  # The values against their allowed ranges: `Sweep.prepare` checks them.
  return conditions, condition_ranges


def plain(value):
  """JSON-ready: numpy scalars and arrays, tuples to lists, NaN/inf to None."""
  if isinstance(value, dict):
    return {str(k): plain(v) for k, v in value.items()}
  if isinstance(value, (list, tuple, np.ndarray)):
    return [plain(v) for v in value]
  if isinstance(value, np.generic):
    value = value.item()
  if isinstance(value, float) and not math.isfinite(value):
    return None
  return value


def check_ranges(names, overrides, ranges):
  """Validates ranges (with the fixed overrides) for every task; ValueError."""
  for name, (low, high) in ranges.items():
    if name not in registry.OVERRIDES:
      raise ValueError(f'unknown range {name!r}; known: '
                       f'{", ".join(sorted(registry.OVERRIDES))}')
    if name in overrides:
      raise ValueError(f'{name!r} is given both as an override and a range')
    fields, allowed = registry.OVERRIDES[name]
    lows = low if isinstance(low, tuple) else (low,)
    highs = high if isinstance(high, tuple) else (high,)
    if len(lows) != len(fields) or len(highs) != len(fields):
      shape = 'X' if len(fields) == 1 else 'X,Y'
      raise ValueError(f'range {name}: low and high must each be {shape} '
                       f'(allowed: {", ".join(map(str, allowed))})')
    for i, (lo, hi, bounds) in enumerate(zip(lows, highs, allowed)):
      label = name if len(fields) == 1 else f'{name}[{i}]'
      if lo > hi:
        raise ValueError(f'range {label}={lo:g}:{hi:g}: low is above high '
                         f'(allowed: {bounds})')
      for end in (lo, hi):
        if not bounds.contains(end):
          raise ValueError(f'range {label}={lo:g}:{hi:g}: {end:g} is out of '
                           f'range: allowed {bounds}')
  for task in names:  # The fixed overrides alone, for a clear message.
    registry.layout_for(task, **overrides)


def make_specs(names, trials, base_seed, overrides, ranges,
               conditions=None, condition_ranges=None):
  """The trials of a sweep, interleaved across tasks, each validated."""
  conditions = dict(conditions or {'base': 'ideal'})
  condition_ranges = dict(condition_ranges or {})
  specs = []
  for trial in range(trials):
    seed = trial_seed(base_seed, trial)
    applied = dict(overrides)
    for name, (low, high) in sorted(ranges.items()):
      applied[name] = draw_range(seed, name, low, high)
    applied_conditions = dict(conditions)
    for name, (low, high) in sorted(condition_ranges.items()):
      value = draw_range(seed, f'condition {name}', low, high)
      applied_conditions[name] = (round(value) if isinstance(low, int)
                                  else value)
    for task in names:
      try:
        registry.layout_for(task, **applied)
      except ValueError as e:
        raise ValueError(f'trial {trial} of {task} (seed {seed}, overrides '
                         f'{applied}): {e}') from None
      specs.append(dict(task=task, seed=seed, trial=trial,
                        base_seed=base_seed, overrides=plain(applied),
                        ranges=plain(ranges),
                        conditions=plain(applied_conditions),
                        condition_ranges=plain(condition_ranges)))
  return specs


def row_key(row):
  """What names a trial in a results file: (task, seed)."""
  return (row['task'], int(row['seed']))


# -- Running one trial (in a worker) ------------------------------------------


def fly_trial(task, seed, overrides, conditions):
  """One mission with the scripted agent: (metrics, world)."""
  # pylint: disable=g-import-not-at-top
  from agents import agent_for
  from morph_tasks import runner
  env = registry.load(task, seed=seed, conditions=conditions, **overrides)
  try:
    result = runner.run_episode(env, agent_for(env))
  finally:
    env.close()
  return result.metrics, result.world


def error_metrics():
  metrics = dict.fromkeys(METRIC_KEYS)
  metrics.update(success=False, failure_reason=ERROR_REASON)
  return metrics


def execute_trial(spec, trial_fn=None):
  """Runs `trial_fn(task, seed, overrides, conditions) -> (metrics, world)`.

  Returns one row.

  An exception in the trial becomes an error row, never lost.
  """
  started = time.perf_counter()
  error = trace = None
  try:
    metrics, world = (trial_fn or fly_trial)(
        spec['task'], spec['seed'], spec['overrides'],
        spec.get('conditions') or {'base': 'ideal'})
    full = dict.fromkeys(METRIC_KEYS)
    full.update(metrics)
    metrics = full
  except Exception as e:  # pylint: disable=broad-except
    metrics, world = error_metrics(), None
    error = ''.join(traceback.format_exception_only(type(e), e)).strip()
    trace = traceback.format_exc()
  return plain(dict(spec, world=world, metrics=metrics, error=error,
                    traceback=trace,
                    wall_time_s=time.perf_counter() - started))


def failed_row(spec, error):
  """A row for a trial whose worker, not the trial, failed."""
  return plain(dict(spec, world=None, metrics=error_metrics(), error=error,
                    traceback=None, wall_time_s=None))
