"""morph-run as a user types it: its conditions flags and their errors."""

import json
import subprocess
import sys

import pytest


def _morph_run(*args):
  return subprocess.run([sys.executable, '-m', 'morph_tasks.apps.run', *args],
                        capture_output=True, text=True, timeout=300,
                        check=False)


@pytest.mark.parametrize('args, message', [
    (['--conditions=sunny'], 'value should be one of <ideal|realistic|harsh>'),
    (['--condition=windy=1'], 'unknown conditions field(s) windy'),
    (['--condition=position_noise_m=2'],
     'position_noise_m=2.0 is not allowed: a number in [0, 0.5] m'),
    (['--condition=position_noise_m'], 'must look like FIELD=VALUE'),
])
def test_bad_conditions_are_usage_errors_before_flying(tmp_path, args, message):
  done = _morph_run('--task=paper_box', f'--output_dir={tmp_path}', *args)
  assert done.returncode != 0
  assert message in done.stderr
  assert not list(tmp_path.iterdir())


def test_metrics_record_the_conditions(tmp_path):
  # A passage too narrow: the agent refuses early, so the mission is short.
  done = _morph_run('--task=paper_box', f'--output_dir={tmp_path}',
                    '--override=corridor_width=0.45', '--conditions=realistic',
                    '--condition=wind_mean_speed_m_s=1.5')
  assert done.returncode == 0, done.stderr
  written = json.loads((tmp_path / 'paper_box' / 'metrics.json').read_text())
  assert written['conditions']['wind_mean_speed_m_s'] == 1.5
  assert written['conditions']['position_noise_m'] == 0.01
  # The arena's sketch, which the path figures are drawn from.
  (opening,) = written['arena']['openings']
  assert opening['width_m'] == 0.45
  assert (tmp_path / 'paper_box' / 'results.png').stat().st_size > 0
