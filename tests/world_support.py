"""Helpers shared by the world's tests (test_world.py, test_world_episodes.py)."""

import numpy as np

CONTROL_TIMESTEP_S = 0.02
AIR_POSITION_M = (0.0, 0.0, 1.5)


def control_steps(seconds):
  return int(round(seconds / CONTROL_TIMESTEP_S))


def weight_n(env):
  """m g of the vehicle, m from its data sheet, g from the model."""
  return env.task.calibration.mass_kg * -env.physics.model.opt.gravity[2]


def rotor_action(thrust_n, morph_rad=0.0):
  return np.array([thrust_n] * 4 + [morph_rad], dtype=float)
