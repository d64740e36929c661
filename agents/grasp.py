"""The morphology-adaptive grasp: theta_m = theta_max s(t), force-checked.

The paper's relations, each a pure function here:
  W_d = min(W_open, W_p - 2 delta_p)      desired footprint width
  W_g = W_o + 2 delta_g                   desired grasp envelope
  F_g = sum_i F_i, F_min <= F_g <= F_max  the force check
  F_min >= m_p g / (mu N_c)               per contact, so F_g >= m_p g / mu
  M_F = F_g - F_min                       the margin, logged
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


class GraspController:
  """Closes the members on a payload until the force check holds.

  The morph command is theta_m = theta_max s(t): s rises quickly to the
  pre-shape that puts the tips on the envelope W_g, then slowly, until the
  force check holds for `hold_time_s`. If s reaches 1 without that, the
  grasp has failed and the planner re-aligns and retries.
  """

  def __init__(self, calibration, parameters=GraspParameters()):
    self._calibration = calibration
    self._parameters = parameters
    self.reset()

  def reset(self):
    self._start_time_s = None
    self._s = 0.0
    self._s_preshape = 0.0
    self._held_since_s = None
    self._last_check = None
    self._last_time_s = None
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

  def begin(self, time_s, object_width_m):
    """Starts closing on a payload W_o wide."""
    envelope = desired_grasp_envelope(object_width_m, self._parameters.delta_g_m)
    theta = self._calibration.theta_for_tip_radius(
        envelope / 2 + self._calibration.tip_radius_m)
    self._s_preshape = theta / self._calibration.theta_max_rad
    self._start_time_s = time_s
    self._last_time_s = time_s
    self._s = 0.0
    self._held_since_s = None
    self.status = 'closing'

  def command(self, time_s, tip_forces_n):
    """The morph command theta_m (rad) for this step."""
    p = self._parameters
    theta_max = self._calibration.theta_max_rad
    if self.status == 'open':
      return 0.0
    check = check_grasp(tip_forces_n, p)
    self._last_check = check
    dt_s, self._last_time_s = time_s - self._last_time_s, time_s
    if self.status == 'closing':
      elapsed = time_s - self._start_time_s
      if elapsed < p.preshape_time_s:
        # Smooth pre-shape (cubic ease-in/out) up to the envelope.
        tau = elapsed / p.preshape_time_s
        self._s = self._s_preshape * (3 * tau ** 2 - 2 * tau ** 3)
        return float(theta_max * self._s)
      self._s = max(self._s, self._s_preshape)
      if check.passed:
        self._held_since_s = (time_s if self._held_since_s is None
                              else self._held_since_s)
        if time_s - self._held_since_s >= p.hold_time_s:
          self.status = 'holding'
      else:
        self._held_since_s = None
        self._s = min(1.0, self._s + p.squeeze_rate_rad_s / theta_max * dt_s)
        if self._s >= 1.0:
          self.status = 'failed'
    return float(theta_max * self._s)

  def release(self):
    self.status = 'open'
    self._s = 0.0
