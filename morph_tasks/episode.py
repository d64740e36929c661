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
  def stage_names(self):
    return STAGE_NAMES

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


STAGE_NAMES = ('lifted', 'in_passage', 'through_passage', 'released',
               'at_rest_in_zone', 'exited')


class RelayProgress:
  """Ground-truth progress of a mission with several payloads, in turn.

  Each payload has its own `Progress` (`payloads`); its `exited` flag says
  it was delivered: at rest in the zone with the vehicle gone from it. The
  stages are each payload's lifted, in and through the passages, released
  and delivered, one payload after another, then `exited`: every payload
  at rest in the zone at once, and the vehicle clear of them all, stable.
  `failure_reason` is the vehicle's failure (`crashed`: tilt, floor,
  physics) or the first payload's that failed.
  """

  PAYLOAD_STAGES = ('lifted', 'in_passage', 'through_passage', 'released',
                    'exited')

  def __init__(self, payloads):
    self.payloads = tuple(payloads)
    self.exited = False
    self.crashed = False
    self.success_time_s = None
    self._vehicle_failure = None

  @property
  def failure_reason(self):
    if self._vehicle_failure is not None:
      return self._vehicle_failure
    return next((p.failure_reason for p in self.payloads if p.failed), None)

  @failure_reason.setter
  def failure_reason(self, reason):
    self._vehicle_failure = reason

  @property
  def failed(self):
    return self.failure_reason is not None

  @property
  def flags(self):
    return tuple(getattr(p, name) for p in self.payloads
                 for name in self.PAYLOAD_STAGES) + (self.exited,)

  @property
  def stage_names(self):
    names = tuple('delivered' if name == 'exited' else name
                  for name in self.PAYLOAD_STAGES)
    return tuple(f'{name}_{k}' for k in range(len(self.payloads))
                 for name in names) + ('exited',)

  @property
  def stage(self):
    """Index of the first stage not yet reached (len(flags) when done)."""
    return next((i for i, flag in enumerate(self.flags) if not flag),
                len(self.flags))

  @property
  def active(self):
    """Index of the payload being delivered (the last one once all are)."""
    return min(self.stage // len(self.PAYLOAD_STAGES), len(self.payloads) - 1)
