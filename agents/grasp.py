"""The morphology-adaptive grasp: theta_m = theta_max s(t), force-checked.

The paper's relations, each a pure function here:
  W_d = min(W_open, W_p - 2 delta_p)      desired footprint width
  W_g = W_o + 2 delta_g                   desired grasp envelope
  F_g = sum_i F_i, F_min <= F_g <= F_max  the force check
  F_min >= m_p g / (mu N_c)               per contact, so F_g >= m_p g / mu
  M_F = F_g - F_min                       the margin, logged

Once the check holds, the grip is regulated: the command closes while the
summed tip force is below the check's threshold and opens while it is above
the band's top, so the grip neither fades nor crushes. A grip whose pads
lose the payload is reported as `slipped`; a grasp that has not held within
its time limit as `failed`.
"""

import dataclasses

import numpy as np

GRAVITY_M_S2 = 9.81


@dataclasses.dataclass(frozen=True)
class GraspParameters:
  """Margins and limits of the grasp, in one place."""
  delta_g_m: float = 0.03  # Envelope margin each side of the payload.
  delta_p_m: float = 0.05  # Clearance each side inside the passage.
  # The gripper's rated load and the worst pad friction it is rated for: the
  # agent does not know the payload's mass or friction, so it checks against
  # these (its own data sheet), not the truth.
  rated_payload_mass_kg: float = 0.6
  rated_min_friction: float = 0.5
  contacts_required: int = 4
  contact_threshold_n: float = 0.3  # A pad reading above this is in contact.
  max_total_force_n: float = 60.0  # F_max: do not crush the payload.
  preshape_time_s: float = 1.0  # Close to the envelope W_g in this time.
  squeeze_rate_rad_s: float = 0.5  # Then close slowly until the check holds.
  hold_time_s: float = 0.4  # The check must hold this long before lift-off.
  # Held, the summed force is kept between the check's threshold and this
  # many times it, closing or opening at `regulate_rate_rad_s`; it is seen
  # through a low-pass filter so that a bump in flight does not move it.
  grip_band_ratio: float = 2.0
  regulate_rate_rad_s: float = 0.2
  force_filter_s: float = 0.1
  # Still held: at least contacts_required - 1 pads in contact and the sum
  # above this share of the check's threshold; lost for `slip_confirm_s`
  # (longer than a pad's bounce), the grasp has slipped.
  held_force_fraction: float = 0.3
  slip_confirm_s: float = 0.1
  # A grasp whose check has not held within this time has failed (longer
  # than the slowest close, from open to theta_max at the squeeze rate).
  time_limit_s: float = 6.0
  # Closing this much further with some pads touching and none more
  # joining, the grasp has stalled: the touching members hold the shared
  # tendon's tension and the others stop short (the forces stay level from
  # there on, realistic trials read 3.6 N on three pads from theta 1.2 to
  # 1.8 rad). Failing then saves the rest of the close for the next try.
  stall_closing_rad: float = 0.3
  # Opening takes this long: the tips leave the payload together, gently
  # (a slower opening lets the last tip push a sphere off at 1 cm/s).
  release_time_s: float = 0.2


def desired_footprint_width(open_width_m, passage_width_m, delta_p_m):
  """W_d = min(W_open, W_p - 2 delta_p)."""
  return min(open_width_m, passage_width_m - 2 * delta_p_m)


def desired_grasp_envelope(object_width_m, delta_g_m):
  """W_g = W_o + 2 delta_g."""
  return object_width_m + 2 * delta_g_m


def minimum_contact_force(payload_mass_kg, friction, n_contacts):
  """F_min per contact = m_p g / (mu N_c): friction alone holds the weight."""
  return payload_mass_kg * GRAVITY_M_S2 / (friction * n_contacts)


@dataclasses.dataclass(frozen=True)
class ForceCheck:
  total_force_n: float  # F_g
  min_force_n: float  # The threshold F_g must reach, N_c x F_min per contact.
  max_force_n: float  # F_max
  contacts: int
  passed: bool

  @property
  def margin_n(self):
    """M_F = F_g - F_min."""
    return self.total_force_n - self.min_force_n


def check_grasp(tip_forces_n, parameters=GraspParameters()):
  """The paper's force check on the four tip readings."""
  forces = np.asarray(tip_forces_n, float)
  contacts = int(np.count_nonzero(forces > parameters.contact_threshold_n))
  per_contact = minimum_contact_force(parameters.rated_payload_mass_kg,
                                      parameters.rated_min_friction,
                                      parameters.contacts_required)
  total = float(forces.sum())
  min_total = per_contact * parameters.contacts_required
  passed = (contacts >= parameters.contacts_required
            and min_total <= total <= parameters.max_total_force_n
            and bool(np.all(forces[forces > parameters.contact_threshold_n]
                            >= 0.5 * per_contact)))
  return ForceCheck(total_force_n=total, min_force_n=min_total,
                    max_force_n=parameters.max_total_force_n,
                    contacts=contacts, passed=passed)


def still_held(tip_forces_n, parameters=GraspParameters()):
  """Whether the pads still hold a payload (looser than the check)."""
  forces = np.asarray(tip_forces_n, float)
  contacts = int(np.count_nonzero(forces > parameters.contact_threshold_n))
  threshold = minimum_contact_force(
      parameters.rated_payload_mass_kg, parameters.rated_min_friction,
      parameters.contacts_required) * parameters.contacts_required
  return (contacts >= parameters.contacts_required - 1
          and forces.sum() >= parameters.held_force_fraction * threshold)


def _ease(tau):
  """Cubic ease-in/out on [0, 1]."""
  tau = min(max(tau, 0.0), 1.0)
  return 3 * tau ** 2 - 2 * tau ** 3


class GraspController:
  """Closes the members on a payload until the force check holds, then holds.

  The morph command is theta_m = theta_max s(t): s rises quickly from the
  open command to the pre-shape that puts the tips on the envelope W_g,
  then slowly, until the force check holds for `hold_time_s`. If s reaches
  1 or the time limit passes without that, the grasp has failed and the
  planner re-aligns and retries. Holding, s is regulated to keep the summed
  tip force in its band, and a lost grip turns the status to `slipped`.

  Open is not always s = 0: near a wall the planner keeps the members
  partly closed (`open_fraction`), and the grasp and the release start and
  end there.
  """

  def __init__(self, calibration, parameters=GraspParameters()):
    self._calibration = calibration
    self._parameters = parameters
    self.reset()

  def reset(self):
    self._start_time_s = None
    self._s = 0.0
    self._s_start = 0.0
    self._s_preshape = 0.0
    self._held_since_s = None
    self._lost_since_s = None
    self._last_check = None
    self._last_time_s = None
    self._force_n = 0.0
    self._open_fraction = 0.0
    self._release = None  # (start time, s at the start) while opening.
    # Pads touching, and the s at which that count last changed.
    self._contacts = 0
    self._s_at_contacts = 0.0
    self.status = 'open'

  @property
  def parameters(self):
    return self._parameters

  @property
  def last_check(self):
    return self._last_check

  @property
  def s(self):
    return self._s

  @property
  def open_fraction(self):
    """The s the members rest at when open (0: fully open)."""
    return self._open_fraction

  def set_open_fraction(self, time_s, fraction):
    """Open members move there over `release_time_s`; later grasps start there."""
    if not 0.0 <= fraction <= 1.0:
      raise ValueError(f'open fraction {fraction!r} must be in [0, 1]')
    if self.status == 'open':
      self._release = (time_s, self._s)
    self._open_fraction = float(fraction)

  def preshape_fraction(self, object_width_m):
    """The s whose free-air tips lie on the envelope W_g of a payload."""
    envelope = desired_grasp_envelope(object_width_m, self._parameters.delta_g_m)
    theta = self._calibration.theta_for_tip_radius(
        envelope / 2 + self._calibration.tip_radius_m)
    return theta / self._calibration.theta_max_rad

  def begin(self, time_s, object_width_m):
    """Starts closing on a payload W_o wide."""
    self._s_preshape = self.preshape_fraction(object_width_m)
    self._s_start = min(self._open_s(time_s), self._s_preshape)
    self._start_time_s = time_s
    self._last_time_s = time_s
    self._s = self._s_start
    self._held_since_s = None
    self._lost_since_s = None
    self._release = None
    self._contacts = 0
    self._s_at_contacts = self._s
    self.status = 'closing'

  def command(self, time_s, tip_forces_n):
    """The morph command theta_m (rad) for this step."""
    p = self._parameters
    theta_max = self._calibration.theta_max_rad
    if self.status == 'open':
      self._s = self._open_s(time_s)
      return float(theta_max * self._s)
    check = check_grasp(tip_forces_n, p)
    self._last_check = check
    dt_s, self._last_time_s = time_s - self._last_time_s, time_s
    self._force_n += (check.total_force_n - self._force_n) * min(
        1.0, dt_s / p.force_filter_s)
    if self.status == 'closing':
      self._close(time_s, dt_s, check)
    elif self.status == 'holding':
      self._hold(time_s, dt_s, check, tip_forces_n)
    return float(theta_max * self._s)

  def _close(self, time_s, dt_s, check):
    p = self._parameters
    elapsed = time_s - self._start_time_s
    if elapsed < p.preshape_time_s:
      self._s = self._s_start + (self._s_preshape - self._s_start) * _ease(
          elapsed / p.preshape_time_s)
      return
    self._s = max(self._s, self._s_preshape)
    if check.passed:
      self._held_since_s = (time_s if self._held_since_s is None
                            else self._held_since_s)
      if time_s - self._held_since_s >= p.hold_time_s:
        self.status = 'holding'
        self._force_n = check.total_force_n
    else:
      self._held_since_s = None
      self._s = min(1.0, self._s + p.squeeze_rate_rad_s
                    / self._calibration.theta_max_rad * dt_s)
    fully_closed = self._s >= 1.0 and self._held_since_s is None
    if self.status == 'closing' and (fully_closed or self._stalled(check)
                                     or elapsed > p.time_limit_s):
      self.status = 'failed'

  def _stalled(self, check):
    """Whether the members have closed `stall_closing_rad` since the last
    pad joined, with some but not all of them touching."""
    p = self._parameters
    if check.contacts != self._contacts:
      self._contacts, self._s_at_contacts = check.contacts, self._s
    closed_rad = (self._s - self._s_at_contacts) * (
        self._calibration.theta_max_rad)
    return (0 < check.contacts < p.contacts_required
            and self._held_since_s is None
            and closed_rad >= p.stall_closing_rad)

  def _hold(self, time_s, dt_s, check, tip_forces_n):
    p = self._parameters
    if not still_held(tip_forces_n, p):
      self._lost_since_s = (time_s if self._lost_since_s is None
                            else self._lost_since_s)
      if time_s - self._lost_since_s >= p.slip_confirm_s:
        self.status = 'slipped'
      return
    self._lost_since_s = None
    step = p.regulate_rate_rad_s / self._calibration.theta_max_rad * dt_s
    if self._force_n < check.min_force_n:
      self._s = min(1.0, self._s + step)
    elif self._force_n > p.grip_band_ratio * check.min_force_n:
      self._s = max(self._s_preshape, self._s - step)

  def release(self, time_s):
    """Opens, over `release_time_s`, to the open fraction."""
    self._release = (time_s, self._s)
    self.status = 'open'

  def _open_s(self, time_s):
    if self._release is None:
      return self._open_fraction
    start_s, from_s = self._release
    tau = (time_s - start_s) / self._parameters.release_time_s
    if tau >= 1.0:
      self._release = None
      return self._open_fraction
    return from_s + (self._open_fraction - from_s) * _ease(tau)
