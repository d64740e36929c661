"""The conditions presets: names, validation, draws, the data sheet."""

import dataclasses
import pathlib

import numpy as np
import pytest

import morph_tasks
from morph_tasks import conditions as conditions_lib


def test_presets_are_named_and_frozen():
  assert set(morph_tasks.CONDITIONS) == {'ideal', 'realistic', 'harsh'}
  with pytest.raises(dataclasses.FrozenInstanceError):
    morph_tasks.CONDITIONS['ideal'].position_noise_m = 1.0


def test_ideal_is_the_default_and_perfect():
  ideal = conditions_lib.IDEAL
  assert ideal == conditions_lib.Conditions()
  assert ideal.position_noise_m == 0 and ideal.rotor_time_constant_s == 0
  assert not ideal.scene_variety and ideal.max_distractors == 0


def test_harsh_is_worse_than_realistic():
  realistic, harsh = conditions_lib.REALISTIC, conditions_lib.HARSH
  assert harsh.position_noise_m > realistic.position_noise_m > 0
  assert harsh.wind_gust_sigma_m_s > realistic.wind_gust_sigma_m_s > 0
  assert harsh.rotor_time_constant_s[0] > realistic.rotor_time_constant_s[1]


def test_every_field_documents_its_source():
  for field in dataclasses.fields(conditions_lib.Conditions):
    assert field.metadata['source'], field.name
    assert conditions_lib.describe(field.name)


@pytest.mark.parametrize('spec, expected', [
    ('realistic', conditions_lib.REALISTIC),
    (conditions_lib.HARSH, conditions_lib.HARSH),
    (dict(base='realistic', wind_mean_speed_m_s=3.0),
     conditions_lib.REALISTIC.replace(wind_mean_speed_m_s=3.0)),
    (dict(rotor_time_constant_s=[0.01, 0.02]),
     conditions_lib.IDEAL.replace(rotor_time_constant_s=(0.01, 0.02))),
])
def test_resolve(spec, expected):
  assert conditions_lib.resolve(spec) == expected


@pytest.mark.parametrize('spec, message', [
    ('sunny', "unknown conditions preset 'sunny'"),
    (dict(base='realistic', windy=1.0), 'unknown conditions field(s) windy'),
    (dict(base='realistic', position_noise_m=-0.1),
     'position_noise_m=-0.1 is not allowed: a number in [0, 0.5] m'),
    (dict(rotor_time_constant_s=(0.05, 0.03)), 'low <= high'),
    (dict(ground_effect=1), 'true or false'),
    (dict(max_distractors=2.5), 'a whole number in [0, 6]'),
    (dict(base='nope'), "unknown conditions preset 'nope'"),
    (3, 'must be a preset name'),
])
def test_bad_conditions_name_the_value_and_the_range(spec, message):
  with pytest.raises(ValueError) as error:
    conditions_lib.resolve(spec)
  assert message in str(error.value)


def test_load_checks_conditions_before_building(monkeypatch):
  def fail(*args, **kwargs):
    raise AssertionError('built before checking')
  monkeypatch.setattr('morph_tasks.registry.Transport', fail)
  with pytest.raises(ValueError, match='position_noise_m'):
    morph_tasks.load('paper_box', conditions=dict(position_noise_m=9.0))


def test_draws_are_per_seed_and_per_field():
  realistic = conditions_lib.REALISTIC
  first = realistic.draw(np.random.RandomState(3))
  again = realistic.draw(np.random.RandomState(3))
  other = realistic.draw(np.random.RandomState(4))
  assert first == again and first != other
  assert 0.03 <= first.rotor_time_constant_s <= 0.05
  # Fixing one field leaves the other draws of the seed as they were.
  fixed = realistic.replace(rotor_time_constant_s=0.04).draw(
      np.random.RandomState(3))
  assert fixed.rotor_time_constant_s == 0.04
  assert fixed.wind_mean_speed_m_s == first.wind_mean_speed_m_s


def test_parse_value():
  parse = conditions_lib.parse_value
  assert parse('rotor_time_constant_s', '0.03:0.05') == (0.03, 0.05)
  assert parse('position_noise_m', '0.02') == 0.02
  assert parse('ground_effect', 'false') is False
  assert parse('max_distractors', '2') == 2
  with pytest.raises(ValueError, match='must be one number'):
    parse('position_noise_m', '0.01:0.02')
  with pytest.raises(ValueError, match='unknown conditions field'):
    parse('nope', '1')


def test_data_sheet_states_typical_values_not_the_draw():
  sheet = conditions_lib.REALISTIC.data_sheet()
  assert sheet.rotor_time_constant_s == pytest.approx(0.04)
  assert sheet.camera_noise_sigma_levels == pytest.approx(4.5)
  assert sheet.pose_latency_s == conditions_lib.REALISTIC.pose_latency_s
  env = morph_tasks.load('paper_box', seed=0, conditions='realistic')
  env.reset()
  assert env.task.sensor_data_sheet == sheet
  assert env.task.drawn_conditions.rotor_time_constant_s != pytest.approx(
      0.04)


def test_readme_table_is_the_presets():
  readme = pathlib.Path(__file__).resolve().parents[1] / 'README.md'
  assert conditions_lib.markdown_table() in readme.read_text()


@pytest.mark.parametrize('seed', [7, [0, 2 ** 32 - 1], [2 ** 31 - 1, 5, 9]])
def test_seeded_random_state_is_numpys_bit_for_bit(seed):
  expected = np.random.RandomState(seed)
  random_state = conditions_lib.seeded_random_state(seed)
  assert str(random_state.get_state()) == str(expected.get_state())
  np.testing.assert_array_equal(random_state.standard_normal(5),
                                expected.standard_normal(5))
  np.testing.assert_array_equal(random_state.randint(2 ** 32, size=4),
                                expected.randint(2 ** 32, size=4))
