"""Runs one episode and measures it: `run_episode(env, agent) -> EpisodeResult`.

The metrics come from the task's ground truth. Two things come from the
agent, and only to be compared with the truth: its commanded reference
path (the RMS error is measured against it, SPEC.md section 5) and its
estimates (payload position, size, shape; passage width).
"""

import dataclasses

import numpy as np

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
  payload_estimate = dict(value=None, row=None)
  while True:
    action = agent.step(timestep)
    if trace['time_s']:  # The agent's answer to the last row's time step.
      _record_command(trace, agent)
      _note_payload_estimate(payload_estimate, agent, len(trace['time_s']) - 1)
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
      task, trace, agent, payload_estimate_row=payload_estimate['row']),
                       trace=trace, world=task.world.as_dict(), frames=frames)


def _note_payload_estimate(latest, agent, row):
  """Remembers the row at which the agent last revised its payload position.

  A payload can move before the agent has seen it (a ball rolling in the
  wind), so the estimate is judged against where the payload was when the
  agent formed it, not where it started.
  """
  estimates = getattr(agent, 'estimates', None) or {}
  value = estimates.get('payload_position_xy_m')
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
  trace['arm_radius_m'] = metrics_lib.arm_radius(tips, com).tolist()
  trace['footprint_area_m2'] = [metrics_lib.footprint_area(t) for t in tips]


def episode_metrics(task, trace, agent=None, payload_estimate_row=None):
  """The metrics of SPEC.md section 7 for a finished episode.

  `payload_estimate_row`: the trace row at which the agent last revised its
  payload position estimate (None: the first row); the estimate is compared
  with the payload's true position then.
  """
  progress, world, log = task.progress, task.world, task.log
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
  carried = (log.array('payload_held') & log.array('payload_airborne'))
  carried = carried[:len(areas)]
  open_radius, open_area = float(radii[0]), float(areas[0])
  if carried.any():
    carry_index = np.flatnonzero(carried)
    tightest = carry_index[np.argmin(areas[carry_index])]
    compact_radius, min_area = float(radii[tightest]), float(areas[tightest])
    lift_index = carry_index[0]
    grip = log.array('grip_force_n')
    grasp_force = float(grip[lift_index])
    friction_bound = (task.payload.mass_kg * GRAVITY_M_S2
                      / task.payload.friction)
    grasp_margin = grasp_force - friction_bound
  else:
    compact_radius = min_area = grasp_force = grasp_margin = None

  payload_final = log.last('payload')
  goal = np.array([world.drop_x_m, world.drop_y_m,
                   task.payload.resting_height_m])
  estimates = getattr(agent, 'estimates', None) or {}
  payload_when_estimated = log.array('payload')[payload_estimate_row or 0]
  position_estimate = estimates.get('payload_position_xy_m')
  passage_estimate = estimates.get('passage_width_m')

  success = bool(progress.exited and not progress.failed
                 and task.wall_contacts == 0)
  return dict(
      success=success,
      failure_reason=None if success else _failure_reason(task, agent),
      mission_time_s=round(float(end_s), 3),
      rms_position_error_m=(metrics_lib.rms_position_error(reference, actual)
                            if has_reference else None),
      max_x_overshoot_m=(metrics_lib.max_overshoot(reference, actual, 0)
                         if has_reference else None),
      max_z_overshoot_m=(metrics_lib.max_overshoot(reference, actual, 2)
                         if has_reference else None),
      final_drop_error_m=metrics_lib.drop_error(payload_final, goal),
      open_arm_radius_m=open_radius,
      compact_arm_radius_m=compact_radius,
      arm_radius_reduction_pct=metrics_lib.reduction_pct(open_radius,
                                                         compact_radius),
      open_footprint_area_m2=open_area,
      min_footprint_area_m2=min_area,
      footprint_reduction_pct=metrics_lib.reduction_pct(open_area, min_area),
      corridor_width_m=float(world.corridor_width_m),
      min_wall_clearance_m=task.min_wall_clearance_m,
      wall_contacts=int(task.wall_contacts),
      payload_position_error_m=(
          None if position_estimate is None else float(np.linalg.norm(
              np.asarray(position_estimate) - payload_when_estimated[:2]))),
      payload_size_error_pct=metrics_lib.relative_error_pct(
          estimates.get('payload_width_m'), float(world.payload_size_m)),
      shape_true=world.payload_shape,
      shape_estimate=estimates.get('shape'),
      passage_width_error_m=(
          None if passage_estimate is None
          else float(abs(passage_estimate - world.corridor_width_m))),
      grasp_force_n=grasp_force,
      grasp_force_margin_n=grasp_margin)


def _failure_reason(task, agent):
  progress = task.progress
  if progress.failed:
    return progress.failure_reason
  abort = getattr(agent, 'abort_reason', None)
  if abort:
    return f'aborted_{abort}'
  if progress.exited and task.wall_contacts:
    return 'wall_contact'
  stages = ('lifted', 'in_passage', 'through_passage', 'released',
            'at_rest_in_zone', 'exited')
  return f'not_{stages[progress.stage]}'
