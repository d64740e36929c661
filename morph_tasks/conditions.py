"""Conditions: the world as real flights meet it (SPEC.md section 8).

A `Conditions` is a frozen dataclass of every imperfection the simulator
models: rotor dynamics, aerodynamics, wind, the pose source, the IMU, the tip
pads and the tendon encoder, the cameras, visual variety, the drop zone's
marker, calibration error and payload contact. `CONDITIONS` holds the three
presets:

- `ideal`: the paper's simulation: exact pose, instant rotors, still air, one
  plain scene, the drop zone handed over exactly.
- `realistic`: an indoor flight of a vehicle of this class (a 1.8 kg, 7-inch
  quadrotor with motion capture or visual-inertial odometry, a BMI088-class
  IMU and global-shutter cameras).
- `harsh`: a bad day: a draughty hall, a worn drivetrain, a noisy pose source.

A field is a number, a flag, or a range `(low, high)` from which each episode
draws a value uniformly (from the environment's random state, so a seed gives
the same episode bit for bit). Each field's metadata carries its unit, the
values it may take and its source.

    morph_tasks.load('paper_box', conditions='realistic')
    morph_tasks.load('paper_box', conditions=dict(base='realistic',
                                                  wind_mean_speed_m_s=3.0))
"""

import dataclasses
import numbers
import zlib

import numpy as np

from arenas.transport import DROP_MARKER_INNER_RADIUS_M
from arenas.transport import DROP_ZONE_RADIUS_M

# Units of the kinds of field; the kind decides what a value may be.
_NUMBER, _RANGE, _FLAG, _COUNT = 'number', 'range', 'flag', 'count'


def _field(default, kind, allowed, unit, source):
  return dataclasses.field(default=default, metadata=dict(
      kind=kind, allowed=allowed, unit=unit, source=source))


_BMI088 = 'Bosch BMI088 data sheet (BST-BMI088-DS001)'


@dataclasses.dataclass(frozen=True)
class Conditions:
  """Every imperfection of the world; the defaults are the ideal world."""

  # -- Rotors ----------------------------------------------------------------
  rotor_time_constant_s: object = _field(
      0.0, _RANGE, (0.0, 0.3), 's',
      'first-order thrust lag of 7-inch motor-propeller pairs: 30-50 ms '
      'from thrust-stand step responses; 60-80 ms for a worn or heavy set')
  rotor_thrust_spread_frac: float = _field(
      0.0, _NUMBER, (0.0, 0.2), '1',
      'each rotor\'s thrust coefficient drawn within +-this of nominal: '
      'propeller and motor tolerances, +-3 % typical')
  rotor_thrust_noise_frac: float = _field(
      0.0, _NUMBER, (0.0, 0.2), '1',
      'white thrust noise, standard deviation as a fraction of the thrust: '
      'blade-passage and ESC ripple, about 1 % on a thrust stand')
  # -- Aerodynamics ----------------------------------------------------------
  air_density_kg_m3: float = _field(
      0.0, _NUMBER, (0.0, 1.5), 'kg/m^3',
      'ISA sea level at 20 C: 1.204 kg/m^3; 0 turns the fluid model off')
  air_viscosity_pa_s: float = _field(
      0.0, _NUMBER, (0.0, 1e-4), 'Pa s',
      'dry air at 20 C: 1.81e-5 Pa s')
  rotor_drag_n_per_m_s: float = _field(
      0.0, _NUMBER, (0.0, 2.0), 'N/(m/s)',
      'lumped rotor (induced) drag, linear in the airspeed in the rotor '
      'plane; RotorPy\'s lumped model gives about 0.3-0.5 N per m/s for '
      'four 7-inch rotors at hover')
  ground_effect: bool = _field(
      False, _FLAG, None, '',
      'thrust gain near the floor, Cheeseman and Bennett (1955): '
      'T / T_inf = 1 / (1 - (R / 4z)^2)')
  # -- Wind ------------------------------------------------------------------
  wind_mean_speed_m_s: object = _field(
      0.0, _RANGE, (0.0, 10.0), 'm/s',
      'mean wind of a random horizontal direction: an indoor hall with '
      'doors and ventilation, 0-2 m/s; a draughty one, 0-5 m/s')
  wind_gust_sigma_m_s: float = _field(
      0.0, _NUMBER, (0.0, 5.0), 'm/s',
      'gusts as an Ornstein-Uhlenbeck process per axis, this standard '
      'deviation (MIL-F-8785C low-altitude light turbulence: about 0.5 m/s)')
  wind_gust_time_constant_s: float = _field(
      2.0, _NUMBER, (0.05, 60.0), 's',
      'correlation time of the gusts: Dryden length scale over a slow '
      'vehicle\'s airspeed, a few seconds')
  # -- Pose source (motion capture or visual-inertial odometry) --------------
  position_noise_m: float = _field(
      0.0, _NUMBER, (0.0, 0.5), 'm',
      'white noise of the position estimate: VIO class 1 cm, a poor one 3 cm')
  position_bias_m: float = _field(
      0.0, _NUMBER, (0.0, 0.5), 'm',
      'slowly wandering bias (first-order Gauss-Markov, this stationary '
      'standard deviation): VIO drift of about 2 cm over a short flight')
  position_bias_time_constant_s: float = _field(
      20.0, _NUMBER, (0.1, 1000.0), 's',
      'correlation time of the position bias: VIO drift wanders over tens '
      'of seconds')
  velocity_noise_m_s: float = _field(
      0.0, _NUMBER, (0.0, 1.0), 'm/s',
      'white noise of the velocity estimate: 3 cm/s VIO class, 8 cm/s poor')
  attitude_noise_deg: float = _field(
      0.0, _NUMBER, (0.0, 10.0), 'deg',
      'white noise of the attitude estimate about each axis: 0.5 deg VIO '
      'class, 1.5 deg poor')
  pose_latency_s: float = _field(
      0.0, _NUMBER, (0.0, 0.2), 's',
      'age of the pose estimate when it arrives: 20 ms VIO or motion '
      'capture over a radio link, 40 ms a slow one')
  # -- IMU -------------------------------------------------------------------
  gyro_noise_density_rad_s_rthz: float = _field(
      0.0, _NUMBER, (0.0, 0.01), 'rad/s/sqrt(Hz)',
      f'{_BMI088}: 0.014 deg/s/sqrt(Hz) = 2.4e-4 rad/s/sqrt(Hz); harsh '
      'three times that (propeller vibration)')
  gyro_bias_rad_s: float = _field(
      0.0, _NUMBER, (0.0, 0.1), 'rad/s',
      f'turn-on bias left after the power-on calibration, drawn per axis '
      f'with this standard deviation; {_BMI088}: zero-rate offset up to '
      '+-1 deg/s uncalibrated, about 0.1 deg/s calibrated')
  accel_noise_density_m_s2_rthz: float = _field(
      0.0, _NUMBER, (0.0, 0.1), 'm/s^2/sqrt(Hz)',
      f'{_BMI088}: 175 ug/sqrt(Hz) = 1.7e-3 m/s^2/sqrt(Hz)')
  accel_bias_m_s2: float = _field(
      0.0, _NUMBER, (0.0, 1.0), 'm/s^2',
      f'turn-on bias per axis (standard deviation); {_BMI088}: zero-g '
      'offset +-20 mg uncalibrated, about 5 mg calibrated')
  # -- Tip pads and tendon encoder -------------------------------------------
  tip_force_noise_n: float = _field(
      0.0, _NUMBER, (0.0, 2.0), 'N',
      'white noise of each tip pad: thin-film force sensors, about 0.05 N')
  tip_force_resolution_n: float = _field(
      0.0, _NUMBER, (0.0, 1.0), 'N',
      'quantum of the tip pads\' readings: a 10-bit ADC over 10 N')
  tendon_encoder_resolution_rad: float = _field(
      0.0, _NUMBER, (0.0, 0.1), 'rad',
      'quantum of the morph-state reading: a 12-bit magnetic encoder '
      '(AS5600 class) on the spool, 2 pi / 4096')
  # -- Cameras ---------------------------------------------------------------
  down_camera_hz: float = _field(
      2.5, _NUMBER, (0.1, 50.0), 'Hz',
      'frame rate of the down camera as perception uses it (rendering is '
      'the largest cost of a mission)')
  front_camera_hz: float = _field(
      1.25, _NUMBER, (0.1, 50.0), 'Hz',
      'frame rate of the front camera')
  camera_noise_sigma_levels: object = _field(
      0.0, _RANGE, (0.0, 64.0), '8-bit levels',
      'read and shot noise of a small global-shutter sensor at indoor '
      'light: standard deviation 3-6 of 255; 8-12 in dim light')
  camera_exposure_drift_frac: float = _field(
      0.0, _NUMBER, (0.0, 0.5), '1',
      'auto-exposure error: image gain drawn within +-this per episode')
  camera_white_balance_drift_frac: float = _field(
      0.0, _NUMBER, (0.0, 0.5), '1',
      'auto-white-balance error: each channel\'s gain within +-this')
  camera_latency_s: float = _field(
      0.0, _NUMBER, (0.0, 0.5), 's',
      'age of a frame when it arrives: exposure, readout and transfer, '
      'about 40 ms for a USB camera')
  depth_noise_m_per_m2: float = _field(
      0.0, _NUMBER, (0.0, 0.1), '1/m',
      'depth noise standard deviation over the squared range, as for a '
      'stereo or time-of-flight sensor (Intel RealSense D435: under 2 % at '
      '2 m, i.e. about 0.01 /m)')
  # -- Scene -----------------------------------------------------------------
  scene_variety: bool = _field(
      False, _FLAG, None, '',
      'floor and wall textures and colours, lights (direction, intensity, '
      'ambient) and the payload\'s colour and material drawn per episode')
  max_distractors: int = _field(
      0, _COUNT, (0, 6), '',
      '0 to this many distractor objects lying on the floor, at least 0.6 m '
      'from the pickup')
  drop_zone_brief_error_m: float = _field(
      0.0, _NUMBER, (0.0, 1.0), 'm',
      'the brief gives the drop zone\'s centre only to within this; the '
      'marker on the floor must be seen')
  # -- Calibration error (the true vehicle against its data sheet) -----------
  mass_error_frac: float = _field(
      0.0, _NUMBER, (0.0, 0.3), '1',
      'true mass within +-this of the data sheet: battery and wiring')
  inertia_error_frac: float = _field(
      0.0, _NUMBER, (0.0, 0.5), '1',
      'true inertia within +-this of the data sheet (CAD against pendulum '
      'measurements)')
  com_offset_m: float = _field(
      0.0, _NUMBER, (0.0, 0.1), 'm',
      'true centre of mass within +-this of the data sheet, per axis')
  camera_mount_angle_error_deg: float = _field(
      0.0, _NUMBER, (0.0, 10.0), 'deg',
      'camera mounting error about each axis: a printed bracket, +-1 deg')
  camera_mount_offset_m: float = _field(
      0.0, _NUMBER, (0.0, 0.05), 'm',
      'camera mounting offset per axis: +-5 mm')
  # -- Payload contact -------------------------------------------------------
  payload_rolling_friction_m: float = _field(
      0.0, _NUMBER, (0.0, 0.05), 'm',
      'rolling friction (torque per newton of normal force) between the '
      'payload and what it touches: a ball on linoleum, about 1-5 mm; 0 '
      'leaves rolling frictionless (MuJoCo condim 4)')
  payload_torsional_friction_m: float = _field(
      0.01, _NUMBER, (0.0, 0.1), 'm',
      'torsional friction: the spin resistance of the contact patch')

  def __post_init__(self):
    for field in dataclasses.fields(self):
      value = getattr(self, field.name)
      if isinstance(value, list):  # A range from JSON or a dict: hashable.
        value = tuple(value)
        object.__setattr__(self, field.name, value)
      _check_value(field, value)

  # -- What varies -----------------------------------------------------------

  def replace(self, **changes):
    """A copy with fields changed; ValueError names an unknown or bad one."""
    _check_field_names(changes)
    return dataclasses.replace(self, **changes)

  def as_dict(self):
    return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple)
                     else v) for f in dataclasses.fields(self)}

  def draw(self, random_state):
    """`DrawnConditions`: every range evaluated once, each from its own stream.

    One number is taken from `random_state`; each field then draws from a
    stream seeded by that number and the field's name, so fixing one field
    (a swept factor) leaves every other draw of the seed as it was.
    """
    base_seed = random_state.randint(2 ** 31)
    values = {}
    for field in dataclasses.fields(self):
      value = getattr(self, field.name)
      if field.metadata['kind'] == _RANGE:
        low, high = _as_range(value)
        stream = seeded_random_state(
            [base_seed, zlib.crc32(field.name.encode())])
        value = float(stream.uniform(low, high)) if high > low else low
      values[field.name] = value
    return DrawnConditions(seed=int(base_seed), **values)

  @property
  def is_ideal(self):
    return self == IDEAL

  @property
  def drop_zone_ring_marker(self):
    """Whether the drop zone is the ring marker (else the ideal green disc).

    A varied scene or an inexact brief needs a marker that can be seen.
    """
    return self.scene_variety or self.drop_zone_brief_error_m > 0

  def data_sheet(self):
    """The sensors' `DataSheet` that these conditions' vehicle publishes."""
    values = dict(drop_zone_marker_radii_m=(
        (DROP_MARKER_INNER_RADIUS_M, DROP_ZONE_RADIUS_M)
        if self.drop_zone_ring_marker else None))
    for field in dataclasses.fields(DataSheet):
      if field.name in values:
        continue
      value = getattr(self, field.name)
      if _FIELDS_BY_NAME[field.name].metadata['kind'] == _RANGE:
        low, high = _as_range(value)
        # A data sheet states a typical value: the middle of the spread.
        value = (low + high) / 2
      values[field.name] = value
    return DataSheet(**values)


@dataclasses.dataclass(frozen=True)
class DataSheet:
  """What the vehicle's sensors' data sheets say (SPEC.md section 5).

  An engineer knows these (noise densities, rates, latencies, resolutions),
  never the episode's draw: a range of the conditions appears as its
  middle. The agent may read this; it never reads `DrawnConditions`.
  """
  rotor_time_constant_s: float
  position_noise_m: float
  position_bias_m: float
  position_bias_time_constant_s: float
  velocity_noise_m_s: float
  attitude_noise_deg: float
  pose_latency_s: float
  gyro_noise_density_rad_s_rthz: float
  gyro_bias_rad_s: float
  accel_noise_density_m_s2_rthz: float
  accel_bias_m_s2: float
  tip_force_noise_n: float
  tip_force_resolution_n: float
  tendon_encoder_resolution_rad: float
  down_camera_hz: float
  front_camera_hz: float
  camera_noise_sigma_levels: float
  camera_exposure_drift_frac: float
  camera_white_balance_drift_frac: float
  camera_latency_s: float
  depth_noise_m_per_m2: float
  # The room: whether colours, textures and lights vary (the payload's
  # colour is then unknown), and how much clutter may lie about.
  scene_variety: bool
  max_distractors: int
  drop_zone_brief_error_m: float
  # The drop zone's marker: a white ring (inner, outer radius, m) around a
  # black disc; None: the ideal world's plain green disc of the zone.
  drop_zone_marker_radii_m: object


class _NoEntropy(np.random.bit_generator.ISeedSequence):
  """A seed sequence of zeros, for a generator that is seeded again at once.

  `MT19937()` hashes fresh OS entropy into its 624 words (about 0.1 ms), and
  `RandomState(seed)` then overwrites every one of them with the legacy
  seeding: over a reset's few dozen streams that unused hashing is the cost
  of the whole draw.
  """

  def generate_state(self, n_words, dtype=np.uint32):
    return np.zeros(n_words, dtype=dtype)


_NO_ENTROPY = _NoEntropy()


def seeded_random_state(seed):
  """`np.random.RandomState(seed)`, the same state bit for bit, built
  without drawing OS entropy first."""
  random_state = np.random.RandomState(np.random.MT19937(_NO_ENTROPY))
  random_state.seed(seed)  # The legacy seeding, as RandomState(seed)'s.
  return random_state


class _DrawnStreams:
  """What a `DrawnConditions` adds to its fields."""

  def stream(self, name):
    """A random state of its own for one effect of this episode."""
    return seeded_random_state([self.seed, zlib.crc32(name.encode())])


DrawnConditions = dataclasses.make_dataclass(
    'DrawnConditions',
    [('seed', int)] + [(f.name, f.type) for f in dataclasses.fields(Conditions)],
    bases=(_DrawnStreams,), frozen=True)
DrawnConditions.__module__ = __name__  # So that it pickles, as a class would.
DrawnConditions.__doc__ = """One episode's conditions: every range drawn to a number.

Its fields are `Conditions`' (derived from it, so the two keep the same
ones) and `seed`, which seeds the episode's noise and gust streams (wind,
sensor noise, per-rotor spread, scene), each from it and a name of its own:
`stream(name)`.
"""


def resolve(conditions):
  """A `Conditions` from a preset name, a dict with `base=`, or a preset.

  Raises:
    ValueError: an unknown preset or field, or a value out of range (the
      message names it and what is allowed).
  """
  if isinstance(conditions, Conditions):
    return conditions
  if isinstance(conditions, str):
    if conditions not in CONDITIONS:
      raise ValueError(f'unknown conditions preset {conditions!r}; presets: '
                       f'{", ".join(CONDITIONS)}')
    return CONDITIONS[conditions]
  if isinstance(conditions, dict):
    changes = dict(conditions)
    base = changes.pop('base', 'ideal')
    if isinstance(base, dict):
      raise ValueError('conditions base= must be a preset name or a '
                       f'Conditions, not a dict: {base!r}')
    return resolve(base).replace(**changes)
  raise ValueError(f'conditions={conditions!r} must be a preset name '
                   f'({", ".join(CONDITIONS)}), a dict with base= and fields '
                   'to change, or a morph_tasks.conditions.Conditions')


def parse_value(name, text):
  """Command-line text of one field ('0.5', '0.03:0.05', 'true') -> value."""
  _check_field_names({name: None})
  kind = _FIELDS_BY_NAME[name].metadata['kind']
  what = f'condition {name}={text!r}'
  if kind == _FLAG:
    lowered = text.strip().lower()
    if lowered not in ('true', 'false', '1', '0'):
      raise ValueError(f'{what} must be true or false')
    return lowered in ('true', '1')
  try:
    parts = [float(v) for v in text.split(':')]
  except ValueError:
    raise ValueError(f'{what} is not a number'
                     + (' or LOW:HIGH' if kind == _RANGE else '')) from None
  if kind == _COUNT:
    if len(parts) != 1 or not parts[0].is_integer():
      raise ValueError(f'{what} must be a whole number')
    return int(parts[0])
  if len(parts) == 2 and kind == _RANGE:
    return tuple(parts)
  if len(parts) != 1:
    raise ValueError(f'{what} must be one number'
                     + (' or LOW:HIGH' if kind == _RANGE else ''))
  return parts[0]


def parse_changes(items):
  """['wind_mean_speed_m_s=3', ...] (command-line text) -> {field: value}."""
  changes = {}
  for item in items:
    name, sep, text = item.partition('=')
    if not sep or not name:
      raise ValueError(f'condition {item!r} must look like FIELD=VALUE')
    changes[name] = parse_value(name, text)
  return changes


def describe(name):
  """'unit; allowed ...; source' of one field, for tables and errors."""
  _check_field_names({name: None})
  return _allowed_text(_FIELDS_BY_NAME[name])


_FIELDS_BY_NAME = {f.name: f for f in dataclasses.fields(Conditions)}


def _check_field_names(changes):
  unknown = sorted(set(changes) - set(_FIELDS_BY_NAME))
  if unknown:
    raise ValueError(f'unknown conditions field(s) {", ".join(unknown)}; '
                     f'fields: {", ".join(_FIELDS_BY_NAME)}')


def _allowed_text(field):
  kind, allowed, unit = (field.metadata[k] for k in ('kind', 'allowed',
                                                     'unit'))
  unit = f' {unit}' if unit and unit != '1' else ''
  if kind == _FLAG:
    return 'true or false'
  low, high = allowed
  text = f'[{low:g}, {high:g}]{unit}'
  if kind == _COUNT:
    return f'a whole number in {text}'
  if kind == _RANGE:
    return f'a number or a range (low, high) with low <= high, in {text}'
  return f'a number in {text}'


def _as_range(value):
  if isinstance(value, (tuple, list)):
    return float(value[0]), float(value[1])
  return float(value), float(value)


def _check_value(field, value):
  kind, allowed = field.metadata['kind'], field.metadata['allowed']
  bad = ValueError(f'conditions field {field.name}={value!r} is not allowed: '
                   f'{_allowed_text(field)}')
  if kind == _FLAG:
    if not isinstance(value, (bool, np.bool_)):
      raise bad
    return
  if kind == _COUNT:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
      raise bad
    parts = (value,)
  elif kind == _RANGE and isinstance(value, (tuple, list)):
    if len(value) != 2:
      raise bad
    parts = tuple(value)
  else:
    parts = (value,)
  for part in parts:
    if isinstance(part, bool) or not isinstance(part, numbers.Real):
      raise bad
    if not np.isfinite(part) or not allowed[0] <= part <= allowed[1]:
      raise bad
  if len(parts) == 2 and parts[0] > parts[1]:
    raise bad


IDEAL = Conditions()

REALISTIC = Conditions(
    rotor_time_constant_s=(0.03, 0.05),
    rotor_thrust_spread_frac=0.03,
    rotor_thrust_noise_frac=0.01,
    air_density_kg_m3=1.204,
    air_viscosity_pa_s=1.81e-5,
    rotor_drag_n_per_m_s=0.4,
    ground_effect=True,
    wind_mean_speed_m_s=(0.0, 2.0),
    wind_gust_sigma_m_s=0.5,
    position_noise_m=0.01,
    position_bias_m=0.02,
    velocity_noise_m_s=0.03,
    attitude_noise_deg=0.5,
    pose_latency_s=0.02,
    gyro_noise_density_rad_s_rthz=2.4e-4,
    gyro_bias_rad_s=1.7e-3,
    accel_noise_density_m_s2_rthz=1.7e-3,
    accel_bias_m_s2=0.05,
    tip_force_noise_n=0.05,
    tip_force_resolution_n=0.01,
    tendon_encoder_resolution_rad=2 * np.pi / 4096,
    camera_noise_sigma_levels=(3.0, 6.0),
    camera_exposure_drift_frac=0.1,
    camera_white_balance_drift_frac=0.05,
    camera_latency_s=0.04,
    depth_noise_m_per_m2=0.01,
    scene_variety=True,
    max_distractors=3,
    drop_zone_brief_error_m=0.3,
    mass_error_frac=0.03,
    inertia_error_frac=0.10,
    com_offset_m=0.01,
    camera_mount_angle_error_deg=1.0,
    camera_mount_offset_m=0.005,
    payload_rolling_friction_m=0.003,
)

HARSH = REALISTIC.replace(
    rotor_time_constant_s=(0.06, 0.08),
    rotor_thrust_spread_frac=0.06,
    rotor_thrust_noise_frac=0.02,
    rotor_drag_n_per_m_s=0.5,
    wind_mean_speed_m_s=(0.0, 5.0),
    wind_gust_sigma_m_s=1.5,
    position_noise_m=0.03,
    position_bias_m=0.05,
    velocity_noise_m_s=0.08,
    attitude_noise_deg=1.5,
    pose_latency_s=0.04,
    gyro_noise_density_rad_s_rthz=7.2e-4,
    gyro_bias_rad_s=5e-3,
    accel_noise_density_m_s2_rthz=5e-3,
    accel_bias_m_s2=0.15,
    tip_force_noise_n=0.15,
    tip_force_resolution_n=0.05,
    tendon_encoder_resolution_rad=2 * np.pi / 1024,
    camera_noise_sigma_levels=(8.0, 12.0),
    camera_exposure_drift_frac=0.25,
    camera_white_balance_drift_frac=0.1,
    camera_latency_s=0.08,
    depth_noise_m_per_m2=0.02,
    mass_error_frac=0.06,
    inertia_error_frac=0.20,
    com_offset_m=0.02,
    camera_mount_angle_error_deg=2.0,
    camera_mount_offset_m=0.01,
)

CONDITIONS = {'ideal': IDEAL, 'realistic': REALISTIC, 'harsh': HARSH}
FIELDS = tuple(f.name for f in dataclasses.fields(Conditions))


def markdown_table():
  """Every field of every preset with its unit and source, as Markdown.

  The README's table is this text; a test keeps the two the same.
  """
  def shown(value):
    if isinstance(value, bool):
      return 'on' if value else 'off'
    if isinstance(value, tuple):
      return f'{value[0]:.4g}-{value[1]:.4g}'
    return f'{value:.4g}'

  lines = ['| field | unit | ' + ' | '.join(CONDITIONS) + ' | source |',
           '|---|---|' + '---|' * len(CONDITIONS) + '---|']
  for field in dataclasses.fields(Conditions):
    values = ' | '.join(shown(getattr(preset, field.name))
                        for preset in CONDITIONS.values())
    unit = field.metadata['unit'] or '-'
    lines.append(f'| `{field.name}` | {unit} | {values} | '
                 f'{field.metadata["source"]} |')
  return '\n'.join(lines) + '\n'
