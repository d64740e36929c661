"""Trains PPO (stable-baselines3) to hover over the payload, then plots it.

    pip install -e ".[learning]"
    python examples/hover_align_ppo.py --output_dir=runs/hover_align
    python examples/hover_align_ppo.py --variants=state --state_steps=20000

The sub-task is `agents.hover_align.HoverAlignEnv`: the learner moves the
set point that the project's PID flies, from its own sensors and the
mission brief ('state') or those plus the down camera's picture
('camera'). For each variant this writes <output_dir>/<variant>/ with the
Monitor log of every training episode, PPO's progress.csv and the trained
model, then summary.json (wall times, evaluation) and learning_curve.png.
"""

import csv
import json
import os
import time

from absl import app
from absl import flags

from entities import rendering as _rendering  # pylint: disable=unused-import

import numpy as np

FLAGS = flags.FLAGS
VARIANTS = ('state', 'camera')
# PPO settings per variant, the same but for the policy. The camera's actor
# and critic have a CNN each: with one CNN shared by both, whose gradients
# the critic's large value errors (returns of -30 to -160) dominate, runs
# stalled at about a metre's final distance (a return of -80), with SB3's
# default 256 picture features, 512 actions an update and 4 epochs, and
# again with 64 features and these settings.
_PPO = dict(n_steps=1024, batch_size=64, n_epochs=10)
PPO_KWARGS = {
    'state': dict(policy='MlpPolicy', **_PPO),
    'camera': dict(policy='MultiInputPolicy', policy_kwargs=dict(
        share_features_extractor=False,
        features_extractor_kwargs=dict(cnn_output_dim=64)), **_PPO),
}
ROLLING_EPISODES = 20  # Episodes per point of the plotted rolling mean.


def _define_flags():
  flags.DEFINE_list('variants', list(VARIANTS), 'Which variants to train.')
  flags.DEFINE_integer('state_steps', 60_000,
                       'Actions (0.1 s each) to train the state variant for.')
  flags.DEFINE_integer('camera_steps', 60_000,
                       'Actions to train the camera variant for.')
  flags.DEFINE_integer('seed', 0, 'Seed of the worlds and of PPO.')
  flags.DEFINE_integer('eval_episodes', 5,
                       'Episodes of the deterministic policy after training.')
  flags.DEFINE_string('task', 'paper_box', 'The morph_tasks task to fly.')
  flags.DEFINE_string('output_dir', 'runs/hover_align', 'Where to write.')
  flags.DEFINE_integer('torch_threads', 1,
                       "Torch's CPU threads (the machine may be shared).")


def train(variant, total_steps, task, seed, output_dir):
  """Trains one variant; returns (model, wall time in s)."""
  # pylint: disable=g-import-not-at-top
  from stable_baselines3 import PPO
  from stable_baselines3.common import logger
  from stable_baselines3.common.monitor import Monitor
  from agents.hover_align import HoverAlignEnv
  env = Monitor(HoverAlignEnv(task=task, camera=variant == 'camera',
                              seed=seed),
                os.path.join(output_dir, 'monitor'),
                info_keywords=('distance_m',))
  kwargs = dict(PPO_KWARGS[variant])
  model = PPO(kwargs.pop('policy'), env, seed=seed, device='cpu', verbose=0,
              **kwargs)
  # PPO's training statistics beside the Monitor log (SB3 would otherwise
  # make an SB3-<date> folder in the system's temporary directory).
  model.set_logger(logger.configure(output_dir, ['csv']))
  started = time.perf_counter()
  model.learn(total_timesteps=total_steps)
  wall_s = time.perf_counter() - started
  model.save(os.path.join(output_dir, 'model'))
  env.close()
  return model, wall_s


def evaluate(model, variant, task, seed, episodes):
  """Mean return and final distance (m) of the deterministic policy."""
  from agents.hover_align import HoverAlignEnv  # pylint: disable=g-import-not-at-top
  env = HoverAlignEnv(task=task, camera=variant == 'camera', seed=seed)
  returns, distances = [], []
  for episode in range(episodes):
    obs, _ = env.reset(seed=seed + 1000 + episode)
    total, done = 0.0, False
    while not done:
      action, _ = model.predict(obs, deterministic=True)
      obs, reward, terminated, truncated, info = env.step(action)
      total += reward
      done = terminated or truncated
    returns.append(total)
    distances.append(info['distance_m'])
  return dict(mean_return=float(np.mean(returns)),
              mean_final_distance_m=float(np.mean(distances)),
              max_final_distance_m=float(np.max(distances)))


def read_monitor(path):
  """SB3's Monitor log (a JSON comment line, then CSV) as numpy columns."""
  with open(path, newline='') as f:
    next(f)  # '#{"t_start": ...}'
    rows = list(csv.DictReader(f))
  return {key: np.array([float(row[key]) for row in rows])
          for key in rows[0]}


def plot_curves(monitor_logs, wall_s, path):
  """Rolling means of return and final distance against training actions."""
  import matplotlib  # pylint: disable=g-import-not-at-top
  matplotlib.use('Agg')
  import matplotlib.pyplot as plt  # pylint: disable=g-import-not-at-top
  fig, (ax_return, ax_distance) = plt.subplots(1, 2, figsize=(10, 3.8))
  for variant, log in monitor_logs.items():
    steps = np.cumsum(log['l'])
    label = f'{variant} ({wall_s[variant] / 60:.1f} min)'
    for ax, key in ((ax_return, 'r'), (ax_distance, 'distance_m')):
      ax.plot(steps, _rolling_mean(np.asarray(log[key]), ROLLING_EPISODES),
              label=label)
  ax_return.set_ylabel('episode return (minus the summed distance, m)')
  ax_distance.set_ylabel('final distance to the payload (m)')
  ax_distance.set_yscale('log')
  for ax in (ax_return, ax_distance):
    ax.set_xlabel('training actions (0.1 s each)')
    ax.grid(alpha=0.3)
    ax.legend()
  fig.suptitle(f'PPO on hover-and-align, rolling mean of {ROLLING_EPISODES} '
               'episodes (wall time in the legend)')
  fig.tight_layout()
  fig.savefig(path, dpi=110)
  plt.close(fig)


def _rolling_mean(values, window):
  """Mean of each value and the up to `window - 1` before it."""
  cumulative = np.cumsum(np.insert(values, 0, 0.0))
  ends = np.arange(1, len(values) + 1)
  starts = np.maximum(ends - window, 0)
  return (cumulative[ends] - cumulative[starts]) / (ends - starts)


def main(argv):
  if len(argv) > 1:
    raise app.UsageError(f'unexpected arguments: {argv[1:]}')
  unknown = set(FLAGS.variants) - set(VARIANTS)
  if unknown:
    raise app.UsageError(f'unknown variants {sorted(unknown)}; known: '
                         f'{", ".join(VARIANTS)}')
  import torch  # pylint: disable=g-import-not-at-top
  torch.set_num_threads(FLAGS.torch_threads)
  steps = {'state': FLAGS.state_steps, 'camera': FLAGS.camera_steps}
  summary, logs, wall_s = {}, {}, {}
  for variant in FLAGS.variants:
    variant_dir = os.path.join(FLAGS.output_dir, variant)
    os.makedirs(variant_dir, exist_ok=True)
    model, wall_s[variant] = train(variant, steps[variant], FLAGS.task,
                                   FLAGS.seed, variant_dir)
    logs[variant] = read_monitor(os.path.join(variant_dir,
                                              'monitor.monitor.csv'))
    summary[variant] = dict(
        training_actions=steps[variant], wall_time_s=wall_s[variant],
        episodes=len(logs[variant]['r']),
        first_episodes_mean_return=float(
            logs[variant]['r'][:ROLLING_EPISODES].mean()),
        evaluation=evaluate(model, variant, FLAGS.task, FLAGS.seed,
                            FLAGS.eval_episodes))
    print(variant, json.dumps(summary[variant]), flush=True)
  with open(os.path.join(FLAGS.output_dir, 'summary.json'), 'w') as f:
    json.dump(dict(task=FLAGS.task, seed=FLAGS.seed,
                   torch_threads=FLAGS.torch_threads, variants=summary),
              f, indent=2)
  plot_curves(logs, wall_s, os.path.join(FLAGS.output_dir,
                                         'learning_curve.png'))
  print('wrote', os.path.abspath(FLAGS.output_dir))


if __name__ == '__main__':
  _define_flags()
  app.run(main)
