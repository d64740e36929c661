"""Perception over frames: estimates that agree, combined, with their spread.

One frame's estimate carries its own one-sigma error, but a frame can also
be wrong outright (a noisy edge row, a member across the view). A track
keeps the last frames of one thing seen (the payload, the passage, the drop
zone), drops those that disagree with the rest, and combines the others
weighted by their errors. What it reports says how far to trust it:
the combined value, its sigma (the larger of what the frames claim and what
their scatter shows) and the number of frames that agree. The planner waits
for enough of them (`Fused.settled`), with a limit on each wait.
"""

import dataclasses

import numpy as np

# Frames further than this many of their combined sigmas from the median,
# and further than the floor below, disagree with it.
AGREEMENT_SIGMAS = 3.0


@dataclasses.dataclass(frozen=True)
class Fused:
  """A value combined over frames (any shape of array) and its uncertainty."""
  value: np.ndarray
  sigma: np.ndarray  # One sigma, per component.
  frames: int  # Frames that agree.
  seen: int  # Frames in the track, agreeing or not.

  def settled(self, min_frames, max_sigma):
    """Enough frames agree, and every component is known to `max_sigma`."""
    return self.frames >= min_frames and bool(np.all(self.sigma <= max_sigma))


def fuse(values, sigmas, min_disagreement):
  """Combines per-frame values (N, K) with per-frame sigmas (N, K).

  A frame agrees when every component is within AGREEMENT_SIGMAS of its
  own and the median's error, or within `min_disagreement` (per component)
  of the median. Returns a `Fused` and the agreeing frames' mask.
  """
  values = np.atleast_2d(np.asarray(values, float))
  sigmas = np.maximum(np.atleast_2d(np.asarray(sigmas, float)), 1e-9)
  median = np.median(values, axis=0)
  typical = np.median(sigmas, axis=0)
  allowed = np.maximum(AGREEMENT_SIGMAS * np.hypot(sigmas, typical),
                       min_disagreement)
  agree = np.all(np.abs(values - median) <= allowed, axis=1)
  if not agree.any():  # No two frames alike: nothing is known yet.
    return Fused(value=median, sigma=np.full_like(median, np.inf), frames=0,
                 seen=len(values)), agree
  weights = 1.0 / np.square(sigmas[agree])
  mean = np.sum(weights * values[agree], axis=0) / np.sum(weights, axis=0)
  claimed = 1.0 / np.sqrt(np.sum(weights, axis=0))
  n = int(agree.sum())
  scatter = (np.std(values[agree], axis=0, ddof=1) / np.sqrt(n) if n > 1
             else np.full_like(mean, np.inf))
  sigma = np.maximum(claimed, scatter) if n > 1 else np.maximum(
      claimed, typical)
  return Fused(value=mean, sigma=sigma, frames=n, seen=len(values)), agree


class Track:
  """The last `window` frames' estimates of one thing, combined on demand.

  `measure(estimate)` gives the (values, sigmas) of an estimate that are
  combined; `fused()` also hands back the agreeing estimates themselves,
  for what is not combined (a shape, a yaw).
  """

  def __init__(self, measure, window, min_disagreement):
    self._measure = measure
    self._window = window
    self._min_disagreement = np.asarray(min_disagreement, float)
    self._estimates = []

  def reset(self):
    self._estimates = []

  def add(self, estimate):
    self._estimates.append(estimate)
    del self._estimates[:-self._window]

  def __len__(self):
    return len(self._estimates)

  def fused(self):
    """A `Fused` of the track's frames and the agreeing estimates.

    (None, []) while the track is empty.
    """
    if not self._estimates:
      return None, []
    measured = [self._measure(e) for e in self._estimates]
    values = np.array([m[0] for m in measured], float)
    sigmas = np.array([m[1] for m in measured], float)
    combined, agree = fuse(values, sigmas, self._min_disagreement)
    return combined, [e for e, a in zip(self._estimates, agree) if a]
