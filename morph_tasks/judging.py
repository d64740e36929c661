"""How the transport task judges each payload's delivery, from ground truth.

One `PayloadJudge` per payload follows it through its stages (lifted, in
and through the passages, released, at rest in the zone, left by the
vehicle) from the simulator's contacts and positions, never from the
agent's beliefs (SPEC.md section 5). The task judges the vehicle itself
(crashes, physics) and, with several payloads, whether the vehicle has
left all of them at rest in the zone (`episode.RelayProgress`).
"""

import math

import mujoco
import numpy as np

from morph_tasks import barriers
from morph_tasks.episode import Progress


class PayloadJudge:
  """One payload's progress: its contacts, its passages, its stages.

  The thresholds are the task's (see `Transport`); `index` is the
  payload's place in the delivery order, which names its columns in the
  episode log (`log_column`).
  """

  def __init__(self, payload, drop_zone, index, lifted_clearance_m,
               at_rest_speed_m_s, exit_distance_m, drop_speed_m_s):
    self.payload = payload
    self.index = index
    self._drop_zone = drop_zone
    self._lifted_clearance_m = lifted_clearance_m
    self._at_rest_speed_m_s = at_rest_speed_m_s
    self._exit_distance_m = exit_distance_m
    self._drop_speed_m_s = drop_speed_m_s
    self._velocity = np.zeros(6)
    self._wrench = np.zeros(6)
    self.progress = Progress()
    self.passages = None
    self.position = None
    self.airborne = False
    self.contacts = None

  def initialize_episode(self, openings):
    """A fresh progress, and the openings as the walls stand this episode."""
    self.progress = Progress()
    self.passages = barriers.Passages(openings)

  def bind(self, physics, vehicle_body_id, vehicle_geom_ids, floor_geom_id):
    """Binds the ids of a compiled model; returns the payload's geom id."""
    self._vehicle_body_id = vehicle_body_id
    self.geom_id = int(physics.bind(self.payload.geom).element_id)
    payload, floor = [self.geom_id], [floor_geom_id]
    self._floor_pairs = pair_set(payload, floor)
    self._vehicle_pairs = pair_set(payload, vehicle_geom_ids)
    self.reach_m = float(physics.model.geom_rbound[self.geom_id])
    return self.geom_id

  # -- Each control step ----------------------------------------------------

  def observe(self, physics, contact_pairs):
    """Reads this step's truth; returns this payload's log columns."""
    data = physics.data.ptr
    self.position = data.geom_xpos[self.geom_id].copy()
    self.contacts = dict(
        floor=not self._floor_pairs.isdisjoint(contact_pairs),
        vehicle=not self._vehicle_pairs.isdisjoint(contact_pairs))
    self.airborne = (self.position[2] > self.payload.resting_height_m
                     + self._lifted_clearance_m
                     and not self.contacts['floor'])
    grip_force_n = (self._grip_force_n(physics, contact_pairs)
                    if self.contacts['vehicle'] else 0.0)
    return {self.column('payload'): self.position,
            self.column('payload_held'): self.contacts['vehicle'],
            self.column('payload_airborne'): self.airborne,
            self.column('grip_force_n'): grip_force_n}

  def column(self, name):
    return log_column(name, self.index)

  def _grip_force_n(self, physics, contact_pairs):
    """Sum of the normal forces between the payload and the vehicle.

    After the legacy step (mj_step2, then mj_step1) `data.contact` lists this
    state's contacts but `efc_force` still holds the forces solved for the
    previous state's, so the two do not match. Solving the constraints for
    this state makes them agree. The next mj_step2 recomputes every field
    this solve writes (with the new controls), warm-started from
    `qacc_warmstart`, which it leaves alone, so the trajectory stays bit for
    bit the same (tests/test_judging.py). Only while the payload touches the
    vehicle: once a control step, not every physics step.
    """
    model, data = physics.model.ptr, physics.data.ptr
    mujoco.mj_fwdActuation(model, data)
    mujoco.mj_fwdAcceleration(model, data)
    mujoco.mj_fwdConstraint(model, data)
    total = 0.0
    for i, pair in enumerate(contact_pairs):
      if pair not in self._vehicle_pairs:
        continue
      mujoco.mj_contactForce(model, data, int(i), self._wrench)
      total += self._wrench[0]
    return float(total)

  def velocity(self, physics):
    """The payload's linear velocity (m/s, world frame)."""
    mujoco.mj_objectVelocity(physics.model.ptr, physics.data.ptr,
                             mujoco.mjtObj.mjOBJ_GEOM, self.geom_id,
                             self._velocity, 0)
    return self._velocity[3:]

  def update(self, physics, com, vehicle_stable):
    """Advances this payload's stages after `observe`.

    `vehicle_stable`: whether the vehicle is level, high and slow enough to
    have left (the task's exit thresholds).
    """
    progress, contacts = self.progress, self.contacts
    if progress.failed:
      return
    if self.passages.outside(self.position):
      progress.failure_reason = 'bypassed_passage'
      return
    airborne = self.airborne
    if airborne and contacts['vehicle']:
      progress.lifted = True
    if (progress.lifted and not progress.through_passage
        and not contacts['vehicle']
        and self._left_the_cage(physics, airborne)):
      progress.failure_reason = 'payload_dropped'
      return
    if progress.lifted and not progress.through_passage:
      self.passages.advance(progress, self.position[0], airborne)
    if progress.through_passage and not contacts['vehicle']:
      progress.released = True
    in_zone = self._drop_zone.inside(self.payload.geom)
    at_rest = (progress.released and contacts['floor']
               and not contacts['vehicle']
               and math.hypot(*self.velocity(physics))
               < self._at_rest_speed_m_s)
    progress.at_rest_in_zone = bool(progress.released and in_zone and at_rest)
    if (progress.at_rest_in_zone and not progress.exited
        and self.left_by(com) and vehicle_stable):
      progress.exited = True
      progress.success_time_s = float(physics.data.ptr.time)

  def left_by(self, com):
    """Whether the vehicle (centre of mass `com`) is far enough away."""
    return math.hypot(com[0] - self.position[0],
                      com[1] - self.position[1]) > self._exit_distance_m

  def _left_the_cage(self, physics, airborne):
    """Whether the payload, out of contact with the vehicle, is down or
    falling away from it."""
    if self.contacts['floor'] or not airborne:
      return True
    vehicle_vz = physics.data.ptr.cvel[self._vehicle_body_id, 5]
    return self.velocity(physics)[2] < vehicle_vz - self._drop_speed_m_s

  def shaping(self, com):
    """Progress in [0, 1) within this payload's current stage."""
    drop_x, drop_y = self._drop_zone.xy_m
    payload = self.position
    apart = math.hypot(com[0] - payload[0], com[1] - payload[1])
    stage = self.progress.stage
    if stage == 0:  # Bring the vehicle over the payload.
      return 0.9 * math.exp(-apart)
    if stage in (1, 2):  # Carry it toward and through the passages.
      target = self.passages.last_exit_x_m
      return 0.9 * math.exp(-max(0.0, target - payload[0]))
    if stage in (3, 4):  # Put it into the zone.
      return 0.9 * math.exp(-math.hypot(payload[0] - drop_x,
                                        payload[1] - drop_y))
    return 0.9 * min(1.0, apart / self._exit_distance_m)


def log_column(name, index):
  """Payload `index`'s name for a log column: the first payload's is plain,
  so one-payload logs read as they always have."""
  return name if index == 0 else f'{name}_{index}'


class StateViews:
  """Views into one MjData of what the task's hooks read every step.

  A view reads the current state. Making one (what `data.xpos` and the
  other MjData attributes do at each access) costs more than most of the
  reads, several times a step; these are made once per MjData. `hub`,
  `com`, `xmat` and `cvel` are the vehicle body's rows.
  """

  def __init__(self, data, vehicle_body_id):
    self.data = data
    self.hub = data.xpos[vehicle_body_id]
    self.com = data.subtree_com[vehicle_body_id]
    self.xmat = data.xmat[vehicle_body_id]
    self.cvel = data.cvel[vehicle_body_id]
    self.geom_xpos = data.geom_xpos
    self.site_xpos = data.site_xpos
    self.qpos = data.qpos
    self.ctrl = data.ctrl
    self.warnings = data.warning.number  # As dm_control's Physics keeps it.


def pair_set(a_ids, b_ids):
  """Every (geom, geom) pair with one in a and the other in b, both orders."""
  pairs = {(int(a), int(b)) for a in a_ids for b in b_ids}
  return frozenset(pairs | {(b, a) for a, b in pairs})


def contact_pairs(physics):
  """The (geom1, geom2) of each active contact, as a list of tuples."""
  return list(map(tuple, physics.data.ptr.contact.geom.tolist()))
