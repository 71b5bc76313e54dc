"""One step of the tracking controller (`tracking.modes.TrackingController`) for one UAV, compiled:
the speed estimates, auto's choice and re-choice, loiter's circle, convoy's capture, guard, weave
and update, and the airspeed command. `controller_steps` runs it over N UAVs for the controller's
`step`; the compiled tracking loop (`sim.tracking_loop`) calls `controller_step_at` itself.

Blocks, column i per UAV: P the controller's parameters (convoy_state.PARAMETER_FIELDS), K the
kinematics the controller flies on (compiled.KINEMATIC_ROWS), T the target as seen
(convoy_state.TARGET_FIELDS), S the state (convoy_state.STATE_FIELDS, updated in place), E the
errors for the law (compiled.ERROR_ROWS).
"""

from __future__ import annotations

import math

import numpy as np

from fwguide.compiled import (AIRSPEED, GRAVITY, GROUND_EAST, GROUND_NORTH, HEADING, TAN_BANK_LIMIT, WIND_EAST,
                              WIND_NORTH, maximum, njit, wrap)
from fwguide.tracking import regulated
from fwguide.tracking.capture import capture_band_at
from fwguide.tracking.choice import APPROACH, CONVOY, LOITER, NONE, mode_for_at
from fwguide.tracking.convoy import (INTERCEPT_BEYOND_TURN_RADII, convoy_capture_at, convoy_errors_at,
                                     convoy_start_at, convoy_update_at, frame_at, weave_geometry_at, weave_summary_at)
from fwguide.tracking.convoy_state import (ALPHA, AUTO, CANDIDATE, CANDIDATE_TIME, CIRCLING, CIRCULATION,
                                           DECISION_ESTIMATE, ENTRY_GAP, FALL_BACK, JOIN, LOITER_DIRECTION, MODE,
                                           AIRSPEED_COMMAND, OFFSET, OUTSIDE_BAND, P_AIRSPEED, P_ALLOWED, P_BANK_LIMIT,
                                           P_DIRECTION, P_FASTEST, P_MAX_AIRSPEED, P_MIN_AIRSPEED, P_MODE,
                                           P_SMOOTHING, P_STANDOFF, P_THESIS, P_TURN_RADIUS, P_WINDOW, PHASE,
                                           PREDICTED_DEVIATION, PROVISIONAL, RECAPTURES, REFERENCE_COURSE, REGULATED,
                                           RENDEZVOUS, SETTLE_IN, SETTLE_OUT, SIDE, SMOOTHED_EAST, SMOOTHED_NORTH,
                                           SPEED_ESTIMATE, SPEED_RATIO, SWITCHES, T_EAST, T_EAST_MPS, T_NORTH,
                                           T_NORTH_MPS, T_TURN_RATE, WEAVE)
from fwguide.tracking.loiter import feasible_exact_at, loiter_errors_at
from fwguide.tracking.weave import weave_period_at
from fwguide.tracking.speed_range import (CONVOY_SPEED_RATIO, LOITER_SPEED_RATIO, loiter_feasible_with_range_at,
                                          pattern_airspeed_at)

GUARD_BAND_FACTOR, GUARD_BAND_MIN = 2.0, 0.5
"""The guard's band: |R − R_d| beyond max(2·b, 0.5)·R_d for a weave period means the pattern is lost."""
AHEAD_MARGIN_TURN_RADII = 0.5
"""The guard's "ahead of the target": more than this many turn radii along its track."""
GEOMETRY_REFRESH_RATIO = 0.02
"""Capture rebuilds the weave's geometry once the speed estimate has moved this far (share of v_a)."""
FAR_LOST_FRACTION = 1.5
"""The guard: a UAV on the pattern farther than this many R_d from the target has lost it at once."""
PATTERN_TURN_RAD = math.radians(30.0)
"""The guard: a target that has turned this far from the course the weave was captured on has moved
the pattern (a route's corner, a U-turn): capture again along the new course."""
APPROACH_MARGIN = 1.05
"""Auto mode approaches on a circle this much wider than the smallest flyable one, r(1 + ρ)²."""
RECHOICE_HOLD_WINDOWS = 1.5
"""Auto re-chooses once the new choice has been wanted for this many estimate windows, net: the
hold clock runs up while the decision estimate points to another pattern and back down while it
points to the one flown (an estimate that hovers at the boundary does not restart it)."""
DECISION_TIME_CONSTANT_WINDOWS = 0.1
"""The re-choice's speed estimate: time constant this many estimate windows (it only has to
smooth the camera's frame-to-frame noise; the hold does the rest)."""
CATCH_UP_DISTANCE_FRACTION = 1.5
"""With an airspeed range, a UAV farther than this many R_d from the target flies the top speed."""
JOIN_SLOWING_FRACTION = 1.0
"""Joining convoy's capture line with a range, the command falls from v_max to the pattern's
airspeed over the last R_d to the entry point. Joining at v_max onto a geometry built for the
pattern's slower airspeed overran it: on the capture grid with the 70–100 % range, 87 of 1536
convoy runs dipped below 0.85·R_d during capture (to 0.35·R_d)."""


@njit
def has_range(P: np.ndarray, i: int) -> bool:
    """Whether the patterns command an airspeed within a range (else all fly the cruise)."""
    return P[P_MAX_AIRSPEED, i] == P[P_MAX_AIRSPEED, i]


@njit
def pattern_airspeed_for(P: np.ndarray, i: int, target_speed_mps: float, convoy: bool) -> float:
    """The airspeed UAV i's pattern flies for a target at |u| through the air: loiter's or convoy's
    (`speed_range.pattern_airspeed_at`); the cruise without a range."""
    speed, cruise = target_speed_mps, P[P_AIRSPEED, i]
    if not has_range(P, i):
        return cruise
    low, high = P[P_MIN_AIRSPEED, i], P[P_MAX_AIRSPEED, i]
    if not convoy:
        return pattern_airspeed_at(speed, low, high, LOITER_SPEED_RATIO)
    if P[P_THESIS, i] != 0.0:
        # The thesis's weave is a constant-airspeed pattern (its S-turn capture, measured with a
        # range, kept gaining the gap it is there to lose): it flies the cruise.
        return cruise
    radius, standoff = P[P_TURN_RADIUS, i], P[P_STANDOFF, i]
    convoy_speed = pattern_airspeed_at(speed, low, high, CONVOY_SPEED_RATIO)
    # Slower only where the regulated weave fits at that speed: elsewhere the thesis's weave is
    # flown, a constant-airspeed pattern (measured on Table 1's cells: at ρ = 0.3–0.4, R_d ≤ 1.6·r
    # its mean distance drifted 27–113 % off R_d at the slower airspeed; at the cruise it holds).
    if not regulated.fits_at(speed / convoy_speed, radius, standoff):
        convoy_speed = cruise
    # A target the regulated pattern circles at top speed is circled there (as without a range),
    # not weaved around at a lower speed whose wider weave does worse.
    if regulated.can_circle_at(speed / high, standoff, radius):
        convoy_speed = high
    return convoy_speed


@njit
def mode_choice_at(P: np.ndarray, S: np.ndarray, W: np.ndarray, i: int, speed_mps: float) -> float:
    """LOITER, CONVOY or NONE for a target at |u| through the air (`tracking.choice`), with the
    airspeed range where one is set: loiter's exact condition with the range, convoy's ratio at
    the airspeed its pattern flies. The ideal weave is S's remembered one (`weave_summary_at`)."""
    over = P[P_STANDOFF, i] / P[P_TURN_RADIUS, i]
    if has_range(P, i):
        loiter = loiter_feasible_with_range_at(speed_mps, P[P_STANDOFF, i], P[P_BANK_LIMIT, i],
                                               P[P_MIN_AIRSPEED, i], P[P_MAX_AIRSPEED, i])
        ratio = speed_mps / pattern_airspeed_for(P, i, speed_mps, True)
    else:
        ratio = speed_mps / P[P_AIRSPEED, i]
        loiter = feasible_exact_at(ratio, 1.0, over, 1.0)
    deviation = math.inf
    if 0.0 < ratio < 1.0 and not loiter:
        deviation = weave_summary_at(S, W, i, ratio, over)[1]
    return mode_for_at(loiter, ratio, deviation, P[P_ALLOWED, i])


@njit
def decide_at(P: np.ndarray, S: np.ndarray, W: np.ndarray, i: int, speed_mps: float) -> float:
    """Auto's choice: the pattern it flies. Where neither mode meets the allowed error and the
    target is slower than the UAV, that is convoy (flown at the larger error; the run's warnings
    say so): "none" and "convoy" are then the same flight, and a choice hovering between them
    must not count as a switch."""
    chosen = mode_choice_at(P, S, W, i, speed_mps)
    if chosen == NONE and speed_mps > 0.0 and speed_mps < pattern_airspeed_for(P, i, speed_mps, True):
        return float(CONVOY)
    return chosen


@njit
def flies_convoy(mode: float, provisional: float, slower: bool) -> bool:
    """Convoy (capture or weave): chosen, or "none" with a slower target, or auto's approach
    towards what its running estimate would choose."""
    if mode == CONVOY or (mode == NONE and slower):
        return True
    return mode == APPROACH and (provisional == CONVOY or (provisional == NONE and slower))


@njit
def on_pattern(phase: float) -> bool:
    """Weaving, or settling into the weave (not yet capturing)."""
    return phase == WEAVE or phase == SETTLE_OUT or phase == SETTLE_IN


@njit
def guard_at(P: np.ndarray, S: np.ndarray, i: int, distance: float, along: float, course_now: float,
             dt_s: float, airspeed_mps: float) -> tuple[bool, float]:
    """(lost, new out-of-band clock) of a convoying UAV: on the pattern (weaving or settling into
    it) it has lost it when ahead of the target or when the target has turned more than
    PATTERN_TURN_RAD from the course the pattern was captured on (the pattern is laid along that
    course); weaving also when out of its band for longer than a weave period or beyond
    FAR_LOST_FRACTION·R_d."""
    phase, standoff, radius = S[PHASE, i], P[P_STANDOFF, i], P[P_TURN_RADIUS, i]
    band = capture_band_at(P[P_ALLOWED, i], S[PREDICTED_DEVIATION, i])
    # Lost means well outside the capture band: a weave disturbed by gusts is better kept than
    # recaptured (measured in light Dryden turbulence: recapturing at b lost the target).
    out = abs(distance - standoff) > maximum(GUARD_BAND_FACTOR * band, GUARD_BAND_MIN) * standoff
    weaving = phase == WEAVE
    clock = S[OUTSIDE_BAND, i] + dt_s if weaving and out else 0.0
    period = weave_period_at(S[ALPHA, i], radius, airspeed_mps)  # the weave as flown now
    # Ahead means clearly ahead: where R_d is small against the weave's width (e.g. ρ = 0.3,
    # R_d = 1.2·r) the ideal weave itself comes alongside the target.
    ahead = along > AHEAD_MARGIN_TURN_RADII * radius
    far = distance > FAR_LOST_FRACTION * standoff
    turned = abs(wrap(course_now - S[REFERENCE_COURSE, i])) > PATTERN_TURN_RAD
    # Settling's S-turn goes out beyond the band by design: only ahead or a turned target end it.
    lost = (weaving and (clock > period or far)) or (on_pattern(phase) and (ahead or turned))
    return lost, clock


@njit
def commanded_airspeed_at(P: np.ndarray, i: int, pattern_mps: float, distance_m: float, convoying: bool,
                          phase: float, to_entry_m: float) -> float:
    """The airspeed command: the pattern's, but the top of the range while catching up (farther
    than CATCH_UP_DISTANCE_FRACTION·R_d, or on convoy's rendezvous): the pattern's airspeed is
    only just above the target's. Joining convoy's capture line, v_max while farther than
    JOIN_SLOWING_FRACTION·R_d from the entry point (`to_entry_m`: the distance to it, its
    along-track part counted only behind it), then linearly down to the pattern's airspeed."""
    standoff, top = P[P_STANDOFF, i], P[P_MAX_AIRSPEED, i]
    if convoying and phase == JOIN:
        share = min(max(to_entry_m / (JOIN_SLOWING_FRACTION * standoff), 0.0), 1.0)
        return pattern_mps + (top - pattern_mps) * share
    if distance_m > CATCH_UP_DISTANCE_FRACTION * standoff or (convoying and phase == RENDEZVOUS):
        return top
    return pattern_mps


@njit
def controller_step_at(P: np.ndarray, K: np.ndarray, T: np.ndarray, S: np.ndarray, W: np.ndarray, E: np.ndarray,
                       i: int, north_m: float, east_m: float, dt_s: float, previous_time_s: float) -> None:
    """UAV i's step (`TrackingController.step`): S updated, E the errors for the law. T is the
    target as seen; with velocity smoothing its velocity is replaced by the smoothed one. W is
    the memo of ideal weaves (`weave.MEMO`)."""
    time_s = previous_time_s + dt_s
    auto = P[P_MODE, i] == AUTO
    window = P[P_WINDOW, i]
    smoothing = P[P_SMOOTHING, i]
    if smoothing > 0.0:
        gain = min(dt_s / smoothing, 1.0)
        if S[SMOOTHED_NORTH, i] != S[SMOOTHED_NORTH, i]:
            S[SMOOTHED_NORTH, i], S[SMOOTHED_EAST, i] = T[T_NORTH_MPS, i], T[T_EAST_MPS, i]
        else:
            S[SMOOTHED_NORTH, i] = S[SMOOTHED_NORTH, i] + gain * (T[T_NORTH_MPS, i] - S[SMOOTHED_NORTH, i])
            S[SMOOTHED_EAST, i] = S[SMOOTHED_EAST, i] + gain * (T[T_EAST_MPS, i] - S[SMOOTHED_EAST, i])
        T[T_NORTH_MPS, i], T[T_EAST_MPS, i] = S[SMOOTHED_NORTH, i], S[SMOOTHED_EAST, i]
    u_n, u_e = T[T_NORTH_MPS, i] - K[WIND_NORTH, i], T[T_EAST_MPS, i] - K[WIND_EAST, i]
    speed_seen = math.hypot(u_n, u_e)
    estimate = S[SPEED_ESTIMATE, i]
    was_mode, was_provisional = S[MODE, i], S[PROVISIONAL, i]
    mode = was_mode
    if auto and mode == APPROACH:  # the mode its running estimate points to, until the first choice
        S[PROVISIONAL, i] = decide_at(P, S, W, i, speed_seen if previous_time_s == 0.0 else estimate)
    # The running speed estimate (time constant estimate_window_s; auto: a running mean over the
    # first window) sets the patterns' geometry in every mode: a filtered velocity is noisy from
    # frame to frame, and the weave's α, q and g_e should not follow that noise.
    if auto:
        weight = min(dt_s / max(time_s, dt_s), 1.0) if time_s <= window else dt_s / window
    else:
        weight = min(dt_s / window, 1.0)
    estimate = estimate + weight * (speed_seen - estimate)
    S[SPEED_ESTIMATE, i] = estimate
    if auto:
        # The re-choice's own estimate (after the first window's running mean): time constant
        # W/10, and a choice wanted for 1.5·W net. A sustained change is followed within 2·W; a
        # car that slows for a corner for 10 s (W = 10 s) is not followed (measured: with W/2 and
        # a hold of W that restarted, it was; docs/tracking.md).
        deciding = S[DECISION_ESTIMATE, i]
        if deciding != deciding or time_s <= window:
            deciding = estimate
        else:
            deciding = deciding + min(dt_s / (DECISION_TIME_CONSTANT_WINDOWS * window), 1.0) * (speed_seen - deciding)
        S[DECISION_ESTIMATE, i] = deciding
        if time_s >= window:
            wanted = decide_at(P, S, W, i, deciding)
            if mode == APPROACH:
                mode = wanted
            since = S[CANDIDATE_TIME, i]
            if wanted != mode:
                since = since + dt_s
                S[CANDIDATE, i] = wanted
            else:
                since = max(since - dt_s, 0.0)
            if since >= RECHOICE_HOLD_WINDOWS * window:
                S[SWITCHES, i] = S[SWITCHES, i] + 1.0
                if S[CANDIDATE, i] == LOITER:
                    # Switching to loiter from convoy's circle keeps the sense it circles in
                    # (reversing at R_d took the UAV out to 2.16·R_d, measured).
                    S[LOITER_DIRECTION, i] = S[CIRCULATION, i] if S[PHASE, i] == CIRCLING else P[P_DIRECTION, i]
                mode = S[CANDIDATE, i]
                since = 0.0
            S[CANDIDATE_TIME, i] = since
    S[MODE, i] = mode
    provisional = S[PROVISIONAL, i]
    airspeed = K[AIRSPEED, i]
    standoff, radius = P[P_STANDOFF, i], P[P_TURN_RADIUS, i]
    slower = speed_seen < P[P_FASTEST, i]
    convoying = flies_convoy(mode, provisional, slower)
    if not convoying:
        ground_n, ground_e = K[GROUND_NORTH, i], K[GROUND_EAST, i]
        if mode == APPROACH:
            # Approach on a circle that can be flown at the speed seen so far (never inside R_d):
            # an infeasible circle is cut on its upwind side, which is how the approach used to dive.
            ratio_seen = min((estimate if time_s > dt_s else speed_seen) / P[P_AIRSPEED, i], 0.999)
            widened = 1.0 + ratio_seen
            circle = maximum(standoff, APPROACH_MARGIN * radius * (widened * widened))
            direction = P[P_DIRECTION, i]
        else:
            circle = standoff
            direction = S[LOITER_DIRECTION, i]
            if direction != direction:
                direction = P[P_DIRECTION, i]
        loiter_errors_at(circle, direction, circle + INTERCEPT_BEYOND_TURN_RADII * radius, north_m, east_m, ground_n,
                         ground_e, T[T_NORTH, i], T[T_EAST, i], T[T_NORTH_MPS, i], T[T_EAST_MPS, i],
                         T[T_TURN_RATE, i], airspeed, K[WIND_NORTH, i], K[WIND_EAST, i], E, i)
    # The pattern's airspeed (with a range, commanded to the plant below) sets ρ for its geometry.
    flown = pattern_airspeed_for(P, i, estimate, convoying)
    ratio = min(max(estimate / flown, 1e-3), 0.999)
    along = lateral = off_track = 0.0
    if convoying:
        entering = previous_time_s == 0.0 or not flies_convoy(was_mode, was_provisional, slower)
        if entering:  # start from the exact chord angle of the speed now estimated, in capture
            convoy_start_at(P, S, W, i, ratio, math.atan2(u_e, u_n))
            convoy_capture_at(P, K, T, S, i, north_m, east_m)
            S[OUTSIDE_BAND, i] = 0.0
        elif (S[PHASE, i] == JOIN or S[PHASE, i] == FALL_BACK) and abs(ratio - S[SPEED_RATIO, i]) > \
                GEOMETRY_REFRESH_RATIO:
            # Until the weave begins, its geometry follows the speed estimate (a hand-off cue's
            # speed can be metres per second off; α, q and g_e built on it would stay wrong).
            weave_geometry_at(P, S, W, i, ratio)
    if S[PHASE, i] >= REGULATED:
        # The regulated weave's feed-forward is the running speed estimate: a car braking for a
        # corner for a few seconds should not send the UAV into loops.
        S[SPEED_RATIO, i] = ratio
    if convoying:
        distance = math.hypot(north_m - T[T_NORTH, i], east_m - T[T_EAST, i])
        course_t, _, _, along, lateral = frame_at(K, T, S, i, north_m, east_m)
        off_track = wrap(K[HEADING, i] - course_t)
        lost, clock = guard_at(P, S, i, distance, along, wrap(K[HEADING, i] - off_track), dt_s, airspeed)
        S[OUTSIDE_BAND, i] = clock if S[PHASE, i] == WEAVE else 0.0
        if lost:
            S[RECAPTURES, i] = S[RECAPTURES, i] + 1.0
            convoy_capture_at(P, K, T, S, i, north_m, east_m)
            S[OUTSIDE_BAND, i] = 0.0
        convoy_errors_at(P, K, T, S, E, i, north_m, east_m)
        capture_ratio, capture_radius = ratio, radius
        if has_range(P, i):
            capture_ratio = min(max(estimate / airspeed, 1e-3), 0.999)
            capture_radius = min(radius, airspeed * airspeed / (K[GRAVITY, i] * K[TAN_BANK_LIMIT, i]))  # r_min (1.19)
        convoy_update_at(P, S, E, i, distance, ratio, dt_s, along, lateral, off_track, airspeed, capture_ratio,
                         capture_radius)
    if has_range(P, i):
        to_entry = 0.0
        if convoying:
            behind = max(-S[ENTRY_GAP, i] - along, 0.0)
            to_entry = math.hypot(behind, S[SIDE, i] * S[OFFSET, i] - lateral)
            # Still turning round onto û (heading more than 90° off it), the pattern's airspeed:
            # the hand-over to JOIN predicted where that turn lands at the airspeed flown, and
            # speeding up in the turn lands it nearer the target.
            if abs(off_track) > 0.5 * math.pi:
                to_entry = 0.0
        S[AIRSPEED_COMMAND, i] = commanded_airspeed_at(
            P, i, flown, math.hypot(north_m - T[T_NORTH, i], east_m - T[T_EAST, i]), convoying, S[PHASE, i], to_entry)


@njit
def controller_steps(P: np.ndarray, K: np.ndarray, T: np.ndarray, S: np.ndarray, W: np.ndarray, E: np.ndarray,
                     north_m: np.ndarray, east_m: np.ndarray, dt_s: float, previous_time_s: float) -> None:
    """`controller_step_at` of every UAV (S and E in place; T's velocity smoothed in place), on one
    thread: called once per step, a parallel launch would cost more than the step (and a sweep's
    workers already have a core each)."""
    for i in range(S.shape[1]):
        controller_step_at(P, K, T, S, W, E, i, north_m[i], east_m[i], dt_s, previous_time_s)


@njit
def controller_start(P: np.ndarray, S: np.ndarray, W: np.ndarray, speed_ratio: np.ndarray,
                     target_course_rad: np.ndarray) -> None:
    """Each UAV's convoy state at the start (`TrackingController.initial`)."""
    for i in range(S.shape[1]):
        convoy_start_at(P, S, W, i, speed_ratio[i], target_course_rad[i])


@njit
def mode_choices(P: np.ndarray, S: np.ndarray, W: np.ndarray, speed_mps: np.ndarray, decide: bool,
                 out: np.ndarray) -> None:
    """`mode_choice_at` (or, with `decide`, `decide_at`) of each UAV for the speeds given."""
    for i in range(out.shape[0]):
        out[i] = decide_at(P, S, W, i, speed_mps[i]) if decide else mode_choice_at(P, S, W, i, speed_mps[i])


@njit
def pattern_airspeeds(P: np.ndarray, speed_mps: np.ndarray, convoy: np.ndarray, out: np.ndarray) -> None:
    """`pattern_airspeed_for` of each UAV."""
    for i in range(out.shape[0]):
        out[i] = pattern_airspeed_for(P, i, speed_mps[i], convoy[i])
