"""Shared pytest setup for the morph-tasks tests."""

# dm_control reads MUJOCO_GL once, when it is first imported: pick the
# headless backend before any test module imports dm_control.
from entities import rendering  # pylint: disable=unused-import  # noqa: F401
