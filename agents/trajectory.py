"""Smooth references planned ahead in time: quintic segments and the scouting circle.

Each segment is fixed when it is planned, from the previous segment's end
state, so the reference never follows the vehicle's measured position
(SPEC.md section 5).
"""

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class State:
  """A reference sample: position, velocity, acceleration (world, SI) and yaw."""
  position: np.ndarray
  velocity: np.ndarray
  acceleration: np.ndarray
  yaw_rad: float = 0.0


def rest(position, yaw_rad=0.0):
  position = np.asarray(position, float)
  return State(position, np.zeros(3), np.zeros(3), float(yaw_rad))


def _quintic_coefficients(p0, v0, a0, p1, v1, a1, duration):
  """Coefficients c0..c5 (rows) of p(t) = sum c_k t^k meeting both ends."""
  t = duration
  c0, c1, c2 = p0, v0, a0 / 2
  m = np.array([[t ** 3, t ** 4, t ** 5],
                [3 * t ** 2, 4 * t ** 3, 5 * t ** 4],
                [6 * t, 12 * t ** 2, 20 * t ** 3]])
  rhs = np.stack([p1 - (c0 + c1 * t + c2 * t ** 2), v1 - (c1 + 2 * c2 * t),
                  a1 - 2 * c2])
  c3, c4, c5 = np.linalg.solve(m, rhs)
  return np.stack([c0, c1, c2, c3, c4, c5])


class Quintic:
  """From a reference state to rest at a goal, minimum-jerk in time."""

  def __init__(self, start, goal_position, start_time_s, duration_s,
               goal_yaw_rad=None):
    self.start_time_s = float(start_time_s)
    self.duration_s = float(duration_s)
    goal_position = np.asarray(goal_position, float)
    goal_yaw = start.yaw_rad if goal_yaw_rad is None else goal_yaw_rad
    # Yaw rides as a fourth coordinate, along the shortest way round.
    goal_yaw = start.yaw_rad + _wrap(goal_yaw - start.yaw_rad)
    p0 = np.append(start.position, start.yaw_rad)
    v0 = np.append(start.velocity, 0.0)
    a0 = np.append(start.acceleration, 0.0)
    p1 = np.append(goal_position, goal_yaw)
    coefficients = _quintic_coefficients(p0, v0, a0, p1, np.zeros(4),
                                         np.zeros(4), self.duration_s)
    # Per coordinate, as floats: `sample` evaluates its polynomials on
    # Python floats, elementwise the same arithmetic as numpy's on 4-vectors
    # at a fraction of the calls.
    self._coordinates = coefficients.T.tolist()
    self.goal = rest(goal_position, goal_yaw)

  @property
  def end_time_s(self):
    return self.start_time_s + self.duration_s

  def sample(self, time_s):
    t = min(max(time_s - self.start_time_s, 0.0), self.duration_s)
    p, v, a = [], [], []
    for c0, c1, c2, c3, c4, c5 in self._coordinates:
      p.append(c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * c5)))))
      v.append(c1 + t * (2 * c2 + t * (3 * c3 + t * (4 * c4 + t * 5 * c5))))
      a.append(2 * c2 + t * (6 * c3 + t * (12 * c4 + t * 20 * c5)))
    return State(np.array(p[:3]), np.array(v[:3]), np.array(a[:3]),
                 float(p[3]))


def duration_for(distance_m, max_speed_m_s, max_accel_m_s2, minimum_s=1.0):
  """A quintic's time for a rest-to-rest move within speed and accel limits.

  Its peak speed is 1.875 d / T and its peak acceleration 5.77 d / T^2.
  """
  return max(minimum_s, 1.875 * distance_m / max_speed_m_s,
             np.sqrt(5.774 * distance_m / max_accel_m_s2))


def straight(start, goal, time_s, max_speed_m_s, max_accel_m_s2,
             yaw_rad=None):
  """A rest-to-rest quintic from `start` (a State) to `goal` (x, y, z)
  beginning at `time_s`, within the speed and acceleration limits, at
  least 1.5 s long; turning to `yaw_rad` on the way (None: keeping it)."""
  distance = float(np.linalg.norm(np.asarray(goal) - start.position))
  return Quintic(start, goal, time_s,
                 duration_for(distance, max_speed_m_s, max_accel_m_s2,
                              minimum_s=1.5),
                 goal_yaw_rad=yaw_rad)


class ScoutingCircle:
  """The paper's x_r = x_o + r_s sin(w_s t), y_r = y_o + r_s cos(w_s t).

  The angular speed ramps up from rest over `ramp_s`, so the reference
  leaves (x_o, y_o + r_s) smoothly; the phase is w_s (t - ramp_s / 2) after.
  """

  def __init__(self, centre_xy, radius_m, omega_rad_s, height_m,
               start_time_s, ramp_s=1.5, yaw_rad=0.0):
    self.centre_xy = np.asarray(centre_xy, float)
    self.radius_m = float(radius_m)
    self.omega_rad_s = float(omega_rad_s)
    self.height_m = float(height_m)
    self.start_time_s = float(start_time_s)
    self.ramp_s = float(ramp_s)
    self.yaw_rad = float(yaw_rad)

  def sample(self, time_s):
    t = max(time_s - self.start_time_s, 0.0)
    w, ramp = self.omega_rad_s, self.ramp_s
    if t < ramp:  # Angular speed rising linearly from 0 to w.
      phase, rate, rate_dot = w * t ** 2 / (2 * ramp), w * t / ramp, w / ramp
    else:
      phase, rate, rate_dot = w * (t - ramp / 2), w, 0.0
    r = self.radius_m
    s, c = np.sin(phase), np.cos(phase)
    position = np.array([self.centre_xy[0] + r * s,
                         self.centre_xy[1] + r * c, self.height_m])
    velocity = np.array([r * c * rate, -r * s * rate, 0.0])
    acceleration = np.array([-r * s * rate ** 2 + r * c * rate_dot,
                             -r * c * rate ** 2 - r * s * rate_dot, 0.0])
    return State(position, velocity, acceleration, self.yaw_rad)

  def turns(self, time_s):
    """How many turns of the circle have been flown."""
    t = max(time_s - self.start_time_s, 0.0)
    w, ramp = self.omega_rad_s, self.ramp_s
    phase = w * t ** 2 / (2 * ramp) if t < ramp else w * (t - ramp / 2)
    return phase / (2 * np.pi)


class Hold:
  """Stay at rest at a state."""

  def __init__(self, state, start_time_s):
    self.goal = rest(state.position, state.yaw_rad)
    self.start_time_s = float(start_time_s)
    self.duration_s = 0.0

  @property
  def end_time_s(self):
    return self.start_time_s

  def sample(self, time_s):
    del time_s
    return self.goal


def _wrap(angle_rad):
  return (angle_rad + np.pi) % (2 * np.pi) - np.pi
