"""Feasibility of the openings' heights, a slalom's barriers, the crates
and pillars on the floor, and the pickup pads.

A layout is checked over the whole range of its draws (each field's bounds),
so every world it can draw is feasible; one that cannot be made so raises a
ValueError naming what does not fit, before anything is built.
"""

import numpy as np

from arenas.pieces import BARRIER_HEIGHT_M
from arenas.transport import ARENA_HALF_WIDTH_M, PILLAR_MIN_HEIGHT_M
from arenas.transport import value_bounds
from morph_tasks.transport import VEHICLE_START_XY_M

# Between one barrier's exit (plus the vehicle's reach, as at the pickup)
# and the next one's nominal entrance: room for the closed vehicle to stop
# beyond the exit, turn to the next opening and line up, and for the front
# camera to see that opening from where it stops (m).
SLALOM_TURN_ROOM_M = 1.5
# Where it stops, the next opening must be in the front camera's view
# (86 degrees across: 1.4 m to each side at 1.5 m), with wall beside it:
# its centre at most this far sideways from the previous one's (m).
SLALOM_MAX_OFFSET_M = 1.0
# Wall beside each opening, and between it and the hall's side walls (m).
MIN_WALL_BESIDE_M = 0.3
# The crates keep this clear (m): of the start (the open members' reach
# on take-off and landing), of the pickup and of the drop zone (the
# scouting circle and the open members over it, the zone's radius), and of
# what the front camera looks at before the first barrier up to the last
# exit (the band across the hall, whose floor it must see plain).
CRATE_START_CLEARANCE_M = 0.8
CRATE_PICKUP_CLEARANCE_M = 0.8
CRATE_DROP_CLEARANCE_M = 0.9
CRATE_BAND_BEFORE_M = 1.5
CRATE_BAND_AFTER_M = 0.5
# Under the carried payload's lowest point at flight height, with room.
CRATE_HEIGHT_MARGIN_M = 0.1
# A pillar keeps this clear (m): of the start, where the vehicle takes off
# and looks at it from (the open members' reach, 0.66 m, and the front
# camera's nearest useful range beyond them); of the pickup, whose survey
# point lies 0.6 m before it (`survey_back_off_m`) and whose scouting circle
# and open members must keep off it; and of the drop zone, flown over open.
PILLAR_START_CLEARANCE_M = 1.0
PILLAR_PICKUP_CLEARANCE_M = 1.5
PILLAR_DROP_CLEARANCE_M = 1.2
# Room to pass beside a pillar, on at least one side, inside the hall: the
# open members' reach and the avoidance margin (`agents.avoidance`).
PILLAR_PASSING_ROOM_M = 1.1


def _bounds(*values):
  return tuple(value_bounds(v) for v in values)


def check_window(layout, limits):
  """Raises ValueError unless every draw of every window and doorway lets
  the carrying vehicle through at flight height (`limits.window_bounds_m`):
  the first barrier's window, and each further barrier's opening."""
  if (layout.window_bottom_m is None) != (layout.window_top_m is None):
    raise ValueError('a window needs both window_bottom_m and window_top_m')
  highest_bottom, lowest_top = limits.window_bounds_m(
      value_bounds(layout.payload_size_m)[1])
  for k, more in enumerate(layout.more_barriers, start=2):
    (bottom_lo, _), (_, top_hi) = _bounds(more.bottom_m, more.top_m)
    if bottom_lo < 0.0 or top_hi > BARRIER_HEIGHT_M:
      raise ValueError(
          f'barrier {k}: its opening from {bottom_lo:.2f} m up to '
          f'{top_hi:.2f} m must stay within the barrier, 0 to '
          f'{BARRIER_HEIGHT_M} m')
  openings = [] if layout.window_bottom_m is None else [
      ('the window', layout.window_bottom_m, layout.window_top_m)]
  openings += [(f'barrier {k}\'s {more.kind}', more.bottom_m, more.top_m)
               for k, more in enumerate(layout.more_barriers, start=2)
               if more.kind != 'slit']
  for what, bottom, top in openings:
    (bottom_lo, bottom_hi), (top_lo, top_hi) = _bounds(bottom, top)
    # A sill or a lintel of no height cannot be built: a further barrier's
    # window has both in every draw, a doorway its lintel.
    if what != 'the window' and (top_hi >= BARRIER_HEIGHT_M or (
        'window' in what and bottom_lo <= 0.0)):
      raise ValueError(
          f'{what}: its top (up to {top_hi:.2f} m) must stay below the '
          f'barrier\'s {BARRIER_HEIGHT_M} m, and a window\'s bottom (from '
          f'{bottom_lo:.2f} m) above the floor, in every draw')
    if bottom_hi > highest_bottom or top_lo < lowest_top:
      raise ValueError(
          f'{what} (bottom up to {bottom_hi:.2f} m, top from {top_lo:.2f} '
          'm) cannot always be passed at the flight height with this '
          f'payload: its bottom must be at most {highest_bottom:.3f} m and '
          f'its top at least {lowest_top:.3f} m')


def check_pads(layout, limits, payload_extent_m):
  """Raises ValueError unless every two pickup pads, wherever drawn, lie
  far enough apart (`limits.min_pad_separation_m`)."""
  separation = limits.min_pad_separation_m(payload_extent_m)
  payloads = layout.payloads
  for i, a in enumerate(payloads):
    for j in range(i + 1, len(payloads)):
      b = payloads[j]
      gaps = [max(0.0, low_b - high_a, low_a - high_b)
              for (low_a, high_a), (low_b, high_b) in (
                  _bounds(a.pickup_x_m, b.pickup_x_m),
                  _bounds(a.pickup_y_m, b.pickup_y_m))]
      if np.hypot(*gaps) < separation:
        raise ValueError(
            f'pickup pads {i} and {j} may lie {np.hypot(*gaps):.2f} m apart;'
            f' they must be at least {separation:.3f} m apart')


def check_barriers(layout, limits, payload_extent_m):
  """Raises ValueError unless every draw of the slalom is passable.

  Checked: each barrier far enough after the one before for the vehicle
  to clear it and line up (`SLALOM_TURN_ROOM_M`), each opening within
  `SLALOM_MAX_OFFSET_M` of the one before and inside the hall, and the drop
  zone clear of the last exit.
  """
  if not layout.more_barriers:
    return
  gap = limits.min_gap_to_barrier_m(payload_extent_m)
  (entrance_lo, entrance_hi), (length_lo, length_hi) = _bounds(
      layout.corridor_x_m, layout.corridor_length_m)
  del length_lo
  exit_hi = entrance_hi + length_hi
  centre_lo, centre_hi = value_bounds(layout.corridor_centre_y_m)
  first_reach = max(abs(centre_lo), abs(centre_hi))
  # The sum of the offsets so far, alternately signed (the opening's centre
  # from the first one's, to `slalom_side`), as an interval.
  shift_lo = shift_hi = 0.0
  sign = 1.0
  for k, more in enumerate(layout.more_barriers, start=2):
    (lo, hi), (_, more_length_hi), (offset_lo, offset_hi), (
        width_lo, width_hi) = _bounds(more.entrance_x_m, more.length_m,
                                      more.offset_y_m, more.width_m)
    needed = exit_hi + gap + SLALOM_TURN_ROOM_M + (hi - lo) / 2
    if lo < needed:
      raise ValueError(
          f'barrier {k}: its entrance (x from {lo:.2f} m) must lie at least '
          f'{needed:.2f} m along the hall, {gap + SLALOM_TURN_ROOM_M:.2f} m '
          f'plus half its range after the exit before it (x up to '
          f'{exit_hi:.2f} m), to clear it, turn and line up')
    if not 0.0 < offset_lo <= offset_hi <= SLALOM_MAX_OFFSET_M:
      raise ValueError(
          f'barrier {k}: offset_y_m from {offset_lo:.2f} to {offset_hi:.2f} '
          f'm must be within (0, {SLALOM_MAX_OFFSET_M}] m, where the '
          'vehicle stopped before it sees the opening')
    if width_lo <= limits.closed_frame_width_m:
      raise ValueError(
          f'barrier {k}: width from {width_lo:.2f} m must exceed the closed '
          f'frame, {limits.closed_frame_width_m:.3f} m')
    if sign > 0:
      shift_lo, shift_hi = shift_lo + offset_lo, shift_hi + offset_hi
    else:
      shift_lo, shift_hi = shift_lo - offset_hi, shift_hi - offset_lo
    sign = -sign
    reach = first_reach + max(abs(shift_lo), abs(shift_hi))
    if reach + width_hi / 2 + MIN_WALL_BESIDE_M > ARENA_HALF_WIDTH_M:
      raise ValueError(
          f'barrier {k}: its opening may reach y = +-{reach + width_hi / 2:.2f}'
          f' m, leaving less than {MIN_WALL_BESIDE_M} m of wall before the '
          f'hall side at {ARENA_HALF_WIDTH_M} m')
    exit_hi = hi + more_length_hi
  drop_lo = value_bounds(layout.drop_x_m)[0]
  if exit_hi + gap > drop_lo:
    raise ValueError(
        f'the drop zone (x from {drop_lo:.2f} m) must lie at least {gap:.3f} '
        f'm after the last exit (x up to {exit_hi:.2f} m)')
  if value_bounds(layout.drop_x_m)[1] + 1.0 > layout.hall_end_x_m:
    raise ValueError(
        f'hall_end_x_m={layout.hall_end_x_m} must lie 1 m beyond the drop '
        'zone, for the vehicle to leave it')


def _box_gap_m(box, x_range, y_range):
  """Least distance between a box (x_lo, x_hi, y_lo, y_hi) and a rectangle."""
  dx = max(x_range[0] - box[1], box[0] - x_range[1], 0.0)
  dy = max(y_range[0] - box[3], box[2] - y_range[1], 0.0)
  return float(np.hypot(dx, dy))


def check_obstacles(layout, limits):
  """Raises ValueError unless every draw keeps every crate out of the way
  and every pillar passable.

  A crate stands lower than the carried payload hangs at flight height
  (the vehicle flies over it); a pillar (at least `PILLAR_MIN_HEIGHT_M`
  tall) higher than the vehicle flies, with room to pass beside it. Both
  keep clear of the start, the pickup, the drop zone (a pillar by more) and
  the band before and through the barriers.
  """
  if not layout.obstacles:
    return
  highest_top = limits.window_bounds_m(
      value_bounds(layout.payload_size_m)[1])[0] - CRATE_HEIGHT_MARGIN_M
  band = (value_bounds(layout.corridor_x_m)[0] - CRATE_BAND_BEFORE_M,
          _last_exit_hi_m(layout) + CRATE_BAND_AFTER_M)
  places = (
      ('the start',
       ((VEHICLE_START_XY_M[0],) * 2, (VEHICLE_START_XY_M[1],) * 2),
       (CRATE_START_CLEARANCE_M, PILLAR_START_CLEARANCE_M)),
      ('the pickup', _bounds(layout.pickup_x_m, layout.pickup_y_m),
       (CRATE_PICKUP_CLEARANCE_M, PILLAR_PICKUP_CLEARANCE_M)),
      ('the drop zone', _bounds(layout.drop_x_m, layout.drop_y_m),
       (CRATE_DROP_CLEARANCE_M, PILLAR_DROP_CLEARANCE_M)))
  for i, crate in enumerate(layout.obstacles):
    (x_lo, x_hi), (y_lo, y_hi), (_, hl), (_, hw), (height_lo, height_hi) = (
        _bounds(crate.x_m, crate.y_m, crate.half_length_m, crate.half_width_m,
                crate.height_m))
    box = (x_lo - hl, x_hi + hl, y_lo - hw, y_hi + hw)
    pillar = height_lo >= PILLAR_MIN_HEIGHT_M
    if not (pillar or 0.0 < height_lo <= height_hi <= highest_top):
      raise ValueError(
          f'crate {i}: height from {height_lo:.2f} to {height_hi:.2f} m must '
          f'be within (0, {highest_top:.3f}] m, under the carried payload, '
          f'or at least {PILLAR_MIN_HEIGHT_M} m (a pillar)')
    if pillar and (box[2] - PILLAR_PASSING_ROOM_M < -ARENA_HALF_WIDTH_M
                   and box[3] + PILLAR_PASSING_ROOM_M > ARENA_HALF_WIDTH_M):
      raise ValueError(
          f'pillar {i} (y from {box[2]:.2f} to {box[3]:.2f} m) must leave '
          f'{PILLAR_PASSING_ROOM_M} m to pass beside it, inside the hall')
    if box[1] > band[0] and box[0] < band[1]:
      raise ValueError(
          f'crate {i} (x from {box[0]:.2f} to {box[1]:.2f} m) must keep out '
          f'of x = {band[0]:.2f} to {band[1]:.2f} m, before and through '
          'the barriers')
    if box[2] < -ARENA_HALF_WIDTH_M or box[3] > ARENA_HALF_WIDTH_M:
      raise ValueError(f'crate {i} (y from {box[2]:.2f} to {box[3]:.2f} m) '
                       f'must stand inside the hall, +-{ARENA_HALF_WIDTH_M} m')
    for what, (x_range, y_range), clearances in places:
      clearance = clearances[pillar]
      if _box_gap_m(box, x_range, y_range) < clearance:
        raise ValueError(f'{("crate", "pillar")[pillar]} {i} must stand at '
                         f'least {clearance} m from {what}')


def _last_exit_hi_m(layout):
  exit_hi = sum(value_bounds(v)[1] for v in (layout.corridor_x_m,
                                             layout.corridor_length_m))
  for more in layout.more_barriers:
    exit_hi = sum(value_bounds(v)[1] for v in (more.entrance_x_m,
                                               more.length_m))
  return exit_hi
