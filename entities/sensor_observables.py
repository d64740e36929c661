"""The vehicle's sensor observables, made cheap to read every control step.

`SensorReading` reads MuJoCo sensors by index, without a binding.
`PerceptionCamera` gives a camera's colour or depth image. dm_control's
`MJCFCamera` builds and frees a MuJoCo scene for every frame, and renders a
depth image in a render pass of its own; here each camera keeps one renderer
per physics (`CameraFrames`) and one render pass fills both the colour and
the depth buffer, so a camera's colour and depth observables (same rate,
same latency) cost one render a frame between them. The pixels are the same
as `MJCFCamera`'s.
"""

import mujoco
import numpy as np
from dm_control.composer.observation import observable
from dm_control.mujoco import engine

from entities import sensor_models

COLOUR, DEPTH = 'colour', 'depth'


def camera_update_interval(rate_hz, physics_timestep_s):
  """Physics steps between the frames of a camera running at `rate_hz`."""
  return max(1, int(round(1.0 / (rate_hz * physics_timestep_s))))


class _ColourAndDepthCamera(engine.Camera):
  """An `engine.Camera` that reads both buffers after one render."""

  def _render_on_gl_thread(self, depth, overlays):
    del depth, overlays  # Both buffers, no overlays: perception images.
    context = self._physics.contexts.mujoco.ptr
    mujoco.mjr_render(self._rect, self._scene.ptr, context)
    mujoco.mjr_readPixels(self._rgb_buffer, self._depth_buffer, self._rect,
                          context)

  def render_colour_and_depth(self, render_flag_overrides):
    """(uint8 (h, w, 3) colour, float32 (h, w, 1) z-depth in metres)."""
    self.update()
    with self.scene.override_flags(render_flag_overrides):
      with self._physics.contexts.gl.make_current() as ctx:
        ctx.call(self._render_on_gl_thread, depth=True, overlays=())
    # The z-buffer's [0, 1] to distance along the optical axis, as
    # `engine.Camera.render(depth=True)` converts it.
    model = self._physics.model
    near = model.vis.map.znear * model.stat.extent
    far = model.vis.map.zfar * model.stat.extent
    depth = near / (1 - self._depth_buffer * (1 - near / far))
    to_pixels = self._physics.contexts.gl.to_pixels
    # The renderer reuses its buffers: hand out copies.
    return (np.array(to_pixels(self._rgb_buffer)),
            np.array(to_pixels(depth), dtype=np.float32)[..., None])


class CameraFrames:
  """One camera's frames, rendered once for its colour and depth readers.

  Each reader (`COLOUR`, `DEPTH`) takes the current frame once: a frame is
  rendered when the simulated time has moved since the last one, or when the
  asking reader has already had it (a reset at the same instant). Two
  readers updated at the same physics steps so share each render.
  """

  def __init__(self, element, height, width, render_flag_overrides):
    self._element = element
    self._height, self._width = height, width
    self._render_flag_overrides = render_flag_overrides
    self._physics = self._camera = None
    self._time_s = None
    self._frame = {}
    self._taken = {COLOUR: False, DEPTH: False}

  def read(self, physics, kind):
    if physics is not self._physics:  # A recompiled model: a new renderer.
      self._camera = _ColourAndDepthCamera(
          physics, height=self._height, width=self._width,
          camera_id=self._element.full_identifier)
      self._physics, self._time_s = physics, None
    time_s = float(physics.data.time)
    if time_s != self._time_s or self._taken[kind]:
      colour, depth = self._camera.render_colour_and_depth(
          self._render_flag_overrides)
      self._frame = {COLOUR: colour, DEPTH: depth}
      self._time_s = time_s
      self._taken = dict.fromkeys(self._taken, False)
    self._taken[kind] = True
    return self._frame[kind]


class PerceptionCamera(observable.MJCFCamera):
  """A colour or depth camera observable reading a shared `CameraFrames`."""

  def __init__(self, frames, element, depth=False, **kwargs):
    super().__init__(element, depth=depth, **kwargs)
    self._frames = frames

  def _callable(self, physics):
    kind = DEPTH if self.depth else COLOUR
    return lambda: self._frames.read(physics, kind)


class SensorReading(observable.MJCFFeature):
  """`MJCFFeature('sensordata', ...)` that reads MjData by index.

  The observation updater calls each observable every control step; going
  through a binding there costs more than the read. The sensors' slice of
  `sensordata` is looked up once per compiled model instead. The values are
  the same.
  """

  def __init__(self, sensors, **kwargs):
    super().__init__('sensordata', sensors, **kwargs)

  def observation_callable(self, physics, random_state=None):
    # Composer's, with the corruptor and the read in one closure: the
    # updater calls it every control step, where each extra Python call
    # costs about as much as the corruptor's arithmetic.
    corruptor = self._corruptor
    if not corruptor:
      return self._callable(physics)
    sensors = self._sensors(physics)
    if (isinstance(sensors, slice)
        and isinstance(corruptor, sensor_models.SensorModel)):
      # The project's noise models read the sensors in place, and draw from
      # their own streams, not from `random_state`.
      return corruptor.reader(physics.data.ptr.sensordata[sensors])
    read = self._callable(physics)
    return lambda: corruptor(read(), random_state=random_state)

  def _callable(self, physics):
    sensors = self._sensors(physics)
    # A view of the whole array, made once: `data.sensordata` makes a new
    # one at each access.
    sensordata = physics.data.ptr.sensordata
    if isinstance(sensors, slice):
      return lambda: sensordata[sensors].copy()
    return lambda: sensordata[sensors]  # Fancy indexing: a copy.

  def _sensors(self, physics):
    """The sensors' indices into `sensordata`: a slice where contiguous."""
    sensors = self._mjcf_element
    sensors = sensors if isinstance(sensors, (list, tuple)) else [sensors]
    model = physics.model
    indices = np.concatenate([
        np.arange(model.sensor_adr[i], model.sensor_adr[i] + model.sensor_dim[i])
        for i in (physics.bind(s).element_id for s in sensors)])
    start, stop = int(indices[0]), int(indices[-1]) + 1
    if np.array_equal(indices, np.arange(start, stop)):
      return slice(start, stop)
    return indices
