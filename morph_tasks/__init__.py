"""morph-tasks: a vision-guided morphing quadcopter carrying payloads."""

from entities import rendering as _rendering  # Must run before dm_control loads.

from morph_tasks.conditions import CONDITIONS
from morph_tasks.registry import ALL, TAGS, load
from morph_tasks.runner import EpisodeResult, run_episode

__all__ = ['ALL', 'CONDITIONS', 'TAGS', 'EpisodeResult', 'load', 'run_episode']
