"""Reusable composer entities: the morphing quadcopter, payloads."""

from entities import rendering as _rendering  # Must run before dm_control loads.

from entities.payloads import PAYLOAD_SHAPES, Payload
from entities.quadcopter import MorphingQuadcopter
from entities.vehicle_geometry import VehicleGeometry

__all__ = ['MorphingQuadcopter', 'PAYLOAD_SHAPES', 'Payload', 'VehicleGeometry']
