"""morph-sweep: fly many missions in parallel, one JSON line per trial.

    morph-sweep --task=random_any --trials=30 --workers=2 \
        --output=runs/any.jsonl
    morph-sweep --task=random_box --trials=40 --range=corridor_width=0.62:0.9
    morph-sweep --task=paper --trials=5 --override=payload_mass=0.4
    morph-sweep --task=random_any --trials=200 --backend=ray \
        --ray_address=HEAD:6379
    morph-sweep --summarize=runs/any.jsonl

Trial i of a task flies with the seed `trial_seed(--seed, i)` (recorded in
its row) and, for each `--range=NAME=LOW:HIGH`, a value drawn uniformly from
that seed; `--override=NAME=VALUE` fixes a parameter for every trial. With a
tag for `--task`, every task of the tag gets `--trials` trials. One row is
reproduced alone by `morph-run --task=TASK --seed=SEED` with the row's
overrides.

The output is JSON Lines, one object per finished trial, appended and
fsync'd by this (the parent) process as trials finish:

    {"task", "seed", "trial", "base_seed",
     "overrides": {name: value, ...}   (applied: fixed and drawn),
     "ranges": {name: [low, high], ...},
     "world": {...}    (the drawn world parameters; null if the trial raised),
     "metrics": {...}  (every key of SPEC.md section 7),
     "error": null | "Type: message", "traceback": null | "...",
     "wall_time_s"}

Rerunning the same command skips the (task, seed) pairs already in the file;
a torn last line (a killed sweep) is dropped first. A trial that raises is
kept, with `success` false and `failure_reason` 'error'. At the end, and with
`--summarize=FILE`, the summary goes next to FILE: <stem>_summary.md,
<stem>_summary.json and <stem>_success_vs_<factor>.png.

Backends: `process` (the standard library's process pool, spawned workers)
and `ray` (a local Ray runtime on loopback, or an existing cluster with
`--ray_address`; every node needs this package installed). Both give the
same rows for the same seeds, wall time aside.
"""

import collections
import concurrent.futures
import fcntl
import json
import math
import multiprocessing
import os
import re
import socket
import sys
import threading
import time
import traceback
import zlib

from absl import app
from absl import flags
from absl import logging

# Must come before dm_control is imported, here and in every worker process
# (workers import this module to run a trial).
from entities import rendering as _rendering  # pylint: disable=unused-import

import numpy as np

from morph_tasks import metrics as metrics_lib
from morph_tasks import registry
from morph_tasks import sweep_stats

_TASK = flags.DEFINE_string('task', 'random_any', 'A task name or a tag.')
_TRIALS = flags.DEFINE_integer('trials', 10, 'Trials per task.')
_SEED = flags.DEFINE_integer(
    'seed', 0, "The sweep's base seed; trial i flies with a seed derived "
    'from it and i.')
_WORKERS = flags.DEFINE_integer(
    'workers', None, 'Trials in flight at once (default: the CPUs here, or '
    "the Ray cluster's CPUs with --ray_address).")
_BACKEND = flags.DEFINE_enum('backend', 'process', ['process', 'ray'],
                             'Where trials run.')
_RAY_ADDRESS = flags.DEFINE_string(
    'ray_address', None, 'Join this Ray cluster (HOST:PORT, ray://HOST:PORT '
    'or auto); default: start a local Ray runtime.')
_RAY_TIMEOUT_S = flags.DEFINE_float(
    'ray_timeout_s', 20.0, 'Give up joining a Ray cluster after this long.')
_OUTPUT = flags.DEFINE_string('output', 'runs/sweep.jsonl',
                              'Results, JSON Lines (appended, resumable).')
_OVERRIDE = flags.DEFINE_multi_string(
    'override', [], 'Fixed world override NAME=VALUE (as morph-run), e.g. '
    'payload_mass=0.4 or pickup_xy=2.1,0.1; repeatable.')
_RANGE = flags.DEFINE_multi_string(
    'range', [], 'Swept world override NAME=LOW:HIGH, uniform per trial from '
    'its seed, e.g. corridor_width=0.62:0.9 or drop_xy=4.8,-0.3:5.3,0.3; '
    'repeatable.')
_SUMMARIZE = flags.DEFINE_string(
    'summarize', None, 'Only summarize this results file (no trials).')

METRIC_KEYS = metrics_lib.METRIC_KEYS  # SPEC.md section 7.
BACKENDS = ('process', 'ray')
ERROR_REASON = 'error'
PROGRESS_EVERY_S = 30.0
# Worker failures this often in a row, no trial finishing: the workers are
# at fault, not the trials.
MAX_WORKER_FAILURES = 3
ORPHAN_CHECK_S = 1.0
INTERRUPTED_EXIT_CODE = 130  # As a shell reports SIGINT.
RAY_LOCAL_IP = '127.0.0.1'
_RAY_CLUSTER_ENV = 'RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER'
_LOOPBACK_HOSTS = ('127.0.0.1', 'localhost', '::1')
LOCAL_PROBE_S = 1.0
_UNSET = object()


# -- Trials: specs, seeds, drawn overrides ------------------------------------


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


def _plain(value):
  """JSON-ready: numpy scalars and arrays, tuples to lists, NaN/inf to None."""
  if isinstance(value, dict):
    return {str(k): _plain(v) for k, v in value.items()}
  if isinstance(value, (list, tuple, np.ndarray)):
    return [_plain(v) for v in value]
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


def make_specs(names, trials, base_seed, overrides, ranges):
  """The trials of a sweep, interleaved across tasks, each validated."""
  specs = []
  for trial in range(trials):
    seed = trial_seed(base_seed, trial)
    applied = dict(overrides)
    for name, (low, high) in sorted(ranges.items()):
      applied[name] = draw_range(seed, name, low, high)
    for task in names:
      try:
        registry.layout_for(task, **applied)
      except ValueError as e:
        raise ValueError(f'trial {trial} of {task} (seed {seed}, overrides '
                         f'{applied}): {e}') from None
      specs.append(dict(task=task, seed=seed, trial=trial,
                        base_seed=base_seed, overrides=_plain(applied),
                        ranges=_plain(ranges)))
  return specs


# -- Running one trial (in a worker) ------------------------------------------


def fly_trial(task, seed, overrides):
  """One mission with the scripted agent: (metrics, world)."""
  # pylint: disable=g-import-not-at-top
  from agents import ScriptedAgent
  from morph_tasks import runner
  env = registry.load(task, seed=seed, **overrides)
  try:
    result = runner.run_episode(env, ScriptedAgent.for_env(env))
  finally:
    env.close()
  return result.metrics, result.world


def error_metrics():
  metrics = dict.fromkeys(METRIC_KEYS)
  metrics.update(success=False, failure_reason=ERROR_REASON)
  return metrics


def execute_trial(spec, trial_fn=None):
  """Runs `trial_fn(task, seed, overrides) -> (metrics, world)`: one row.

  An exception in the trial becomes an error row, never lost.
  """
  started = time.perf_counter()
  error = trace = None
  try:
    metrics, world = (trial_fn or fly_trial)(spec['task'], spec['seed'],
                                             spec['overrides'])
    full = dict.fromkeys(METRIC_KEYS)
    full.update(metrics)
    metrics = full
  except Exception as e:  # pylint: disable=broad-except
    metrics, world = error_metrics(), None
    error = ''.join(traceback.format_exception_only(type(e), e)).strip()
    trace = traceback.format_exc()
  return _plain(dict(spec, world=world, metrics=metrics, error=error,
                     traceback=trace,
                     wall_time_s=time.perf_counter() - started))


def failed_row(spec, error):
  """A row for a trial whose worker, not the trial, failed."""
  return _plain(dict(spec, world=None, metrics=error_metrics(), error=error,
                     traceback=None, wall_time_s=None))


def _watch_parent(parent_pid):
  """In a worker: exit once the sweep is gone (killed), not linger forever."""
  def watch():
    while os.getppid() == parent_pid:
      time.sleep(ORPHAN_CHECK_S)
    os._exit(1)  # pylint: disable=protected-access
  threading.Thread(target=watch, daemon=True).start()


# -- Backends ------------------------------------------------------------------


class _WorkerFailures:
  """Failures of the workers, not of the trials: retry, record, or give up.

  A trial whose worker failed is recorded as an error only once some trial
  has finished in this run (until then it is held back: it is more likely
  the workers than the trial). Failures in a row with no trial finishing in
  between end the sweep, recording nothing for them.
  """

  def __init__(self, on_row):
    self._on_row = on_row
    self._streak = 0
    self._proven = False
    self._held = []

  def finished(self, row):
    self._streak, self._proven = 0, True
    for held in self._held:
      self._on_row(held)
    self._held.clear()
    self._on_row(row)

  def failed(self, what, keys):
    """Counts one failure of the workers; raises RuntimeError after too many."""
    self._streak += 1
    if self._streak >= MAX_WORKER_FAILURES:
      raise RuntimeError(
          f'{what} failed {self._streak} times in a row with no trial '
          f'finishing (last in flight: {keys}); is the trial function '
          'importable by a fresh worker process (spawn, or a Ray worker), '
          "and a script that runs a sweep guarded by if __name__ == "
          "'__main__'?")

  def record(self, row):
    if self._proven:
      self._on_row(row)
    else:
      self._held.append(row)

  def close(self):
    if self._held:
      logging.warning('sweep: %d trial(s) lost their worker, left out (no '
                      'trial finished in this run): %s', len(self._held),
                      [row_key(r) for r in self._held])


class ProcessBackend:
  """The standard library's process pool, with spawned workers.

  A worker that dies (a crash in native code, the OOM killer) breaks the
  pool and every trial in flight with it. Those trials are flown again, one
  at a time, and one that kills its worker alone is recorded as an error.
  """

  def __init__(self, workers):
    self.workers = workers

  def start(self):
    pass

  def close(self):
    pass

  def run(self, specs, trial_fn, on_row, on_idle):
    pending, suspects = collections.deque(specs), set()
    failures = _WorkerFailures(on_row)
    context = multiprocessing.get_context('spawn')

    def new_pool():
      return concurrent.futures.ProcessPoolExecutor(
          max_workers=self.workers, mp_context=context,
          initializer=_watch_parent, initargs=(os.getpid(),))

    pool, in_flight = new_pool(), {}
    try:
      while pending or in_flight:
        cap = 1 if suspects else self.workers
        while pending and len(in_flight) < cap:
          spec = pending.popleft()
          in_flight[pool.submit(execute_trial, spec, trial_fn)] = spec
        done, _ = concurrent.futures.wait(
            in_flight, timeout=PROGRESS_EVERY_S,
            return_when=concurrent.futures.FIRST_COMPLETED)
        if not done:
          on_idle(len(in_flight))
          continue
        broken = False
        for future in done:
          try:
            row = future.result()
          except concurrent.futures.process.BrokenProcessPool:
            broken = True  # Handled below, with the rest in flight.
            continue
          except Exception as e:  # pylint: disable=broad-except
            row = failed_row(in_flight[future],
                             f'worker: {type(e).__name__}: {e}')
          spec = in_flight.pop(future)
          suspects.discard(row_key(spec))
          failures.finished(row)
        if broken:
          lost = list(in_flight.values())
          in_flight.clear()
          pool.shutdown(wait=False, cancel_futures=True)
          keys = [row_key(s) for s in lost]
          failures.failed('worker processes', keys)
          if len(lost) == 1 and keys[0] in suspects:  # Died alone: culprit.
            suspects.discard(keys[0])
            failures.record(failed_row(lost[0], 'worker process died'))
          else:
            logging.warning('sweep: a worker died; flying %s again, one at a '
                            'time', keys)
            suspects.update(keys)
            pending.extendleft(reversed(lost))
          pool = new_pool()
    finally:
      pool.shutdown(wait=False, cancel_futures=True)
      failures.close()


class RayBackend:
  """Ray: a local runtime on loopback, or an existing cluster."""

  def __init__(self, workers, address=None, timeout_s=20.0):
    self.workers = workers
    self.address = address
    self.timeout_s = timeout_s
    self._started = False
    self._saved_env = self._saved_constant = _UNSET

  def start(self):
    """Starts or joins Ray; ValueError if Ray is missing or unreachable."""
    local = self.address in (None, 'local')
    if local:
      self._loopback_only()
    try:
      import ray  # pylint: disable=g-import-not-at-top
    except ImportError:
      self.close()
      raise ValueError("--backend=ray needs Ray: pip install "
                       "'morph-tasks[ray]' (or 'ray>=2.9')") from None
    if ray.is_initialized():  # A caller's own runtime: use it, leave it up.
      self.close()
      self.workers = self.workers or _cluster_cpus(ray)
      return
    if local:
      # Workers import what the sweep imports, as spawned processes do.
      kwargs = dict(address='local',
                    num_cpus=self.workers or os.cpu_count() or 1,
                    _node_ip_address=RAY_LOCAL_IP,
                    runtime_env=dict(env_vars=dict(
                        PYTHONPATH=os.pathsep.join(p for p in sys.path if p))))
    else:
      _probe(self.address, self.timeout_s)
      kwargs = dict(address=self.address)
      host, port = _host_port(self.address)
      if host in _LOOPBACK_HOSTS and not _tcp_open(
          ray.util.get_node_ip_address(), port, LOCAL_PROBE_S):
        # A cluster on loopback only (`ray start --node-ip-address=
        # 127.0.0.1`): keep Ray from swapping in the machine's address.
        self._loopback_only()
    try:
      # In the main thread: Ray's driver does not work when started from
      # another one, so the time limit is the probe's.
      ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
    except Exception as e:  # pylint: disable=broad-except
      self.close()
      what = self.address or 'a local runtime'
      raise ValueError(f'Ray: could not start or join {what}: {e}') from e
    self._started = True
    self.workers = self.workers or _cluster_cpus(ray)

  def _loopback_only(self):
    # Ray swaps 127.0.0.1 for the machine's address unless it believes it
    # is on a laptop (no clusters): say so, for loopback runtimes only.
    self._saved_env = os.environ.get(_RAY_CLUSTER_ENV)
    os.environ[_RAY_CLUSTER_ENV] = '0'
    constants = sys.modules.get('ray._private.ray_constants')
    if constants is not None:  # Ray was imported already.
      self._saved_constant = constants.ENABLE_RAY_CLUSTER
      constants.ENABLE_RAY_CLUSTER = False

  def close(self):
    if self._started:
      import ray  # pylint: disable=g-import-not-at-top
      ray.shutdown()
      self._started = False
    if self._saved_env is not _UNSET:
      if self._saved_env is None:
        os.environ.pop(_RAY_CLUSTER_ENV, None)
      else:
        os.environ[_RAY_CLUSTER_ENV] = self._saved_env
      self._saved_env = _UNSET
    if self._saved_constant is not _UNSET:
      sys.modules['ray._private.ray_constants'].ENABLE_RAY_CLUSTER = (
          self._saved_constant)
      self._saved_constant = _UNSET

  def run(self, specs, trial_fn, on_row, on_idle):
    import ray  # pylint: disable=g-import-not-at-top
    remote = ray.remote(num_cpus=1)(execute_trial)
    pending, in_flight = collections.deque(specs), {}
    failures = _WorkerFailures(on_row)
    try:
      while pending or in_flight:
        while pending and len(in_flight) < self.workers:
          spec = pending.popleft()
          in_flight[remote.remote(spec, trial_fn)] = spec
        ready, _ = ray.wait(list(in_flight), num_returns=1,
                            timeout=PROGRESS_EVERY_S)
        if not ready:
          on_idle(len(in_flight))
          continue
        for ref in ready:
          spec = in_flight.pop(ref)
          try:
            row = ray.get(ref)
          except ray.exceptions.RayError as e:
            # Ray retried it already if a worker died; this is what is left
            # (a worker that could not load the trial, a lost node).
            failures.failed('Ray tasks', [row_key(spec)])
            failures.record(failed_row(spec, f'ray: {_last_line(e)}'))
            continue
          failures.finished(row)
    finally:
      for ref in in_flight:
        ray.cancel(ref, force=True)
      failures.close()


def _last_line(error):
  """The last line of an error's text, without terminal colours."""
  text = re.sub(r'\x1b\[[0-9;]*m', '', str(error))
  lines = [line.strip() for line in text.splitlines() if line.strip()]
  return lines[-1] if lines else type(error).__name__


def _cluster_cpus(ray):
  return max(1, int(ray.cluster_resources().get('CPU', 1)))


def _host_port(address):
  """'HOST:PORT' or 'ray://HOST:PORT' -> (host, port); ValueError if neither."""
  host, colon, port = address.split('://', 1)[-1].rpartition(':')
  if not colon or not host or not port.isdigit():
    raise ValueError(f'--ray_address={address!r} must be HOST:PORT, '
                     'ray://HOST:PORT or auto')
  return host.strip('[]'), int(port)


def _tcp_open(host, port, timeout_s):
  try:
    socket.create_connection((host, port), timeout=timeout_s).close()
  except OSError:
    return False
  return True


def _probe(address, timeout_s):
  """Fails fast, naming the address, unless a Ray cluster answers there."""
  if address == 'auto':
    return
  host, port = _host_port(address)
  try:
    socket.create_connection((host, port), timeout=timeout_s).close()
  except OSError as e:
    raise ValueError(f'--ray_address={address!r}: no Ray cluster reachable '
                     f'there ({e}); start one with `ray start --head` or '
                     'leave the flag out for a local runtime') from None
  if not address.startswith('ray://') and not _gcs_answers(
      f'{host}:{port}', timeout_s):
    raise ValueError(f'--ray_address={address!r}: something listens there '
                     f'but no Ray cluster answered within {timeout_s:g} s '
                     '(--ray_timeout_s)')


def _gcs_answers(hostport, timeout_s):
  """Whether a Ray head (its GCS) answers at HOST:PORT within the time."""
  import ray._raylet  # pylint: disable=g-import-not-at-top
  answered = threading.Event()

  def connect():  # Blocks, retrying, for as long as Ray pleases.
    try:
      # pylint: disable-next=protected-access
      ray._raylet.GcsClient(address=hostport)
      answered.set()
    except Exception:  # pylint: disable=broad-except
      pass

  threading.Thread(target=connect, daemon=True).start()
  return answered.wait(timeout_s)


# -- The results file ----------------------------------------------------------


def row_key(row):
  return (row['task'], int(row['seed']))


def read_rows(path):
  """Rows of a results file: (rows, bad line numbers, torn tail bytes).

  A last line without its newline is a torn write, unless it parses (then
  it is a good row whose newline is missing). Duplicates keep the first.
  """
  with open(path, 'rb') as f:
    data = f.read()
  end = data.rfind(b'\n') + 1
  lines, tail = data[:end].split(b'\n')[:-1], data[end:]
  rows, bad, seen, torn = [], [], set(), b''
  for number, line in enumerate(lines + [tail], 1):
    if not line.strip():
      continue
    row = _parse_row(line)
    if row is None:
      if number <= len(lines):
        bad.append(number)
      else:
        torn = tail
    elif row_key(row) not in seen:
      seen.add(row_key(row))
      rows.append(row)
  return rows, bad, torn


def _parse_row(line):
  try:
    row = json.loads(line)
    row_key(row)
  except (ValueError, KeyError, TypeError):
    return None
  return row if isinstance(row.get('metrics'), dict) else None


def _config(row):
  ranges = row.get('ranges') or {}
  fixed = {k: v for k, v in (row.get('overrides') or {}).items()
           if k not in ranges}
  return json.dumps(dict(overrides=fixed, ranges=ranges), sort_keys=True)


class ResultsFile:
  """The sweep's JSON Lines file: locked, repaired, appended and fsync'd."""

  def __init__(self, path):
    self.path = path
    self._fd = None
    self._created = False
    self.appended = 0

  def open(self):
    """Opens (creating) and locks the file, repairing a torn tail: rows."""
    directory = os.path.dirname(os.path.abspath(self.path))
    os.makedirs(directory, exist_ok=True)
    self._created = not os.path.exists(self.path)
    self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_APPEND, 0o644)
    try:
      fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
      self.close()
      raise ValueError(
          f'{self.path} is being written by another sweep') from None
    rows, bad, torn = read_rows(self.path)
    size = os.fstat(self._fd).st_size
    if bad:
      logging.warning('%s: dropping %d unreadable line(s): %s', self.path,
                      len(bad), bad)
      self._rewrite(rows)
    elif torn:
      logging.warning('%s: dropping a torn last line (%d bytes) left by an '
                      'interrupted sweep', self.path, len(torn))
      os.ftruncate(self._fd, size - len(torn))
      os.fsync(self._fd)
    elif size and _last_byte(self._fd, size) != b'\n':
      self._write(b'\n')  # A good last row without its newline.
    return rows

  def _rewrite(self, rows):
    from morph_tasks import figures  # pylint: disable=g-import-not-at-top
    figures.atomic_write(self.path, lambda p: _write_lines(p, rows))
    os.close(self._fd)  # The old file's, now replaced.
    self._fd = os.open(self.path, os.O_RDWR | os.O_APPEND)
    fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)

  def append(self, row):
    self._write((json.dumps(row) + '\n').encode())
    self.appended += 1

  def _write(self, data):
    view = memoryview(data)
    while view:
      view = view[os.write(self._fd, view):]
    os.fsync(self._fd)

  def close(self):
    """Closes and unlocks; removes the file if this sweep made it in vain."""
    if self._fd is not None:
      if self._created and not self.appended:
        os.remove(self.path)
      os.close(self._fd)  # Also releases the lock.
      self._fd = None


def _last_byte(fd, size):
  return os.pread(fd, 1, size - 1)


def _write_lines(path, rows):
  with open(path, 'w') as f:
    for row in rows:
      f.write(json.dumps(row) + '\n')
    f.flush()
    os.fsync(f.fileno())


# -- Progress ------------------------------------------------------------------


class Progress:
  """Counts finished trials and logs done, success so far, rate, time left."""

  def __init__(self, total, previous_rows, clock=time.monotonic):
    self.total = total
    self.done = len(previous_rows)
    self.previous = self.done
    self.successes = sum(bool(r['metrics'].get('success'))
                         for r in previous_rows)
    self._clock = clock
    self._started = clock()

  def add(self, row):
    self.done += 1
    self.successes += bool(row['metrics'].get('success'))

  def line(self, running=None):
    finished = self.done - self.previous
    elapsed = self._clock() - self._started
    rate = finished / elapsed if finished and elapsed > 0 else None
    left = self.total - self.done
    text = (f'{self.done}/{self.total} trials done'
            + (f' ({self.previous} before)' if self.previous else '')
            + f', success {self.successes}/{self.done}'
            + (f' ({100 * self.successes / self.done:.0f} %)'
               if self.done else ''))
    if running is not None:
      text += f', {running} running'
    if rate:
      text += f', {60 * rate:.1f} trials/min, ~{_duration(left / rate)} left'
    return text


def _duration(seconds):
  seconds = int(round(seconds))
  if seconds >= 3600:
    return f'{seconds // 3600}h{seconds % 3600 // 60:02d}m'
  if seconds >= 60:
    return f'{seconds // 60}m{seconds % 60:02d}s'
  return f'{seconds}s'


# -- The sweep -----------------------------------------------------------------


def make_backend(backend, workers, ray_address=None, ray_timeout_s=20.0):
  if backend == 'process':
    if ray_address:
      raise ValueError('--ray_address needs --backend=ray')
    return ProcessBackend(workers or os.cpu_count() or 1)
  if backend == 'ray':
    return RayBackend(workers, ray_address, ray_timeout_s)
  raise ValueError(f'backend {backend!r} is not one of {", ".join(BACKENDS)}')


def sweep(task, trials, output, seed=0, workers=None, backend='process',
          ray_address=None, ray_timeout_s=20.0, overrides=None, ranges=None,
          trial_fn=None, summary=True):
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
    ray_timeout_s: how long to wait for Ray to start or answer.
    overrides: fixed world overrides {name: value}.
    ranges: swept overrides {name: (low, high)}, uniform per trial.
    trial_fn: `(task, seed, overrides) -> (metrics, world)`, picklable (a
      module-level function); None flies the scripted agent.
    summary: also write the summary files next to `output`.

  Raises:
    ValueError: bad input, before any trial runs and before `output` is
      touched.
  """
  run = Sweep.prepare(task, trials, output, seed=seed, workers=workers,
                      backend=backend, ray_address=ray_address,
                      ray_timeout_s=ray_timeout_s, overrides=overrides,
                      ranges=ranges, trial_fn=trial_fn)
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
              overrides=None, ranges=None, trial_fn=None):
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
    check_ranges(names, overrides, ranges)
    if trial_fn is None:
      _check_agent_imports()
    specs = make_specs(names, trials, seed, overrides, ranges)
    before = read_rows(output)[0] if os.path.exists(output) else []
    _check_same_config(output, before, specs[0])
    engine = make_backend(backend, workers, ray_address, ray_timeout_s)
    missing = {row_key(s) for s in specs} - {row_key(r) for r in before}
    if missing:  # Else nothing to fly: no need to start Ray.
      engine.start()
    results = ResultsFile(output)
    try:
      rows = results.open()
      if not missing and {row_key(s) for s in specs} - {
          row_key(r) for r in rows}:  # The file lost rows since it was read.
        engine.start()
    except BaseException:
      results.close()
      engine.close()
      raise
    return cls(specs, names, engine, results, rows, trial_fn, backend)

  def run(self):
    """Flies the missing trials, appending each row as it comes: all rows."""
    rows, results, engine = self._rows, self._results, self._engine
    try:
      done = {row_key(r) for r in rows}
      wanted = {row_key(s) for s in self._specs}
      todo = [s for s in self._specs if row_key(s) not in done]
      progress = Progress(len(self._specs),
                          [r for r in rows if row_key(r) in wanted])
      logging.info('sweep: %d trial(s) of %s into %s: %d already there, %d '
                   'to fly on %d %s worker(s)', len(self._specs),
                   ', '.join(self._names), results.path,
                   len(self._specs) - len(todo), len(todo), engine.workers,
                   self._backend)

      def on_row(row):
        key = row_key(row)
        if key in done:  # Never twice.
          return
        done.add(key)
        results.append(row)
        rows.append(row)
        progress.add(row)
        m = row['metrics']
        logging.info('sweep: %s seed %d: %s%s (%.1f s); %s', key[0], key[1],
                     'success' if m['success'] else m['failure_reason'],
                     f' [{row["error"]}]' if row.get('error') else '',
                     row['wall_time_s'] or 0.0, progress.line())

      def on_idle(running):
        logging.info('sweep: %s', progress.line(running))

      if todo:
        engine.run(todo, self._trial_fn, on_row, on_idle)
    finally:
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
  # pylint: disable=g-import-not-at-top
  from morph_tasks import figures
  summary = sweep_stats.summarize(rows)
  paths = summary_paths(path)
  written = []
  title = summary_title(path)
  markdown = sweep_stats.summary_markdown(summary, title=title)
  figures.atomic_write(paths['markdown'], lambda p: _write_text(p, markdown))
  figures.atomic_write(
      paths['json'],
      lambda p: _write_text(p, json.dumps(summary, indent=2) + '\n'))
  written += [paths['markdown'], paths['json']]
  for factor, bins in summary['success_vs'].items():
    if any(b['trials'] for b in bins):
      target = paths[f'success_vs_{factor}']
      plot_success_vs(factor, bins, target)
      written.append(target)
  return summary, written


def _write_text(path, text):
  with open(path, 'w') as f:
    f.write(text)


def plot_success_vs(factor, bins, path):
  """Binned success rate against one factor, with 95 % Wilson error bars."""
  # pylint: disable=g-import-not-at-top
  from morph_tasks import figures
  import matplotlib.pyplot as plt
  used = [b for b in bins if b['trials']]
  centres = [(b['low'] + b['high']) / 2 for b in used]
  rates = [b['rate'] for b in used]
  errors = [[max(0.0, b['rate'] - b['ci95_low']) for b in used],
            [max(0.0, b['ci95_high'] - b['rate']) for b in used]]
  fig, ax = plt.subplots(figsize=(5.5, 3.8))
  widths = [b['high'] - b['low'] for b in used]
  if any(widths):
    ax.bar(centres, rates, width=[0.9 * w for w in widths], color='C0',
           alpha=0.35)
  ax.errorbar(centres, rates, yerr=errors, fmt='o', color='C0', capsize=4)
  for x, b in zip(centres, used):
    ax.annotate(f'n={b["trials"]}', (x, 1.06), ha='center', fontsize=7)
  ax.set_ylim(-0.05, 1.15)
  ax.set_xlabel(sweep_stats.FACTORS[factor])
  ax.set_ylabel('success rate (95 % Wilson)')
  ax.set_title(f'success against {factor.replace("_", " ")} '
               f'({sum(b["trials"] for b in used)} trials)')
  fig.tight_layout()
  figures.atomic_write(path, lambda p: fig.savefig(p, dpi=90))
  plt.close(fig)


def summarize_file(path):
  """Summary of a results file (read only; a torn tail is ignored)."""
  if not os.path.isfile(path):
    raise ValueError(f'--summarize={path!r}: no such file')
  rows, bad, torn = read_rows(path)
  if bad or torn:
    logging.warning('%s: ignoring %d unreadable line(s)%s', path, len(bad),
                    ' and a torn last line' if torn else '')
  return write_summary(path, rows)


# -- Command line --------------------------------------------------------------


def main(argv):
  if len(argv) > 1:
    raise app.UsageError(f'unexpected arguments: {argv[1:]}')
  try:  # Bad input: a usage error, before any trial flies.
    if _SUMMARIZE.value:
      run = None
      summary, written = summarize_file(_SUMMARIZE.value)
    else:
      run = Sweep.prepare(
          _TASK.value, _TRIALS.value, _OUTPUT.value, seed=_SEED.value,
          workers=_WORKERS.value, backend=_BACKEND.value,
          ray_address=_RAY_ADDRESS.value, ray_timeout_s=_RAY_TIMEOUT_S.value,
          overrides=registry.parse_overrides(_OVERRIDE.value),
          ranges=parse_ranges(_RANGE.value))
  except ValueError as e:
    raise app.UsageError(str(e)) from e
  path = _SUMMARIZE.value or _OUTPUT.value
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
  app.run(main)


if __name__ == '__main__':
  run_main()
