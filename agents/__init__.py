"""The scripted agent: perception, mission planner, grasp and flight control."""

from entities import rendering as _rendering  # Must run before dm_control loads.

from agents.scripted import ScriptedAgent

__all__ = ['ScriptedAgent']
