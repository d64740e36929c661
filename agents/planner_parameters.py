"""The mission planner's parameters: heights, speeds, timings and limits.

Apart from `planner.py` so that the phases read on their own; every wait's
limit is here (see `planner.WAIT_REASONS`).
"""

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class PlannerParameters:
  """Heights, speeds and timings of the mission, in one place."""
  # Paper, Table I: nominal flight height.
  flight_height_m: float = 1.5
  alignment_height_m: float = 1.2
  max_speed_m_s: float = 1.0
  max_accel_m_s2: float = 1.0
  max_vertical_speed_m_s: float = 0.6
  max_vertical_accel_m_s2: float = 0.8
  carry_speed_m_s: float = 0.8
  carry_accel_m_s2: float = 0.6
  # The scouting circle of the paper, r_s and w_s.
  scouting_radius_m: float = 0.3
  min_scouting_radius_m: float = 0.05
  # Keep the open members this far from the barrier while scouting.
  barrier_clearance_m: float = 0.1
  survey_back_off_m: float = 0.6
  scouting_omega_rad_s: float = 2 * np.pi / 5.0
  scouting_min_time_s: float = 2.0
  scouting_max_turns: float = 1.5
  # Circles flown (the first and re-surveys) before giving up on the payload.
  max_surveys: int = 2
  # A payload the wind has rolled away: after a circle that found nothing,
  # circles centred further downwind (the estimator's external force), a
  # step at a time. From 1.5 m the down camera (70 deg) sees 1 m to each
  # side, the circle adds 0.3 m: steps of 1.2 m leave little gap between
  # views.
  search_step_m: float = 1.2
  max_search_steps: int = 4
  # The hall's walls (the site plan): 3 m either side of its axis, the
  # west one at x = -1.5 m. The circle stays clear of them by its radius,
  # the open members' reach and this margin.
  hall_half_width_m: float = 3.0
  hall_west_x_m: float = -1.5
  search_wall_margin_m: float = 0.3
  # Steady wind acceleration (m/s^2) below this names no direction. Harsh
  # winds read 0.4 to 1.3; the estimator's external force also holds model
  # errors: one realistic flight read 0.3 to 0.55 pointing about 70 deg away
  # from where its payload rolled (the search then finds nothing, and
  # refuses later than it would have).
  min_wind_accel_m_s2: float = 0.3
  # The time constant (s) of the mean over which the wind is judged.
  wind_mean_time_s: float = 5.0
  # A payload that moves (rolled by the wind, pushed by a member) is
  # followed: its own frames of the last `motion_window_s` (the down camera
  # gives 2.5 a second; at least `motion_min_frames` of them over
  # `motion_min_span_s`) fit its velocity. Faster than
  # `payload_moving_speed_m_s` (about three sigmas of that fit, from 1 cm
  # frames over a second) it is not descended on: the vehicle moves over
  # where it will be `follow_lead_s` later, or waits over it, until it
  # stops; at rest but farther than `follow_distance_m` from below the
  # vehicle, it is aligned over again. At most `max_follows` such moves.
  motion_window_s: float = 2.0
  motion_min_frames: int = 3
  motion_min_span_s: float = 0.7
  payload_moving_speed_m_s: float = 0.03
  follow_lead_s: float = 1.5
  max_follow_lead_m: float = 0.5
  follow_distance_m: float = 0.15
  # At rest up to `descend_aside_m` from below (farther than
  # `follow_distance_m`), it is gone down to on a slant from where the
  # vehicle hovers, with no move over it first (`search._descend_aside`).
  descend_aside_m: float = 0.25
  follow_wait_s: float = 3.0
  max_follows: int = 12
  # Slower than `catch_speed_m_s`, a payload rolling under a descent is
  # caught rather than left: the descent goes on, aimed where its frames
  # put it `catch_lead_s` on (more lead overshot cylinders that stopped
  # again), if that lies within `catch_distance_m` of the goal; farther
  # than `catch_reaim_m`, the goal is moved there, within the speed limits
  # and at least `catch_reaim_s`, at most `max_catch_aims` times (then it
  # stays). Faster rollers (one realistic cylinder sped up to 0.22 m/s)
  # are left and followed.
  catch_speed_m_s: float = 0.12
  catch_lead_s: float = 0.3
  catch_distance_m: float = 0.2
  catch_reaim_m: float = 0.04
  catch_reaim_s: float = 0.8
  max_catch_aims: int = 6
  # Lost from view (no frame of it within `motion_window_s`), or not found
  # by a circle: a survey from `survey_height_m`, where the down camera
  # (70 deg by 86 deg) sees 1.7 m by 2.3 m to each side, over where it was
  # going; what is found there must match the payload's size (within
  # `survey_width_tolerance_frac`) and shape as it was seen before.
  # `survey_look_s` of frames at most, `max_payload_surveys` surveys. Over
  # where it was, the alignment waits `lost_after_s` for a frame first.
  lost_after_s: float = 1.5
  survey_height_m: float = 2.5
  survey_look_s: float = 2.5
  survey_width_tolerance_frac: float = 0.35
  max_payload_surveys: int = 2
  # A step: the move there and the circle's first frames (2 s); then, over
  # the payload found, aligning and going down to it.
  search_step_s: float = 5.0
  align_and_descend_s: float = 5.0
  # How well a payload must be known, over how many agreeing frames: to
  # leave the circle, and then, from above it, to descend.
  localized_detections: int = 4
  localized_sigma_m: float = 0.01
  localized_width_sigma_frac: float = 0.04
  localized_shape_agreement: float = 0.75
  alignment_settle_s: float = 0.8
  # Waiting over the payload for that: at most this long, then a look from
  # lower (depth noise falls with the square of range), then a re-survey.
  alignment_max_wait_s: float = 4.0
  alignment_looks: int = 2
  look_lower_by_m: float = 0.2
  payload_window: int = 6
  passage_view_distance_m: float = 1.2
  # A view this close to the centre line is as good as on it: closer than
  # the pose estimate's drift between two views (5 cm in harsh conditions),
  # so it does not chase its own estimate.
  passage_view_tolerance_m: float = 0.05
  passage_search_back_off_m: float = 0.5
  passage_settle_s: float = 0.8
  passage_detections: int = 3
  passage_sigma_m: float = 0.01
  # Waiting for the passage: at most this long per look, and this many
  # looks (each from a little nearer), then a refusal.
  passage_max_wait_s: float = 8.0
  passage_looks: int = 3
  passage_look_closer_m: float = 0.2
  passage_window: int = 8
  # The passage is taken as narrower than seen by this many of its sigmas.
  passage_width_sigmas: float = 1.0
  # Each side keeps at least this many of the vehicle's lateral sigmas in
  # the passage (`lateral_hold_sigma_m`, set by the agent), when more than
  # the grasp parameters' delta_p: a passage it cannot hold its line
  # through is refused, not tried.
  passage_hold_sigmas: float = 2.0
  # The drop zone's marker, looked for from beside the zone (the carried
  # payload hides the floor below), from either side in turn.
  marker_look_offset_m: float = 0.6
  marker_detections: int = 2
  marker_sigma_m: float = 0.02
  marker_max_wait_s: float = 3.0
  # The tips meet the payload this fraction of its height above the floor:
  # below the middle, so the members cage it from underneath.
  contact_height_fraction: float = 0.35
  release_clearance_m: float = 0.02
  # A carried cylinder is turned to lie along the wind where the wind's
  # mean acceleration reads at least this (m/s^2); below, its direction is
  # not trusted and the yaw is kept.
  release_wind_accel_m_s2: float = 0.1
  # Better than the circles' mean: the external acceleration over the
  # hovers (the reference slower than `hover_speed_m_s`), once they add up
  # to `wind_hover_s`, where it reads at least `min_hover_wind_accel_m_s2`
  # (a calm day reads the estimator's model errors, under 0.1).
  hover_speed_m_s: float = 0.05
  wind_hover_s: float = 2.0
  min_hover_wind_accel_m_s2: float = 0.15
  release_open_s: float = 0.8
  # Low over the zone, the payload is brought over the marker's centre
  # (where there is a marker to see): settled this long, then frames of the
  # two together, this many agreeing to this sigma, at most this long; a
  # move when it is off by more than the tolerance, at most so many moves.
  # The payload sways in the cage by about 2 cm, and a move sets it
  # swaying: a smaller offset is left alone.
  placement_settle_s: float = 0.5
  placement_detections: int = 4
  # The marker's centre as the match's sigma tells it (a weak match: 2-4
  # cm a frame, though frames agree within millimetres).
  placement_sigma_m: float = 0.02
  # The marker is looked for this far around where it was seen from beside:
  # the pose estimate's drift since, and that look's error.
  placement_search_m: float = 0.08
  placement_max_wait_s: float = 2.0
  placement_tolerance_m: float = 0.03
  max_placement_moves: int = 1
  # Farther than this is more than the payload's place in the cage and the
  # pose's drift explain (half the zone's radius): not acted on.
  max_placement_move_m: float = 0.15
  exit_distance_m: float = 1.0
  max_grasp_attempts: int = 3
  # A grasp that failed with some pads untouched: the tendon's tension stops
  # the free members short of a payload lying off the cage's centre, so the
  # next descent aims this much further from the untouched side, up to
  # `max_aim_correction_m` in all (the hub sat 3-5 cm off in the failed
  # realistic grasps, where the down camera's fix of the payload was off).
  aim_correction_step_m: float = 0.03
  max_aim_correction_m: float = 0.06
  # What the rest of a mission takes, for the brief's time limit (as flown
  # in paper and random missions): another grasp (a set-down or a look
  # from above, a descent, the close) 9 s; from the grasp to the exit 24 s,
  # and 7 s more where the zone's marker is looked for and the payload
  # brought over it; placing a payload again 18 s. A refusal
  # is safe: it sets down, rises and lands, in 8 s.
  grasp_again_s: float = 9.0
  grasp_to_exit_s: float = 24.0
  marker_placement_s: float = 7.0
  place_again_s: float = 18.0
  landing_s: float = 8.0
  # The time budget (`budget`): a refusal's landing, estimated from its
  # moves to its site (worked out again this often), must end this long
  # before the limit; no landing takes longer than `max_landing_s`. The
  # nominal rest of a mission near its end, as flown: from beyond the
  # passage to the exit 9 s (`marker_placement_s` more for the marker); low
  # over the zone, the marker servo's look, move and settle 3.6-3.9 s
  # (realistic random missions traced), the settle look that sees the
  # payload at rest 1.2 s, the exit's way to the task's exit distance 1.4 s.
  landing_site_every_s: float = 1.0
  landing_margin_s: float = 1.0
  max_landing_s: float = 20.0
  release_to_exit_s: float = 9.0
  placement_servo_s: float = 4.0
  settle_seen_s: float = 1.5
  exit_s: float = 1.4
  # A relay leg's take-off, approach and scouting, to its first look from
  # above (some 11 s under ideal, as flown).
  leg_search_s: float = 10.0
  # The trial lift raises the payload this little (a drop from there is a
  # set-down, and the task counts a payload as lifted from 5 cm) and holds
  # `carry_check_s` while the tips and the thrust confirm the load.
  trial_lift_m: float = 0.02
  carry_check_s: float = 1.0
  # The altitude loop must carry at least this much beyond the bare
  # vehicle; a lighter load cannot be told from its wander.
  min_carried_mass_kg: float = 0.08
  # The zone marker's radius (the brief's standard zone), less a margin for
  # the down camera's error: a payload seen beyond it is placed again.
  drop_zone_radius_m: float = 0.3
  drop_zone_margin_m: float = 0.05
  max_placements: int = 2
  # Looking for it at rest after the release: this many agreeing frames,
  # at most this long per look, two looks.
  settle_detections: int = 3
  settle_look_s: float = 3.0
  settle_turn_s: float = 1.5  # The turn by 45 degrees between the looks.
  # Farther than this from the zone it may lie near the barrier, which the
  # cameras do not see from here: it is not fetched.
  max_replace_distance_m: float = 1.0
  # How long (s) a phase may wait, once its motion has ended, for what it
  # waits for: longer than the phase's own waits before it looks again
  # (alignment_max_wait_s, passage_max_wait_s, marker_max_wait_s); the
  # others wait for nothing but settle times shorter than
  # `phase_wait_limit_s`.
  alignment_wait_limit_s: float = 6.0
  grasp_wait_limit_s: float = 8.0
  transport_wait_limit_s: float = 10.0
  release_wait_limit_s: float = 6.0
  settle_wait_limit_s: float = 6.0
  phase_wait_limit_s: float = 3.0
  max_payload_width_m: float = 0.30  # Wider than this: too big for the cage.
  landing_offset_m: float = 0.9  # Land this far short of the payload.
  landed_height_margin_m: float = 0.03
