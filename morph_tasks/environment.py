"""The environment the tasks run in: composer's, with less Python per step.

dm_control's `Physics.step` does `mj_step2; mj_step1` (the legacy step, which
leaves positions, velocities and contacts in step with the new state) inside
a generator-based context manager that checks MuJoCo's warning counters, and
reaches the model through a chain of wrapper properties. On this model that
adds a third to a half to the cost of the step itself, every physics step.
`Physics` here makes the same two calls and the same warning check, inline;
the states, the warnings and the errors are the same. `Environment` is
`composer.Environment` building that `Physics` when it compiles the model.

With `recompile_mjcf_every_episode=False` composer still compiles once more
on the first reset, after `initialize_episode_mjcf`, and so builds a second
Physics and a second rendering context for the same model. `Environment`
compares the model's XML with the one it compiled and keeps the Physics
when they match.

Its observation updater is `observation_updater.Updater`: composer's
readings, bit for bit, with less bookkeeping every physics step.
"""

import mujoco
import numpy as np
from dm_control import composer
from dm_control import mjcf

from morph_tasks import observation_updater

_RK4 = int(mujoco.mjtIntegrator.mjINT_RK4)


class Physics(mjcf.Physics):
  """`mjcf.Physics` whose single legacy step skips the Python overhead."""

  def _reload_from_data(self, data):
    super()._reload_from_data(data)
    # The raw model, data and options `step` uses, looked up once per data
    # (every other way to a new model or data comes through here): through
    # the wrappers' properties they cost a tenth of the step's overhead.
    self._step_pointers = (self.model.ptr, self.data.ptr, self.model.ptr.opt)

  def step(self, nstep=1):
    model, data, opt = self._step_pointers
    if nstep != 1 or not self.legacy_step or opt.integrator == _RK4:
      return super().step(nstep)
    # What `check_invalid_state` does, without the context manager: the
    # counters are compared as bytes, and only if they moved, as numbers.
    warnings = self._warnings
    before = warnings.tobytes()
    # The legacy step for Euler and implicit integrators, as dm_control's.
    mujoco.mj_step2(model, data)
    mujoco.mj_step1(model, data)
    if warnings.tobytes() != before:
      counts_before = np.frombuffer(before, dtype=warnings.dtype).copy()
      if (warnings > counts_before).any():
        self._report_new_warnings(counts_before)

  def _report_new_warnings(self, counts_before):
    """Raises or logs exactly as dm_control's `check_invalid_state` does."""
    counts_after = self._warnings.copy()
    self._warnings[:] = counts_before
    with self.check_invalid_state():
      self._warnings[:] = counts_after


class Environment(composer.Environment):
  """`composer.Environment` stepping the `Physics` above, observed by
  `observation_updater.Updater`.

  Takes composer's arguments by keyword.
  """

  def __init__(self, task, **kwargs):
    # Set before composer's constructor compiles the model the first time.
    self._keep_unchanged_model = not kwargs.get(
        'recompile_mjcf_every_episode', True)
    self._compiled_source = None
    # Schedule plans, shared by the updater of every compiled model.
    self._observation_plans = {}
    super().__init__(task, **kwargs)

  def _recompile_physics(self):
    mjcf_model = self._task.root_entity.mjcf_model
    physics = getattr(self, '_physics', None)
    source = None
    if self._keep_unchanged_model:
      source = (mjcf_model.to_xml_string(), mjcf_model.get_assets())
      if physics is not None and source == self._compiled_source:
        return  # The same model: keep its Physics (reset() resets the state).
    # composer.Environment._recompile_physics, with this module's Physics.
    if physics:
      physics.free()
    self._physics = Physics.from_mjcf_model(mjcf_model)
    self._physics.legacy_step = self._legacy_step
    self._compiled_source = source

  def _make_observation_updater(self):
    # composer.Environment._make_observation_updater, with this project's
    # updater.
    pad_with_initial_value = (
        self._delayed_observation_padding
        == composer.ObservationPadding.INITIAL_VALUE)
    return observation_updater.Updater(
        self._task.observables, self._task.physics_steps_per_control_step,
        self._strip_singleton_obs_buffer_dim, pad_with_initial_value,
        plans=self._observation_plans)
