"""Arenas that assemble the transport world, procedurally from a seed."""

from entities import rendering as _rendering  # Must run before dm_control loads.

from arenas.transport import PAPER_LAYOUT, TransportArena, WorldLayout, random_layout

__all__ = ['PAPER_LAYOUT', 'TransportArena', 'WorldLayout', 'random_layout']
