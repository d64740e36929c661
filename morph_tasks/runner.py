"""Runs one episode and measures it: `run_episode(env, agent) -> EpisodeResult`.

The metrics come from the task's ground truth. Two things come from the
agent, and only to be compared with the truth: its commanded reference
path (the RMS error is measured against it, SPEC.md section 5) and its
estimates (payload position, size, shape; passage width).

With several payloads the metrics add `payloads` (each payload's own
measures, `PAYLOAD_KEYS`) and `openings` (each opening's), and the
payload keys of SPEC.md section 7 take the worst over the payloads (the
drop error, to the zone's centre, is then at least the payloads' spacing
from it, by design).
"""

import dataclasses
import functools

import numpy as np

from morph_tasks import judging
from morph_tasks import metrics as metrics_lib

GRAVITY_M_S2 = 9.81
# Once the agent reports its mission over, wait this long for the task to
# confirm success (the payload settling in the zone) before giving up.
SETTLE_GRACE_S = 3.0
# A phase's figure frame is taken this long after it begins.
STAGE_FRAME_DELAY_S = 1.0

TRACE_COLUMNS = (
    'time_s', 'phase', 'reference_x_m', 'reference_y_m', 'reference_z_m',
    'x_m', 'y_m', 'z_m', 'morph_command_rad', 'morph_state_rad',
    'arm_radius_m', 'footprint_area_m2', 'tip_force_0_n', 'tip_force_1_n',
    'tip_force_2_n', 'tip_force_3_n', 'payload_x_m', 'payload_y_m',
    'payload_z_m')
# Each payload's own measures (its entry of `payloads`, several payloads).
PAYLOAD_KEYS = (
    'shape_true', 'shape_estimate', 'lifted', 'delivered', 'delivered_time_s',
    'final_drop_error_m', 'zone_margin_m', 'compact_arm_radius_m',
    'min_footprint_area_m2',
    'grasp_force_n', 'grasp_force_margin_n', 'payload_position_error_m',
    'payload_size_error_pct')


@dataclasses.dataclass
class EpisodeResult:
  metrics: dict
  # Column name -> list, one entry per control step. The ground-truth
  # columns are read from the task's log when the episode ends.
  trace: dict
  world: dict  # The drawn world parameters.
  frames: dict = dataclasses.field(default_factory=dict)  # Phase -> image.

  def trace_rows(self):
    return zip(*(self.trace[c] for c in TRACE_COLUMNS))


def run_episode(env, agent, on_step=None, stage_frame_camera=None,
                frame_size=(360, 480)):
  """Flies one episode with `agent` and measures it.

  Args:
    env: a morph_tasks environment (composer.Environment of `Transport`).
    agent: anything with `step(timestep) -> action`; the scripted agent's
      `reference`, `phase`, `morph_command_rad`, `estimates`, `done` and
      `abort_reason` are used when present.
    on_step: optional callback(timestep, agent) after every step.
    stage_frame_camera: if given, a camera name, or a callable returning an
      image, for one frame of each phase, `STAGE_FRAME_DELAY_S` into it
      (for the paper's stage figure).
    frame_size: (height, width) of those frames.

  Returns:
    An `EpisodeResult`.
  """
  timestep = env.reset()
  task = env.task
  trace = {c: [] for c in TRACE_COLUMNS}
  frames = {}
  done_since_s = None
  phase_start = (None, 0.0)
  payload_estimates = [dict(value=None, row=None) for _ in task.payloads]
  while True:
    action = agent.step(timestep)
    if trace['time_s']:  # The agent's answer to the last row's time step.
      _record_command(trace, agent)
      _note_payload_estimate(payload_estimates, agent,
                             len(trace['time_s']) - 1)
    timestep = env.step(action)
    _record_observation(trace, timestep)
    phase, time_s = getattr(agent, 'phase', None), trace['time_s'][-1]
    if phase != phase_start[0]:
      phase_start = (phase, time_s)
    if stage_frame_camera and phase is not None and phase not in frames and (
        time_s - phase_start[1] >= STAGE_FRAME_DELAY_S):
      frames[phase] = (stage_frame_camera() if callable(stage_frame_camera)
                       else env.physics.render(*frame_size,
                                               camera_id=stage_frame_camera))
    if on_step is not None:
      on_step(timestep, agent)
    if timestep.last():
      break
    if getattr(agent, 'done', False):
      time_s = trace['time_s'][-1]
      done_since_s = time_s if done_since_s is None else done_since_s
      if getattr(agent, 'abort_reason', None) or (
          time_s - done_since_s > SETTLE_GRACE_S):
        break
  _record_command(trace, None)  # The last time step gets no answer.
  _add_ground_truth(trace, task)
  return EpisodeResult(metrics=episode_metrics(
      task, trace, agent,
      payload_estimate_rows=[e['row'] for e in payload_estimates]),
                       trace=trace, world=task.world.as_dict(), frames=frames)


def _note_payload_estimate(latest_by_payload, agent, row):
  """Remembers the row at which the agent last revised its payload position.

  A payload can move before the agent has seen it (a ball rolling in the
  wind), so the estimate is judged against where the payload was when the
  agent formed it, not where it started. Per payload: the one the agent
  says it is delivering (`payload_index`, else the first).
  """
  estimates = getattr(agent, 'estimates', None) or {}
  value = estimates.get('payload_position_xy_m')
  latest = latest_by_payload[getattr(agent, 'payload_index', 0)]
  if value is not None and value != latest['value']:
    latest['value'], latest['row'] = value, row


def _record_observation(trace, timestep):
  """What the time step tells; the truth at its time comes at the end."""
  obs = timestep.observation
  forces = obs['quadcopter/tip_forces']
  trace['time_s'].append(float(obs['mission_time'][0]))
  trace['morph_state_rad'].append(float(obs['quadcopter/morph_state'][0]))
  for i in range(4):
    trace[f'tip_force_{i}_n'].append(float(forces[i]))


def _record_command(trace, agent):
  """What `agent` commanded in answer to the last row's time step.

  A row's reference is the one commanded at the row's time, so the RMS
  error and the overshoot compare it with the position at that same
  instant. `agent` None: no answer (NaN).
  """
  reference = getattr(agent, 'reference', None)
  ref = reference.position if reference is not None else (np.nan,) * 3
  trace['phase'].append(getattr(agent, 'phase', None))
  trace['reference_x_m'].append(float(ref[0]))
  trace['reference_y_m'].append(float(ref[1]))
  trace['reference_z_m'].append(float(ref[2]))
  trace['morph_command_rad'].append(
      float(getattr(agent, 'morph_command_rad', np.nan)))


def _add_ground_truth(trace, task):
  """The task's per-step ground truth, as trace columns."""
  log = task.log
  hub, tips, com = log.array('hub'), log.array('tips'), log.array('com')
  payload = log.array('payload')
  for axis, column in enumerate(('x_m', 'y_m', 'z_m')):
    trace[column] = hub[:, axis].tolist()
  for axis, column in enumerate(('payload_x_m', 'payload_y_m', 'payload_z_m')):
    trace[column] = payload[:, axis].tolist()
  # Every further payload's path too (for the figures; not in trace.csv).
  for k in range(1, len(task.payloads)):
    more = log.array(judging.log_column('payload', k))
    for axis, name in enumerate('xyz'):
      trace[f'payload_{k}_{name}_m'] = more[:, axis].tolist()
  trace['arm_radius_m'] = metrics_lib.arm_radius(tips, com).tolist()
  trace['footprint_area_m2'] = [metrics_lib.footprint_area(t) for t in tips]


def episode_metrics(task, trace, agent=None, payload_estimate_rows=None):
  """The metrics of SPEC.md section 7 for a finished episode.

  `payload_estimate_rows`: per payload, the trace row at which the agent
  last revised its position estimate (None: the first row); the estimate is
  compared with the payload's true position then.
  """
  progress, world = task.progress, task.world
  time_s = np.asarray(trace['time_s'])
  end_s = (progress.success_time_s if progress.success_time_s is not None
           else float(time_s[-1]))
  reference = np.stack([trace['reference_x_m'], trace['reference_y_m'],
                        trace['reference_z_m']], axis=1)
  # Up to success, over the rows the agent commanded (not the last one).
  window = (time_s <= end_s + 1e-9) & np.isfinite(reference).all(axis=1)
  reference = reference[window]
  actual = np.stack([trace['x_m'], trace['y_m'], trace['z_m']], axis=1)[window]
  has_reference = bool(window.any())

  radii = np.asarray(trace['arm_radius_m'])
  areas = np.asarray(trace['footprint_area_m2'])
  open_radius, open_area = float(radii[0]), float(areas[0])
  rows = payload_estimate_rows or [None] * len(task.payloads)
  per_payload = [
      _payload_metrics(task, k, _estimates_for(agent, k), rows[k], radii,
                       areas)
      for k in range(len(task.payloads))]
  estimates = _estimates_for(agent, 0)
  passage_estimate = estimates.get('passage_width_m')
  success = bool(progress.exited and not progress.failed
                 and task.wall_contacts == 0)
  payload = (per_payload[0] if len(per_payload) == 1
             else _worst_of(per_payload))
  metrics = dict(
      success=success,
      failure_reason=None if success else _failure_reason(task, agent),
      mission_time_s=round(float(end_s), 3),
      rms_position_error_m=(metrics_lib.rms_position_error(reference, actual)
                            if has_reference else None),
      max_x_overshoot_m=(metrics_lib.max_overshoot(reference, actual, 0)
                         if has_reference else None),
      max_z_overshoot_m=(metrics_lib.max_overshoot(reference, actual, 2)
                         if has_reference else None),
      final_drop_error_m=payload['final_drop_error_m'],
      open_arm_radius_m=open_radius,
      compact_arm_radius_m=payload['compact_arm_radius_m'],
      arm_radius_reduction_pct=metrics_lib.reduction_pct(
          open_radius, payload['compact_arm_radius_m']),
      open_footprint_area_m2=open_area,
      min_footprint_area_m2=payload['min_footprint_area_m2'],
      footprint_reduction_pct=metrics_lib.reduction_pct(
          open_area, payload['min_footprint_area_m2']),
      corridor_width_m=float(world.corridor_width_m),
      min_wall_clearance_m=task.min_wall_clearance_m,
      wall_contacts=int(task.wall_contacts),
      payload_position_error_m=payload['payload_position_error_m'],
      payload_size_error_pct=payload['payload_size_error_pct'],
      shape_true=payload['shape_true'],
      shape_estimate=payload['shape_estimate'],
      passage_width_error_m=(
          None if passage_estimate is None
          else float(abs(passage_estimate - world.corridor_width_m))),
      grasp_force_n=payload['grasp_force_n'],
      grasp_force_margin_n=payload['grasp_force_margin_n'])
  if len(per_payload) > 1:
    metrics['payloads'] = per_payload
    metrics['openings'] = _opening_metrics(task, trace, estimates)
  return metrics


def _estimates_for(agent, k):
  """The agent's beliefs about payload k (`leg_estimates`, else `estimates`)."""
  legs = getattr(agent, 'leg_estimates', None)
  if legs is not None:
    return legs[k] if k < len(legs) else {}
  return (getattr(agent, 'estimates', None) or {}) if k == 0 else {}


def _payload_metrics(task, k, estimates, estimate_row, radii, areas):
  """Payload k's own measures (`PAYLOAD_KEYS`) from the task's log.

  Its compact radius and least footprint are over the steps it was carried
  (held and airborne). The drop error is measured to the zone's centre
  (SPEC.md section 4), where with several payloads only one can lie: the
  zone margin says how far inside the zone's edge it came to lie (m,
  negative outside).
  """
  log, world = task.log, task.world
  payload, drawn = task.payloads[k], world.payloads[k]
  progress = task.payload_progress[k]
  column = functools.partial(judging.log_column, index=k)
  carried = (log.array(column('payload_held'))
             & log.array(column('payload_airborne')))
  carried = carried[:len(areas)]
  if carried.any():
    carry_index = np.flatnonzero(carried)
    tightest = carry_index[np.argmin(areas[carry_index])]
    compact_radius, min_area = float(radii[tightest]), float(areas[tightest])
    lift_index = carry_index[0]
    grip = log.array(column('grip_force_n'))
    grasp_force = float(grip[lift_index])
    friction_bound = payload.mass_kg * GRAVITY_M_S2 / payload.friction
    grasp_margin = grasp_force - friction_bound
  else:
    compact_radius = min_area = grasp_force = grasp_margin = None
  positions = log.array(column('payload'))
  goal = np.array([world.drop_x_m, world.drop_y_m, payload.resting_height_m])
  position_estimate = estimates.get('payload_position_xy_m')
  when_estimated = positions[estimate_row or 0]
  return dict(
      shape_true=drawn.shape,
      shape_estimate=estimates.get('shape'),
      lifted=bool(progress.lifted),
      delivered=bool(progress.exited),
      delivered_time_s=progress.success_time_s,
      final_drop_error_m=metrics_lib.drop_error(positions[-1], goal),
      zone_margin_m=float(task.arena.drop_zone.radius_m - np.hypot(
          positions[-1][0] - world.drop_x_m, positions[-1][1] - world.drop_y_m)),
      compact_arm_radius_m=compact_radius,
      min_footprint_area_m2=min_area,
      grasp_force_n=grasp_force,
      grasp_force_margin_n=grasp_margin,
      payload_position_error_m=(
          None if position_estimate is None else float(np.linalg.norm(
              np.asarray(position_estimate) - when_estimated[:2]))),
      payload_size_error_pct=metrics_lib.relative_error_pct(
          estimates.get('payload_width_m'), float(drawn.size_m)))


def _worst_of(per_payload):
  """The payload keys of SPEC.md section 7 over several payloads: the
  largest error, the least compact grasp, the weakest grip; the shapes
  joined in delivery order."""

  def worst(key, pick):
    values = [m[key] for m in per_payload if m[key] is not None]
    return pick(values) if values else None

  return dict(
      final_drop_error_m=worst('final_drop_error_m', max),
      compact_arm_radius_m=worst('compact_arm_radius_m', max),
      min_footprint_area_m2=worst('min_footprint_area_m2', max),
      grasp_force_n=worst('grasp_force_n', min),
      grasp_force_margin_n=worst('grasp_force_margin_n', min),
      payload_position_error_m=worst('payload_position_error_m', max),
      payload_size_error_pct=worst('payload_size_error_pct', max),
      shape_true='+'.join(m['shape_true'] for m in per_payload),
      shape_estimate='+'.join(str(m['shape_estimate']) for m in per_payload))


def _opening_metrics(task, trace, estimates):
  """Each opening: where it stands, how often the vehicle crossed it each
  way, and the agent's width error if its passage lies in it."""
  estimate = estimates.get('passage_width_m')
  centre = estimates.get('passage_centre_y_m')
  hub_x = np.asarray(trace['x_m'])
  openings = []
  for opening in task.arena.openings:
    low, high = opening.y_range_m
    seen = estimate is not None and low <= centre <= high
    forward, backward = metrics_lib.crossings(hub_x, opening.entrance_x_m,
                                              opening.exit_x_m)
    openings.append(dict(
        kind=opening.kind, width_m=float(opening.width_m),
        centre_y_m=float(opening.centre_y_m),
        entrance_x_m=float(opening.entrance_x_m),
        crossings_forward=forward, crossings_back=backward,
        passage_width_error_m=(float(abs(estimate - opening.width_m))
                               if seen else None)))
  return openings


def _failure_reason(task, agent):
  progress = task.progress
  if progress.failed:
    return progress.failure_reason
  abort = getattr(agent, 'abort_reason', None)
  if abort:
    return f'aborted_{abort}'
  if progress.exited and task.wall_contacts:
    return 'wall_contact'
  return f'not_{progress.stage_names[progress.stage]}'
