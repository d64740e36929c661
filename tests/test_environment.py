"""The environment's Physics steps as dm_control's does, on its own data."""

import numpy as np
from dm_control import mjcf

from morph_tasks import environment


def _model():
  root = mjcf.RootElement()
  root.option.timestep = 0.002
  body = root.worldbody.add('body', pos=(0, 0, 1))
  body.add('freejoint')
  body.add('geom', type='box', size=(0.1, 0.1, 0.1), mass=1.0)
  root.worldbody.add('geom', type='plane', size=(5, 5, 0.1))
  return root


def _trajectory(physics, steps=300):
  states = []
  for _ in range(steps):
    physics.step()
    states.append(physics.data.qpos.copy())
  return np.array(states)


def test_the_same_states_as_dm_controls_step():
  ours = environment.Physics.from_mjcf_model(_model())
  theirs = mjcf.Physics.from_mjcf_model(_model())
  assert _trajectory(ours).tobytes() == _trajectory(theirs).tobytes()


def test_a_copy_steps_its_own_data():
  physics = environment.Physics.from_mjcf_model(_model())
  physics.step()
  copy = physics.copy(share_model=True)
  before = physics.data.qpos.copy()
  copy.step()
  assert physics.data.qpos.tobytes() == before.tobytes()
  assert copy.data.qpos.tobytes() != before.tobytes()


def test_an_integrator_changed_later_is_honoured():
  # RK4 takes dm_control's own step, which this Physics leaves to it.
  model = _model()
  model.option.integrator = 'RK4'
  theirs = mjcf.Physics.from_mjcf_model(model)
  ours = environment.Physics.from_mjcf_model(_model())
  ours.model.opt.integrator = theirs.model.opt.integrator
  assert _trajectory(ours).tobytes() == _trajectory(theirs).tobytes()
