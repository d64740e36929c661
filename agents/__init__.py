"""The scripted agent: perception, mission planner, grasp and flight control."""

from entities import rendering as _rendering  # Must run before dm_control loads.

from agents.relay import RelayAgent
from agents.scripted import ScriptedAgent

__all__ = ['RelayAgent', 'ScriptedAgent', 'agent_for']


def agent_for(env, **kwargs):
  """The scripted agent for `env`'s task: `RelayAgent` if it has several
  payloads, else `ScriptedAgent` (`kwargs` go to its `for_env`)."""
  if len(env.task.payloads) > 1:
    return RelayAgent.for_env(env, **kwargs)
  return ScriptedAgent.for_env(env, **kwargs)
