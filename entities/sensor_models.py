"""Sensor noise models: what the world does to a reading before it arrives.

Pure numpy, no simulator. Each model is a dm_control observable `corruptor`:
called with the clean reading, it returns what the sensor reports. A model
is built for one episode from that episode's drawn conditions and owns a
random state of its own (the corruptor ignores the one the observation
updater passes), so each effect draws from its own stream and a seed gives
the same readings bit for bit. A model keeps its state (turn-on biases, a
wandering drift) between calls; the updater calls it once per sample.

The small sensors run every control step, where a call into numpy costs
more than the arithmetic: their noise (and the drift) is computed a block
of samples at a time (`Block`), so a reading costs one or two operations.
"""

import abc
import functools
import itertools
import math
import statistics
import sys

import numpy as np

# The attribute, set True on a function of no arguments, saying that each
# call returns an array that nothing else gives out or changes (composer's
# buffers copy what they are given, in case it is a view of memory that
# changes).
RETURNS_NEW_ARRAY = 'returns_new_array'


class Block:
  """Rows of precomputed noise, refilled `size` at a time by `fill(size)`.

  `fill` gives an array (its rows are the rows) or an iterator of rows.
  `take()` gives the next row (a view into the block: use it, do not keep
  it). The first block is filled at the first take, each next one when
  the last is used up: `fill` draws when one draw at a time would have.
  """

  def __init__(self, fill, size=256):
    # An iterator's `__next__`: no Python frame per row.
    self.take = itertools.chain.from_iterable(
        map(_rows, map(fill, itertools.repeat(size)))).__next__


def _rows(block):
  """A block's rows: an array's as a list of views made when it is filled
  (a take is then a list iterator's step, not an array iterator's new
  view), an iterator as it is. Views are not tracked by the garbage
  collector; a list of a block's tuples or lists would be a burst of
  hundreds of tracked objects, enough to start a collection."""
  return list(block) if isinstance(block, np.ndarray) else block


class SensorModel(abc.ABC):
  """A corruptor with its own random state."""

  def __init__(self, random_state):
    self._random = random_state

  @abc.abstractmethod
  def __call__(self, value, random_state=None):
    """The reading the sensor reports for the clean `value`.

    `random_state` is the observation updater's, unused: each model draws
    from its own stream.
    """

  def reader(self, sensors):
    """A function of no arguments giving, at each call, `self(sensors)`:
    the reading of `sensors`, an array the simulator updates in place.

    A model returns a new array and keeps none of its input, so it reads
    the sensors in place, without a copy. Each call's array is given out
    once and changed by no one (a new one, or a row of a precomputed block
    used once): the function says so (`RETURNS_NEW_ARRAY`), and the
    observation updater keeps it without a copy of its own.
    """
    read = self._reader(sensors)
    setattr(read, RETURNS_NEW_ARRAY, True)
    return read

  def _reader(self, sensors):
    """`reader`'s function, a model's own where it can skip a call."""
    return lambda: self(sensors)


def white_noise_sigma(noise_density, sample_period_s):
  """Standard deviation of one sample of white noise of a given density.

  A reading that is the mean over its sample period of a white process of
  density `noise_density` (unit/sqrt(Hz)) has this standard deviation.
  """
  return noise_density / np.sqrt(sample_period_s)


class AdditiveNoise(SensorModel):
  """White noise plus a turn-on bias drawn once per episode, per axis."""

  def __init__(self, random_state, dim, sigma, bias_sigma=0.0):
    super().__init__(random_state)
    self.bias = bias_sigma * random_state.standard_normal(dim)
    self._errors = Block(lambda n: self.bias + float(sigma)
                         * random_state.standard_normal((n, dim)))

  def __call__(self, value, random_state=None):
    return value + self._errors.take()

  def _reader(self, sensors):
    take = self._errors.take  # `__call__` without its frame.
    return lambda: sensors + take()


class GaussMarkovBias:
  """A first-order Gauss-Markov process (a wandering bias), per axis.

  b[k+1] = a b[k] + sqrt(1 - a^2) sigma w[k], a = exp(-dt / tau): its
  stationary standard deviation is `sigma` and its correlation time `tau`.
  It starts from the stationary distribution, as a drift that has been
  wandering since long before the episode.
  """

  def __init__(self, random_state, dim, sigma, time_constant_s,
               sample_period_s):
    self._random, self._dim = random_state, dim
    self._a = float(np.exp(-sample_period_s / time_constant_s))
    self._step_sigma = float(sigma) * np.sqrt(1.0 - self._a ** 2)
    self.value = float(sigma) * random_state.standard_normal(dim)
    self._powers = None

  def steps(self, n):
    """The next `n` values, (n, dim); `value` is then the last.

    b[k] = a^(k+1) b[-1] + sum_j<=k a^(k-j) kick[j]: the recursion as one
    product with a lower-triangular matrix of powers of a.
    """
    if self._powers is None or len(self._powers) != n:
      lags = np.subtract.outer(np.arange(n), np.arange(n))
      self._powers = np.where(lags >= 0, self._a ** np.maximum(lags, 0), 0.0)
    kicks = self._step_sigma * self._random.standard_normal((n, self._dim))
    values = (self._powers @ kicks
              + self._a ** np.arange(1, n + 1)[:, None] * self.value)
    self.value = values[-1]
    return values


class PositionEstimate(SensorModel):
  """A position estimate: white noise on a slowly wandering bias."""

  def __init__(self, random_state, noise_m, bias_m, bias_time_constant_s,
               sample_period_s):
    super().__init__(random_state)
    self.bias = GaussMarkovBias(random_state, 3, bias_m,
                                bias_time_constant_s, sample_period_s)
    self._errors = Block(lambda n: self.bias.steps(n) + float(noise_m)
                         * random_state.standard_normal((n, 3)))

  def __call__(self, value, random_state=None):
    return value + self._errors.take()

  def _reader(self, sensors):
    take = self._errors.take  # `__call__` without its frame.
    return lambda: sensors + take()


def quaternion_multiply(q, r):
  """Hamilton products of (..., 4) arrays of (w, x, y, z) quaternions."""
  w0, x0, y0, z0 = np.moveaxis(np.asarray(q, float), -1, 0)
  w1, x1, y1, z1 = np.moveaxis(np.asarray(r, float), -1, 0)
  return np.stack([w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
                   w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
                   w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
                   w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1], axis=-1)


def rotation_quaternions(rotation_vectors):
  """(n, 4) quaternions of (n, 3) rotation vectors (axis times angle)."""
  angles = np.linalg.norm(rotation_vectors, axis=-1, keepdims=True)
  # sin(a/2)/a, which tends to 1/2 as a -> 0.
  scale = np.where(angles > 0, np.sin(angles / 2) / np.where(
      angles > 0, angles, 1.0), 0.5)
  return np.concatenate([np.cos(angles / 2), scale * rotation_vectors],
                        axis=-1)


def _right_product_matrices(r):
  """(n, 4, 4) M with M @ q = q * r, for (n, 4) quaternions r."""
  w, x, y, z = r.T
  return np.stack([np.stack([w, -x, -y, -z], -1),
                   np.stack([x, w, z, -y], -1),
                   np.stack([y, -z, w, x], -1),
                   np.stack([z, y, -x, w], -1)], axis=1)


class AttitudeNoise(SensorModel):
  """An attitude estimate: the true one turned by a small random rotation.

  The rotation vector, in the body frame, has independent normal components
  of standard deviation `sigma_rad`: reading = truth * error.
  """

  def __init__(self, random_state, sigma_rad):
    super().__init__(random_state)
    self._errors = Block(lambda n: _right_product_matrices(
        rotation_quaternions(float(sigma_rad)
                             * random_state.standard_normal((n, 3)))))

  def __call__(self, value, random_state=None):
    # A unit quaternion times a unit quaternion: unit, to rounding.
    return self._errors.take() @ value

  def _reader(self, sensors):
    take = self._errors.take  # `__call__` without its frame.
    # `np.dot` makes the BLAS call `@` makes, with less dispatch around it.
    return lambda: np.dot(take(), sensors)


def quantize(value, resolution):
  """`value` rounded to a multiple of `resolution` (as it is if 0)."""
  if resolution <= 0:
    return value
  return np.rint(value / resolution) * resolution


def _rint(value):
  """`np.rint` of a float, on floats: round half to even, the sign of zero
  kept (`round` gives an int; `copysign` puts the sign back), a nan or an
  infinity as it is (`round` takes finite numbers only)."""
  if value - value == 0.0:  # Finite: inf - inf and nan - nan are nan.
    return math.copysign(round(value), value)
  return value


class ForcePads(SensorModel):
  """Force pads: white noise, then the ADC's quantum; never negative.

  Pads are untouched most of the time. The noise block holds, for each
  sample, the noise and the reading of pads that feel no force
  (the formula on zeros, worked out for the whole block at once); the
  reader gives that reading when every pad reads zero. The sign of a zero
  never reaches a reading: the floor makes it 0.0. Otherwise the reader
  works on floats (`_rint`, and `np.maximum`'s choice: the reading if it is
  above 0 or nan, else 0.0). Both are `__call__`'s numbers.
  """

  def __init__(self, random_state, dim, noise_n, resolution_n):
    super().__init__(random_state)
    self._resolution_n = float(resolution_n)

    def fill(n):
      # Rows of both as views, paired by `zip` as they are taken.
      noise = float(noise_n) * random_state.standard_normal((n, dim))
      untouched = np.maximum(quantize(0.0 + noise, self._resolution_n), 0.0)
      return zip(list(noise), list(untouched))
    self._noise = Block(fill)

  def __call__(self, value, random_state=None):
    noise, _ = self._noise.take()
    noisy = quantize(value + noise, self._resolution_n)
    return np.maximum(noisy, 0.0)

  def _reader(self, sensors):
    take, resolution_n = self._noise.take, self._resolution_n

    def read():
      noise, untouched = take()
      forces = sensors.tolist()
      if not any(forces):  # Every pad at zero, of either sign.
        return untouched  # A row of the block, used once, never changed.
      readings = []
      for force, pad_noise in zip(forces, noise.tolist()):
        reading = force + pad_noise
        if resolution_n > 0:
          reading = _rint(reading / resolution_n) * resolution_n
        readings.append(reading if reading > 0.0 or reading != reading
                        else 0.0)
      return np.array(readings)
    return read


class Encoder(SensorModel):
  """An absolute encoder: the reading in whole quanta."""

  def __init__(self, random_state, resolution):
    super().__init__(random_state)
    self._resolution = float(resolution)

  def __call__(self, value, random_state=None):
    return quantize(value, self._resolution)

  def _reader(self, sensors):
    resolution = self._resolution
    if resolution <= 0:  # Exact: a copy, never the simulator's array.
      return lambda: sensors.copy()
    # `quantize` on floats (`_rint`): the same numbers, cheaper on the one
    # or few angles an encoder reads.
    return lambda: np.array([_rint(angle / resolution) * resolution
                             for angle in sensors.tolist()])


# The noise sigma of a camera is stated at mid-grey, where half its variance
# is read noise (constant) and half shot noise (proportional to the signal).
MID_GREY_LEVEL = 128.0


def camera_noise_variance(signal_levels, sigma_levels):
  """Noise variance (levels^2) of pixels of the given signal (levels)."""
  return sigma_levels ** 2 * 0.5 * (1.0 + signal_levels / MID_GREY_LEVEL)


_LITTLE_ENDIAN = sys.byteorder == 'little'


@functools.lru_cache(maxsize=1)
def _normal_quantiles():
  """2^16 equiprobable quantiles of the standard normal, unit variance."""
  inv_cdf = statistics.NormalDist().inv_cdf
  quantiles = np.array([inv_cdf((i + 0.5) / 2 ** 16) for i in range(2 ** 16)])
  return (quantiles / quantiles.std()).astype(np.float32)


class ImageNoise:
  """Standard normal noise for whole images, fast.

  An image needs tens of thousands of normals a frame; drawing them costs
  more than the rest of the camera model. Here each is one of 2^16
  equiprobable quantiles of the normal picked by a random 16-bit integer:
  unit variance, tails cut at 4.3 sigma, three times faster.
  """

  def __init__(self, random_state):
    self._generator = np.random.default_rng(
        random_state.randint(2 ** 32, size=4))
    self._quantiles = _normal_quantiles()

  def standard_normal(self, shape):
    # `take` gives what indexing gives, in a third of the time.
    return np.take(self._quantiles, self._uniform_uint16(shape))

  def _uniform_uint16(self, shape):
    """`integers(0, 2^16 - 1, endpoint=True, dtype=uint16)` of the
    generator, in a third of the time where it can be.

    numpy draws the whole 16-bit range as the halves of 32-bit draws, low
    first, and PCG64 gives its 32-bit draws as the halves of its 64-bit
    outputs, low first: a count that is a multiple of four, drawn with no
    32-bit half pending, is the generator's next raw outputs read as 16-bit
    integers on a little-endian machine, and leaves the generator where
    `integers` leaves it. Otherwise `integers` itself.
    """
    count = math.prod(shape)
    bit_generator = self._generator.bit_generator
    if (count % 4 == 0 and _LITTLE_ENDIAN
        and not bit_generator.state['has_uint32']):
      return bit_generator.random_raw(count // 4).view(np.uint16).reshape(
          shape)
    return self._generator.integers(0, 2 ** 16 - 1, size=shape,
                                    endpoint=True, dtype=np.uint16)


class CameraImage(SensorModel):
  """An 8-bit colour camera: exposure and white-balance gains, read and shot
  noise, quantization and saturation.

  The gains are drawn once per episode: the image gain within
  +-`exposure_drift_frac` of 1 (auto-exposure error), each channel's within
  +-`white_balance_drift_frac` (auto-white-balance error).
  """

  def __init__(self, random_state, sigma_levels, exposure_drift_frac,
               white_balance_drift_frac):
    super().__init__(random_state)
    exposure = 1.0 + random_state.uniform(-exposure_drift_frac,
                                          exposure_drift_frac)
    white_balance = 1.0 + random_state.uniform(
        -white_balance_drift_frac, white_balance_drift_frac, size=3)
    self.gains = exposure * white_balance
    # A pixel's signal (levels, after the gains, saturated) and its noise's
    # standard deviation depend only on its 8-bit value and its channel:
    # both are looked up in tables of every (value, channel), computed with
    # the float32 arithmetic a frame's pixels would get. The noise variance
    # is camera_noise_variance(signal) = read + shot * signal.
    read_variance = np.float32(0.5 * float(sigma_levels) ** 2)
    shot_variance = np.float32(read_variance / MID_GREY_LEVEL)
    levels = np.arange(256, dtype=np.float32)
    signal = np.minimum(self.gains.astype(np.float32)[:, None] * levels,
                        np.float32(255.0))
    # Table row of (channel, value): 256 channel + value.
    self._signal_table = signal.ravel()
    self._sigma_table = np.sqrt(shot_variance * signal + read_variance).ravel()
    self._channel_offsets = 256 * np.arange(3, dtype=np.intp)
    self._noise = ImageNoise(random_state)
    self._table_index = None

  def __call__(self, value, random_state=None):
    # In place where it can be: a frame is 37 000 numbers.
    if self._table_index is None or self._table_index.shape != value.shape:
      self._table_index = np.empty(value.shape, np.intp)
      # Each pixel's channel offset, written out for the whole frame: added
      # to the frame in one pass, where the three offsets broadcast along
      # the last axis make numpy loop over three numbers at a time (four
      # times slower). The same sums.
      self._pixel_offsets = np.ascontiguousarray(
          np.broadcast_to(self._channel_offsets, value.shape))
    index = np.add(value, self._pixel_offsets, out=self._table_index)
    signal = np.take(self._signal_table, index)
    noise = np.take(self._sigma_table, index)
    noise *= self._noise.standard_normal(signal.shape)
    signal += noise
    np.rint(signal, out=signal)
    return np.clip(signal, 0, 255, out=signal).astype(np.uint8)


class DepthImage(SensorModel):
  """A depth camera whose noise grows with the square of the range.

  sigma = `noise_m_per_m2` * depth^2, as for stereo (disparity error) and,
  roughly, time-of-flight sensors; a reading is never negative.
  """

  def __init__(self, random_state, noise_m_per_m2):
    super().__init__(random_state)
    self._noise_m_per_m2 = np.float32(noise_m_per_m2)
    self._noise = ImageNoise(random_state)

  def __call__(self, value, random_state=None):
    noise = self._noise.standard_normal(value.shape)
    noisy = value + self._noise_m_per_m2 * value * value * noise
    return np.maximum(noisy, np.float32(0.0))
