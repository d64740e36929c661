"""Tests of morph-sweep: statistics, rows, resuming, backends, bad input.

Most sweeps here fly an injected fast trial (a module-level function, so
spawned workers can import it); a few fly real, short missions. Run as a
script, this file is the kill-and-resume test's sweep process.
"""

import importlib.util
import json
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from morph_tasks import registry
from morph_tasks.apps import results_file
from morph_tasks.apps import sweep
from morph_tasks.apps import sweep_stats
from morph_tasks.apps import sweep_trials

HERE = os.path.dirname(os.path.abspath(__file__))
SHAPES = ('box', 'cylinder', 'sphere')
SLOW_TRIAL_S = 0.3
KILL_TRIALS = 12
WAIT_FOR_ROWS_S = 120.0

# Not imported here: the sweep imports Ray itself, when a sweep needs it.
HAVE_RAY = importlib.util.find_spec('ray') is not None
needs_ray = pytest.mark.skipif(
    not HAVE_RAY, reason="Ray is not installed (pip install 'ray>=2.9')")


def _agent_imports():
  try:
    import agents.scripted  # pylint: disable=g-import-not-at-top,unused-import
  except Exception:  # pylint: disable=broad-except
    return False
  return True


needs_agent = pytest.mark.skipif(
    not _agent_imports(), reason='the scripted agent does not import yet')


# -- Injected trials (module level: workers import them) -----------------------


def fast_trial(task, seed, overrides, conditions):
  """Deterministic fake mission: metrics from the seed and the overrides."""
  rng = np.random.RandomState(seed % 2**32)
  shape = task.split('_')[1] if task != 'random_any' else SHAPES[seed % 3]
  world = dict(payload_shape=shape,
               corridor_width_m=overrides.get('corridor_width',
                                              float(rng.uniform(0.62, 0.9))),
               payload_size_m=float(rng.uniform(0.15, 0.24)),
               payload_mass_kg=overrides.get('payload_mass',
                                             float(rng.uniform(0.2, 0.5))))
  if seed % 5 == 0:
    raise RuntimeError(f'injected failure at seed {seed}')
  success = world['corridor_width_m'] > 0.7
  metrics = dict(success=success,
                 failure_reason=None if success else 'wall_contact',
                 rms_position_error_m=float(rng.uniform(0.1, 0.3)),
                 final_drop_error_m=float(rng.uniform(0.0, 0.2)),
                 footprint_reduction_pct=np.float64(rng.uniform(70, 90)),
                 corridor_width_m=world['corridor_width_m'],
                 shape_true=shape, wall_contacts=np.int64(0),
                 grasp_force_n=float('nan'))
  return metrics, world


def slow_trial(task, seed, overrides, conditions):
  time.sleep(SLOW_TRIAL_S)
  return fast_trial(task, seed + 1, overrides, conditions)  # Never the injected error.


def crashing_trial(task, seed, overrides, conditions):
  """Kills its worker process at trial 2 of base seed 0 (or always)."""
  if seed == sweep_trials.trial_seed(0, 2) or overrides.get('payload_mass') == 0.25:
    os._exit(3)  # pylint: disable=protected-access
  return fast_trial(task, seed + 1, overrides, conditions)


# A Ray head on loopback for the cluster test: prints its address, stays up
# until its standard input closes.
RAY_HEAD = """
import os, sys
os.environ['RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER'] = '0'
import ray
ray.init(num_cpus=2, include_dashboard=False, runtime_env=dict(
    env_vars=dict(PYTHONPATH=os.environ['PYTHONPATH'])))
print(ray.get_runtime_context().gcs_address, flush=True)
sys.stdin.read()
ray.shutdown()
"""


def _lines(path):
  with open(path, 'rb') as f:
    return f.read().splitlines()


def _keys(path):
  return [(r['task'], r['seed']) for r in map(json.loads, _lines(path))]


def _without_wall_time(rows):
  return {sweep_trials.row_key(r): {k: v for k, v in r.items() if k != 'wall_time_s'}
          for r in rows}


# -- Statistics ----------------------------------------------------------------


class TestStats:

  @pytest.mark.parametrize('successes, trials, expected', [
      # By hand: centre (p + z^2/2n) / (1 + z^2/n), half-width
      # z / (1 + z^2/n) sqrt(p(1-p)/n + z^2/4n^2), z = 1.96.
      (0, 10, (0.0, 0.27753)),
      (10, 10, (0.72247, 1.0)),
      (5, 10, (0.23659, 0.76341)),
      (1, 4, (0.04558, 0.69936)),
  ])
  def test_wilson_interval_known_values(self, successes, trials, expected):
    low, high = sweep_stats.wilson_interval(successes, trials)
    assert low == pytest.approx(expected[0], abs=1e-5)
    assert high == pytest.approx(expected[1], abs=1e-5)

  def test_wilson_interval_edges(self):
    assert sweep_stats.wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError, match='11 of 10'):
      sweep_stats.wilson_interval(11, 10)

  def test_percentile_interpolates_and_skips_missing(self):
    values = [4.0, None, 1.0, float('nan'), 3.0, 2.0]
    assert sweep_stats.percentile(values, 50) == pytest.approx(2.5)
    assert sweep_stats.percentile(values, 95) == pytest.approx(3.85)
    assert sweep_stats.percentile(values, 0) == 1.0
    assert sweep_stats.percentile(values, 100) == 4.0
    assert sweep_stats.percentile([None], 50) is None
    assert sweep_stats.percentile([7.0], 95) == 7.0

  def test_binning(self):
    assert sweep_stats.bin_edges([0.6, 0.7, 0.8, 0.9]) == pytest.approx(
        [0.6, 0.75, 0.9])
    assert sweep_stats.bin_edges([0.5, 0.5, None]) == [0.5, 0.5]
    assert sweep_stats.bin_edges([None]) == []
    bins = sweep_stats.binned_success([0.6, 0.7, 0.8, 0.9, None],
                                      [True, False, True, True, True],
                                      [0.6, 0.75, 0.9])
    assert [(b['trials'], b['successes']) for b in bins] == [(2, 1), (2, 2)]
    assert bins[0]['rate'] == 0.5
    assert (bins[0]['ci95_low'], bins[0]['ci95_high']) == pytest.approx(
        sweep_stats.wilson_interval(1, 2))

  def test_summarize_hand_made_rows(self):
    def row(shape, success, reason=None, rms=None, width=0.7):
      return dict(task=f'random_{shape}', seed=len(rows),
                  world=dict(payload_shape=shape, corridor_width_m=width,
                             payload_size_m=0.2, payload_mass_kg=None),
                  metrics=dict(success=success, failure_reason=reason,
                               rms_position_error_m=rms, shape_true=shape))
    rows = []
    rows += [row('box', True, rms=0.1), row('box', True, rms=0.3, width=0.9)]
    rows += [row('box', False, 'wall_contact', rms=5.0)]
    rows += [row('sphere', False, 'error'), row('sphere', False, 'error')]
    summary = sweep_stats.summarize(rows)
    assert summary['trials'] == 5
    assert summary['success']['overall']['successes'] == 2
    assert summary['success']['by_shape']['box']['rate'] == pytest.approx(2 / 3)
    assert summary['success']['by_shape']['sphere']['rate'] == 0.0
    rms = summary['distributions']['rms_position_error_m']['overall']
    assert rms == dict(n=2, median=pytest.approx(0.2), p95=pytest.approx(0.29))
    assert summary['failure_reasons'] == {'error': 2, 'wall_contact': 1}
    width_bins = summary['success_vs']['corridor_width']
    assert sum(b['trials'] for b in width_bins) == 5
    assert summary['success_vs']['payload_mass'] == []  # No values.
    text = sweep_stats.summary_markdown(summary)
    assert '| box | 2/3 | 66.7 %' in text
    assert '| error | 2 |' in text


# -- Seeds, ranges, specs ------------------------------------------------------


class TestSpecs:

  def test_trial_seeds_are_stable_and_distinct(self):
    seeds = [sweep_trials.trial_seed(7, i) for i in range(200)]
    assert seeds == [sweep_trials.trial_seed(7, i) for i in range(200)]
    assert len(set(seeds)) == 200
    assert seeds[:5] != [sweep_trials.trial_seed(8, i) for i in range(5)]

  def test_ranges_draw_from_the_seed_within_bounds(self):
    specs = sweep_trials.make_specs(('random_box',), 50, 3,
                             dict(payload_mass=0.3),
                             dict(corridor_width=(0.62, 0.9)))
    widths = [s['overrides']['corridor_width'] for s in specs]
    assert all(0.62 <= w <= 0.9 for w in widths)
    assert len(set(widths)) == 50
    assert {s['overrides']['payload_mass'] for s in specs} == {0.3}
    again = sweep_trials.make_specs(('random_box',), 50, 3, dict(payload_mass=0.3),
                             dict(corridor_width=(0.62, 0.9),
                                  payload_size=(0.15, 0.2)))
    # Adding a range leaves the others' draws alone.
    assert [s['overrides']['corridor_width'] for s in again] == widths

  def test_pair_ranges(self):
    specs = sweep_trials.make_specs(('random_any',), 5, 0, {},
                             dict(drop_xy=((4.8, -0.3), (5.3, 0.3))))
    for spec in specs:
      x, y = spec['overrides']['drop_xy']
      assert 4.8 <= x <= 5.3 and -0.3 <= y <= 0.3

  def test_parse_flags(self):
    assert sweep_trials.parse_ranges(['corridor_width=0.6:0.9']) == {
        'corridor_width': (0.6, 0.9)}
    assert sweep_trials.parse_ranges(['drop_xy=4.8,-0.3:5.3,0.3']) == {
        'drop_xy': ((4.8, -0.3), (5.3, 0.3))}
    assert registry.parse_overrides(['pickup_xy=2,0.1']) == {
        'pickup_xy': (2.0, 0.1)}
    with pytest.raises(ValueError, match='LOW:HIGH'):
      sweep_trials.parse_ranges(['corridor_width=0.6'])

  def test_parse_conditions(self):
    conditions, ranges = sweep_trials.parse_conditions(
        'realistic', ['wind_mean_speed_m_s=3', 'rotor_time_constant_s=0.03:0.05'],
        ['position_noise_m=0:0.05'])
    assert conditions == dict(base='realistic', wind_mean_speed_m_s=3.0,
                              rotor_time_constant_s=(0.03, 0.05))
    assert ranges == dict(position_noise_m=(0.0, 0.05))
    with pytest.raises(ValueError, match='FIELD=VALUE'):
      sweep_trials.parse_conditions('ideal', ['wind'], [])
    with pytest.raises(ValueError, match='low is above high'):
      sweep_trials.parse_conditions('ideal', [], ['position_noise_m=0.2:0.1'])
    with pytest.raises(ValueError, match='both as a condition'):
      sweep_trials.parse_conditions('ideal', ['position_noise_m=0.1'],
                                    ['position_noise_m=0:0.2'])

  def test_condition_ranges_draw_per_trial_into_every_spec(self):
    specs = sweep_trials.make_specs(
        ['random_box'], 20, 0, {}, {}, dict(base='realistic'),
        dict(position_noise_m=(0.0, 0.05), max_distractors=(0, 3)))
    noises = [s['conditions']['position_noise_m'] for s in specs]
    assert all(0.0 <= n <= 0.05 for n in noises)
    assert len(set(noises)) == len(specs)
    assert {s['conditions']['max_distractors'] for s in specs} <= {0, 1, 2, 3}
    assert all(s['conditions']['base'] == 'realistic' for s in specs)
    assert specs[0]['condition_ranges'] == dict(
        position_noise_m=[0.0, 0.05], max_distractors=[0, 3])


# -- Bad input -----------------------------------------------------------------


class TestBadInput:

  @pytest.mark.parametrize('kwargs, message', [
      (dict(task='no_such_task'), "no task or tag named 'no_such_task'"),
      (dict(trials=0), r'--trials=0 must be an integer >= 1'),
      (dict(trials=-3), r'--trials=-3 must be an integer >= 1'),
      (dict(workers=0), r'--workers=0 must be an integer >= 1'),
      (dict(seed=-1), r'--seed=-1 must be an integer >= 0'),
      (dict(ranges=dict(corridor_width=(0.9, 0.7))),
       r'corridor_width=0.9:0.7: low is above high \(allowed: \(0.38, 2.5\] m'),
      (dict(ranges=dict(corridor_width=(0.3, 0.7))),
       r'0.3 is out of range: allowed \(0.38, 2.5\] m'),
      (dict(ranges=dict(wind=(0.0, 1.0))), "unknown range 'wind'"),
      (dict(ranges=dict(pickup_xy=(2.0, 2.2))), 'must each be X,Y'),
      (dict(overrides=dict(corridor_width=0.7),
            ranges=dict(corridor_width=(0.6, 0.8))), 'both as an override'),
      (dict(overrides=dict(payload_mass=9.0)), 'payload_mass=9.0 is out of'),
      (dict(backend='slurm'), "backend 'slurm' is not one of"),
      (dict(ray_address='127.0.0.1:1'), '--ray_address needs --backend=ray'),
      (dict(conditions=dict(base='sunny')), "unknown conditions preset 'sunny'"),
      (dict(conditions=dict(base='realistic', windy=1.0)),
       r'unknown conditions field\(s\) windy'),
      (dict(condition_ranges=dict(position_noise_m=(0.0, 0.9))),
       r'position_noise_m=0.9 is not allowed: a number in \[0, 0.5\] m'),
  ])
  def test_raises_before_any_work(self, tmp_path, kwargs, message):
    output = str(tmp_path / 'out.jsonl')
    args = dict(task='random_any', trials=2, output=output,
                trial_fn=fast_trial, summary=False)
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
      sweep.sweep(**args)
    assert os.listdir(tmp_path) == []

  @needs_ray
  def test_unreachable_ray_address(self, tmp_path):
    output = str(tmp_path / 'out.jsonl')
    with pytest.raises(ValueError, match=r"--ray_address='127.0.0.1:1': no "
                       'Ray cluster reachable'):
      sweep.sweep('random_any', 2, output, backend='ray',
                  ray_address='127.0.0.1:1', ray_timeout_s=2.0,
                  trial_fn=fast_trial)
    assert os.listdir(tmp_path) == []

  @needs_ray
  def test_a_listener_that_is_not_ray(self, tmp_path):
    output = str(tmp_path / 'out.jsonl')
    with socket.create_server(('127.0.0.1', 0)) as server:
      address = '127.0.0.1:%d' % server.getsockname()[1]
      with pytest.raises(ValueError, match=f"--ray_address='{address}': no "
                         r'Ray cluster answered within 3 s'):
        sweep.sweep('random_any', 2, output, backend='ray',
                    ray_address=address, ray_timeout_s=3.0,
                    trial_fn=fast_trial)
    assert os.listdir(tmp_path) == []

  def test_command_line_usage_error(self, tmp_path):
    output = tmp_path / 'out.jsonl'
    done = subprocess.run(
        [sys.executable, '-m', 'morph_tasks.apps.sweep', '--trials=0',
         f'--output={output}'], capture_output=True, text=True, timeout=120,
        check=False)
    assert done.returncode != 0
    assert '--trials=0 must be an integer >= 1' in done.stderr
    assert not output.exists()

  def test_another_configuration_in_the_file(self, tmp_path):
    output = str(tmp_path / 'out.jsonl')
    sweep.sweep('random_box', 1, output, workers=1, trial_fn=slow_trial,
                summary=False)
    with pytest.raises(ValueError, match='another sweep configuration'):
      sweep.sweep('random_box', 2, output, workers=1, trial_fn=slow_trial,
                  overrides=dict(payload_mass=0.4), summary=False)
    assert len(_lines(output)) == 1


# -- Rows, resuming, errors, summary -------------------------------------------


class TestSweep:

  def test_rows_appended_resumed_and_summarized(self, tmp_path):
    output = str(tmp_path / 'sweep.jsonl')
    ranges = dict(corridor_width=(0.62, 0.9))
    rows = sweep.sweep('random_any', 6, output, seed=11, workers=2,
                       ranges=ranges, trial_fn=fast_trial)
    first = _lines(output)
    assert len(first) == len(rows) == 6
    seeds = {sweep_trials.trial_seed(11, i) for i in range(6)}
    assert {r['seed'] for r in map(json.loads, first)} == seeds
    row = json.loads(first[0])
    assert set(row) == {'task', 'seed', 'trial', 'base_seed', 'overrides',
                        'ranges', 'conditions', 'condition_ranges', 'world',
                        'metrics', 'error', 'traceback', 'wall_time_s'}
    assert row['conditions'] == {'base': 'ideal'}
    assert set(row['metrics']) == set(sweep_trials.METRIC_KEYS)
    assert row['ranges'] == {'corridor_width': [0.62, 0.9]}

    # Errors are rows too, and the sweep goes on.
    errors = [r for r in rows if r['error']]
    assert all(r['seed'] % 5 == 0 for r in errors)
    for r in errors:
      assert 'injected failure' in r['error']
      assert r['metrics']['success'] is False
      assert r['metrics']['failure_reason'] == 'error'
    assert all(r['metrics']['grasp_force_n'] is None for r in rows)  # NaN.

    # Rerun with more trials: the six are kept as they are, four added.
    rows = sweep.sweep('random_any', 10, output, seed=11, workers=2,
                       ranges=ranges, trial_fn=fast_trial)
    lines = _lines(output)
    assert lines[:6] == first
    assert len(lines) == len(rows) == 10
    assert len(set(_keys(output))) == 10
    # The same command once more flies nothing.
    sweep.sweep('random_any', 10, output, seed=11, workers=2, ranges=ranges,
                trial_fn=fast_trial)
    assert _lines(output) == lines

    stem = str(tmp_path / 'sweep')
    summary = json.loads(open(stem + '_summary.json').read())
    assert summary['trials'] == 10
    assert summary['success']['overall']['successes'] == sum(
        json.loads(l)['metrics']['success'] for l in lines)
    assert '95 % Wilson' in open(stem + '_summary.md').read()
    for factor in ('corridor_width', 'payload_size', 'payload_mass'):
      assert os.path.getsize(f'{stem}_success_vs_{factor}.png') > 0

  def test_progress_bar_counts_trials_and_successes(self, tmp_path, capsys):
    output = str(tmp_path / 'sweep.jsonl')
    sweep.sweep('random_box', 2, output, workers=1, trial_fn=slow_trial,
                summary=False)
    capsys.readouterr()
    rows = sweep.sweep('random_box', 4, output, workers=1,
                       trial_fn=slow_trial, summary=False)
    bar = capsys.readouterr().err.split('\r')[-1]
    successes = sum(r['metrics']['success'] for r in rows)
    assert '4/4' in bar
    assert f'success {successes}/4' in bar

  def test_torn_last_line_is_dropped_on_resume(self, tmp_path):
    output = str(tmp_path / 'sweep.jsonl')
    sweep.sweep('random_box', 3, output, workers=1, trial_fn=slow_trial,
                summary=False)
    good = _lines(output)
    with open(output, 'ab') as f:
      f.write(good[-1][:40])  # A kill in the middle of a write.
    rows, bad, torn = results_file.read_rows(output)
    assert (len(rows), bad, torn) == (3, [], good[-1][:40])
    sweep.sweep('random_box', 4, output, workers=1, trial_fn=slow_trial,
                summary=False)
    lines = _lines(output)
    assert lines[:3] == good and len(lines) == 4
    assert len({tuple(k) for k in _keys(output)}) == 4

  def test_bad_middle_line_and_missing_newline_are_repaired(self, tmp_path):
    output = str(tmp_path / 'sweep.jsonl')
    sweep.sweep('random_box', 2, output, workers=1, trial_fn=slow_trial,
                summary=False)
    good = _lines(output)
    with open(output, 'wb') as f:
      f.write(good[0] + b'\n{"torn\n' + good[1])  # No final newline.
    sweep.sweep('random_box', 3, output, workers=1, trial_fn=slow_trial,
                summary=False)
    lines = _lines(output)
    assert lines[:2] == good and len(lines) == 3

  def test_summarize_command(self, tmp_path):
    output = str(tmp_path / 'runs.jsonl')
    sweep.sweep('random_any', 4, output, workers=1, trial_fn=fast_trial,
                summary=False)
    with open(output, 'ab') as f:
      f.write(b'{"task": "rand')  # Ignored, and left alone: read only.
    done = subprocess.run(
        [sys.executable, '-m', 'morph_tasks.apps.sweep', f'--summarize={output}'],
        capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert '4 trials.' in done.stdout
    assert 'Success rate (95 % Wilson interval)' in done.stdout
    for suffix in ('_summary.md', '_summary.json',
                   '_success_vs_corridor_width.png'):
      assert os.path.exists(str(tmp_path / 'runs') + suffix)
    assert _lines(output)[-1] == b'{"task": "rand'

  def test_kill_and_resume(self, tmp_path):
    output = str(tmp_path / 'killed.jsonl')
    command = [sys.executable, os.path.abspath(__file__), output]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    try:
      deadline = time.monotonic() + WAIT_FOR_ROWS_S
      while time.monotonic() < deadline and process.poll() is None:
        if os.path.exists(output) and len(_lines(output)) >= 3:
          break
        time.sleep(0.05)
      assert process.poll() is None, 'the sweep ended before it was killed'
      process.send_signal(signal.SIGKILL)
    finally:
      process.kill()
      process.wait()
    before = _lines(output)
    assert 3 <= len(before) < KILL_TRIALS
    for line in before:
      json.loads(line)
    subprocess.run(command, check=True, timeout=WAIT_FOR_ROWS_S,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    keys = _keys(output)
    expected = {('random_any', sweep_trials.trial_seed(0, i))
                for i in range(KILL_TRIALS)}
    assert sorted(keys) == sorted(expected)  # Every trial, exactly once.
    assert _lines(output)[:len(before)] == before

  def test_a_trial_that_kills_its_worker_is_an_error_row(self, tmp_path):
    output = str(tmp_path / 'crash.jsonl')
    rows = sweep.sweep('random_box', 5, output, workers=2,
                       trial_fn=crashing_trial, summary=False)
    assert sorted(_keys(output)) == sorted(
        ('random_box', sweep_trials.trial_seed(0, i)) for i in range(5))
    (dead,) = [r for r in rows if r['error']]
    assert dead['seed'] == sweep_trials.trial_seed(0, 2)
    assert dead['error'] == 'worker process died'
    assert dead['metrics']['failure_reason'] == 'error'

  def test_workers_that_always_die_end_the_sweep(self, tmp_path):
    output = str(tmp_path / 'crash.jsonl')
    with pytest.raises(RuntimeError, match='3 times in a row'):
      sweep.sweep('random_box', 4, output, workers=1, trial_fn=crashing_trial,
                  overrides=dict(payload_mass=0.25), summary=False)
    assert not os.path.exists(output)

  @needs_ray
  def test_process_and_ray_give_identical_rows(self, tmp_path):
    args = dict(task='random_any', trials=6, seed=5, workers=2,
                ranges=dict(payload_mass=(0.2, 0.5)), trial_fn=fast_trial,
                summary=False)
    by_process = sweep.sweep(output=str(tmp_path / 'process.jsonl'),
                             backend='process', **args)
    by_ray = sweep.sweep(output=str(tmp_path / 'ray.jsonl'), backend='ray',
                         **args)
    assert len(by_ray) == 6
    assert _without_wall_time(by_ray) == _without_wall_time(by_process)

  @needs_ray
  def test_ray_cluster_by_address(self, tmp_path):
    """A sweep joins a running cluster (a head on loopback, in another
    process) with --ray_address, and leaves it running."""
    head = subprocess.Popen(
        [sys.executable, '-c', RAY_HEAD], stdin=subprocess.PIPE,
        stdout=subprocess.PIPE, text=True,
        env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
    try:
      address = head.stdout.readline().strip()
      assert address.startswith('127.0.0.1:'), address
      args = dict(task='random_any', trials=4, seed=3, workers=2,
                  trial_fn=fast_trial, summary=False)
      by_cluster = sweep.sweep(output=str(tmp_path / 'cluster.jsonl'),
                               backend='ray', ray_address=address,
                               ray_timeout_s=60.0, **args)
      assert head.poll() is None  # The cluster is the user's: still up.
      by_process = sweep.sweep(output=str(tmp_path / 'process.jsonl'),
                               backend='process', **args)
      assert _without_wall_time(by_cluster) == _without_wall_time(by_process)
    finally:
      head.stdin.close()  # The head shuts its runtime down and exits.
      head.wait(timeout=60)


# -- Real missions -------------------------------------------------------------


REAL_ARGS = dict(task='random_box', trials=1, seed=2, workers=1,
                 overrides=dict(corridor_width=0.45), summary=False)


@pytest.fixture(scope='module')
def real_rows(tmp_path_factory):
  """A real mission on a world the agent must refuse (it ends quickly),
  flown by the command line as a user would: its rows and its stdout."""
  output = str(tmp_path_factory.mktemp('real') / 'real.jsonl')
  done = subprocess.run(
      [sys.executable, '-m', 'morph_tasks.apps.sweep', '--task=random_box',
       '--trials=1', '--seed=2', '--workers=1', '--backend=process',
       '--override=corridor_width=0.45', f'--output={output}'],
      capture_output=True, text=True, timeout=300, check=False)
  assert done.returncode == 0, done.stderr
  assert 'Sweep summary: real.jsonl' in done.stdout
  return [json.loads(line) for line in _lines(output)]


@needs_agent
class TestRealTrials:

  def test_real_trial_row(self, real_rows):
    (row,) = real_rows
    assert row['error'] is None, row['traceback']
    assert set(row['metrics']) >= set(sweep_trials.METRIC_KEYS)
    assert row['world']['corridor_width_m'] == pytest.approx(0.45)
    assert row['metrics']['success'] is False
    registry.layout_for('random_box', **row['overrides'])  # Reproducible.

  @needs_ray
  def test_real_trial_same_on_ray(self, real_rows, tmp_path):
    by_ray = sweep.sweep(output=str(tmp_path / 'ray.jsonl'), backend='ray',
                         **REAL_ARGS)
    assert _without_wall_time(by_ray) == _without_wall_time(real_rows)


def _kill_me_sweep(output):
  """The sweep that test_kill_and_resume kills and reruns."""
  sweep.sweep('random_any', KILL_TRIALS, output, seed=0, workers=2,
              trial_fn=slow_trial, summary=False)


if __name__ == '__main__':
  _kill_me_sweep(sys.argv[1])
