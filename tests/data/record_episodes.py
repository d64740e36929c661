"""Records one-payload episodes for tests/test_relay.py's bit-for-bit check.

Run once from a checkout of the code to compare against (it was main at
b2a95ea, before the task took several payloads):

    python tests/data/record_episodes.py tests/data/one_payload_episodes.npz

The scripted agent flies each episode under ideal conditions; its actions
are stored, with digests of what the task made of them (every step's qpos,
observations, rewards and the final progress), so that the check replays
the actions and does not depend on the agent.
"""

import hashlib
import sys

import numpy as np

import morph_tasks
from agents.scripted import ScriptedAgent

EPISODES = (('paper_box', 0), ('paper_cylinder', 0), ('random_any', 3))


def replay(env, actions):
  """Steps `env` through `actions`; the digests of what it did."""
  qpos, obs, rewards = hashlib.sha1(), hashlib.sha1(), []
  env.reset()
  for action in actions:
    timestep = env.step(action)
    qpos.update(env.physics.data.qpos.tobytes())
    for key in sorted(timestep.observation):
      obs.update(np.asarray(timestep.observation[key]).tobytes())
    rewards.append(timestep.reward)
  flags = np.array(env.task.progress.flags, bool)
  return qpos.hexdigest(), obs.hexdigest(), np.array(rewards), flags


def main(path):
  arrays = {}
  for name, seed in EPISODES:
    env = morph_tasks.load(name, seed=seed, conditions='ideal')
    agent = ScriptedAgent.for_env(env)
    timestep, actions = env.reset(), []
    while not timestep.last() and not agent.done:
      actions.append(agent.step(timestep))
      timestep = env.step(actions[-1])
    env = morph_tasks.load(name, seed=seed, conditions='ideal')
    qpos, obs, rewards, flags = replay(env, actions)
    key = f'{name}_{seed}'
    arrays.update({f'{key}_actions': np.array(actions),
                   f'{key}_qpos_sha1': np.array(qpos),
                   f'{key}_obs_sha1': np.array(obs),
                   f'{key}_rewards': rewards, f'{key}_flags': flags})
    print(key, len(actions), flags, qpos[:10])
  np.savez_compressed(path, **arrays)


if __name__ == '__main__':
  main(sys.argv[1])
