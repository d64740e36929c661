"""Smoke test of morph-bench: it runs with tiny settings and writes valid JSON.

No timing is asserted: this machine's speed is not the test's business.
"""

import json
import os
import subprocess
import sys

import numpy as np

from morph_tasks import registry
from morph_tasks.apps import bench
from morph_tasks.apps import bench_mission
from morph_tasks import transport


def test_bench_writes_its_report(tmp_path):
  output = tmp_path / 'bench.json'
  completed = subprocess.run(
      [sys.executable, '-m', 'morph_tasks.apps.bench', '--repetitions=1',
       '--env_control_steps=20', '--mission_max_s=0.5',
       '--sweep_trials=1', '--sweep_workers=1', f'--output={output}'],
      capture_output=True, text=True, timeout=600, check=False,
      env=dict(os.environ, PYTHONUNBUFFERED='1'))
  assert completed.returncode == 0, completed.stderr[-2000:]
  report = json.loads(output.read_text())

  assert report['cpu'] in os.sched_getaffinity(0)
  for section, key in (('raw', 'steps_per_s'), ('env', 'steps_per_s'),
                       ('env', 'ratio_to_raw'),
                       ('env_realistic', 'steps_per_s'),
                       ('env_realistic', 'ratio_to_raw'),
                       ('env_realistic', 'step_time_to_ideal'),
                       ('env_realistic', 'constraint_rows'),
                       ('env_hover', 'step_time_to_ideal'),
                       ('env_hover', 'step_time_to_ideal_cpu'),
                       ('sweep', 'missions_per_hour')):
    stats = report[section][key]
    assert stats['min'] <= stats['median'] <= stats['max']
    assert stats['min'] > 0
    assert len(stats['runs']) == 1
  for name in ('ideal', 'realistic'):
    hover = report['env_hover'][name]
    assert hover['steps_per_s']['min'] > 0
    assert hover['constraint_rows']['min'] > 0
  assert report['raw']['timestep_s'] == transport.PHYSICS_TIMESTEP_S
  assert list(report['missions']) == list(bench.MISSION_CONDITIONS)
  for mission in report['missions'].values():
    assert mission['sim_s'] >= 0.5
    assert mission['metrics'] is None  # Capped: no metrics.
    assert set(mission['split_s']) == set(bench_mission.SPLIT_COMPONENTS)
    assert mission['split_s']['physics']['median'] > 0
    assert mission['real_time_factor']['min'] > 0
  fast = report['missions']['realistic_cameras_10_5_hz']
  assert fast['conditions'] == dict(base='realistic', down_camera_hz=10.0,
                                    front_camera_hz=5.0)
  # The faster cameras render more frames in the same time.
  assert (fast['calls']['camera_render']
          > report['missions']['realistic']['calls']['camera_render'])
  # The realistic preset's sensors are noisy: their models take time.
  assert report['missions']['realistic']['split_s']['sensor_noise'][
      'median'] > 0
  assert report['profile']['top'] and report['profile']['sim_s'] >= 0.5
  sweep = report['sweep']
  assert sweep['trials'] == 1 and sweep['cpus'] == sorted(
      os.sched_getaffinity(0))
  assert report['peak_rss_mb'] > 0
  assert 'env / raw' in completed.stdout
  assert 'step time realistic / ideal' in completed.stdout


def test_split_timer_counts_exclusive_time():
  timer = bench_mission.SplitTimer()
  inner = timer.wrap('inner', lambda: sum(range(20000)))
  outer = timer.wrap('outer', lambda: [inner() for _ in range(3)])
  outer()
  assert timer.calls == {'inner': 3, 'outer': 1}
  assert timer.exclusive_s['inner'] > 0
  assert timer.exclusive_s['outer'] >= 0


def test_patches_are_undone():

  class Owner:

    def method(self):
      return 'original'

  with bench_mission.patched({(Owner, 'method'): lambda self: 'patched',
                       (Owner, 'extra'): 1}):
    assert Owner().method() == 'patched'
    assert Owner.extra == 1
  assert Owner().method() == 'original'
  assert not hasattr(Owner, 'extra')


def test_instrumented_flight_charges_every_corruptor_to_sensor_noise():
  env = registry.load('paper_box', seed=0, conditions='realistic')
  timer = bench_mission.SplitTimer()
  with bench_mission.patched(bench_mission._instrumentation(timer, env)):  # pylint: disable=protected-access
    env.reset()
    at_reset = timer.calls.get('sensor_noise', 0)
    env.step(np.zeros(5))
  # The 8 small sensors' noise models each read once a control step (the
  # cameras are not due in the first one).
  assert timer.calls['sensor_noise'] - at_reset == 8
