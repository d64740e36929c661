"""Whole missions: the paper's three succeed; an impossible passage is refused.

These fly the scripted agent end to end in the real environment, cameras and
all, and judge it by the task's ground truth.
"""

import numpy as np
import pytest

import morph_tasks
from agents import ScriptedAgent
from morph_tasks import metrics

# The bars for the paper missions (the paper's own numbers beside).
MAX_RMS_M = 0.10  # Paper: 0.27-0.31.
MAX_X_OVERSHOOT_M = 0.15  # Paper: 0.50-0.56.
MAX_Z_OVERSHOOT_M = 0.05  # Paper: 0.07-0.09.
MAX_DROP_ERROR_M = 0.10  # Paper: 0.14-0.18.
MIN_FOOTPRINT_REDUCTION_PCT = 75.0
MAX_COMPACT_RADIUS_M = 0.34
MAX_PAYLOAD_POSITION_ERROR_M = 0.03
MAX_PAYLOAD_SIZE_ERROR_PCT = 15.0
MAX_PASSAGE_WIDTH_ERROR_M = 0.03
PAPER_CORRIDOR_M = {'box': 0.60, 'cylinder': 0.60, 'sphere': 0.69}


def _fly(name, **overrides):
  env = morph_tasks.load(name, seed=0, **overrides)
  agent = ScriptedAgent.for_env(env)
  return env, agent, morph_tasks.run_episode(env, agent)


@pytest.mark.parametrize('shape', ['box', 'cylinder', 'sphere'])
def test_paper_mission_succeeds_and_beats_the_paper(shape):
  env, _, result = _fly(f'paper_{shape}')
  m = result.metrics
  assert tuple(m) == metrics.METRIC_KEYS  # SPEC.md section 7, in order.
  assert m['success'], m['failure_reason']
  assert m['mission_time_s'] <= 45.0
  assert m['rms_position_error_m'] <= MAX_RMS_M
  assert m['max_x_overshoot_m'] <= MAX_X_OVERSHOOT_M
  assert m['max_z_overshoot_m'] <= MAX_Z_OVERSHOOT_M
  assert m['final_drop_error_m'] <= MAX_DROP_ERROR_M
  assert m['footprint_reduction_pct'] >= MIN_FOOTPRINT_REDUCTION_PCT
  assert m['compact_arm_radius_m'] <= MAX_COMPACT_RADIUS_M
  assert m['corridor_width_m'] == pytest.approx(PAPER_CORRIDOR_M[shape])
  assert m['wall_contacts'] == 0
  assert m['payload_position_error_m'] <= MAX_PAYLOAD_POSITION_ERROR_M
  assert m['payload_size_error_pct'] <= MAX_PAYLOAD_SIZE_ERROR_PCT
  assert m['shape_estimate'] == m['shape_true'] == shape
  assert m['passage_width_error_m'] <= MAX_PASSAGE_WIDTH_ERROR_M
  assert m['grasp_force_margin_n'] > 0
  # The payload was carried by contact alone: held while airborne.
  log = env.task.log
  assert np.any(log.array('payload_held') & log.array('payload_airborne'))


def test_too_narrow_a_passage_ends_in_a_safe_landing():
  env, agent, result = _fly('paper_box', corridor_width=0.45)
  m = result.metrics
  assert not m['success']
  assert m['failure_reason'] == 'aborted_passage_too_narrow'
  assert agent.phase == 'landed'
  assert not env.task.progress.crashed
  assert not env.task.progress.lifted
  # Standing upright on its members, rotors off, away from the payload.
  assert env.task.log.last('tilt') < np.deg2rad(5)
  tip_forces = result.trace['tip_force_0_n'][-1]
  assert tip_forces > 0
