"""Sensor noise models: what the world does to a reading before it arrives.

Pure numpy, no simulator. Each model is a dm_control observable `corruptor`:
called with the clean reading, it returns what the sensor reports. A model
is built for one episode from that episode's drawn conditions and owns a
random state of its own (the corruptor ignores the one the observation
updater passes), so each effect draws from its own stream and a seed gives
the same readings bit for bit. A model keeps its state (turn-on biases, a
wandering drift) between calls; the updater calls it once per sample.
"""

import abc

import numpy as np


class SensorModel(abc.ABC):
  """A corruptor with its own random state."""

  def __init__(self, random_state):
    self._random = random_state

  def __call__(self, value, random_state=None):
    del random_state  # Each model draws from its own stream.
    return self.corrupt(np.asarray(value))

  @abc.abstractmethod
  def corrupt(self, value):
    """The reading the sensor reports for the clean `value`."""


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
    self._dim, self._sigma = dim, float(sigma)
    self.bias = bias_sigma * self._random.standard_normal(dim)

  def corrupt(self, value):
    return (value + self.bias
            + self._sigma * self._random.standard_normal(self._dim))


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
    self.value = float(sigma) * self._random.standard_normal(dim)

  def step(self):
    self.value = (self._a * self.value
                  + self._step_sigma * self._random.standard_normal(self._dim))
    return self.value


class PositionEstimate(SensorModel):
  """A position estimate: white noise on a slowly wandering bias."""

  def __init__(self, random_state, noise_m, bias_m, bias_time_constant_s,
               sample_period_s):
    super().__init__(random_state)
    self._noise_m = float(noise_m)
    self.bias = GaussMarkovBias(random_state, 3, bias_m,
                                bias_time_constant_s, sample_period_s)

  def corrupt(self, value):
    return (value + self.bias.step()
            + self._noise_m * self._random.standard_normal(3))


def quaternion_multiply(q, r):
  """Hamilton product of (w, x, y, z) quaternions."""
  w0, x0, y0, z0 = q
  w1, x1, y1, z1 = r
  return np.array([w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
                   w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
                   w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
                   w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1])


def rotation_quaternion(rotation_vector):
  """The (w, x, y, z) quaternion of a rotation vector (axis times angle)."""
  angle = float(np.linalg.norm(rotation_vector))
  if angle == 0.0:
    return np.array([1.0, 0.0, 0.0, 0.0])
  axis = rotation_vector / angle
  return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])


class AttitudeNoise(SensorModel):
  """An attitude estimate: the true one turned by a small random rotation.

  The rotation vector, in the body frame, has independent normal components
  of standard deviation `sigma_rad`.
  """

  def __init__(self, random_state, sigma_rad):
    super().__init__(random_state)
    self._sigma_rad = float(sigma_rad)

  def corrupt(self, value):
    error = rotation_quaternion(
        self._sigma_rad * self._random.standard_normal(3))
    noisy = quaternion_multiply(value, error)
    return noisy / np.linalg.norm(noisy)


def quantize(value, resolution):
  """`value` rounded to a multiple of `resolution` (as it is if 0)."""
  if resolution <= 0:
    return value
  return np.round(value / resolution) * resolution


class ForcePads(SensorModel):
  """Force pads: white noise, then the ADC's quantum; never negative."""

  def __init__(self, random_state, dim, noise_n, resolution_n):
    super().__init__(random_state)
    self._dim = dim
    self._noise_n, self._resolution_n = float(noise_n), float(resolution_n)

  def corrupt(self, value):
    noisy = value + self._noise_n * self._random.standard_normal(self._dim)
    return np.maximum(quantize(noisy, self._resolution_n), 0.0)


class Encoder(SensorModel):
  """An absolute encoder: the reading in whole quanta."""

  def __init__(self, random_state, resolution):
    super().__init__(random_state)
    self._resolution = float(resolution)

  def corrupt(self, value):
    return quantize(value, self._resolution)


# The noise sigma of a camera is stated at mid-grey, where half its variance
# is read noise (constant) and half shot noise (proportional to the signal).
MID_GREY_LEVEL = 128.0


def camera_noise_variance(signal_levels, sigma_levels):
  """Noise variance (levels^2) of pixels of the given signal (levels)."""
  return sigma_levels ** 2 * 0.5 * (1.0 + signal_levels / MID_GREY_LEVEL)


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
    self._sigma_levels = float(sigma_levels)
    exposure = 1.0 + self._random.uniform(-exposure_drift_frac,
                                          exposure_drift_frac)
    white_balance = 1.0 + self._random.uniform(
        -white_balance_drift_frac, white_balance_drift_frac, size=3)
    self.gains = exposure * white_balance

  def corrupt(self, value):
    signal = np.minimum(value * self.gains, 255.0)
    noise = self._random.standard_normal(signal.shape)
    noisy = signal + np.sqrt(camera_noise_variance(
        signal, self._sigma_levels)) * noise
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


class DepthImage(SensorModel):
  """A depth camera whose noise grows with the square of the range.

  sigma = `noise_m_per_m2` * depth^2, as for stereo (disparity error) and,
  roughly, time-of-flight sensors; a reading is never negative.
  """

  def __init__(self, random_state, noise_m_per_m2):
    super().__init__(random_state)
    self._noise_m_per_m2 = float(noise_m_per_m2)

  def corrupt(self, value):
    noise = self._random.standard_normal(value.shape).astype(np.float32)
    noisy = value + np.float32(self._noise_m_per_m2) * value * value * noise
    return np.maximum(noisy, np.float32(0.0))
