"""Composer's observation updater with its per-step bookkeeping trimmed.

`composer.observation.Updater` runs every physics step and every control
step, and on this task its bookkeeping costs about as much as the
observations it takes. `Updater` here gives the same observations, bit for
bit, the same calls in the same order (so corruptors and variations draw the
same random numbers), with less Python around them:

- `update` (every physics step) returns at once while no observable is due,
  instead of looking at every observable's schedule: most steps of a control
  step take no observation at all.
- `prepare_for_next_control_step` plans each observable's next updates and
  drops the ones no read will see (the costly part, for observables with a
  delay or an update interval). An observable that keeps one reading and
  updates whole control steps apart (a delayed pose estimate, a camera) has
  none to drop, so the search is skipped. For any other observable whose
  interval and delay are plain numbers the plan depends only on where the
  schedule and the buffered readings stand relative to the current step,
  so it is computed once for each such situation and then looked up.
  Variations (callables) are drawn every time, as composer does.
- An observable whose buffer holds one reading, read without a buffer
  dimension (this project's environment strips it), keeps just that reading
  (and, with a delay and a regular plan, the readings on their way) instead
  of composer's deques of in-flight observations. Where the observable's
  callable returns a new array each call (a noise model's reader says so),
  the reading is kept without composer's copy.
- `get_observation` reads a flat list made at reset.

Written against dm_control 1.0.52's updater and buffer (setup.cfg pins it):
it reads their private fields.
"""

import collections

import numpy as np
from dm_control.composer.observation import obs_buffer
from dm_control.composer.observation import updater as updater_lib

from entities import sensor_models

# Plans kept per shared cache before it is emptied: a memory bound only. A
# fixed interval and delay give a few dozen situations at most.
_MAX_PLANS = 4096


class _LatestReading(obs_buffer.Buffer):
  """A `Buffer` of size one, no delay, no buffer dimension: the last value.

  `read` gives what composer's buffer gives there: a copy of the last value
  inserted, as inserted (`np.array(value)`). Its deque of pending readings
  stays empty, so composer's schedule planning sees the same buffer.
  """

  def __init__(self, buffer, latest):
    super().__init__(buffer_size=1, shape=buffer.shape, dtype=buffer.dtype,
                     strip_singleton_buffer_dim=True)
    self._latest = latest

  def insert(self, timestamp, delay, value):
    del timestamp  # The last value is all a buffer of one ever gives.
    if delay != 0:
      raise ValueError(f'a buffer without delay got delay={delay!r}')
    self._latest = np.array(value)

  def read(self, current_time):
    del current_time
    return self._latest.copy()


class _LatestNewReading(_LatestReading):
  """`_LatestReading` of an observable whose callable returns a new array
  that nothing else holds (`RETURNS_NEW_ARRAY`): kept as it is, the copy
  composer's buffer makes would be a second one of the same numbers."""

  def insert(self, timestamp, delay, value):
    del timestamp
    if delay != 0:
      raise ValueError(f'a buffer without delay got delay={delay!r}')
    self._latest = value


class _DelayedReading(obs_buffer.Buffer):
  """A `Buffer` of size one, no buffer dimension, for a regular schedule.

  For an observable planned without composer's search (`_REGULAR`), which
  never asks this buffer what is pending. Made from composer's buffer after
  the reset's first reading. `read` gives what composer's buffer gives: a
  copy of the newest reading that has arrived (an inserted reading arrives
  `delay` steps after it was taken), else the padding (the first reading,
  or zeros). Pending readings as (arrival, value) pairs in order of
  arrival, not composer's in-flight objects. With `new_arrays`, the
  observable's callable returns a new array that nothing else holds
  (`RETURNS_NEW_ARRAY`): it is kept without a copy.
  """

  def __init__(self, buffer, new_arrays=False):
    super().__init__(buffer_size=1, shape=buffer.shape, dtype=buffer.dtype,
                     strip_singleton_buffer_dim=True)
    self._new_arrays = new_arrays
    # Composer's buffer after the reset's first reading: what has arrived
    # (that reading, or the padding) and what is on its way.
    self._arrived = buffer._arrived_deque[-1].value  # pylint: disable=protected-access
    self._pending = collections.deque(
        (o.arrival, o.value) for o in buffer._pending_deque)  # pylint: disable=protected-access

  def insert(self, timestamp, delay, value):
    # What has arrived is delivered at the next read, which is never earlier
    # than this reading's timestamp. A fixed delay on a schedule that moves
    # forward: readings arrive in the order they were taken.
    arrival = timestamp + delay
    if self._pending and arrival < self._pending[-1][0]:
      raise ValueError(f'a reading arriving at step {arrival} after one '
                       f'arriving at {self._pending[-1][0]}: the schedule is '
                       'not regular')
    # A copy, as composer's buffer makes, unless the value is a new array
    # that nothing else holds.
    self._pending.append(
        (arrival, value if self._new_arrays else np.array(value)))

  def read(self, current_time):
    # Delivers what has arrived by now, the newest last.
    pending = self._pending
    while pending and pending[0][0] <= current_time:
      self._arrived = pending.popleft()[1]
    return self._arrived.copy()


class Updater(updater_lib.Updater):
  """`composer.observation.Updater`, the same readings with less overhead.

  `plans` is a dict shared by the updaters of one environment (each
  recompile makes a new updater), so a plan outlives the model it was made
  for; a plan depends on no model.
  """

  def __init__(self, observables, physics_steps_per_control_step=1,
               strip_singleton_buffer_dim=False,
               pad_with_initial_value=False, plans=None):
    super().__init__(observables, physics_steps_per_control_step,
                     strip_singleton_buffer_dim, pad_with_initial_value)
    self._plans = {} if plans is None else plans
    self._next_due_step = -np.inf
    self._plan_kinds = []
    self._flat = None

  def reset(self, physics, random_state):
    super().reset(physics, random_state)
    steps = self._physics_steps_per_control_step
    self._plan_kinds = [(enabled, _plan_kind(enabled, steps))
                        for enabled in self._enabled_list]
    for enabled, kind in self._plan_kinds:
      buffer = enabled.buffer
      if buffer._has_buffer_dim or enabled.buffer_size != 1:  # pylint: disable=protected-access
        continue
      new_arrays = getattr(enabled.observation_callable,
                           sensor_models.RETURNS_NEW_ARRAY, False)
      if enabled.delay == 0:
        # The reading the reset took, as composer's buffer holds it.
        latest = buffer._arrived_deque[-1].value  # pylint: disable=protected-access
        enabled.buffer = (_LatestNewReading if new_arrays
                          else _LatestReading)(buffer, latest)
      elif kind is _REGULAR:
        enabled.buffer = _DelayedReading(buffer, new_arrays)
    self._flat = None if self._is_nested else [
        (name, enabled.buffer, enabled.observable.aggregator)
        for name, enabled in self._enabled_structure.items()]
    self._next_due_step = -np.inf  # Until the first plan.

  def prepare_for_next_control_step(self):
    if self._enabled_structure is None:
      raise RuntimeError('`reset` must be called before `before_step`.')
    steps = self._physics_steps_per_control_step
    counter = self._step_counter
    for enabled, kind in self._plan_kinds:
      if kind is _EVERY_STEP:
        # Composer's plan for an observable read every step: its last
        # `buffer_size` steps of the control step.
        for i in reversed(range(enabled.buffer_size)):
          enabled.update_schedule.append((counter + steps - i,
                                          updater_lib.DEFAULT_DELAY))
      elif kind is _REGULAR:
        # `_plan` for an interval and a delay that are plain numbers (no
        # variation to draw) where no update can go unseen (nothing to
        # drop): the schedule is extended with those numbers directly.
        # Written out here: the call would cost as much as the loop.
        schedule = enabled.update_schedule
        interval, delay = enabled.update_interval, enabled.delay
        last_scheduled_step = schedule[-1][0] if schedule else counter
        max_step = counter + 2 * steps
        while last_scheduled_step < max_step:
          last_scheduled_step += interval
          schedule.append((last_scheduled_step, delay))
      elif kind is _FIXED:
        self._planned(enabled, counter, steps)
      else:
        _plan(enabled, counter, steps)
    self._next_due_step = self._earliest_scheduled_step()

  def _planned(self, enabled, counter, steps):
    """`_plan` for a fixed interval and delay, looked up where seen before."""
    schedule = enabled.update_schedule
    pending = enabled.buffer._pending_deque  # pylint: disable=protected-access
    key = (enabled.update_interval, enabled.delay, enabled.buffer_size, steps,
           counter % steps,
           tuple((t - counter, d) for t, d in schedule),
           tuple((o.timestamp - counter, o.delay) for o in pending))
    plan = self._plans.get(key)
    if plan is None:
      _plan(enabled, counter, steps)
      if len(self._plans) >= _MAX_PLANS:
        self._plans.clear()
      self._plans[key] = tuple((t - counter, d) for t, d in schedule)
    else:
      schedule.clear()
      schedule.extend((counter + t, d) for t, d in plan)

  def _earliest_scheduled_step(self):
    steps = [enabled.update_schedule[0][0] for enabled in self._enabled_list
             if enabled.update_schedule]
    return min(steps) if steps else np.inf

  def update(self):
    # Composer's update takes an observable when the head of its schedule is
    # this step. Before the earliest head no observable is due.
    if self._step_counter + 1 < self._next_due_step:
      self._step_counter += 1
      return
    super().update()
    self._next_due_step = self._earliest_scheduled_step()

  def get_observation(self):
    if self._flat is None:
      return super().get_observation()
    counter = self._step_counter
    out = type(self._enabled_structure)()
    for name, buffer, aggregator in self._flat:
      value = buffer.read(counter)
      out[name] = aggregator(value) if aggregator else value
    return out


# How an observable's updates are planned (its interval, delay and buffer
# size are fixed from one reset to the next).
_EVERY_STEP = 'every step'  # Composer's shortcut: no delay, every step.
_DRAWN = 'drawn'  # A variation: drawn at each planned update, as composer.
_REGULAR = 'regular'  # Planned directly: no update can go unseen.
_FIXED = 'fixed'  # Planned once for each situation, then looked up.


def _plan_kind(enabled, steps):
  interval, delay = enabled.update_interval, enabled.delay
  if (interval == updater_lib.DEFAULT_UPDATE_INTERVAL
      and delay == updater_lib.DEFAULT_DELAY and enabled.buffer_size < steps):
    return _EVERY_STEP
  if callable(interval) or callable(delay) or callable(enabled.buffer_size):
    return _DRAWN
  # One reading kept, updates whole control steps apart, a fixed delay: the
  # updates arrive at least a control step apart, so each is the newest at
  # one read and composer's search for unseen updates finds none.
  if enabled.buffer_size == 1 and interval % steps == 0:
    return _REGULAR
  return _FIXED


def _plan(enabled, counter, steps):
  """Composer's plan for an observable with a delay or an update interval.

  The schedule runs two control steps ahead; the updates that no read will
  see are dropped. As `Updater.prepare_for_next_control_step` in dm_control
  1.0.52 does it.
  """
  schedule = enabled.update_schedule
  last_scheduled_step = schedule[-1][0] if schedule else counter
  max_step = counter + 2 * steps
  while last_scheduled_step < max_step:
    next_step = last_scheduled_step + updater_lib._call_if_callable(  # pylint: disable=protected-access
        enabled.update_interval)
    next_delay = updater_lib._call_if_callable(enabled.delay)  # pylint: disable=protected-access
    schedule.append((next_step, next_delay))
    last_scheduled_step = next_step
  enabled.buffer.drop_unobserved_upcoming_items(schedule, steps)
