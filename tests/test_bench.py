"""Smoke test of morph-bench: it runs with tiny settings and writes valid JSON.

No timing is asserted: this machine's speed is not the test's business.
"""

import json
import os
import subprocess
import sys

from morph_tasks.apps import bench
from morph_tasks import transport


def test_bench_writes_its_report(tmp_path):
  output = tmp_path / 'bench.json'
  completed = subprocess.run(
      [sys.executable, '-m', 'morph_tasks.apps.bench', '--repetitions=1',
       '--env_control_steps=20', '--mission_max_s=0.5',
       f'--output={output}'],
      capture_output=True, text=True, timeout=600, check=False,
      env=dict(os.environ, PYTHONUNBUFFERED='1'))
  assert completed.returncode == 0, completed.stderr[-2000:]
  report = json.loads(output.read_text())

  assert report['cpu'] in os.sched_getaffinity(0)
  for section, key in (('raw', 'steps_per_s'), ('env', 'steps_per_s'),
                       ('env', 'ratio_to_raw'),
                       ('env_realistic', 'steps_per_s'),
                       ('env_realistic', 'step_time_to_ideal'),
                       ('env_realistic', 'ratio_to_raw'),
                       ('mission', 'real_time_factor')):
    stats = report[section][key]
    assert stats['min'] <= stats['median'] <= stats['max']
    assert stats['min'] > 0
    assert len(stats['runs']) == 1
  assert report['raw']['timestep_s'] == transport.PHYSICS_TIMESTEP_S
  mission = report['mission']
  assert mission['sim_s'] >= 0.5
  assert mission['metrics'] is None  # Capped: no metrics.
  assert set(mission['split_s']) == set(bench.SPLIT_COMPONENTS)
  assert mission['split_s']['physics']['median'] > 0
  assert report['peak_rss_mb'] > 0
  assert 'env / raw' in completed.stdout
  assert 'step time realistic / ideal' in completed.stdout


def test_split_timer_counts_exclusive_time():
  timer = bench.SplitTimer()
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

  with bench._patched({(Owner, 'method'): lambda self: 'patched',
                       (Owner, 'extra'): 1}):
    assert Owner().method() == 'patched'
    assert Owner.extra == 1
  assert Owner().method() == 'original'
  assert not hasattr(Owner, 'extra')
