"""What the planner has seen: tracks of frames, and when to trust them.

Each camera frame's estimate goes to a `perception_fusion.Track` of its
kind (the payload, the passage, the drop zone's marker, the carried
payload against the marker). The planner asks here whether a thing is known well enough to act on: enough agreeing
frames, each component within the planner's sigma bounds, and for the
payload one shape named by most of them. Until then it waits for another
frame, with a limit on each wait (the planner's).
"""

import dataclasses

import numpy as np

from agents import perception
from agents import perception_fusion


class Beliefs:
  """The payload, passage and marker tracks, and their acceptance tests.

  `parameters` are the planner's (`PlannerParameters`): frames needed,
  sigma bounds and the tracks' windows.
  """

  def __init__(self, parameters):
    p = self._parameters = parameters
    # Frames closer than 1 cm (2 cm along the barrier's depth) always agree.
    self.payload_track = perception_fusion.Track(
        _payload_measure, p.payload_window, (0.01, 0.01, 0.01))
    self.passage_track = perception_fusion.Track(
        _passage_measure, p.passage_window, (0.01, 0.01, 0.02))
    self.marker_track = perception_fusion.Track(
        _marker_measure, p.payload_window, (0.01, 0.01))
    # Frames of the carried payload against the marker: 5 mm always agree.
    self.placement_track = perception_fusion.Track(
        _placement_measure, p.payload_window, (0.005, 0.005))

  def add(self, payload, passage, marker, placement=None):
    """Adds each frame's estimate that is not None to its track."""
    for track, estimate in ((self.payload_track, payload),
                            (self.passage_track, passage),
                            (self.marker_track, marker),
                            (self.placement_track, placement)):
      if estimate is not None:
        track.add(estimate)

  def known_marker_xy_m(self):
    """The marker's centre, once enough frames agree on it closely."""
    p = self._parameters
    fused, _ = self.marker_track.fused()
    if fused is None or not fused.settled(p.marker_detections,
                                          p.marker_sigma_m):
      return None
    return fused.value

  def known_placement_error(self):
    """The marker's centre less the carried payload's (x, y; m), once
    enough frames agree on it closely."""
    p = self._parameters
    fused, _ = self.placement_track.fused()
    if fused is None or not fused.settled(p.placement_detections,
                                          p.placement_sigma_m):
      return None
    return fused.value

  def known_payload(self):
    """The payload combined over agreeing frames, if known well enough.

    Enough frames must agree, its position and width be known to the
    parameters' sigmas, and most of those frames name one shape.
    """
    p = self._parameters
    fused, agreeing = self.payload_track.fused()
    if fused is None or fused.frames < p.localized_detections:
      return None
    x, y, width = fused.value
    sigma_x, sigma_y, sigma_width = fused.sigma
    if (max(sigma_x, sigma_y) > p.localized_sigma_m
        or sigma_width > p.localized_width_sigma_frac * width):
      return None
    shapes = [e.shape for e in agreeing]
    shape = max(set(shapes), key=shapes.count)
    if shapes.count(shape) < p.localized_shape_agreement * len(shapes):
      return None
    same = [e for e in agreeing if e.shape == shape]
    return dataclasses.replace(
        same[-1], position_xy_m=np.array([x, y]), width_m=float(width),
        height_m=float(width),
        length_m=perception.median([e.length_m for e in same]),
        yaw_rad=perception.median([e.yaw_rad for e in same]),
        position_sigma_m=float(max(sigma_x, sigma_y)),
        width_sigma_m=float(sigma_width), frames=fused.frames)

  def _combined_passage(self, fused, latest):
    width, centre_y, entrance_x = fused.value
    sigma_width, sigma_centre, sigma_entrance = fused.sigma
    return dataclasses.replace(
        latest, width_m=float(width), centre_y_m=float(centre_y),
        entrance_x_m=float(entrance_x), width_sigma_m=float(sigma_width),
        centre_sigma_m=float(sigma_centre),
        entrance_sigma_m=float(sigma_entrance), frames=fused.frames)

  def known_passage(self):
    """The passage combined over agreeing frames, if known well enough."""
    fused, agreeing = self.passage_track.fused()
    if fused is None or not fused.settled(self._parameters.passage_detections,
                                          self._parameters.passage_sigma_m):
      return None
    return self._combined_passage(fused, agreeing[-1])

  def passage_guess(self):
    """The passage from whatever frames there are (None if none)."""
    fused, agreeing = self.passage_track.fused()
    if fused is None or not agreeing:
      return None
    return self._combined_passage(fused, agreeing[-1])


def _payload_measure(estimate):
  """What a payload track combines: x, y, width, with their sigmas."""
  sigma = estimate.position_sigma_m
  return ((*estimate.position_xy_m, estimate.width_m),
          (sigma, sigma, estimate.width_sigma_m))


def _passage_measure(estimate):
  return ((estimate.width_m, estimate.centre_y_m, estimate.entrance_x_m),
          (estimate.width_sigma_m, estimate.centre_sigma_m,
           estimate.entrance_sigma_m))


def _placement_measure(estimate):
  return tuple(estimate.offset_xy_m), (estimate.sigma_m, estimate.sigma_m)


def _marker_measure(estimate):
  return tuple(estimate.centre_xy_m), (estimate.sigma_m, estimate.sigma_m)
