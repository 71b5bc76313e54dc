"""Convoy mode: weave behind the target between two lines at ±q, THESIS §9 (3.64)–(3.88), Fig 3.7.

The weave's geometry (lines at ±q = r(1 − cos α), the gap-holding chord angle sin α/α = ρ, its
period, entry gap and predicted deviation) is `tracking.weave`; here: flying it and capturing it.

Adaptive law (3.76)–(3.88), sign derived. dΔL/dα = 4r(ρ − cos α) > 0 at the root (tan α > α), so a
UAV too far behind (ΔR > 0) needs a smaller α (a straighter weave advances faster). The thesis
asks the next period's gap change to cancel the measured error, ΔL(α_{i+1}) = −ΔR_i (3.76); taken
absolutely (solved exactly for α_{i+1} by brentq, its linearisation around α_i being (3.80)–(3.82):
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
from dataclasses import dataclass, replace
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from fwguide.frames import wrap_angle
from fwguide.messages import PathErrors
from fwguide.paths.base import select_errors
from fwguide.messages import Kinematics
from fwguide.messages import TargetState
from fwguide.targets import velocity_through_air
from fwguide.tracking import regulated
from fwguide.tracking.intercept import collision_course
from fwguide.tracking.loiter import LoiterGeometry
from fwguide.tracking.convoy_state import (CIRCLING, FALL_BACK, JOIN, REGULATED, RENDEZVOUS, SETTLE_IN, SETTLE_OUT,
                                          WEAVE, ConvoyState, begin_weave, plan_course_error, where_state)
from fwguide.tracking.rendezvous import TWO_PI, rendezvous_plans
from fwguide.tracking.turns import heading_errors, landing_lateral, predicted_along
from fwguide.tracking.weave import (chord_angle_exact, chord_angle_for_gap_change, line_offset,
                                   predicted_convoy_deviation, weave_entry_gap)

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
      entry point (`_fall_back_errors`), backwards on the UAV's side, so the target overtakes at a
      safe distance; JOIN once a full-rate turn onto û would land within 0.5·r of a capture line,
      at most LANDING_MARGIN_FRACTION·r ahead of the entry gap and no nearer than
      SAFE_DISTANCE_FRACTION·R_d to the target (or once the UAV is r behind the entry gap).
    Far behind the entry point, JOIN closes on it on the collision course.
    """

    standoff_m: float | np.ndarray
    radius_m: float | np.ndarray
    adaptive_gain: float = 0.5
    integral_gain: float = 0.1
    switch_band_fraction: float = 0.02
    switch_band_min_m: float = 0.5
    pattern: str = "regulated"
    """"regulated" (`tracking.regulated`) or "thesis" (the per-period adaptive weave and its capture)."""

    def __post_init__(self) -> None:
        if self.pattern not in PATTERNS:
            raise ValueError(f"convoy pattern = {self.pattern!r}: allowed: {', '.join(PATTERNS)}")

    def start(self, count: int, speed_ratio: ArrayLike, target_course_rad: ArrayLike) -> ConvoyState:
        ratio = np.broadcast_to(np.asarray(speed_ratio, dtype=float), (count,))
        alpha = np.array([chord_angle_exact(min(max(r, 1e-3), 0.999)) for r in ratio])
        radius = np.broadcast_to(np.asarray(self.radius_m, dtype=float), (count,))
        standoff = np.broadcast_to(np.asarray(self.standoff_m, dtype=float), (count,))
        gap = np.array([weave_entry_gap(min(max(r, 1e-3), 0.999), s / q) for r, s, q in zip(ratio, standoff, radius)])
        entry = gap * radius
        offset = cast(np.ndarray, line_offset(alpha, radius))  # arrays in, an array out
        zeros = np.zeros(count)
        return ConvoyState(np.ones(count), alpha, offset, zeros.copy(), zeros.copy(),
                           zeros.copy(), zeros.copy(), np.broadcast_to(target_course_rad, (count,)).astype(float),
                           zeros.copy(), np.full(count, float(JOIN)), np.ones(count), entry, zeros.copy(),
                           np.array([predicted_convoy_deviation(min(max(r, 1e-3), 0.999), s / q)
                                     for r, s, q in zip(ratio, standoff, radius)]), np.ones(count),
                           zeros.copy(), zeros.copy(), np.ones(count), zeros.copy(),
                           np.broadcast_to(target_course_rad, (count,)).astype(float),
                           np.clip(ratio, 1e-3, 0.999).astype(float), zeros.copy())

    def _frame(self, north_m: np.ndarray, east_m: np.ndarray, kinematics: Kinematics, target: TargetState,
               state: ConvoyState) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(course of û, t̂, n̂, along-track a, lateral y) of the UAVs relative to the target."""
        u_n, u_e = velocity_through_air(target, kinematics)
        moving = np.hypot(u_n, u_e) > 0.1
        course_t = np.where(moving, np.arctan2(u_e, u_n), state.course_rad)
        t_n, t_e = np.cos(course_t), np.sin(course_t)
        d_n, d_e = north_m - target.north_m, east_m - target.east_m
        return course_t, t_n, t_e, d_n * t_n + d_e * t_e, -d_n * t_e + d_e * t_n

    def errors(self, north_m: np.ndarray, east_m: np.ndarray, kinematics: Kinematics, target: TargetState,
               state: ConvoyState) -> tuple[PathErrors, ConvoyState]:
        """Errors to what the UAV flies now (weave line, capture line, S-turn line, the collision
        course to the entry point, or the fall-back circle), in the air mass: course error =
        heading − course wanted."""
        course_t, t_n, t_e, along, lateral = self._frame(north_m, east_m, kinematics, target, state)
        state = replace(state, course_rad=course_t)
        weave_offset = np.where(state.offset_m < CENTRE_LINE_BELOW_M, 0.0, state.active * state.offset_m)
        capture_offset = np.where(state.phase == SETTLE_OUT, state.offset_m + state.settle_offset_m, state.offset_m)
        offset = np.where(state.phase == WEAVE, weave_offset, state.side * capture_offset)
        cross_track = lateral - offset
        line_course = course_t
        course_error = wrap_angle(kinematics.heading_rad - line_course)
        airspeed = np.broadcast_to(np.asarray(kinematics.airspeed_mps, dtype=float), along.shape)
        errors = PathErrors(
            cross_track_m=cross_track,
            cross_track_rate_mps=airspeed * np.sin(course_error),
            along_path_speed_mps=airspeed * np.cos(course_error),
            course_error_rad=course_error,
            path_course_rad=line_course,
            curvature_1pm=0.0,
            path_course_rate_rps=np.broadcast_to(target.turn_rate_rps, cross_track.shape),
            along_track_m=along,
        )
        # Far behind the entry point E, JOIN closes on E on the collision course (in the air mass:
        # E moves at u) rather than flying to the line first and then along it.
        far = (state.phase == JOIN) & self._far_behind_entry(state, along, lateral)
        if np.any(far):
            to_along, to_lateral = -state.entry_gap_m - along, state.side * state.offset_m - lateral
            speed_u = np.hypot(*velocity_through_air(target, kinematics))
            wanted = collision_course(to_along * t_n - to_lateral * t_e, to_along * t_e + to_lateral * t_n,
                                      speed_u * t_n, speed_u * t_e, airspeed)
            direct = heading_errors(wanted, wrap_angle(kinematics.heading_rad - wanted), airspeed, along)
            errors = select_errors(far, direct, errors)
        rendezvous = state.phase == RENDEZVOUS
        if np.any(rendezvous):
            errors = select_errors(rendezvous, heading_errors(
                course_t + state.plan_heading_rad, plan_course_error(kinematics.heading_rad - course_t, state),
                airspeed, along), errors)
        fall_back = state.phase == FALL_BACK
        if np.any(fall_back):
            errors = select_errors(fall_back, self._fall_back_errors(north_m, east_m, kinematics, target, state), errors)
        circling = state.phase == CIRCLING
        if np.any(circling):
            circle = np.broadcast_to(np.asarray(self.standoff_m, dtype=float), along.shape)
            errors = select_errors(circling, self._air_circle_errors(north_m, east_m, kinematics, target, circle,
                                                                     state.circulation), errors)
        regulating = state.phase == REGULATED
        if np.any(regulating):
            off_track = wrap_angle(kinematics.heading_rad - course_t)
            width = regulated.half_width(state.speed_ratio, self.radius_m)
            error = regulated.anticipated_error(regulated.gap_error(along, lateral, self.standoff_m, width),
                                                off_track, state.speed_ratio, airspeed)
            relative = regulated.relative_heading(error, state.gap_integral_ms, state.speed_ratio,
                                                  airspeed, state.active, lateral, width)
            heading_error = regulated.course_error(off_track, relative)
            direct = heading_errors(course_t + relative, heading_error, airspeed, along)
            errors = select_errors(regulating, direct, errors)
        return errors, state

    def _far_behind_entry(self, state: ConvoyState, along: np.ndarray, lateral: np.ndarray) -> np.ndarray:
        """Behind the entry point E on the UAV's capture line and farther from it than R_d +
        INTERCEPT_BEYOND_TURN_RADII·r: where JOIN closes on E on the collision course."""
        to_along, to_lateral = -state.entry_gap_m - along, state.side * state.offset_m - lateral
        return (to_along > 0.0) & (np.hypot(to_along, to_lateral) > np.asarray(self.standoff_m, dtype=float)
                                   + INTERCEPT_BEYOND_TURN_RADII * np.asarray(self.radius_m, dtype=float))

    def _fall_back_errors(self, north_m: np.ndarray, east_m: np.ndarray, kinematics: Kinematics, target: TargetState,
                          state: ConvoyState) -> PathErrors:
        """The loiter field about the target on the circle through the weave's entry point (at
        least R_d), circulating backwards on the UAV's side (clockwise right of û), in the air
        mass (target velocity u, no wind): the target overtakes at a safe distance and the back of
        the circle passes the capture lines at the entry gap. A UAV already on that circle ahead of
        the target keeps the sense it circles in (reversing there would turn it across the
        target's path) and goes round the front instead."""
        return self._air_circle_errors(north_m, east_m, kinematics, target, self._fall_back_radius(state),
                                       state.circulation)

    @staticmethod
    def _air_circle_errors(north_m: np.ndarray, east_m: np.ndarray, kinematics: Kinematics, target: TargetState,
                           radius_m: np.ndarray, circulation: np.ndarray) -> PathErrors:
        """The loiter field about the target in the air mass (target velocity u, no wind)."""
        airspeed = np.asarray(kinematics.airspeed_mps, dtype=float)
        in_air = TargetState(target.north_m, target.east_m, *velocity_through_air(target, kinematics),
                             target.turn_rate_rps)
        return LoiterGeometry(radius_m, circulation).errors(north_m, east_m, airspeed * kinematics.cos_heading,
                                                            airspeed * kinematics.sin_heading, in_air, airspeed)

    def _fall_back_radius(self, state: ConvoyState) -> np.ndarray:
        """The fall-back circle: through the weave's entry point, at least R_d."""
        return np.maximum(np.hypot(state.entry_gap_m, state.offset_m), np.asarray(self.standoff_m, dtype=float))

    def capture(self, state: ConvoyState, north_m: np.ndarray, east_m: np.ndarray, kinematics: Kinematics,
                target: TargetState, mask: np.ndarray) -> ConvoyState:
        """Start capture for the UAVs in `mask`: the side of the track they are on; JOIN where the
        capture line is reached behind the entry gap, or behind the target no nearer to it than
        JOIN_DISTANCE_FRACTION·R_d (a_pred, less |u|/v_a of the way in beyond 2r; an S-turn then
        loses the rest), else FALL_BACK."""
        course_t, _, _, along, lateral = self._frame(north_m, east_m, kinematics, target, state)
        u_n, u_e = velocity_through_air(target, kinematics)
        airspeed = np.asarray(kinematics.airspeed_mps, dtype=float)
        ratio = np.minimum(np.hypot(u_n, u_e) / airspeed, 0.999)
        radius = np.broadcast_to(np.asarray(self.radius_m, dtype=float), along.shape)
        standoff = np.broadcast_to(np.asarray(self.standoff_m, dtype=float), along.shape)
        side = np.where(lateral >= 0.0, 1.0, -1.0)
        off_track = wrap_angle(kinematics.heading_rad - course_t)
        predicted = predicted_along(along, np.abs(off_track), ratio, radius)
        predicted = predicted - ratio * np.maximum(np.abs(lateral - side * state.offset_m) - 2.0 * radius, 0.0)
        lands_at = landing_lateral(lateral, off_track, radius)
        safe = np.hypot(predicted, np.maximum(np.minimum(np.abs(lands_at), state.offset_m), 0.0)) >= \
            JOIN_DISTANCE_FRACTION * standoff
        phase = np.where((predicted <= -state.entry_gap_m) | ((predicted < 0.0) & safe), float(JOIN), float(FALL_BACK))
        circle = self._fall_back_radius(state)
        p_n, p_e = north_m - target.north_m, east_m - target.east_m
        rel_n, rel_e = airspeed * kinematics.cos_heading - u_n, airspeed * kinematics.sin_heading - u_e
        distance = np.maximum(np.hypot(p_n, p_e), 1e-9)
        tangential = (p_n * rel_e - p_e * rel_n) / distance
        on_circle = (np.abs(distance - circle) <= radius) & (np.abs(tangential) >= 0.3 * airspeed) & (along > 0.0)
        circulation = np.where(on_circle, np.sign(tangential), side)
        state = replace(state, phase=np.where(mask, phase, state.phase), side=np.where(mask, side, state.side),
                        reference_course_rad=np.where(mask, course_t, state.reference_course_rad),
                        circulation=np.where(mask, circulation, state.circulation),
                        period_time_s=np.where(mask, 0.0, state.period_time_s))
        # Near the entry point (not closing on it from far behind), the quickest safe rendezvous
        # replaces falling back or following the line (`tracking.rendezvous`: why).
        far = self._far_behind_entry(state, along, lateral)
        opening = (p_n * rel_n + p_e * rel_e) / distance  # the range rate through the air
        candidates = np.flatnonzero(mask & ~far & (opening > RENDEZVOUS_OPENING_FRACTION * airspeed)
                                    & (ratio >= RENDEZVOUS_MIN_SPEED_RATIO))
        if candidates.size == 0:
            return state
        speed = np.hypot(u_n, u_e)
        entry_distance = np.hypot(state.entry_gap_m, state.offset_m)
        keep_out = SAFE_DISTANCE_FRACTION * np.minimum(np.minimum(standoff, np.hypot(along, lateral)), entry_distance)
        airspeed = np.broadcast_to(airspeed, along.shape)
        horizon = np.clip(4.0 * (np.hypot(along, lateral) + state.entry_gap_m + 2.0 * math.pi * radius)
                          / np.maximum(airspeed - speed, 0.05 * airspeed), 30.0, 3000.0)
        i = candidates
        plan = rendezvous_plans(along[i], lateral[i], off_track[i], speed[i], airspeed[i], radius[i],
                                state.entry_gap_m[i], state.offset_m[i], keep_out[i], horizon[i])
        plan["deadline_s"] = PLAN_OVERRUN * plan["time_s"] + 2.0 * math.pi * radius[i] / airspeed[i]
        chosen = np.zeros(along.shape, dtype=bool)
        chosen[i] = plan["ok"]

        def planned(key: str, default: np.ndarray) -> np.ndarray:
            value = np.array(default, dtype=float)
            value[i] = np.where(plan["ok"], plan[key], value[i])
            return value

        return replace(state, phase=np.where(chosen, float(RENDEZVOUS), state.phase),
                       side=planned("side", state.side),
                       plan_heading_rad=planned("heading_rad", state.plan_heading_rad),
                       plan_turn=planned("first_turn", state.plan_turn),
                       plan_final_turn=planned("final_turn", state.plan_final_turn),
                       plan_deadline_s=planned("deadline_s", state.plan_deadline_s))

    def track_coordinates(self, north_m: np.ndarray, east_m: np.ndarray, kinematics: Kinematics, target: TargetState,
                          state: ConvoyState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(a, y, φ): how far ahead of the target the UAV is along û, a = (P − T)·û (negative:
        behind), how far right of its track, and heading − course of û (positive: to the right)."""
        course_t, _, _, along, lateral = self._frame(north_m, east_m, kinematics, target, state)
        return along, lateral, wrap_angle(kinematics.heading_rad - course_t)

    def update(self, state: ConvoyState, errors: PathErrors, distance_m: np.ndarray, speed_ratio: ArrayLike,
               dt_s: float, track_coordinates: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
               airspeed_mps: np.ndarray | float, capture_speed_ratio: ArrayLike | None = None,
               capture_turn_radius_m: ArrayLike | None = None) -> ConvoyState:
        """Capture transitions; accumulate the period's distance; switch lines on arrival; adapt
        α once per period. The regulated weave: flip its heading's sign across the track and
        integrate its gap error. `speed_ratio` is ρ of the pattern's geometry (at the airspeed it
        flies). The capture predicts where a full-rate turn onto û lands with ρ and the turn radius
        at the airspeed flown now, `capture_speed_ratio` and `capture_turn_radius_m` (defaults: ρ
        and r): with an airspeed range the UAV may still be slowing to the pattern's airspeed, and
        below the top speed its full-rate turn is tighter than r."""
        regulating = state.phase >= REGULATED
        if np.any(regulating):
            if track_coordinates is None:
                raise ValueError("the regulated weave needs track_coordinates (ConvoyGeometry.track_coordinates)")
            along, lateral, off_track = track_coordinates
            phase, active, circulation = regulated.next_phase(state.phase, state.active, state.circulation, along,
                                                              lateral, off_track, state.speed_ratio, self.standoff_m,
                                                              self.radius_m)
            integral = np.where(state.phase == REGULATED, regulated.next_integral(
                state.gap_integral_ms, along, lateral, self.standoff_m, airspeed_mps, dt_s), state.gap_integral_ms)
            # Back from a circle the weave starts afresh, as at capture.
            integral = np.where((state.phase == CIRCLING) & (phase == REGULATED), 0.0, integral)
            state = replace(state, phase=np.where(regulating, phase, state.phase),
                            circulation=np.where(regulating, circulation, state.circulation),
                            active=np.where(regulating, regulated.next_sign(active, lateral), state.active),
                            gap_integral_ms=np.where(regulating, integral, state.gap_integral_ms))
            if np.all(regulating):
                return state
            return where_state(regulating, state, self._thesis_update(
                state, errors, distance_m, speed_ratio, dt_s, track_coordinates, capture_speed_ratio,
                capture_turn_radius_m))
        return self._thesis_update(state, errors, distance_m, speed_ratio, dt_s, track_coordinates, capture_speed_ratio,
                                   capture_turn_radius_m)

    def _thesis_update(self, state: ConvoyState, errors: PathErrors, distance_m: np.ndarray, speed_ratio: ArrayLike,
                       dt_s: float, track_coordinates: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
                       capture_speed_ratio: ArrayLike | None = None,
                       capture_turn_radius_m: ArrayLike | None = None) -> ConvoyState:
        band = np.minimum(np.maximum(self.switch_band_fraction * state.offset_m, self.switch_band_min_m),
                          0.25 * state.offset_m)
        on_line = (np.abs(errors.cross_track_m) <= band) & (np.abs(errors.course_error_rad) <= SWITCH_COURSE_RAD)
        if track_coordinates is not None and np.any(state.phase != WEAVE):
            state = self._capture_step(state, on_line, *track_coordinates, speed_ratio, capture_speed_ratio,
                                       capture_turn_radius_m)
        weaving = state.phase == WEAVE
        integral = state.distance_integral + distance_m * dt_s
        period_time = state.period_time_s + dt_s
        # The band stays well inside the 2q between the lines, so a switch can never re-trigger.
        arrived = on_line & weaving
        completes = arrived & (state.active > 0)
        # A weave narrower than CENTRE_LINE_BELOW_M is flown as the target's track itself (catching
        # up): switching between lines centimetres apart would only chatter the bank. Its periods
        # are then timed by the weave it stands for, 4rα/v.
        straight = (state.offset_m < CENTRE_LINE_BELOW_M) & weaving
        if np.any(straight):
            radius = np.broadcast_to(np.asarray(self.radius_m, dtype=float), np.shape(state.alpha_rad))
            period = 4.0 * radius * state.alpha_rad / np.maximum(errors.along_path_speed_mps, 1.0)
            arrived = arrived & ~straight
            completes = np.where(straight, period_time >= period, completes)
        alpha, periods = state.alpha_rad, state.periods
        if np.any(completes):
            mean_distance = integral / np.maximum(period_time, 1e-9)
            error = mean_distance - np.broadcast_to(np.asarray(self.standoff_m, dtype=float), alpha.shape)
            adapt = completes & (periods > 0)  # the first arrival only ends the approach
            error_sum = np.where(adapt, state.error_sum_m + error, state.error_sum_m)
            ratio = np.broadcast_to(np.asarray(speed_ratio, dtype=float), alpha.shape)
            radius = np.broadcast_to(np.asarray(self.radius_m, dtype=float), alpha.shape)
            alpha = alpha.copy()
            for i in np.flatnonzero(adapt):
                wanted = -(self.adaptive_gain * error[i] + self.integral_gain * error_sum[i])
                alpha[i] = chord_angle_for_gap_change(ratio[i], radius[i], wanted)
            periods = periods + completes
            integral = np.where(completes, 0.0, integral)
            period_time = np.where(completes, 0.0, period_time)
        else:
            error_sum = state.error_sum_m
        return replace(
            state,
            active=np.where(arrived, -state.active, state.active),
            alpha_rad=alpha,
            offset_m=line_offset(alpha, self.radius_m) + np.zeros_like(alpha),
            distance_integral=integral,
            period_time_s=period_time,
            periods=periods,
            switches=state.switches + arrived,
            error_sum_m=error_sum,
        )

    def _capture_step(self, state: ConvoyState, on_line: np.ndarray, along: np.ndarray, lateral: np.ndarray,
                      off_track: np.ndarray, speed_ratio: ArrayLike, turn_speed_ratio: ArrayLike | None = None,
                      turn_radius_m: ArrayLike | None = None) -> ConvoyState:
        """The capture phases' transitions (class docstring); a UAV joining, or back from an
        S-turn, begins the weave on its capture line at the entry gap, its adaptive law from scratch.
        `turn_speed_ratio`, `turn_radius_m` (defaults ρ, r): ρ and the full-rate turn radius at the
        airspeed flown now, for where a turn onto û lands."""
        phase = state.phase
        radius = np.broadcast_to(np.asarray(self.radius_m, dtype=float), along.shape)
        ratio = np.broadcast_to(np.asarray(speed_ratio, dtype=float), along.shape)
        turning = ratio if turn_speed_ratio is None else np.broadcast_to(np.asarray(turn_speed_ratio, dtype=float),
                                                                        along.shape)
        turn_radius = radius if turn_radius_m is None else np.broadcast_to(np.asarray(turn_radius_m, dtype=float),
                                                                          along.shape)
        plan_turn = state.plan_turn
        rendezvous = phase == RENDEZVOUS
        if np.any(rendezvous):
            # The first turn ends on the planned heading; the straight ends where the final turn
            # (the planned direction, at the full rate) lands on the capture line: the
            # path-following law then flies that turn onto the line (JOIN).
            remaining = np.mod(plan_turn * (state.plan_heading_rad - off_track), TWO_PI)
            aligned = (plan_turn == 0.0) | (remaining <= PLAN_ALIGNED_RAD) | (remaining >= TWO_PI - PLAN_ALIGNED_RAD)
            plan_turn = np.where(rendezvous & aligned, 0.0, plan_turn)
            landing = landing_lateral(lateral, off_track, radius, state.plan_final_turn)
            to_go = state.side * state.offset_m - landing
            reached = aligned & ((to_go * np.sign(np.sin(off_track)) <= 0.0) | (np.abs(to_go) <= 1.0))
            overrun = state.period_time_s > state.plan_deadline_s
            phase = np.where(rendezvous & (reached | overrun), float(JOIN), phase)
        predicted = predicted_along(along, np.abs(off_track), turning, turn_radius)
        # Where the turn onto û lands sideways; hand over when that is near a capture line (on
        # whichever side), at most LANDING_MARGIN_FRACTION·r ahead of the entry gap and no nearer
        # the target than SAFE_DISTANCE_FRACTION·R_d — or once the UAV is r behind the entry gap anyway.
        lands_at = landing_lateral(lateral, off_track, turn_radius)
        landing_side = np.where(lands_at >= 0.0, 1.0, -1.0)
        standoff = np.broadcast_to(np.asarray(self.standoff_m, dtype=float), along.shape)
        near_line = (np.abs(lands_at - landing_side * state.offset_m) <= 0.5 * radius) & \
            (np.hypot(predicted, lands_at) >= SAFE_DISTANCE_FRACTION * standoff)
        landing = -state.entry_gap_m + LANDING_MARGIN_FRACTION * radius
        handover = (phase == FALL_BACK) & (((predicted <= landing) & near_line) | (along <= -state.entry_gap_m - radius))
        phase = np.where(handover, float(JOIN), phase)
        phase = np.where((phase == JOIN) & (along > 0.0), float(FALL_BACK), phase)
        phase = np.where((state.phase == SETTLE_OUT) & on_line, float(SETTLE_IN), phase)
        # `on_line` refers to the line flown this step: only a UAV that was on its capture line judges.
        judged = ((state.phase == JOIN) & (phase == JOIN) | (state.phase == SETTLE_IN)) & on_line
        excess = state.entry_gap_m + along  # > 0: ahead of the entry gap
        tolerance = SETTLE_TOLERANCE_FRACTION * radius
        regulate = regulated.fits(ratio, radius, standoff) if self.pattern == "regulated" else \
            np.zeros(along.shape, dtype=bool)
        # The regulated weave takes any gap from the entry gap (less the tolerance) on, and needs
        # no exact arrival (a lagging roll can keep a UAV from ever meeting the thesis's sub-metre
        # band): near its capture line and nearly parallel to it is enough.
        near_capture_line = (np.abs(lateral - state.side * state.offset_m)
                             <= np.maximum(NEAR_LINE_FRACTION * state.offset_m, NEAR_LINE_MIN_M)) \
            & (np.abs(off_track) <= NEAR_LINE_COURSE_RAD)
        # Near the line geometrically, not merely "on" what is flown: far behind, JOIN flies a
        # collision course onto the entry point, whose along-track gap is the entry gap itself.
        handed = (state.phase == JOIN) & (phase == JOIN) & regulate & near_capture_line & (excess >= -tolerance)
        begin = (judged & ~regulate & (np.abs(excess) <= tolerance)) | handed
        settle = judged & ~regulate & (excess > tolerance)
        phase = np.where(judged & (excess < -tolerance), float(JOIN), phase)
        settle_offset = state.settle_offset_m
        if np.any(settle):
            phase = np.where(settle, float(SETTLE_OUT), phase)
            settle_offset = settle_offset.copy()
            for i in np.flatnonzero(settle):
                theta = chord_angle_for_gap_change(min(max(ratio[i], 1e-3), 0.999), radius[i], excess[i])
                settle_offset[i] = 2.0 * radius[i] * (1.0 - math.cos(theta))
        # The capture line is on the side the UAV has come round to.
        side = np.where(handover, np.where(near_line, landing_side, np.where(lateral >= 0.0, 1.0, -1.0)), state.side)
        state = begin_weave(replace(state, phase=phase, settle_offset_m=settle_offset, side=side, plan_turn=plan_turn),
                             begin, regulate)
        if self.pattern == "regulated":
            # A target slow enough to circle at R_d (a car slowing for a junction while the UAV is
            # still capturing) is circled from wherever the capture has got to: the capture line
            # runs along the target's course, which such a target can change faster than the
            # capture follows it (measured: a random car at ρ 0.4–0.9 in wind, overflown at
            # 0.07·R_d and then 2.45·R_d away through a thesis S-turn).
            circle = (state.phase != WEAVE) & (state.phase < REGULATED) & regulated.can_circle(ratio, standoff, radius)
            if np.any(circle):
                state = replace(state, phase=np.where(circle, float(CIRCLING), state.phase),
                                circulation=np.where(circle, regulated.circling_sense(along, lateral, off_track, ratio),
                                                     state.circulation),
                                gap_integral_ms=np.where(circle, 0.0, state.gap_integral_ms))
        return state
