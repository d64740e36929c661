"""What the transport task records of an episode: its progress and its log."""

import dataclasses

import numpy as np


@dataclasses.dataclass
class Progress:
  """Ground-truth mission progress.

  Each flag latches once reached, except `at_rest_in_zone`, which holds only
  while the payload lies still inside the zone. `crashed` is the vehicle's
  own failure (tilt, floor, physics); `failure_reason` names any failure
  that ended the mission, the crashes' and the task's judgements alike.
  """
  lifted: bool = False
  in_passage: bool = False
  through_passage: bool = False
  released: bool = False
  at_rest_in_zone: bool = False
  exited: bool = False
  crashed: bool = False
  failure_reason: str = None
  success_time_s: float = None

  @property
  def failed(self):
    return self.failure_reason is not None

  @property
  def flags(self):
    return (self.lifted, self.in_passage, self.through_passage,
            self.released, self.at_rest_in_zone, self.exited)

  @property
  def stage(self):
    """Index of the first stage not yet reached (len(flags) when done)."""
    return next((i for i, flag in enumerate(self.flags) if not flag),
                len(self.flags))


class EpisodeLog:
  """Append-only per-step arrays of ground truth."""

  def __init__(self):
    self._columns = {}

  def append(self, **values):
    for key, value in values.items():
      self._columns.setdefault(key, []).append(value)

  def last(self, key):
    column = self._columns.get(key)
    return column[-1] if column else None

  def __len__(self):
    column = self._columns.get('time_s')
    return len(column) if column else 0

  def array(self, key):
    return np.asarray(self._columns.get(key, []))

  def keys(self):
    return self._columns.keys()
