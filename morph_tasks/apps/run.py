"""morph-run: fly missions with the scripted agent, write metrics, traces, figures.

    morph-run --task=paper --output_dir=runs/paper          # the paper's three
    morph-run --task=random_box --seed=4 --video
    morph-run --task=paper_box --override=corridor_width=0.7
    morph-run --task=paper --conditions=realistic

(or `python -m morph_tasks.apps.run` with the same flags). For each episode:
<output_dir>/<task>/metrics.json, trace.csv, results.png (and video.mp4 with
--video: see `video.MissionVideo`). For several tasks (a tag) also table.md
beside the paper's Table II, results_grid.png and stage_grid.png.
"""

import csv
import json
import os

from absl import app
from absl import flags
from absl import logging
import tqdm

from entities import rendering as _rendering  # pylint: disable=unused-import

from morph_tasks import conditions as conditions_lib
from morph_tasks import registry
from morph_tasks import runner
from morph_tasks.apps import arena_sketch
from morph_tasks.apps import figures
from morph_tasks.apps import files
from morph_tasks.apps import video as video_lib

FLAGS = flags.FLAGS


def define_flags():
  """The command line's flags.

  Defined when the app starts, not on import, so that importing this module
  (tests, notebooks, the other apps) clashes with no other app's flags.
  """
  flags.DEFINE_string('task', 'paper', 'A task name or a tag.')
  flags.DEFINE_integer('seed', 0, 'Seed of each episode.')
  flags.DEFINE_string('output_dir', 'runs/latest', 'Where to write results.')
  flags.DEFINE_bool('video', False, 'Also write an MP4 per episode.')
  flags.DEFINE_bool('viewer', False,
                    "Fly in dm_control's interactive viewer instead.")
  flags.DEFINE_multi_string(
      'override', [], 'World override NAME=VALUE, e.g. corridor_width=0.7 or '
      'pickup_xy=2.1,0.1; repeatable.')
  flags.DEFINE_enum('conditions', 'ideal', list(conditions_lib.CONDITIONS),
                    'Conditions preset (morph_tasks.CONDITIONS).')
  flags.DEFINE_multi_string(
      'condition', [], 'Change one field of the preset, FIELD=VALUE (a range '
      'field also LOW:HIGH), e.g. wind_mean_speed_m_s=3; repeatable.')


VIDEO_FPS = 25
VIDEO_SIZE = (360, 480)


def fly(task_name, seed, overrides, output_dir, video=False,
        conditions='ideal'):
  """One episode of `task_name`; writes its files.

  Returns:
    (the `EpisodeResult`, the `ArenaSketch` of its world).
  """
  from agents import agent_for  # pylint: disable=g-import-not-at-top
  env = registry.load(task_name, seed=seed, conditions=conditions,
                      **overrides)
  agent = agent_for(env)
  episode_dir = os.path.join(output_dir, task_name)
  os.makedirs(episode_dir, exist_ok=True)
  writer, cameras = None, []
  video_path = os.path.join(episode_dir, 'video.mp4')
  frame_every = max(1, round(1.0 / (VIDEO_FPS * env.control_timestep())))
  # Simulated seconds out of the time limit (a mission may end before it).
  bar = tqdm.tqdm(total=env.task.time_limit_s, desc=task_name,
                  dynamic_ncols=True, mininterval=1.0,
                  bar_format='{l_bar}{bar}| {n:.1f}/{total:.0f} sim s '
                  '[{elapsed}<{remaining}{postfix}]')
  shown = dict(time_s=0.0, phase=None)
  # The stage figure's frame of the payload carried through the first
  # opening, taken in its middle.
  in_opening = {}

  def camera():
    # Made at the first frame: the episode's reset compiles its model.
    if not cameras:
      cameras.append(video_lib.MissionVideo(env, *VIDEO_SIZE))
    return cameras[0]

  def on_step(timestep, agent):
    nonlocal writer
    time_s = float(timestep.observation['mission_time'][0])
    bar.update(time_s - shown['time_s'])
    shown['time_s'] = time_s
    if agent.phase != shown['phase']:
      shown['phase'] = agent.phase
      bar.set_postfix_str(f'phase {agent.phase}', refresh=False)
    if not in_opening and camera().in_opening_middle():
      in_opening[figures.IN_OPENING_FRAME] = camera().still()
    if video and round(time_s / env.control_timestep()) % frame_every == 0:
      if writer is None:
        import imageio  # pylint: disable=g-import-not-at-top
        writer = imageio.get_writer(video_path + '.part.mp4', fps=VIDEO_FPS,
                                    macro_block_size=8)
      writer.append_data(camera().frame(agent.phase))

  try:
    # The stage figure's frames from the video's view, barriers cut away.
    result = runner.run_episode(env, agent, on_step=on_step,
                                stage_frame_camera=lambda: camera().still())
  finally:
    bar.close()
    if writer is not None:
      writer.close()
  if writer is not None:
    os.replace(video_path + '.part.mp4', video_path)
  result.frames.update(in_opening)
  sketch = arena_sketch.sketch_of(env)
  write_episode(result, sketch, episode_dir, env.task.conditions)
  m = result.metrics
  logging.info('%s: success=%s (%s), %.1f s, rms %.3f m, drop error %.3f m',
               task_name, m['success'], m['failure_reason'],
               m['mission_time_s'], m['rms_position_error_m'] or float('nan'),
               m['final_drop_error_m'])
  for k, payload in enumerate(m.get('payloads', ())):
    logging.info(
        '  payload %d (%s): delivered=%s at %s s, drop error %.3f m from '
        'the zone centre, grasp force %s N, position error %s m', k,
        payload['shape_true'], payload['delivered'],
        payload['delivered_time_s'], payload['final_drop_error_m'],
        _rounded(payload['grasp_force_n']),
        _rounded(payload['payload_position_error_m']))
  for opening in m.get('openings', ()):
    logging.info('  %s opening %.2f m wide at x %.2f m: crossed %d forward, '
                 '%d back', opening['kind'], opening['width_m'],
                 opening['entrance_x_m'], opening['crossings_forward'],
                 opening['crossings_back'])
  return result, sketch


def _rounded(value):
  return None if value is None else round(value, 3)


def write_episode(result, sketch, episode_dir, conditions):
  """metrics.json (with the world, its sketch and the conditions),
  trace.csv, results.png."""
  payload = dict(metrics=result.metrics, world=result.world,
                 arena=sketch.as_dict(), conditions=conditions.as_dict())
  files.write_text(os.path.join(episode_dir, 'metrics.json'),
                   json.dumps(payload, indent=2) + '\n')

  def write_trace(path):
    with open(path, 'w', newline='') as f:
      out = csv.writer(f)
      out.writerow(runner.TRACE_COLUMNS)
      out.writerows(result.trace_rows())

  files.atomic_write(os.path.join(episode_dir, 'trace.csv'), write_trace)
  label = result.world['payload_shape']
  figures.plot_results_grid({label: result}, {label: sketch},
                            os.path.join(episode_dir, 'results.png'))


def main(argv):
  if len(argv) > 1:
    raise app.UsageError(f'unexpected arguments: {argv[1:]}')
  try:  # Validate everything before flying anything.
    names = registry.names_for(FLAGS.task)
    overrides = registry.parse_overrides(FLAGS.override)
    for name in names:
      registry.layout_for(name, **overrides)
    conditions = conditions_lib.resolve(dict(
        base=FLAGS.conditions,
        **conditions_lib.parse_changes(FLAGS.condition)))
  except ValueError as e:
    raise app.UsageError(str(e)) from e
  if FLAGS.viewer:
    view(names[0], FLAGS.seed, overrides, conditions)
    return
  logging.info('conditions: %s%s', FLAGS.conditions,
               ''.join(f', {item}' for item in FLAGS.condition))
  results, sketches = {}, {}
  for name in names:
    results[name], sketches[name] = fly(
        name, FLAGS.seed, overrides, FLAGS.output_dir, video=FLAGS.video,
        conditions=conditions)
  if len(results) > 1:
    # Labelled by payload shape when the shapes tell the missions apart.
    by_shape = len({r.world['payload_shape'] for r in results.values()}) == len(
        results)
    label_of = {name: r.world['payload_shape'] if by_shape else name
                for name, r in results.items()}
    by_label = {label_of[name]: r for name, r in results.items()}
    sketch_by_label = {label_of[name]: s for name, s in sketches.items()}
    files.write_text(os.path.join(FLAGS.output_dir, 'table.md'),
                     figures.results_table_markdown(by_label))
    figures.plot_results_grid(by_label, sketch_by_label,
                              os.path.join(FLAGS.output_dir,
                                           'results_grid.png'))
    figures.plot_stage_grid(by_label, os.path.join(FLAGS.output_dir,
                                                   'stage_grid.png'))
  logging.info('wrote %s', os.path.abspath(FLAGS.output_dir))


def view(task_name, seed, overrides, conditions):
  """dm_control's interactive viewer, flown by the scripted agent."""
  if not os.environ.get('DISPLAY') and os.environ.get('MUJOCO_GL') != 'glfw':
    raise app.UsageError('--viewer needs a display (DISPLAY is not set)')
  from dm_control import viewer  # pylint: disable=g-import-not-at-top
  from agents import agent_for  # pylint: disable=g-import-not-at-top
  env = registry.load(task_name, seed=seed, conditions=conditions,
                      **overrides)
  agent = agent_for(env)
  viewer.launch(env, policy=agent.step)


def run_main():
  define_flags()
  app.run(main)


if __name__ == '__main__':
  run_main()
