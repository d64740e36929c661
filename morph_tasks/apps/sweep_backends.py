"""Where a sweep's trials run: a local process pool, or Ray.

Both run `sweep_trials.execute_trial` on each spec and hand every row to
`on_row` in the calling (the sweep's) process as it finishes, which alone
writes the results file. A trial that kills its worker (a crash in native
code, the OOM killer) is that trial's failure: an error row. Workers that
keep failing with no trial finishing end the sweep.
"""

import concurrent.futures
import multiprocessing
import os
import re
import socket
import subprocess
import sys

from absl import logging
import pebble

from morph_tasks.apps import sweep_trials

BACKENDS = ('process', 'ray')
# Worker failures this often in a row, no trial finishing: the workers are
# at fault, not the trials.
MAX_WORKER_FAILURES = 3
# A Ray task whose worker died is flown once more (its node may have been
# lost) before it is recorded as an error.
RAY_MAX_RETRIES = 1
# Read by Ray when it is first imported: with it off, Ray keeps to
# loopback instead of swapping in the machine's address.
RAY_CLUSTER_ENV = 'RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER'
LOOPBACK_HOSTS = ('127.0.0.1', 'localhost', '::1')


def make_backend(backend, workers, ray_address=None, ray_timeout_s=20.0):
  """A backend by name; ValueError for an unknown one or a stray address."""
  if backend == 'process':
    if ray_address:
      raise ValueError('--ray_address needs --backend=ray')
    return ProcessBackend(workers or os.cpu_count() or 1)
  if backend == 'ray':
    return RayBackend(workers, ray_address, ray_timeout_s)
  raise ValueError(f'backend {backend!r} is not one of {", ".join(BACKENDS)}')


class WorkerFailures:
  """Failures of the workers, not of the trials: record them, or give up.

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

  def failed(self, spec, error, what):
    """One trial's worker failed; RuntimeError after too many in a row."""
    self._streak += 1
    key = sweep_trials.row_key(spec)
    if self._streak >= MAX_WORKER_FAILURES:
      raise RuntimeError(
          f'{what} failed {self._streak} times in a row with no trial '
          f'finishing (last: {key}: {error}); is the trial function '
          'importable by a fresh worker process (spawn, or a Ray worker), '
          "and a script that runs a sweep guarded by if __name__ == "
          "'__main__'?")
    row = sweep_trials.failed_row(spec, error)
    if self._proven:
      self._on_row(row)
    else:
      self._held.append(row)

  def close(self):
    if self._held:
      logging.warning('sweep: %d trial(s) lost their worker, left out (no '
                      'trial finished in this run): %s', len(self._held),
                      [sweep_trials.row_key(r) for r in self._held])


class ProcessBackend:
  """A pool of spawned worker processes (pebble's, which replaces a worker
  that dies and fails only the trial it was running)."""

  def __init__(self, workers):
    self.workers = workers

  def start(self):
    pass

  def close(self):
    pass

  def run(self, specs, trial_fn, on_row):
    failures = WorkerFailures(on_row)
    pool = pebble.ProcessPool(max_workers=self.workers,
                              context=multiprocessing.get_context('spawn'))
    try:
      futures = {pool.schedule(sweep_trials.execute_trial,
                               args=(spec, trial_fn)): spec for spec in specs}
      for future in concurrent.futures.as_completed(futures):
        spec = futures[future]
        try:
          row = future.result()
        except pebble.ProcessExpired as e:
          failures.failed(spec, 'worker process died', 'worker processes')
          logging.warning('sweep: %s: its worker died (exit code %s)',
                          sweep_trials.row_key(spec), e.exitcode)
          continue
        except Exception as e:  # pylint: disable=broad-except
          # The row did not come back (it could not be pickled, say).
          failures.failed(spec, f'worker: {type(e).__name__}: {e}',
                          'worker processes')
          continue
        failures.finished(row)
    finally:
      pool.stop()
      pool.join()
      failures.close()


class RayBackend:
  """Ray tasks: on a local runtime (loopback only), or an existing cluster.

  Only Ray's public API: `ray.init`, remote tasks with retries, `ray.wait`.
  """

  def __init__(self, workers, address=None, timeout_s=20.0):
    self.workers = workers
    self.address = address
    self.timeout_s = timeout_s
    self._started = False

  @property
  def local(self):
    return self.address in (None, 'local')

  @property
  def loopback(self):
    """A local runtime, or a cluster joined at a loopback address (one
    started on this machine with `--node-ip-address=127.0.0.1`)."""
    return self.local or (self.address != 'auto' and _host_port(
        self.address)[0] in LOOPBACK_HOSTS)

  def start(self):
    """Starts or joins Ray; ValueError if Ray is missing or unreachable."""
    if self.loopback and 'ray' not in sys.modules:
      os.environ.setdefault(RAY_CLUSTER_ENV, '0')
    try:
      import ray  # pylint: disable=g-import-not-at-top
    except ImportError:
      raise ValueError("--backend=ray needs Ray: pip install "
                       "'morph-tasks[ray]' (or 'ray>=2.9')") from None
    if ray.is_initialized():  # A caller's own runtime: use it, leave it up.
      self.workers = self.workers or _cluster_cpus(ray)
      return
    if self.local:
      # Workers import what the sweep imports, as spawned processes do.
      kwargs = dict(address='local',
                    num_cpus=self.workers or os.cpu_count() or 1,
                    runtime_env=dict(env_vars=dict(
                        PYTHONPATH=os.pathsep.join(p for p in sys.path if p))))
    else:
      check_reachable(self.address, self.timeout_s, loopback=self.loopback)
      kwargs = dict(address=self.address)
    try:
      ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
    except Exception as e:  # pylint: disable=broad-except
      what = self.address or 'a local runtime'
      raise ValueError(f'Ray: could not start or join {what}: {e}') from e
    self._started = True
    self.workers = self.workers or _cluster_cpus(ray)

  def close(self):
    if self._started:
      import ray  # pylint: disable=g-import-not-at-top
      ray.shutdown()
      self._started = False

  def run(self, specs, trial_fn, on_row):
    import ray  # pylint: disable=g-import-not-at-top
    remote = ray.remote(num_cpus=1, max_retries=RAY_MAX_RETRIES)(
        sweep_trials.execute_trial)
    pending, in_flight = list(reversed(specs)), {}
    failures = WorkerFailures(on_row)
    try:
      while pending or in_flight:
        # No more in flight than workers, so a long sweep's rows come in
        # order and an interrupted one leaves few trials half flown.
        while pending and len(in_flight) < self.workers:
          spec = pending.pop()
          in_flight[remote.remote(spec, trial_fn)] = spec
        (ref,), _ = ray.wait(list(in_flight), num_returns=1)
        spec = in_flight.pop(ref)
        try:
          row = ray.get(ref)
        except ray.exceptions.RayError as e:
          # What is left after Ray's retries: a worker that died each time,
          # one that could not load the trial, a lost node.
          failures.failed(spec, f'ray: {_last_line(e)}', 'Ray tasks')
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


def check_reachable(address, timeout_s, loopback=False):
  """Fails fast, naming the address, unless a Ray cluster answers there.

  `ray.init` waits out Ray's own, long, connection retries (minutes, where
  something else listens), and must run in the main thread. So: a plain
  TCP connect first, then `ray.init` in a child process that is given
  `timeout_s` to join and is ended after it.
  """
  if address != 'auto':
    host, port = _host_port(address)
    try:
      socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as e:
      raise ValueError(f'--ray_address={address!r}: no Ray cluster reachable '
                       f'there ({e}); start one with `ray start --head` or '
                       'leave the flag out for a local runtime') from None
  probe = ('import sys, ray; ray.init(address=sys.argv[1], '
           'include_dashboard=False, log_to_driver=False); ray.shutdown()')
  try:
    done = subprocess.run(
        [sys.executable, '-c', probe, address], capture_output=True,
        text=True, timeout=timeout_s, check=False,
        env=dict(os.environ, **({RAY_CLUSTER_ENV: '0'} if loopback else {})))
  except subprocess.TimeoutExpired:
    raise ValueError(f'--ray_address={address!r}: no Ray cluster answered '
                     f'within {timeout_s:g} s (--ray_timeout_s)') from None
  if done.returncode != 0:
    raise ValueError(f'--ray_address={address!r}: could not join a Ray '
                     f'cluster there: {_last_line(done.stderr)}')
