"""The route through a sequence of barriers, one opening after another.

The mission brief names where each barrier stands (its entrance's nominal
x, as it names the nominal pickup); where its opening is, the front camera
finds. The planner flies each opening as it flies one: it looks at it from
before it, lines up on its centre line and goes straight through. Beyond
every barrier but the last it stops on that centre line short of the next
barrier, from where the front camera sees the next opening (to either
side), and looks again; beyond the last it goes on to the drop zone.
"""

import dataclasses


@dataclasses.dataclass(frozen=True)
class RouteParameters:
  # Where the vehicle stops between two barriers: this far before the next
  # one's nominal entrance. From there the front camera (86 degrees across)
  # sees 1.4 m to each side of its centre line at that barrier; the task's
  # slalom draws keep the next opening within that, and keep the stop clear
  # of the last exit (`morph_tasks.route_checks`).
  stop_before_next_m: float = 1.5


class Route:
  """Which barrier is next, and where the leg through the current one ends."""

  def __init__(self, barrier_entrances_x_m=(),
               parameters=RouteParameters()):
    """A route past barriers at these nominal entrances, in order along +x.

    Args:
      barrier_entrances_x_m: one nominal x per barrier; none or one for a
        world of one barrier.
      parameters: `RouteParameters`.

    Raises:
      ValueError: entrances not in increasing order.
    """
    entrances = tuple(float(x) for x in barrier_entrances_x_m)
    if any(b <= a for a, b in zip(entrances, entrances[1:])):
      raise ValueError(f'barrier_entrances_x_m={entrances!r} must increase '
                       'along the route')
    self._entrances_x_m = entrances
    self._p = parameters
    self._next = 0  # Index of the barrier being passed or looked at.

  @property
  def barriers(self):
    """How many barriers the route passes (at least one)."""
    return max(1, len(self._entrances_x_m))

  @property
  def passed(self):
    """How many barriers are behind the vehicle."""
    return self._next

  @property
  def more_after_this(self):
    """Whether another barrier follows the one being passed."""
    return self._next + 1 < self.barriers

  def leg_end_x_m(self, drop_x_m):
    """Where the straight leg through the current opening ends (x).

    Short of the next barrier while there is one; level with the drop zone
    beyond the last (the task keeps the zone clear of the last exit).
    """
    if not self.more_after_this:
      return float(drop_x_m)
    return self._entrances_x_m[self._next + 1] - self._p.stop_before_next_m

  def pass_one(self):
    """Counts the current barrier as passed; returns whether one is next."""
    if self._next >= self.barriers:
      raise ValueError(f'all {self.barriers} barriers are already passed')
    self._next += 1
    return self._next < self.barriers
