"""Frames of a mission worth watching: the vehicle in view the whole way.

A free camera looks at the vehicle from above and to the side. The barrier
is tall and the opening narrow, so near it no view from the side sees in:
there the camera swings round behind the vehicle, in line with the opening,
choosing each frame the widest angle from which rays to each of the
vehicle's parts meet nothing else first (`mujoco.mj_ray`, on the geom groups that
are drawn). An overhead inset shows the whole arena with the vehicle
ringed, and an overlay gives the mission time, the agent's phase and live
numbers from the task's ground truth: speed, grip force, wall clearance.
No camera is added to the model; nothing here changes the simulation.
"""

import math

# Must come before dm_control is imported.
from entities import rendering as _rendering  # pylint: disable=unused-import

import cv2
import mujoco
import numpy as np
from dm_control.mujoco import engine

from arenas.transport import ARENA_HALF_WIDTH_M
from arenas.transport import ARENA_X_RANGE_M

# The main view: distance and elevation (down) from the vehicle, and the
# angles from straight behind (+x is the direction of travel) it may take,
# widest first; 0 is in line with the opening.
DISTANCE_M = 3.2
ELEVATION_DEG = -28.0
SIDE_ANGLES_DEG = (55.0, 45.0, 35.0, 25.0, 15.0, 8.0, 0.0)
# The camera turns at most this fast, so cuts are sweeps.
MAX_TURN_DEG_S = 120.0
# Looking this far ahead along the vehicle's velocity, the camera starts
# turning before the barrier would cut in.
LOOKAHEAD_S = 1.0
# The camera looks at a point this far below the hub, between the vehicle
# and a payload in its cage.
LOOKAT_DROP_M = 0.25
# A ray that stops this short of its target point reached it (the point is
# a geom's centre, inside the geom).
RAY_SLACK_M = 1e-3
# Geom groups MuJoCo draws by default (0-2); a ray ignores the rest.
VISIBLE_GROUPS = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)
# The overhead inset: a fraction of the frame's width, over the arena's
# centre from high enough to hold the whole arena.
INSET_WIDTH_FRACTION = 0.34
INSET_MARGIN_PX = 6
TEXT_COLOUR = (255, 255, 255)
RING_COLOUR = (255, 220, 0)


class MissionVideo:
  """Renders one mission's frames; make one per episode, after its reset.

  Args:
    env: the morph_tasks environment (its task is a `Transport`).
    height: frame height in pixels.
    width: frame width in pixels.
    arena_x_m: the arena's (low, high) x, for the inset's framing.
    arena_half_width_m: the arena's half width in y.
  """

  def __init__(self, env, height=360, width=480, arena_x_m=ARENA_X_RANGE_M,
               arena_half_width_m=ARENA_HALF_WIDTH_M):
    self._physics = env.physics
    self._task = env.task
    self._size = (height, width)
    self._main = engine.MovableCamera(self._physics, height, width)
    inset_w = int(width * INSET_WIDTH_FRACTION) // 2 * 2
    inset_h = inset_w * 3 // 4 // 2 * 2
    self._inset = engine.MovableCamera(self._physics, inset_h, inset_w)
    self._inset_size = (inset_h, inset_w)
    fovy_rad = math.radians(float(self._physics.model.vis.global_.fovy))
    self._inset_focal_px = inset_h / 2 / math.tan(fovy_rad / 2)
    # High enough that the arena's length fills the width or its width
    # the height, whichever needs more, with a little margin.
    half_x_m = (arena_x_m[1] - arena_x_m[0]) / 2
    self._inset_centre = np.array([arena_x_m[0] + half_x_m, 0.0, 0.0])
    self._inset_distance_m = 1.05 * self._inset_focal_px * max(
        arena_half_width_m / (inset_h / 2), half_x_m / (inset_w / 2))
    model = self._physics.model
    self._vehicle_geom_ids = frozenset(
        model.name2id(g.full_identifier, 'geom')
        for g in self._task.vehicle.mjcf_model.find_all('geom'))
    self._vehicle_body_id = int(
        self._physics.bind(self._task.vehicle.body).element_id)
    self._payload_geom_id = int(
        self._physics.bind(self._task.payload.geom).element_id)
    self._vehicle_geom_id_array = np.array(sorted(self._vehicle_geom_ids))
    self._azimuth_deg = self._turned_at_s = None
    self._last = None  # (time_s, hub) of the previous frame.
    self._hit_geom = np.zeros(1, dtype=np.int32)

  @property
  def vehicle_geom_ids(self):
    """Ids of the vehicle's geoms (for segmentation checks)."""
    return self._vehicle_geom_ids

  @property
  def azimuth_deg(self):
    """The main camera's angle off straight behind, as last aimed."""
    return self._azimuth_deg

  @property
  def inset_size(self):
    """(height, width) of the overhead inset, in pixels."""
    return self._inset_size

  def frame(self, phase=None):
    """The next frame (height, width, 3) uint8, with inset and overlay."""
    time_s, hub, velocity = self._state()
    # A copy the drawing can write to (renders come as flipped views).
    image = np.ascontiguousarray(self.render_main(hub, velocity, time_s))
    self._paste_inset(image, hub)
    self._draw_overlay(image, time_s, phase, velocity)
    return image

  def render_main(self, hub, velocity, time_s, segmentation=False):
    """The main view alone (segmentation: (objid, objtype) per pixel)."""
    self._aim(hub, velocity, time_s)
    return self._main.render(segmentation=segmentation)

  def _state(self):
    """Mission time, hub position and velocity (m, m/s), ground truth."""
    data = self._physics.data
    time_s = float(data.time)
    hub = data.xpos[self._vehicle_body_id].copy()
    if self._last is None or time_s <= self._last[0]:
      velocity = np.zeros(3)
    else:
      velocity = (hub - self._last[1]) / (time_s - self._last[0])
    self._last = (time_s, hub)
    return time_s, hub, velocity

  # -- The main camera ----------------------------------------------------------

  def _aim(self, hub, velocity, time_s):
    targets = [hub, hub + LOOKAHEAD_S * velocity]
    wanted = SIDE_ANGLES_DEG[-1]
    for angle in SIDE_ANGLES_DEG:
      if all(self._clear_from(self._camera_position(t, angle), t)
             for t in targets):
        wanted = angle
        break
    if self._azimuth_deg is None:
      self._azimuth_deg, self._turned_at_s = wanted, time_s
    step = MAX_TURN_DEG_S * max(0.0, time_s - self._turned_at_s)
    self._azimuth_deg += float(np.clip(wanted - self._azimuth_deg, -step,
                                       step))
    self._turned_at_s = time_s
    self._main.set_pose(self._lookat(hub), DISTANCE_M, self._azimuth_deg,
                        ELEVATION_DEG)

  def _lookat(self, hub):
    return hub - np.array([0.0, 0.0, LOOKAT_DROP_M])

  def _camera_position(self, hub, side_angle_deg):
    """Where the camera sits for a view from `side_angle_deg` off behind.

    MuJoCo's free camera sits `distance` back from its lookat along its
    viewing direction (azimuth about +z from +x, elevation above level).
    """
    azimuth, elevation = map(math.radians, (side_angle_deg, ELEVATION_DEG))
    forward = np.array([math.cos(elevation) * math.cos(azimuth),
                        math.cos(elevation) * math.sin(azimuth),
                        math.sin(elevation)])
    return self._lookat(hub) - DISTANCE_M * forward

  def _clear_from(self, camera, hub):
    """Whether rays from `camera` to the centres of the vehicle's geoms (as
    if the vehicle's hub were at `hub`) meet the vehicle or its payload
    before anything else."""
    data = self._physics.data
    offset = hub - data.xpos[self._vehicle_body_id]
    for point in data.geom_xpos[self._vehicle_geom_id_array] + offset:
      ray = point - camera
      length = float(np.linalg.norm(ray))
      distance = mujoco.mj_ray(self._physics.model.ptr, data.ptr, camera,
                               ray / length, VISIBLE_GROUPS, 1, -1,
                               self._hit_geom)
      if distance < 0 or distance >= length - RAY_SLACK_M:
        continue  # Nothing in between.
      hit = int(self._hit_geom[0])
      if hit in self._vehicle_geom_ids or hit == self._payload_geom_id:
        continue
      return False
    return True

  # -- The inset and the overlay ---------------------------------------------

  def _paste_inset(self, image, hub):
    self._inset.set_pose(self._inset_centre, self._inset_distance_m, 90.0,
                         -90.0)
    inset = np.ascontiguousarray(self._inset.render())
    h, w = self._inset_size
    # Top-down with +y up the image: x right, y up, about the centre.
    depth = self._inset_distance_m - hub[2]
    u = w / 2 + (hub[0] - self._inset_centre[0]) * self._inset_focal_px / depth
    v = h / 2 - (hub[1] - self._inset_centre[1]) * self._inset_focal_px / depth
    cv2.circle(inset, (int(round(u)), int(round(v))), 9, RING_COLOUR, 2,
               cv2.LINE_AA)
    top, left = INSET_MARGIN_PX, image.shape[1] - w - INSET_MARGIN_PX
    image[top:top + h, left:left + w] = inset
    cv2.rectangle(image, (left - 1, top - 1), (left + w, top + h),
                  TEXT_COLOUR, 1)

  def _draw_overlay(self, image, time_s, phase, velocity):
    log = self._task.log
    grip = log.last('grip_force_n')
    clearance = self._task.min_wall_clearance_m
    lines = [f't {time_s:5.1f} s   {phase or "-"}',
             f'speed {np.linalg.norm(velocity):4.2f} m/s',
             f'grip {0.0 if grip is None else grip:4.1f} N',
             'min wall clearance '
             + ('-' if clearance is None else f'{clearance:.2f} m')]
    band = image[:14 + 18 * len(lines), :230]
    band[:] = (band * 0.45).astype(np.uint8)  # Darkened, for contrast.
    for i, text in enumerate(lines):
      cv2.putText(image, text, (8, 20 + 18 * i), cv2.FONT_HERSHEY_SIMPLEX,
                  0.5, TEXT_COLOUR, 1, cv2.LINE_AA)
