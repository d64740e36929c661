"""The camera noise model's tables against its formula, pixel by pixel."""

import numpy as np
import pytest

from entities import sensor_models


def _formula(value, gains, sigma_levels, normals):
  """The colour camera model written out on the frame, in float32."""
  read_variance = np.float32(0.5 * sigma_levels ** 2)
  shot_variance = np.float32(read_variance / sensor_models.MID_GREY_LEVEL)
  signal = np.minimum(value.astype(np.float32) * gains.astype(np.float32),
                      np.float32(255.0))
  sigma = np.sqrt(shot_variance * signal + read_variance)
  noisy = np.rint(signal + sigma * normals)
  return np.clip(noisy, 0, 255).astype(np.uint8)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_colour_frames_are_the_formulas(seed):
  sigma_levels = 5.0 + 3.0 * seed
  models = [sensor_models.CameraImage(np.random.RandomState(seed),
                                      sigma_levels, 0.2, 0.2)
            for _ in range(2)]
  # Every value in every channel, dark and saturated pixels among them.
  value = np.random.RandomState(10 + seed).randint(
      0, 256, size=(96, 128, 3)).astype(np.uint8)
  value[:2].reshape(-1, 3)[:256] = np.arange(256, dtype=np.uint8)[:, None]
  for _ in range(3):  # Successive frames draw new noise.
    normals = models[1]._noise.standard_normal(value.shape)  # pylint: disable=protected-access
    expected = _formula(value, models[1].gains, sigma_levels, normals)
    np.testing.assert_array_equal(models[0](value), expected)
