"""Convoy mode: weave behind the target between two lines at ±q, THESIS §9 (3.64)–(3.88), Fig 3.7.

The weave's geometry (lines at ±q = r(1 − cos α), the gap-holding chord angle sin α/α = ρ, its
period, entry gap and predicted deviation) is `tracking.weave`; here: flying it and capturing it.

Adaptive law (3.76)–(3.88), sign derived. dΔL/dα = 4r(ρ − cos α) > 0 at the root (tan α > α), so a
UAV too far behind (ΔR > 0) needs a smaller α (a straighter weave advances faster). The thesis
asks the next period's gap change to cancel the measured error, ΔL(α_{i+1}) = −ΔR_i (3.76); taken
absolutely (solved exactly for α_{i+1} by Brent's method, its linearisation around α_i being (3.80)–(3.82):
Δα_i = −ΔR_i/(4r(ρ − cos α_i))) this is a proportional law on the gap. Applied as an increment
to α_i it would integrate and oscillate (measured: the gap swings 70–320 m for R_d = 141 m). Used
here: ΔL(α_{i+1}) = −(g·ΔR_i + g_I·ΣΔR) with g = 0.5 and a small integral g_I = 0.1 that absorbs a
wrong speed estimate, α clamped to [0.15, 3.0]; q_{i+1} = r(1 − cos α_{i+1}) (the exact form of
(3.86)). The distance measurement ΔR_i is the
time-mean UAV–target distance over the period just completed minus R_d — the same "nominal" as
Table 1 (docs/tracking.md) — taken at every arrival on l₊.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fwguide.compiled import (ALONG_PATH_SPEED, ALONG_TRACK, ALONG_TRACK_ERROR, AIRSPEED, COS_HEADING, COURSE_ERROR,
                              CROSS_TRACK, CROSS_TRACK_RATE, CURVATURE, HEADING, MOVING_PATH_RATE, PATH_COURSE,
                              PATH_COURSE_RATE, SIN_HEADING, WIND_EAST, WIND_NORTH, maximum, njit, sign, wrap)
from fwguide.paths.dubins import mod_two_pi
from fwguide.tracking import regulated
from fwguide.tracking.convoy_state import (ACTIVE, ALPHA, CIRCLING, CIRCULATION, CONVOY_SWITCHES, COURSE,
                                          DISTANCE_INTEGRAL, ENTRY_GAP, ERROR_SUM, FALL_BACK, GAP_INTEGRAL, JOIN,
                                          KEY_DEVIATION, KEY_ENTRY_GAP, KEY_RATIO, KEY_STANDOFF, OFFSET, P_ADAPTIVE_GAIN,
                                          P_INTEGRAL_GAIN, P_STANDOFF, P_SWITCH_FRACTION, P_SWITCH_MIN, P_THESIS,
                                          P_TURN_RADIUS, PERIOD_TIME, PERIODS, PHASE, PLAN_DEADLINE, PLAN_FINAL_TURN,
                                          PLAN_HEADING, PLAN_TURN, PREDICTED_DEVIATION, REFERENCE_COURSE, REGULATED,
                                          RENDEZVOUS, SETTLE_IN, SETTLE_OFFSET, SETTLE_OUT, SIDE, SPEED_RATIO,
                                          T_EAST, T_EAST_MPS, T_NORTH, T_NORTH_MPS, T_TURN_RATE, WEAVE, begin_weave_at,
                                          plan_course_error_at)
from fwguide.tracking.intercept import collision_course_at
from fwguide.tracking.loiter import loiter_errors_at
from fwguide.tracking.rendezvous import TWO_PI, rendezvous_plan_at
from fwguide.tracking.turns import heading_errors_at, landing_lateral_at, predicted_along_at, short_turn
from fwguide.tracking.weave import (chord_angle_at, chord_angle_for_gap_change_at, line_offset_at, memo_summary_at,
                                   ratio_key, weave_key, weave_period_at)

SWITCH_COURSE_RAD = math.radians(5.0)
CENTRE_LINE_BELOW_M = 2.0

PATTERNS = ("regulated", "thesis")
"""Convoy's patterns: the weave with its chord angle set every step from the gap error
(`tracking.regulated`), or the thesis's per-period adaptive weave and its capture (this module)."""
PLAN_ALIGNED_RAD = math.radians(3.0)
"""A rendezvous' first turn ends within this of the planned heading."""
PLAN_OVERRUN = 2.0
"""A rendezvous that has not handed over after this many times its planned duration (+ one
full turn) is abandoned for the line-following capture (a target that turned, a gust)."""
RENDEZVOUS_OPENING_FRACTION = 0.25
"""Plan a rendezvous when capture starts with the UAV flying away from the target through the air
faster than this share of v_a, and the target through the air at least RENDEZVOUS_MIN_SPEED_RATIO·v_a."""
RENDEZVOUS_MIN_SPEED_RATIO = 0.7
INTERCEPT_BEYOND_TURN_RADII = 3.0
"""JOIN closes on the entry point on the collision course while farther than R_d + this many r."""
NEAR_LINE_FRACTION, NEAR_LINE_MIN_M, NEAR_LINE_COURSE_RAD = 0.25, 5.0, math.radians(20.0)
"""Near the capture line, for the handover to the regulated weave: within max(q/4, 5 m) and 20°."""
SETTLE_TOLERANCE_FRACTION = 0.1
"""A capture-line arrival within this share of r of the entry gap begins the weave."""
SAFE_DISTANCE_FRACTION = 0.95
"""Fall back until the half turn lands no nearer to the target than this share of R_d."""
JOIN_DISTANCE_FRACTION = 0.9
"""Join directly where the capture line is reached no nearer to the target than this share of R_d
(the undershoot allowed from far starts is 0.15)."""
LANDING_MARGIN_FRACTION = 0.3
"""Fall back until the half turn lands this share of r ahead of the entry gap (an S-turn loses a
small excess cheaply; being behind costs (v_a − |u|) of catch-up)."""


@dataclass(frozen=True)
class ConvoyGeometry:
    """The weave and its capture. Everything is flown in the air mass: there the target moves at
    u = v_t − w, the lines run along û, and a line parallel to the target's motion is a fixed
    path, so the capture lines are flown exactly as a path (docs/tracking.md, "Capture").

    Capture, per UAV, on the side s of û the UAV is on; its capture line is the weave's line on
    that side (offset s·q); a_pred = a + r·(sin φ − ρφ) is where the UAV would be along the track
    once turned onto û at the full rate (a its along-track position, φ = |heading − course of û|):
    - JOIN: follow the capture line with the path-following Dubins law. On it, behind the entry
      gap g_e (the along-track gap of the ideal weave at a line arrival) the UAV catches up; within
      SETTLE_TOLERANCE_FRACTION·r of it the weave begins, at that phase; ahead of it, SETTLE.
    - SETTLE_OUT, SETTLE_IN: an S-turn out to the parallel line 2r(1 − cos θ) farther from the
      track and back (four arcs of θ, flown with the weave's surface), θ chosen so that it loses
      the excess, 4r(ρθ − sin θ) (3.70); then the arrival is judged again.
    - FALL_BACK, when joining would reach the capture line nearer than JOIN_DISTANCE_FRACTION·R_d
      to the target (the UAV beside or ahead of it): the loiter field on the circle through the
      entry point (`fall_back_radius_at`), backwards on the UAV's side, so the target overtakes at a
      safe distance; JOIN once a full-rate turn onto û would land within 0.5·r of a capture line,
      at most LANDING_MARGIN_FRACTION·r ahead of the entry gap and no nearer than
      SAFE_DISTANCE_FRACTION·R_d to the target (or once the UAV is r behind the entry gap).
    Far behind the entry point, JOIN closes on it on the collision course.
    """

    standoff_m: float | np.ndarray
    radius_m: float
    adaptive_gain: float = 0.5
    integral_gain: float = 0.1
    switch_band_fraction: float = 0.02
    switch_band_min_m: float = 0.5
    pattern: str = "regulated"
    """"regulated" (`tracking.regulated`) or "thesis" (the per-period adaptive weave and its capture)."""

    def __post_init__(self) -> None:
        if self.pattern not in PATTERNS:
            raise ValueError(f"convoy pattern = {self.pattern!r}: allowed: {', '.join(PATTERNS)}")


# The convoy's kernels: one UAV, column i of the blocks. P: the controller's parameters
# (convoy_state.PARAMETER_FIELDS), K: kinematics (compiled.KINEMATIC_ROWS), T: the target seen
# (convoy_state.TARGET_FIELDS), S: the state (convoy_state.STATE_FIELDS), E: errors (ERROR_ROWS).


@njit
def weave_summary_at(S: np.ndarray, W: np.ndarray, i: int, speed_ratio: float,
                     standoff_over_r: float) -> tuple[float, float]:
    """(g_e/r, predicted deviation) of the ideal weave (`weave.weave_entry_gap`,
    `weave.predicted_convoy_deviation`: the same rounded inputs), remembered per UAV for the last
    inputs, else looked up in the memo W (`weave.memo_summary_at`)."""
    speed_key, standoff_key = ratio_key(speed_ratio), weave_key(standoff_over_r)
    if S[KEY_RATIO, i] != speed_key or S[KEY_STANDOFF, i] != standoff_key:
        S[KEY_ENTRY_GAP, i], S[KEY_DEVIATION, i] = memo_summary_at(W, speed_key, standoff_key)
        S[KEY_RATIO, i], S[KEY_STANDOFF, i] = speed_key, standoff_key
    return S[KEY_ENTRY_GAP, i], S[KEY_DEVIATION, i]


@njit
def weave_geometry_at(P: np.ndarray, S: np.ndarray, W: np.ndarray, i: int, speed_ratio: float) -> None:
    """The weave's geometry for ρ (clipped to [0.001, 0.999]): α, q, g_e, the predicted deviation
    and the ρ they were built for."""
    ratio = min(max(speed_ratio, 1e-3), 0.999)
    radius, standoff = P[P_TURN_RADIUS, i], P[P_STANDOFF, i]
    alpha = chord_angle_at(ratio)
    entry, deviation = weave_summary_at(S, W, i, ratio, standoff / radius)
    S[ALPHA, i] = alpha
    S[OFFSET, i] = line_offset_at(alpha, radius)
    S[ENTRY_GAP, i] = entry * radius
    S[PREDICTED_DEVIATION, i] = deviation
    S[SPEED_RATIO, i] = ratio


@njit
def convoy_start_at(P: np.ndarray, S: np.ndarray, W: np.ndarray, i: int, speed_ratio: float,
                    target_course_rad: float) -> None:
    """A fresh convoy state for UAV i: JOIN on the right-hand line, the weave built for ρ."""
    for row in (DISTANCE_INTEGRAL, PERIOD_TIME, PERIODS, CONVOY_SWITCHES, ERROR_SUM, SETTLE_OFFSET, PLAN_HEADING,
                PLAN_TURN, PLAN_DEADLINE, GAP_INTEGRAL):
        S[row, i] = 0.0
    for row in (ACTIVE, SIDE, CIRCULATION, PLAN_FINAL_TURN):
        S[row, i] = 1.0
    S[PHASE, i] = float(JOIN)
    S[COURSE, i] = target_course_rad
    S[REFERENCE_COURSE, i] = target_course_rad
    weave_geometry_at(P, S, W, i, speed_ratio)


@njit
def frame_at(K: np.ndarray, T: np.ndarray, S: np.ndarray, i: int, north_m: float,
             east_m: float) -> tuple[float, float, float, float, float]:
    """(course of û, t̂, n̂, along-track a, lateral y) of UAV i relative to the target."""
    u_n, u_e = T[T_NORTH_MPS, i] - K[WIND_NORTH, i], T[T_EAST_MPS, i] - K[WIND_EAST, i]
    course_t = math.atan2(u_e, u_n) if math.hypot(u_n, u_e) > 0.1 else S[COURSE, i]
    t_n, t_e = math.cos(course_t), math.sin(course_t)
    d_n, d_e = north_m - T[T_NORTH, i], east_m - T[T_EAST, i]
    return course_t, t_n, t_e, d_n * t_n + d_e * t_e, -d_n * t_e + d_e * t_n


@njit
def far_behind_entry_at(P: np.ndarray, S: np.ndarray, i: int, along: float, lateral: float) -> bool:
    """Behind the entry point E on the UAV's capture line and farther from it than R_d +
    INTERCEPT_BEYOND_TURN_RADII·r: where JOIN closes on E on the collision course."""
    to_along, to_lateral = -S[ENTRY_GAP, i] - along, S[SIDE, i] * S[OFFSET, i] - lateral
    return to_along > 0.0 and math.hypot(to_along, to_lateral) > P[P_STANDOFF, i] + \
        INTERCEPT_BEYOND_TURN_RADII * P[P_TURN_RADIUS, i]


@njit
def air_circle_errors_at(K: np.ndarray, T: np.ndarray, E: np.ndarray, i: int, north_m: float, east_m: float,
                         radius_m: float, circulation: float) -> None:
    """The loiter field about the target in the air mass (target velocity u, no wind)."""
    airspeed = K[AIRSPEED, i]
    loiter_errors_at(radius_m, circulation, math.nan, north_m, east_m, airspeed * K[COS_HEADING, i],
                     airspeed * K[SIN_HEADING, i], T[T_NORTH, i], T[T_EAST, i], T[T_NORTH_MPS, i] - K[WIND_NORTH, i],
                     T[T_EAST_MPS, i] - K[WIND_EAST, i], T[T_TURN_RATE, i], airspeed, 0.0, 0.0, E, i)


@njit
def fall_back_radius_at(P: np.ndarray, S: np.ndarray, i: int) -> float:
    """The fall-back circle: through the weave's entry point, at least R_d."""
    return maximum(math.hypot(S[ENTRY_GAP, i], S[OFFSET, i]), P[P_STANDOFF, i])


@njit
def convoy_errors_at(P: np.ndarray, K: np.ndarray, T: np.ndarray, S: np.ndarray, E: np.ndarray, i: int,
                     north_m: float, east_m: float) -> None:
    """Column i of E: the errors to what the UAV flies now (weave line, capture line, S-turn line,
    the collision course to the entry point, the fall-back circle, the regulated weave's heading
    or its circle), in the air mass: course error = heading − course wanted. The target's course
    through the air is remembered (S[COURSE]) for when it stops."""
    course_t, t_n, t_e, along, lateral = frame_at(K, T, S, i, north_m, east_m)
    S[COURSE, i] = course_t
    phase, heading, airspeed = S[PHASE, i], K[HEADING, i], K[AIRSPEED, i]
    if phase == JOIN and far_behind_entry_at(P, S, i, along, lateral):
        # Far behind the entry point E, JOIN closes on E on the collision course (in the air
        # mass: E moves at u) rather than flying to the line first and then along it.
        to_along, to_lateral = -S[ENTRY_GAP, i] - along, S[SIDE, i] * S[OFFSET, i] - lateral
        speed_u = math.hypot(T[T_NORTH_MPS, i] - K[WIND_NORTH, i], T[T_EAST_MPS, i] - K[WIND_EAST, i])
        wanted = collision_course_at(to_along * t_n - to_lateral * t_e, to_along * t_e + to_lateral * t_n,
                                     speed_u * t_n, speed_u * t_e, airspeed, 0.0, 0.0)
        heading_errors_at(wanted, wrap(heading - wanted), airspeed, along, E, i)
    elif phase == RENDEZVOUS:
        heading_errors_at(course_t + S[PLAN_HEADING, i], plan_course_error_at(heading - course_t, S, i), airspeed,
                          along, E, i)
    elif phase == FALL_BACK:
        air_circle_errors_at(K, T, E, i, north_m, east_m, fall_back_radius_at(P, S, i), S[CIRCULATION, i])
    elif phase == CIRCLING:
        air_circle_errors_at(K, T, E, i, north_m, east_m, P[P_STANDOFF, i], S[CIRCULATION, i])
    elif phase == REGULATED:
        off_track = wrap(heading - course_t)
        ratio, radius = S[SPEED_RATIO, i], P[P_TURN_RADIUS, i]
        width = regulated.half_width_at(ratio, radius)
        error = regulated.anticipated_error_at(regulated.gap_error_at(along, lateral, P[P_STANDOFF, i], width),
                                               off_track, ratio, airspeed)
        relative = regulated.relative_heading_at(error, S[GAP_INTEGRAL, i], ratio, airspeed, S[ACTIVE, i], lateral,
                                                 width)
        heading_errors_at(course_t + relative, regulated.course_error_at(off_track, relative), airspeed, along, E, i)
    else:
        offset = S[OFFSET, i]
        if phase == WEAVE:
            line = 0.0 if offset < CENTRE_LINE_BELOW_M else S[ACTIVE, i] * offset
        else:
            line = S[SIDE, i] * (offset + S[SETTLE_OFFSET, i] if phase == SETTLE_OUT else offset)
        course_error = wrap(heading - course_t)
        E[CROSS_TRACK, i] = lateral - line
        E[CROSS_TRACK_RATE, i] = airspeed * math.sin(course_error)
        E[ALONG_PATH_SPEED, i] = airspeed * math.cos(course_error)
        E[COURSE_ERROR, i] = course_error
        E[PATH_COURSE, i] = course_t
        E[CURVATURE, i] = 0.0
        E[PATH_COURSE_RATE, i] = T[T_TURN_RATE, i]
        E[ALONG_TRACK, i] = along
        E[ALONG_TRACK_ERROR, i] = 0.0
        E[MOVING_PATH_RATE, i] = 0.0


@njit
def convoy_capture_at(P: np.ndarray, K: np.ndarray, T: np.ndarray, S: np.ndarray, i: int, north_m: float,
                      east_m: float) -> None:
    """Start capture for UAV i: the side of the track it is on; JOIN where the capture line is
    reached behind the entry gap, or behind the target no nearer to it than
    JOIN_DISTANCE_FRACTION·R_d (a_pred, less |u|/v_a of the way in beyond 2r; an S-turn then
    loses the rest), else FALL_BACK; near the entry point and opening fast, the quickest safe
    rendezvous instead (`tracking.rendezvous`: why)."""
    course_t, _, _, along, lateral = frame_at(K, T, S, i, north_m, east_m)
    u_n, u_e = T[T_NORTH_MPS, i] - K[WIND_NORTH, i], T[T_EAST_MPS, i] - K[WIND_EAST, i]
    airspeed = K[AIRSPEED, i]
    radius, standoff = P[P_TURN_RADIUS, i], P[P_STANDOFF, i]
    offset, entry_gap = S[OFFSET, i], S[ENTRY_GAP, i]
    ratio = min(math.hypot(u_n, u_e) / airspeed, 0.999)
    side = 1.0 if lateral >= 0.0 else -1.0
    off_track = wrap(K[HEADING, i] - course_t)
    predicted = predicted_along_at(along, abs(off_track), ratio, radius)
    predicted = predicted - ratio * max(abs(lateral - side * offset) - 2.0 * radius, 0.0)
    lands_at = landing_lateral_at(lateral, off_track, radius, short_turn(off_track))
    safe = math.hypot(predicted, max(min(abs(lands_at), offset), 0.0)) >= JOIN_DISTANCE_FRACTION * standoff
    phase = float(JOIN) if (predicted <= -entry_gap) or (predicted < 0.0 and safe) else float(FALL_BACK)
    circle = fall_back_radius_at(P, S, i)
    p_n, p_e = north_m - T[T_NORTH, i], east_m - T[T_EAST, i]
    rel_n, rel_e = airspeed * K[COS_HEADING, i] - u_n, airspeed * K[SIN_HEADING, i] - u_e
    distance = maximum(math.hypot(p_n, p_e), 1e-9)
    tangential = (p_n * rel_e - p_e * rel_n) / distance
    on_circle = abs(distance - circle) <= radius and abs(tangential) >= 0.3 * airspeed and along > 0.0
    S[PHASE, i] = phase
    S[SIDE, i] = side
    S[REFERENCE_COURSE, i] = course_t
    S[CIRCULATION, i] = sign(tangential) if on_circle else side
    S[PERIOD_TIME, i] = 0.0
    opening = (p_n * rel_n + p_e * rel_e) / distance  # the range rate through the air
    if far_behind_entry_at(P, S, i, along, lateral) or not opening > RENDEZVOUS_OPENING_FRACTION * airspeed or \
            not ratio >= RENDEZVOUS_MIN_SPEED_RATIO:
        return
    speed = math.hypot(u_n, u_e)
    entry_distance = math.hypot(entry_gap, offset)
    keep_out = SAFE_DISTANCE_FRACTION * min(min(standoff, math.hypot(along, lateral)), entry_distance)
    horizon = min(max(4.0 * (math.hypot(along, lateral) + entry_gap + 2.0 * math.pi * radius)
                      / maximum(airspeed - speed, 0.05 * airspeed), 30.0), 3000.0)
    ok, time, first_turn, _, heading, final_turn, plan_side, _ = rendezvous_plan_at(
        along, lateral, off_track, speed, airspeed, radius, entry_gap, offset, keep_out, horizon)
    if ok:
        S[PHASE, i] = float(RENDEZVOUS)
        S[SIDE, i] = plan_side
        S[PLAN_HEADING, i] = heading
        S[PLAN_TURN, i] = first_turn
        S[PLAN_FINAL_TURN, i] = final_turn
        S[PLAN_DEADLINE, i] = PLAN_OVERRUN * time + 2.0 * math.pi * radius / airspeed


@njit
def convoy_update_at(P: np.ndarray, S: np.ndarray, E: np.ndarray, i: int, distance_m: float, speed_ratio: float,
                     dt_s: float, along: float, lateral: float, off_track: float, airspeed_mps: float,
                     capture_speed_ratio: float, capture_turn_radius_m: float) -> None:
    """Capture transitions; accumulate the period's distance; switch lines on arrival; adapt α
    once per period (E: this step's errors). The regulated weave: flip its heading's sign across
    the track and integrate its gap error. `speed_ratio` is ρ of the pattern's geometry (at the
    airspeed it flies). The capture predicts where a full-rate turn onto û lands with ρ and the
    turn radius at the airspeed flown now, `capture_speed_ratio` and `capture_turn_radius_m`: with
    an airspeed range the UAV may still be slowing to the pattern's airspeed, and below the top
    speed its full-rate turn is tighter than r."""
    phase = S[PHASE, i]
    if phase >= REGULATED:
        standoff, radius = P[P_STANDOFF, i], P[P_TURN_RADIUS, i]
        new_phase, active, circulation = regulated.next_phase_at(phase, S[ACTIVE, i], S[CIRCULATION, i], along,
                                                                 lateral, off_track, S[SPEED_RATIO, i], standoff,
                                                                 radius)
        integral = S[GAP_INTEGRAL, i]
        if phase == REGULATED:
            integral = regulated.next_integral_at(integral, along, lateral, standoff, airspeed_mps, dt_s)
        if phase == CIRCLING and new_phase == REGULATED:
            integral = 0.0  # back from a circle the weave starts afresh, as at capture
        S[PHASE, i] = new_phase
        S[CIRCULATION, i] = circulation
        S[ACTIVE, i] = regulated.next_sign_at(active, lateral)
        S[GAP_INTEGRAL, i] = integral
        return
    offset = S[OFFSET, i]
    band = min(max(P[P_SWITCH_FRACTION, i] * offset, P[P_SWITCH_MIN, i]), 0.25 * offset)
    on_line = abs(E[CROSS_TRACK, i]) <= band and abs(E[COURSE_ERROR, i]) <= SWITCH_COURSE_RAD
    if phase != WEAVE:
        _capture_step_at(P, S, i, on_line, along, lateral, off_track, speed_ratio, capture_speed_ratio,
                         capture_turn_radius_m)
    weaving = S[PHASE, i] == WEAVE
    integral = S[DISTANCE_INTEGRAL, i] + distance_m * dt_s
    period_time = S[PERIOD_TIME, i] + dt_s
    # The band stays well inside the 2q between the lines, so a switch can never re-trigger.
    arrived = on_line and weaving
    completes = arrived and S[ACTIVE, i] > 0
    radius = P[P_TURN_RADIUS, i]
    if S[OFFSET, i] < CENTRE_LINE_BELOW_M and weaving:
        # A weave narrower than CENTRE_LINE_BELOW_M is flown as the target's track itself (catching
        # up): switching between lines centimetres apart would only chatter the bank. Its periods
        # are then timed by the weave it stands for, 4rα/v.
        period = weave_period_at(S[ALPHA, i], radius, max(E[ALONG_PATH_SPEED, i], 1.0))
        arrived = False
        completes = period_time >= period
    alpha = S[ALPHA, i]
    if completes:
        error = integral / max(period_time, 1e-9) - P[P_STANDOFF, i]
        if S[PERIODS, i] > 0:  # the first arrival only ends the approach
            S[ERROR_SUM, i] = S[ERROR_SUM, i] + error
            wanted = -(P[P_ADAPTIVE_GAIN, i] * error + P[P_INTEGRAL_GAIN, i] * S[ERROR_SUM, i])
            alpha = chord_angle_for_gap_change_at(speed_ratio, radius, wanted)
        S[PERIODS, i] = S[PERIODS, i] + 1.0
        integral = 0.0
        period_time = 0.0
    if arrived:
        S[ACTIVE, i] = -S[ACTIVE, i]
        S[CONVOY_SWITCHES, i] = S[CONVOY_SWITCHES, i] + 1.0
    S[ALPHA, i] = alpha
    S[OFFSET, i] = line_offset_at(alpha, radius) + 0.0
    S[DISTANCE_INTEGRAL, i] = integral
    S[PERIOD_TIME, i] = period_time


@njit
def _capture_step_at(P: np.ndarray, S: np.ndarray, i: int, on_line: bool, along: float, lateral: float,
                     off_track: float, speed_ratio: float, turn_speed_ratio: float, turn_radius_m: float) -> None:
    """The capture phases' transitions (ConvoyGeometry's docstring); a UAV joining, or back from
    an S-turn, begins the weave on its capture line at the entry gap, its adaptive law from
    scratch. `turn_speed_ratio`, `turn_radius_m`: ρ and the full-rate turn radius at the airspeed
    flown now, for where a turn onto û lands."""
    was = S[PHASE, i]
    phase = was
    radius, standoff = P[P_TURN_RADIUS, i], P[P_STANDOFF, i]
    offset, entry_gap, old_side = S[OFFSET, i], S[ENTRY_GAP, i], S[SIDE, i]
    if was == RENDEZVOUS:
        # The first turn ends on the planned heading; the straight ends where the final turn (the
        # planned direction, at the full rate) lands on the capture line: the path-following law
        # then flies that turn onto the line (JOIN).
        plan_turn = S[PLAN_TURN, i]
        remaining = mod_two_pi(plan_turn * (S[PLAN_HEADING, i] - off_track))
        aligned = plan_turn == 0.0 or remaining <= PLAN_ALIGNED_RAD or remaining >= TWO_PI - PLAN_ALIGNED_RAD
        if aligned:
            S[PLAN_TURN, i] = 0.0
        to_go = old_side * offset - landing_lateral_at(lateral, off_track, radius, S[PLAN_FINAL_TURN, i])
        reached = aligned and (to_go * sign(math.sin(off_track)) <= 0.0 or abs(to_go) <= 1.0)
        if reached or S[PERIOD_TIME, i] > S[PLAN_DEADLINE, i]:
            phase = float(JOIN)
    predicted = predicted_along_at(along, abs(off_track), turn_speed_ratio, turn_radius_m)
    # Where the turn onto û lands sideways; hand over when that is near a capture line (on
    # whichever side), at most LANDING_MARGIN_FRACTION·r ahead of the entry gap and no nearer
    # the target than SAFE_DISTANCE_FRACTION·R_d — or once the UAV is r behind the entry gap anyway.
    lands_at = landing_lateral_at(lateral, off_track, turn_radius_m, short_turn(off_track))
    landing_side = 1.0 if lands_at >= 0.0 else -1.0
    near_line = abs(lands_at - landing_side * offset) <= 0.5 * radius and \
        math.hypot(predicted, lands_at) >= SAFE_DISTANCE_FRACTION * standoff
    handover = phase == FALL_BACK and ((predicted <= -entry_gap + LANDING_MARGIN_FRACTION * radius and near_line)
                                       or along <= -entry_gap - radius)
    if handover:
        phase = float(JOIN)
    if phase == JOIN and along > 0.0:
        phase = float(FALL_BACK)
    if was == SETTLE_OUT and on_line:
        phase = float(SETTLE_IN)
    # `on_line` refers to the line flown this step: only a UAV that was on its capture line judges.
    judged = ((was == JOIN and phase == JOIN) or was == SETTLE_IN) and on_line
    excess = entry_gap + along  # > 0: ahead of the entry gap
    tolerance = SETTLE_TOLERANCE_FRACTION * radius
    regulate = P[P_THESIS, i] == 0.0 and regulated.fits_at(speed_ratio, radius, standoff)
    # The regulated weave takes any gap from the entry gap (less the tolerance) on, and needs no
    # exact arrival (a lagging roll can keep a UAV from ever meeting the thesis's sub-metre band):
    # near its capture line and nearly parallel to it is enough. Near the line geometrically, not
    # merely "on" what is flown: far behind, JOIN flies a collision course onto the entry point,
    # whose along-track gap is the entry gap itself.
    near_capture_line = abs(lateral - old_side * offset) <= max(NEAR_LINE_FRACTION * offset, NEAR_LINE_MIN_M) and \
        abs(off_track) <= NEAR_LINE_COURSE_RAD
    handed = was == JOIN and phase == JOIN and regulate and near_capture_line and excess >= -tolerance
    begin = (judged and not regulate and abs(excess) <= tolerance) or handed
    settle = judged and not regulate and excess > tolerance
    if judged and excess < -tolerance:
        phase = float(JOIN)
    if settle:
        phase = float(SETTLE_OUT)
        theta = chord_angle_for_gap_change_at(min(max(speed_ratio, 1e-3), 0.999), radius, excess)
        S[SETTLE_OFFSET, i] = 2.0 * radius * (1.0 - math.cos(theta))
    if handover:  # the capture line is on the side the UAV has come round to
        S[SIDE, i] = landing_side if near_line else (1.0 if lateral >= 0.0 else -1.0)
    S[PHASE, i] = phase
    if begin:
        begin_weave_at(S, i, regulate)
    if P[P_THESIS, i] == 0.0 and S[PHASE, i] != WEAVE and S[PHASE, i] < REGULATED and \
            regulated.can_circle_at(speed_ratio, standoff, radius):
        # A target slow enough to circle at R_d (a car slowing for a junction while the UAV is
        # still capturing) is circled from wherever the capture has got to: the capture line runs
        # along the target's course, which such a target can change faster than the capture
        # follows it (measured: a random car at ρ 0.4–0.9 in wind, overflown at 0.07·R_d and then
        # 2.45·R_d away through a thesis S-turn).
        S[PHASE, i] = float(CIRCLING)
        S[CIRCULATION, i] = regulated.circling_sense_at(along, lateral, off_track, speed_ratio)
        S[GAP_INTEGRAL, i] = 0.0



