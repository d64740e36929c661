"""The refusal's landing site: clear of what the down camera saw on the floor.

Frames are made up: a level floor seen from above, with a crate (or the
vehicle's own members) standing in it, as `perception.see_floor` would
return it; the map and the site choice need nothing else.
"""

import types

import numpy as np
import pytest

from agents import floor_map as floor_map_lib
from agents import planner as planner_lib
from entities.quadcopter import MorphingQuadcopter

OPEN_REACH_M = 0.66
NOMINAL_XY_M = (1.4, 0.0)
MARGIN_M = floor_map_lib.FloorMapParameters().margin_m


def _frame(centre_xy_m, crates=(), members=False, half_view_m=1.0,
           camera_height_m=1.5):
  """A floor view from `camera_height_m` over `centre_xy_m`, `half_view_m`
  each way, with box `crates` ((x0, x1, y0, y1, height_m)) on the floor; with
  `members`, the vehicle's own member tips show 0.6 m below the camera."""
  x0, y0 = np.asarray(centre_xy_m, float)
  xs = np.arange(x0 - half_view_m, x0 + half_view_m, 0.02)
  ys = np.arange(y0 - half_view_m, y0 + half_view_m, 0.02)
  x, y = np.meshgrid(xs, ys, indexing='ij')
  z = np.zeros_like(x)
  for cx0, cx1, cy0, cy1, height_m in crates:
    z[(x >= cx0) & (x <= cx1) & (y >= cy0) & (y <= cy1)] = height_m
  if members:
    ring = np.abs(np.hypot(x - x0, y - y0) - 0.6) < 0.03
    z[ring] = camera_height_m - 0.6
  return types.SimpleNamespace(
      centre_m=np.array([x0, y0, camera_height_m]),
      points_m=np.stack([x, y, z], -1), height_m=z,
      depth_m=camera_height_m - z, sigma_m=np.full_like(z, 0.005),
      near=np.ones_like(z, bool), floor=z == 0.0)


def _map(*frames):
  floor_map = floor_map_lib.FloorMap()
  for frame in frames:
    floor_map.observe(frame)
  return floor_map


# Frames along the way from the start to the pickup, and over the pickup.
ALONG_THE_WAY_XY_M = [(x, 0.0) for x in np.arange(0.0, 2.6, 0.3)]
# A 17 cm crate a quarter metre from the nominal site, on the way back.
CRATE = (0.85, 1.15, -0.05, 0.35, 0.17)


def _room_m(site_xy_m, crate):
  """How far the crate's nearest point lies from the site (m)."""
  x0, x1, y0, y1, _ = crate
  dx = max(x0 - site_xy_m[0], 0.0, site_xy_m[0] - x1)
  dy = max(y0 - site_xy_m[1], 0.0, site_xy_m[1] - y1)
  return float(np.hypot(dx, dy))


def test_with_nothing_seen_near_the_nominal_site_is_kept():
  far_crate = (2.5, 2.8, 0.8, 1.1, 0.17)
  floor_map = _map(*(_frame(xy, crates=[far_crate])
                     for xy in ALONG_THE_WAY_XY_M))
  assert floor_map.occupied_boxes_m.size  # The crate is seen, far off.
  site, room_m = floor_map.landing_site(NOMINAL_XY_M, -1, OPEN_REACH_M)
  assert tuple(site) == NOMINAL_XY_M
  assert room_m >= OPEN_REACH_M + MARGIN_M


@pytest.mark.parametrize('away_sign', [-1, 1])
def test_a_crate_within_reach_moves_the_site_away_on_the_side_it_came_from(
    away_sign):
  floor_map = _map(*(_frame(xy, crates=[CRATE], half_view_m=2.0)
                     for xy in ALONG_THE_WAY_XY_M))
  assert _room_m(NOMINAL_XY_M, CRATE) < 0.3
  site, room_m = floor_map.landing_site(NOMINAL_XY_M, away_sign, OPEN_REACH_M)
  # Measured to the points seen, on a 2 cm grid within the crate's sides.
  assert _room_m(site, CRATE) > room_m - 0.03
  assert room_m >= OPEN_REACH_M + MARGIN_M
  # Never nearer the pickup (before the passage) or the passage (beyond).
  assert away_sign * (site[0] - NOMINAL_XY_M[0]) >= 0.0
  # The nearest such spot: beside the crate (or past it, beyond the zone),
  # not a metre and a half back.
  assert np.linalg.norm(site - NOMINAL_XY_M) < 1.0


def test_a_spot_is_free_only_once_its_surroundings_were_seen():
  # The camera looked 1 m either side of the way: beside the crate lies
  # unseen, so the site goes back behind it, over the start.
  floor_map = _map(*(_frame(xy, crates=[CRATE], half_view_m=1.0)
                     for xy in ALONG_THE_WAY_XY_M))
  site, room_m = floor_map.landing_site(NOMINAL_XY_M, -1, OPEN_REACH_M)
  assert room_m >= OPEN_REACH_M + MARGIN_M
  assert _room_m(site, CRATE) > room_m - 0.03
  assert site[0] < CRATE[0] - OPEN_REACH_M and abs(site[1]) < 0.2


def test_without_a_free_spot_known_the_one_with_most_room_is_taken():
  # Seen only in a strip 1.6 m wide: no spot has the open reach's room.
  floor_map = _map(*(_frame((x, 0.0), crates=[CRATE], half_view_m=0.8)
                     for x in (1.0, 1.4, 1.8)))
  site, room_m = floor_map.landing_site(NOMINAL_XY_M, -1, OPEN_REACH_M)
  assert 0.3 < room_m < OPEN_REACH_M
  needed_m = OPEN_REACH_M + floor_map_lib.FloorMapParameters().margin_m
  assert room_m == pytest.approx(float(floor_map.room_m(
      site, unseen_within_m=needed_m)))
  assert room_m > floor_map.room_m(np.array(NOMINAL_XY_M),
                                   unseen_within_m=needed_m)
  assert _room_m(site, CRATE) > room_m - 0.03


def test_the_vehicles_own_members_are_not_an_obstacle():
  floor_map = _map(*(_frame(xy, members=True) for xy in ALONG_THE_WAY_XY_M))
  assert not floor_map.occupied_boxes_m.size
  site, _ = floor_map.landing_site(NOMINAL_XY_M, -1, OPEN_REACH_M)
  assert tuple(site) == NOMINAL_XY_M


def test_a_hovering_camera_is_binned_once():
  floor_map = _map(_frame((1.0, 0.0)))
  seen = len(floor_map._seen)
  floor_map.observe(_frame((1.1, 0.0), crates=[CRATE]))  # 0.1 m on: skipped.
  assert not floor_map.occupied_boxes_m.size and len(floor_map._seen) == seen


def test_a_bad_side_raises():
  with pytest.raises(ValueError, match='away_sign=0'):
    floor_map_lib.FloorMap().landing_site(NOMINAL_XY_M, 0, OPEN_REACH_M)


@pytest.fixture(scope='module')
def calibration():
  return MorphingQuadcopter().calibration()


def _refusing_planner(calibration):
  planner = planner_lib.MissionPlanner(calibration)
  brief = planner_lib.MissionBrief(pickup_xy_m=(2.3, 0.0), drop_xy_m=(5.0, 0.0))
  planner.start(0.0, np.array([0.0, 0.0, 0.565]), brief)
  return planner


def test_the_refusals_landing_site_is_clear_of_the_crate_seen(calibration):
  """The planner's own landing site, short of the pickup, with the map."""
  planner = _refusing_planner(calibration)
  nominal = np.array([2.3 - planner.parameters.landing_offset_m, 0.0])
  site, theta_rad = planner._landing_site()
  assert np.array_equal(site[:2], nominal) and theta_rad == 0.0
  for xy in ALONG_THE_WAY_XY_M:
    planner.floor_map.observe(_frame(xy, crates=[CRATE]))
  site, theta_rad = planner._landing_site()
  assert _room_m(site[:2], CRATE) > OPEN_REACH_M + MARGIN_M - 0.03
  assert site[0] <= nominal[0] and theta_rad == 0.0
  assert site[2] == planner.parameters.alignment_height_m


@pytest.mark.parametrize('half_view_m', [1.0, 0.7])
def test_without_room_for_the_open_members_they_land_closed_if_they_stand(
    calibration, half_view_m):
  """Seen only in a narrow strip: the members close as far as the room of
  the best spot asks, unless the tips would then stand too narrow."""
  planner = _refusing_planner(calibration)
  for x in (1.0, 1.4, 1.8):
    planner.floor_map.observe(_frame((x, 0.0), crates=[CRATE],
                                     half_view_m=half_view_m))
  site, theta_rad = planner._landing_site()
  p = planner.floor_map.parameters
  room_m = float(planner.floor_map.room_m(
      site[:2], unseen_within_m=calibration.open_reach_m + p.margin_m))
  assert room_m < calibration.open_reach_m + p.margin_m
  closed = calibration.theta_for_reach(room_m - p.margin_m)
  if half_view_m == 1.0:  # Room for members closed part of the way.
    assert theta_rad == closed > 0.0
    assert calibration.reach_at(theta_rad) <= room_m - p.margin_m
    assert calibration.tip_radius_at(theta_rad) >= p.min_stance_radius_m
  else:  # Closed that far (or at all), the tips would not hold it up.
    assert closed is None or (calibration.tip_radius_at(closed)
                              < p.min_stance_radius_m)
    assert theta_rad == 0.0
