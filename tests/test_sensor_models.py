"""The sensor noise models against their formulas: the camera's tables pixel by
pixel, the small sensors' blocks of draws row by row."""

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
  # Successive frames draw new noise; a frame of another size after them.
  small = np.random.RandomState(20 + seed).randint(
      0, 256, size=(48, 80, 3)).astype(np.uint8)
  for frame in (value, value, value, small, value):
    normals = models[1]._noise.standard_normal(frame.shape)  # pylint: disable=protected-access
    expected = _formula(frame, models[1].gains, sigma_levels, normals)
    np.testing.assert_array_equal(models[0](frame), expected)


def test_image_noise_is_the_quantiles_at_the_generators_integers():
  # Frame-sized draws (read from the raw outputs) and small ones of every
  # count modulo four (drawn by `integers`, and leaving a 32-bit half
  # pending), in a random order: the same integers as `integers` on a
  # twin generator, and the generators in step after them.
  seed = np.random.RandomState(3)
  noise = sensor_models.ImageNoise(np.random.RandomState(8))
  twin = np.random.default_rng(
      np.random.RandomState(8).randint(2 ** 32, size=4))
  quantiles = sensor_models._normal_quantiles()  # pylint: disable=protected-access
  shapes = [(96, 128, 3), (96, 128, 1), (1,), (2,), (3,), (4,), (5, 2)]
  for shape in [shapes[i] for i in seed.randint(len(shapes), size=200)]:
    expected = quantiles[twin.integers(0, 2 ** 16 - 1, size=shape,
                                       endpoint=True, dtype=np.uint16)]
    assert noise.standard_normal(shape).tobytes() == expected.tobytes()
  assert noise._generator.integers(2 ** 62) == twin.integers(2 ** 62)  # pylint: disable=protected-access


def test_blocks_give_the_draws_in_order_and_draw_only_when_due():
  draws = []

  def fill(size):
    rows = np.arange(len(draws) * 3, (len(draws) + size) * 3.0).reshape(-1, 3)
    draws.extend(rows.tolist())
    return rows

  block = sensor_models.Block(fill, size=4)
  assert not draws  # Nothing drawn before the first take.
  taken = [block.take().tolist() for _ in range(9)]
  assert taken == draws[:9] and len(draws) == 12


def test_additive_noise_is_the_stream_in_blocks_and_leaves_its_input():
  model = sensor_models.AdditiveNoise(np.random.RandomState(5), 3, 0.1, 0.2)
  stream = np.random.RandomState(5)
  bias = 0.2 * stream.standard_normal(3)
  value = np.array([1.0, -2.0, 3.0])
  for block in range(2):
    errors = bias + 0.1 * stream.standard_normal((256, 3))
    for row in errors[:256 if block == 0 else 5]:
      reading = model(value)
      assert reading.tobytes() == (value + row).tobytes()
  assert value.tolist() == [1.0, -2.0, 3.0]


def _small_sensor_models(seed):
  random_state = np.random.RandomState(seed)
  return [
      (sensor_models.AdditiveNoise(random_state, 3, 0.1, 0.2), 3),
      (sensor_models.PositionEstimate(random_state, 0.01, 0.02, 30.0, 0.02), 3),
      (sensor_models.AttitudeNoise(random_state, 0.01), 4),
      (sensor_models.ForcePads(random_state, 4, 0.05, 0.01), 4),
      (sensor_models.Encoder(random_state, 0.002), 4),
      (sensor_models.Encoder(random_state, 0.0), 4)]


def test_readers_read_in_place_what_the_models_give():
  # Two models drawn alike: one called on copies, one reading an array
  # that changes in place under it.
  for (called, dim), (reading, _) in zip(_small_sensor_models(6),
                                         _small_sensor_models(6)):
    sensors = np.zeros(dim)
    read = reading.reader(sensors)
    for step in range(300):  # Past a block's refill.
      sensors[:] = np.sin(np.arange(dim) + 0.1 * step)
      if step % 3 == 0:  # At rest (untouched pads), zeros of either sign.
        sensors[:] = np.where(np.arange(dim) % 2, 0.0, -0.0)
        if step % 2:
          sensors[:] = 0.0
      expected = called(sensors.copy())
      reading_now = read()
      assert reading_now.tobytes() == expected.tobytes()
      assert reading_now is not sensors


def test_readers_return_a_new_array_each_call_and_say_so():
  # The observation updater keeps a reader's array without a copy: each
  # call's must be new, and held by neither the model nor the simulator.
  for model, dim in _small_sensor_models(7):
    sensors = np.linspace(-1.0, 1.0, dim)
    read = model.reader(sensors)
    assert getattr(read, sensor_models.RETURNS_NEW_ARRAY)
    first, second = read(), read()
    assert first is not second
    assert not np.shares_memory(first, sensors)
    assert not np.shares_memory(first, second)


# Values where rounding and the pads' floor at zero can go wrong: signed
# zeros, halves of a quantum (ties to even), just either side of them,
# infinities, nan, and magnitudes past any fraction.
_EDGES = np.array([
    -0.0, 0.0, 0.005, -0.005, 0.015, -0.015, 0.025, -0.025, 0.0049999999,
    -0.0050000001, 1e-320, -1e-320, np.inf, -np.inf, np.nan, 1e300, -1e300,
    2.0 ** 53, 0.01, -0.01, 3.3, -3.3])


def test_rint_on_floats_is_numpys():
  values = np.concatenate([
      _EDGES, np.arange(-200, 201) * 0.5,
      np.random.RandomState(0).standard_normal(2000) * 10.0 ** np.arange(
          -6, 14).repeat(100)])
  for value in values.tolist():
    assert np.float64(sensor_models._rint(value)).tobytes() == (  # pylint: disable=protected-access
        np.rint(np.float64(value)).tobytes()), value


@pytest.mark.parametrize('noise', [0.0, 0.003])
@pytest.mark.parametrize('resolution', [0.0, 0.01])
def test_float_readers_match_the_models_at_the_edges(noise, resolution):
  # Four pads and one encoder angle at a time, through every edge value
  # and untouched pads (zeros of either sign).
  pads = [sensor_models.ForcePads(np.random.RandomState(2), 4, noise,
                                  resolution)
          for _ in range(2)]
  encoders = [sensor_models.Encoder(np.random.RandomState(2), 0.01)
              for _ in range(2)]
  pad_sensors, angle = np.zeros(4), np.zeros(1)
  read_pads, read_angle = pads[1].reader(pad_sensors), encoders[1].reader(angle)
  signed_zeros = [[0.0] * 4, [-0.0] * 4, [-0.0, 0.0, -0.0, 0.0]]
  for start in range(len(_EDGES)):
    for forces in [np.roll(_EDGES, -start)[:4]] + signed_zeros:
      pad_sensors[:] = forces
      angle[:] = _EDGES[start]
      assert read_pads().tobytes() == pads[0](pad_sensors.copy()).tobytes()
      assert read_angle().tobytes() == encoders[0](angle.copy()).tobytes()
