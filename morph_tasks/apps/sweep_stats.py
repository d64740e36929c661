"""Statistics of a sweep's rows, as pure functions on plain numbers.

Nothing here touches the simulator, the file system or a plot: the sweep
reads its JSON Lines file, hands the rows in, and writes what comes out.
"""

import collections
import math

import numpy as np
from scipy import stats

CONFIDENCE = 0.95

# The metrics whose spread the summary reports (over successful trials: a
# drop error or a footprint reduction means little for a mission that never
# carried its payload).
DISTRIBUTION_METRICS = ('rms_position_error_m', 'final_drop_error_m',
                        'footprint_reduction_pct')
# Factor name -> the world parameter it is read from.
FACTORS = {
    'corridor_width': 'corridor_width_m',
    'payload_size': 'payload_size_m',
    'payload_mass': 'payload_mass_kg',
}
MAX_BINS = 8


def wilson_interval(successes, trials, confidence=CONFIDENCE):
  """Wilson score interval (low, high) for `successes` out of `trials`.

  Unlike the normal approximation it stays inside [0, 1] and is not empty at
  0/n or n/n. With no trials it is the whole of [0, 1].
  """
  if trials < 0 or successes < 0 or successes > trials:
    raise ValueError(f'need 0 <= successes <= trials, got {successes} of '
                     f'{trials}')
  if trials == 0:  # binomtest needs a trial; nothing is known yet.
    return 0.0, 1.0
  interval = stats.binomtest(successes, trials).proportion_ci(
      confidence_level=confidence, method='wilson')
  return float(interval.low), float(interval.high)


def percentile(values, q):
  """The q-th percentile (0-100), linearly interpolated (numpy's default).

  Missing values (None, NaN) are ignored; with none left, None.
  """
  if not 0 <= q <= 100:
    raise ValueError(f'percentile q={q!r} must be in [0, 100]')
  data = [v for v in values if _is_number(v)]
  return float(np.percentile(data, q)) if data else None


def success_rate(successes, trials):
  """Successes out of trials with the 95 % Wilson interval; rate None at 0."""
  low, high = wilson_interval(successes, trials)
  return dict(trials=trials, successes=successes,
              rate=successes / trials if trials else None,
              ci95_low=low, ci95_high=high)


def bin_edges(values, max_bins=MAX_BINS):
  """Equal-width bin edges over the values' span, about sqrt(n) bins.

  All values equal (a fixed factor): one bin, [v, v].
  """
  data = [float(v) for v in values if _is_number(v)]
  if not data:
    return []
  low, high = min(data), max(data)
  if low == high:
    return [low, high]
  count = max(1, min(max_bins, round(math.sqrt(len(data)))))
  return [low + (high - low) * i / count for i in range(count)] + [high]


def binned_success(values, successes, edges):
  """Success rate per bin: a list of dicts with 'low', 'high' and the rate.

  Bins are [edge_i, edge_i+1), the last one closed; pairs whose value is
  missing are left out.
  """
  if len(values) != len(successes):
    raise ValueError(f'{len(values)} values but {len(successes)} outcomes')
  count = max(0, len(edges) - 1)
  counts, wins = [0] * count, [0] * count
  for value, success in zip(values, successes):
    if not _is_number(value) or not count:
      continue
    index = _bin_index(float(value), edges)
    if index is not None:
      counts[index] += 1
      wins[index] += bool(success)
  return [dict(low=edges[i], high=edges[i + 1],
               **success_rate(wins[i], counts[i])) for i in range(count)]


def _bin_index(value, edges):
  if value < edges[0] or value > edges[-1]:
    return None
  for i in range(len(edges) - 1):
    if value < edges[i + 1]:
      return i
  return len(edges) - 2


def distribution(values):
  """{'n', 'median', 'p95'} of the values that are numbers."""
  data = [v for v in values if _is_number(v)]
  return dict(n=len(data), median=percentile(data, 50),
              p95=percentile(data, 95))


def _is_number(value):
  return (isinstance(value, (int, float)) and not isinstance(value, bool)
          and math.isfinite(value))


def row_shape(row):
  """The payload shape of a row: the truth, the drawn world, else 'unknown'."""
  metrics, world = row.get('metrics') or {}, row.get('world') or {}
  return metrics.get('shape_true') or world.get('payload_shape') or 'unknown'


def row_factor(row, factor):
  """A factor's value in a row: the drawn world, else the applied override."""
  field = FACTORS[factor]
  value = (row.get('world') or {}).get(field)
  if value is None:
    value = (row.get('overrides') or {}).get(factor)
  return value if _is_number(value) else None


def summarize(rows):
  """The summary of a sweep's rows (dicts as the sweep writes them).

  Returns:
    A dict: 'trials', 'success' ('overall' and 'by_shape', each a
    `success_rate`), 'distributions' (metric -> 'overall' and 'by_shape'
    `distribution`s over successful trials), 'failure_reasons' (reason ->
    count, most common first) and 'success_vs' (factor -> `binned_success`).
  """
  rows = list(rows)
  outcomes = [bool((r.get('metrics') or {}).get('success')) for r in rows]
  shapes = [row_shape(r) for r in rows]
  by_shape = collections.defaultdict(list)
  for shape, row, success in zip(shapes, rows, outcomes):
    by_shape[shape].append((row, success))

  success = dict(
      overall=success_rate(sum(outcomes), len(rows)),
      by_shape={shape: success_rate(sum(s for _, s in items), len(items))
                for shape, items in sorted(by_shape.items())})

  def successful_values(items, key):
    return [(r.get('metrics') or {}).get(key) for r, s in items if s]

  everything = list(zip(rows, outcomes))
  distributions = {
      key: dict(overall=distribution(successful_values(everything, key)),
                by_shape={shape: distribution(successful_values(items, key))
                          for shape, items in sorted(by_shape.items())})
      for key in DISTRIBUTION_METRICS}

  reasons = collections.Counter(
      (r.get('metrics') or {}).get('failure_reason') or 'unknown'
      for r, s in everything if not s)
  failure_reasons = dict(sorted(reasons.items(),
                                key=lambda item: (-item[1], item[0])))

  success_vs = {}
  for factor in FACTORS:
    values = [row_factor(r, factor) for r in rows]
    success_vs[factor] = binned_success(values, outcomes, bin_edges(values))
  return dict(trials=len(rows), success=success, distributions=distributions,
              failure_reasons=failure_reasons, success_vs=success_vs)


def _fmt(value, digits=3):
  if value is None:
    return '-'
  return f'{value:.{digits}f}'


def _rate_cells(rate):
  if rate['rate'] is None:
    return '0/0 | - | -'
  return (f'{rate["successes"]}/{rate["trials"]} | '
          f'{100 * rate["rate"]:.1f} % | '
          f'[{100 * rate["ci95_low"]:.1f}, {100 * rate["ci95_high"]:.1f}] %')


def summary_markdown(summary, title='Sweep summary'):
  """The summary as a Markdown page."""
  lines = [f'# {title}', '', f'{summary["trials"]} trials.', '',
           '## Success rate (95 % Wilson interval)', '',
           '| shape | successes | rate | 95 % interval |', '|---|---|---|---|']
  for shape, rate in summary['success']['by_shape'].items():
    lines.append(f'| {shape} | {_rate_cells(rate)} |')
  lines.append(f'| **all** | {_rate_cells(summary["success"]["overall"])} |')
  lines += ['', '## Distributions over successful trials', '',
            '| metric | shape | n | median | 95th percentile |',
            '|---|---|---|---|---|']
  for key, spread in summary['distributions'].items():
    for shape, d in list(spread['by_shape'].items()) + [
        ('all', spread['overall'])]:
      if not d['n'] and shape != 'all':
        continue
      lines.append(f'| {key} | {shape} | {d["n"]} | {_fmt(d["median"])} | '
                   f'{_fmt(d["p95"])} |')
  lines += ['', '## Failure reasons', '']
  if summary['failure_reasons']:
    lines += ['| reason | trials |', '|---|---|']
    lines += [f'| {reason} | {count} |'
              for reason, count in summary['failure_reasons'].items()]
  else:
    lines.append('None.')
  for factor, bins in summary['success_vs'].items():
    lines += ['', f'## Success against {factor.replace("_", " ")}', '']
    if not any(b['trials'] for b in bins):
      lines.append('No values.')
      continue
    lines += [f'| {FACTORS[factor]} | successes | rate | 95 % interval |',
              '|---|---|---|---|']
    lines += [f'| {b["low"]:.3f}-{b["high"]:.3f} | {_rate_cells(b)} |'
              for b in bins]
  return '\n'.join(lines) + '\n'
