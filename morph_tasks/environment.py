"""The environment the tasks run in: composer's, with a leaner physics step.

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

`Updater` plans the samples of delayed and slow observables (the noisy pose
estimate, the cameras) without composer's search for unseen samples, which
cannot find any there; the observations are the same.
"""

import mujoco
import numpy as np
from dm_control import composer
from dm_control import mjcf
from dm_control.composer import observation

_RK4 = int(mujoco.mjtIntegrator.mjINT_RK4)


class Physics(mjcf.Physics):
  """`mjcf.Physics` whose single legacy step skips the Python overhead."""

  def step(self, nstep=1):
    model, data = self.model.ptr, self.data.ptr
    if (nstep != 1 or not self.legacy_step
        or model.opt.integrator == _RK4):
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


class Updater(observation.Updater):
  """composer's observation updater, planning regular samples directly.

  For an observable with a delay or a slow rate, composer plans each
  control step's samples and then searches them for ones no read will see
  (`Buffer.drop_unobserved_upcoming_items`): for a delayed pose reading
  that search costs more than the reading. With a buffer of one, a fixed
  delay and an update interval of whole control steps, no sample can go
  unseen (the reads come one control step apart, a sample is the latest
  for one interval), so the search finds nothing and is skipped here. The
  schedules, and so the observations, are the same.
  """

  def prepare_for_next_control_step(self):
    steps_per_control = self._physics_steps_per_control_step
    searched = []
    for enabled in self._enabled_list:
      interval, delay = enabled.update_interval, enabled.delay
      if (callable(interval) or callable(delay) or enabled.buffer_size != 1
          or interval % steps_per_control
          or (interval == 1 and delay == 0)):
        searched.append(enabled)
        continue
      schedule = enabled.update_schedule
      last = schedule[-1][0] if schedule else self._step_counter
      while last < self._step_counter + 2 * steps_per_control:
        last += interval
        schedule.append((last, delay))
    # composer's own planning for the rest.
    enabled_list, self._enabled_list = self._enabled_list, searched
    try:
      super().prepare_for_next_control_step()
    finally:
      self._enabled_list = enabled_list


class Environment(composer.Environment):
  """`composer.Environment` stepping the `Physics` above.

  Takes composer's arguments by keyword.
  """

  def __init__(self, task, **kwargs):
    # Set before composer's constructor compiles the model the first time.
    self._keep_unchanged_model = not kwargs.get(
        'recompile_mjcf_every_episode', True)
    self._compiled_source = None
    super().__init__(task, **kwargs)

  def _make_observation_updater(self):
    # composer.Environment._make_observation_updater, with `Updater` above.
    return Updater(
        self._task.observables, self._task.physics_steps_per_control_step,
        self._strip_singleton_obs_buffer_dim,
        self._delayed_observation_padding
        == composer.ObservationPadding.INITIAL_VALUE)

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
