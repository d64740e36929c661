"""Frames of a mission worth watching: the vehicle in view the whole way.

A free camera follows the vehicle from above and to the side. A barrier is
tall and its openings narrow, so near one no view from outside sees in: the
main view cuts the barriers away, as a section drawing does. Every solid
part of every barrier (`arena.barrier_walls`, however many there are) is
drawn solid only up to `CUT_BELOW_HUB_M` under the vehicle's hub and as a
faint ghost above, so the openings' outlines stay and the vehicle with its
payload is seen threading them. The cut follows the vehicle's height and
is made everywhere: no wall pops in or out of view, and the next barrier
beyond the one being passed does not fill the frame. An overhead inset
shows the whole arena with the vehicle ringed, and an overlay gives the
mission time, the agent's phase and live numbers from the task's ground
truth: speed, grip force, wall clearance. The cut is made in the rendered
scene only (`scene_callback`): no camera is added to the model, and
nothing here changes the simulation.
"""

import math

# Must come before dm_control is imported.
from entities import rendering as _rendering  # pylint: disable=unused-import

import cv2
import mujoco
import numpy as np
from dm_control.mujoco import engine

# The main view: distance and elevation (down) from the vehicle, and its
# angle off straight behind (+x is the direction of travel).
DISTANCE_M = 3.2
ELEVATION_DEG = -28.0
AZIMUTH_DEG = 55.0
# The camera looks at a point this far below the hub, between the vehicle
# and a payload in its cage.
LOOKAT_DROP_M = 0.25
# The cut: barrier parts are cut this far below the hub (under the
# members' tips and a caged payload, about 0.6 m down), and drawn above it
# with this opacity.
CUT_BELOW_HUB_M = 0.75
GHOST_ALPHA = 0.12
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
    arena_x_m: the arena's (low, high) x, for the inset's framing; None:
      its room's.
    arena_half_width_m: the arena's half width in y; None: its room's.
    shadows: draw shadows (off saves rendering time, as in tests).
  """

  def __init__(self, env, height=360, width=480, arena_x_m=None,
               arena_half_width_m=None, shadows=True):
    self._physics = env.physics
    self._task = env.task
    room = self._task.arena.room
    arena_x_m = room.x_range_m if arena_x_m is None else arena_x_m
    if arena_half_width_m is None:
      arena_half_width_m = room.half_width_m
    self._shadows = shadows
    model = self._physics.model
    self._cut_ids = frozenset(
        int(self._physics.bind(geom).element_id)
        for geom in self._task.arena.barrier_walls)
    # Room for the ghost of every cut part besides what MuJoCo would draw.
    max_geom = max(1000, 2 * model.ngeom + len(self._cut_ids))
    self._main = engine.MovableCamera(self._physics, height, width,
                                      max_geom=max_geom,
                                      scene_callback=self._cut_barriers)
    # Where the main view cuts (set per render; None: no cut).
    self._cut_height_m = None
    self._segmenting = False
    inset_w = int(width * INSET_WIDTH_FRACTION) // 2 * 2
    inset_h = inset_w * 3 // 4 // 2 * 2
    self._inset = engine.MovableCamera(self._physics, inset_h, inset_w,
                                       scene_callback=_no_shadows)
    self._inset_size = (inset_h, inset_w)
    fovy_rad = math.radians(float(model.vis.global_.fovy))
    self._inset_focal_px = inset_h / 2 / math.tan(fovy_rad / 2)
    # High enough that the arena's length fills the width or its width
    # the height, whichever needs more, with a little margin.
    half_x_m = (arena_x_m[1] - arena_x_m[0]) / 2
    self._inset_centre = np.array([arena_x_m[0] + half_x_m, 0.0, 0.0])
    self._inset_distance_m = 1.05 * self._inset_focal_px * max(
        arena_half_width_m / (inset_h / 2), half_x_m / (inset_w / 2))
    self._vehicle_geom_ids = frozenset(
        model.name2id(g.full_identifier, 'geom')
        for g in self._task.vehicle.mjcf_model.find_all('geom'))
    self._vehicle_body_id = int(
        self._physics.bind(self._task.vehicle.body).element_id)
    self._last = None  # (time_s, hub) of the previous frame.

  @property
  def vehicle_geom_ids(self):
    """Ids of the vehicle's geoms (for segmentation checks)."""
    return self._vehicle_geom_ids

  @property
  def inset_size(self):
    """(height, width) of the overhead inset, in pixels."""
    return self._inset_size

  def frame(self, phase=None):
    """The next frame (height, width, 3) uint8, with inset and overlay."""
    time_s, hub, velocity = self._state()
    # A copy the drawing can write to (renders come as flipped views).
    image = np.ascontiguousarray(self.render_main(hub))
    self._paste_inset(image, hub)
    self._draw_overlay(image, time_s, phase, velocity)
    return image

  def still(self):
    """The main view alone at the vehicle as it is now (for figures)."""
    return self.render_main(
        self._physics.data.xpos[self._vehicle_body_id]).copy()

  def in_opening_middle(self):
    """Whether the hub is inside an opening, past its middle (ground truth)."""
    hub = self._physics.data.xpos[self._vehicle_body_id]
    return any(o.contains(hub) and hub[0] >= (o.entrance_x_m + o.exit_x_m) / 2
               for o in self._task.arena.openings)

  def render_main(self, hub, segmentation=False, cut=True):
    """The main view at `hub` (segmentation: (objid, objtype) per pixel).

    `cut` False draws the barriers whole (for comparison). A segmentation
    leaves the ghosts out: it says what the solid scene shows.
    """
    hub = np.asarray(hub, float)
    self._cut_height_m = hub[2] - CUT_BELOW_HUB_M if cut else None
    self._segmenting = segmentation
    self._main.set_pose(hub - np.array([0.0, 0.0, LOOKAT_DROP_M]),
                        DISTANCE_M, AZIMUTH_DEG, ELEVATION_DEG)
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

  # -- The cut ---------------------------------------------------------------

  def _cut_barriers(self, physics, scene):
    """Cuts the barrier parts at `_cut_height_m`.

    A part (an axis-aligned box) keeps its solid piece below the cut and,
    unless segmenting, gets a ghost of the rest, drawn after the scene.
    """
    del physics  # Unused.
    scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self._shadows
    if self._cut_height_m is None:
      return
    cut_z, ghosts = self._cut_height_m, []
    for i in range(scene.ngeom):
      geom = scene.geoms[i]
      if (geom.objtype != mujoco.mjtObj.mjOBJ_GEOM
          or geom.objid not in self._cut_ids):
        continue
      half = np.array(geom.size, float)
      centre = np.array(geom.pos, float)
      bottom, top = centre[2] - half[2], centre[2] + half[2]
      if cut_z >= top:
        continue
      kept = max(0.0, cut_z - bottom)
      ghost_bottom = bottom + kept
      ghosts.append((geom, centre, half, ghost_bottom, top))
      if kept > 0:
        geom.size[2] = kept / 2
        geom.pos[2] = bottom + kept / 2
      else:  # Nothing solid left: hidden (its ghost stands for it).
        geom.rgba[3] = 0.0
        geom.transparent = 1
        geom.castshadow = 0
    if self._segmenting:
      return
    for geom, centre, half, bottom, top in ghosts:
      if scene.ngeom >= scene.maxgeom:
        break
      scene.ngeom += 1
      ghost = scene.geoms[scene.ngeom - 1]
      rgba = np.array(geom.rgba, np.float32)
      rgba[3] = GHOST_ALPHA
      mujoco.mjv_initGeom(
          ghost, int(mujoco.mjtGeom.mjGEOM_BOX),
          np.array([half[0], half[1], (top - bottom) / 2]),
          np.array([centre[0], centre[1], (top + bottom) / 2]),
          np.array(geom.mat, float).ravel(), rgba)
      ghost.category = int(mujoco.mjtCatBit.mjCAT_DECOR)
      ghost.transparent = 1  # Drawn after the solid scene, blended.
      ghost.castshadow = 0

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
    # Every payload's grip column (one per payload): the held one's counts.
    grip = sum(log.last(key) or 0.0 for key in log.keys()
               if key.startswith('grip_force_n'))
    clearance = self._task.min_wall_clearance_m
    lines = [f't {time_s:5.1f} s   {phase or "-"}',
             f'speed {np.linalg.norm(velocity):4.2f} m/s',
             f'grip {grip:4.1f} N',
             'min wall clearance '
             + ('-' if clearance is None else f'{clearance:.2f} m')]
    band = image[:14 + 18 * len(lines), :230]
    band[:] = (band * 0.45).astype(np.uint8)  # Darkened, for contrast.
    for i, text in enumerate(lines):
      cv2.putText(image, text, (8, 20 + 18 * i), cv2.FONT_HERSHEY_SIMPLEX,
                  0.5, TEXT_COLOUR, 1, cv2.LINE_AA)


def _no_shadows(physics, scene):
  """The inset's scene: shadows, small from above, cost more than they show."""
  del physics  # Unused.
  scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
