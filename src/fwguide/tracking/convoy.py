"""Convoy mode: weave behind the target between two lines at ±q, THESIS §9 (3.64)–(3.88), Fig 3.7.

Geometry. Lines l₊ and l₋ run parallel to the target's course through T ± q·n̂ (n̂ to the right of
the target's course). The UAV follows one with the Dubins sliding law; on reaching it (|y_e| ≤
the switch band and |χ_e| ≤ 5°) it switches to the other. Going from one line to the other is two
arcs of chord angle α (radius r), so 2q = 2r(1 − cos α) (3.68); one period (l₋ → l₊ → l₋) is four
arcs: the UAV flies L_u = 4rα (3.66), advances L_Tu = 4r·sin α along the track (3.67), the target
L_T = 4rα·v_t/v_a (3.69), and the gap changes by ΔL = L_T − L_Tu = 4r(α·ρ − sin α), ρ = v_t/v_a
(3.70). The gap holds when sin α/α = ρ: `chord_angle_exact` solves it (brentq); (3.74) is its
Taylor start α₀ ≈ √(6(1 − ρ)) and (3.75) q₀ ≈ r·α₀²/2.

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

import functools
import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq

from fwguide.frames import wrap_angle
from fwguide.paths.base import PathErrors
from fwguide.targets import TargetState

ALPHA_MIN_RAD, ALPHA_MAX_RAD = 0.15, 3.0
SWITCH_COURSE_RAD = math.radians(5.0)
CENTRE_LINE_BELOW_M = 2.0



def chord_angle_exact(speed_ratio: float) -> float:
    """α with sin α/α = ρ (the gap-holding weave), 0 < ρ < 1."""
    if not 0.0 < speed_ratio < 1.0:
        raise ValueError(f"speed ratio v_t/v_a = {speed_ratio!r}: convoy needs 0 < ρ < 1")
    return float(brentq(lambda a: math.sin(a) / a - speed_ratio, 1e-9, math.pi - 1e-12, xtol=1e-14))


def chord_angle_start(speed_ratio: float) -> float:
    """THESIS (3.74): α₀ ≈ √(6(v_a − v_t)/v_a), the Taylor root of sin α/α = ρ."""
    return math.sqrt(6.0 * (1.0 - speed_ratio))


def gap_change(alpha_rad, speed_ratio, radius_m):
    """ΔL = 4r(α·ρ − sin α): how much the gap to the target grows over one period (3.70)."""
    return 4.0 * radius_m * (alpha_rad * speed_ratio - np.sin(alpha_rad))


def chord_angle_for_gap_change(speed_ratio: float, radius_m: float, wanted_m: float) -> float:
    """α whose period changes the gap by `wanted_m` (clamped to what [α_min, α_max] can do)."""
    low = gap_change(ALPHA_MIN_RAD, speed_ratio, radius_m)
    high = gap_change(ALPHA_MAX_RAD, speed_ratio, radius_m)
    if wanted_m <= low:
        return ALPHA_MIN_RAD
    if wanted_m >= high:
        return ALPHA_MAX_RAD
    return float(brentq(lambda a: gap_change(a, speed_ratio, radius_m) - wanted_m, ALPHA_MIN_RAD, ALPHA_MAX_RAD,
                        xtol=1e-12))


def line_offset(alpha_rad, radius_m):
    """q = r(1 − cos α), THESIS (3.68) (its Taylor form r·α²/2 is (3.86))."""
    return radius_m * (1.0 - np.cos(alpha_rad))


@dataclass(frozen=True)
class ConvoyState:
    """Per UAV (N,): active line (+1 right, −1 left), chord angle α, offset q, the running
    distance integral and time of the current period, completed periods, switches, last course."""

    active: np.ndarray
    alpha_rad: np.ndarray
    offset_m: np.ndarray
    distance_integral: np.ndarray
    period_time_s: np.ndarray
    periods: np.ndarray
    switches: np.ndarray
    course_rad: np.ndarray
    error_sum_m: np.ndarray


@dataclass(frozen=True)
class ConvoyGeometry:
    standoff_m: float | np.ndarray
    radius_m: float | np.ndarray
    adaptive_gain: float = 0.5
    integral_gain: float = 0.1
    switch_band_fraction: float = 0.02
    switch_band_min_m: float = 0.5

    def start(self, count: int, speed_ratio, target_course_rad) -> ConvoyState:
        ratio = np.broadcast_to(np.asarray(speed_ratio, dtype=float), (count,))
        alpha = np.array([chord_angle_exact(min(max(r, 1e-3), 0.999)) for r in ratio])
        zeros = np.zeros(count)
        return ConvoyState(np.ones(count), alpha, line_offset(alpha, self.radius_m) + zeros, zeros.copy(), zeros.copy(),
                           zeros.copy(), zeros.copy(), np.broadcast_to(target_course_rad, (count,)).astype(float),
                           zeros.copy())

    def errors(self, north_m, east_m, ground_north_mps, ground_east_mps, target: TargetState,
               state: ConvoyState) -> tuple[PathErrors, ConvoyState]:
        speed = target.speed_mps
        moving = speed > 0.1
        course_t = np.where(moving, np.arctan2(target.east_mps, target.north_mps), state.course_rad)
        state = replace(state, course_rad=course_t)
        t_n, t_e = np.cos(course_t), np.sin(course_t)
        r_n, r_e = -t_e, t_n
        offset = np.where(state.offset_m < CENTRE_LINE_BELOW_M, 0.0, state.active * state.offset_m)
        d_n = north_m - (target.north_m + offset * r_n)
        d_e = east_m - (target.east_m + offset * r_e)
        cross_track = d_n * r_n + d_e * r_e
        rel_n = ground_north_mps - target.north_mps
        rel_e = ground_east_mps - target.east_mps
        course = np.arctan2(ground_east_mps, ground_north_mps)
        course_error = wrap_angle(course - course_t)
        ground_speed = np.hypot(ground_north_mps, ground_east_mps)
        errors = PathErrors(
            cross_track_m=cross_track,
            cross_track_rate_mps=rel_n * r_n + rel_e * r_e,
            along_path_speed_mps=ground_speed * np.cos(course_error),
            course_error_rad=course_error,
            path_course_rad=course_t,
            curvature_1pm=0.0,
            path_course_rate_rps=np.broadcast_to(target.turn_rate_rps, cross_track.shape),
            along_track_m=d_n * t_n + d_e * t_e,
        )
        return errors, state

    def update(self, state: ConvoyState, errors: PathErrors, distance_m, speed_ratio, dt_s: float) -> ConvoyState:
        """Accumulate the period's distance; switch lines on arrival; adapt α once per period."""
        integral = state.distance_integral + distance_m * dt_s
        period_time = state.period_time_s + dt_s
        # The band stays well inside the 2q between the lines, so a switch can never re-trigger.
        band = np.minimum(np.maximum(self.switch_band_fraction * state.offset_m, self.switch_band_min_m),
                          0.25 * state.offset_m)
        arrived = (np.abs(errors.cross_track_m) <= band) & (np.abs(errors.course_error_rad) <= SWITCH_COURSE_RAD)
        completes = arrived & (state.active > 0)
        # A weave narrower than CENTRE_LINE_BELOW_M is flown as the target's track itself (catching
        # up): switching between lines centimetres apart would only chatter the bank. Its periods
        # are then timed by the weave it stands for, 4rα/v.
        straight = state.offset_m < CENTRE_LINE_BELOW_M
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
        return ConvoyState(
            active=np.where(arrived, -state.active, state.active),
            alpha_rad=alpha,
            offset_m=line_offset(alpha, self.radius_m) + np.zeros_like(alpha),
            distance_integral=integral,
            period_time_s=period_time,
            periods=periods,
            switches=state.switches + arrived,
            course_rad=state.course_rad,
            error_sum_m=error_sum,
        )


def ideal_weave_distance(speed_ratio: float, standoff_over_r: float, samples: int = 4000):
    """Distance/r over one period of the ideal weave (four arcs of the exact α, radius r, the
    target straight at ρ·v_a), its mean set to R_d: the model behind the predictions."""
    alpha = chord_angle_exact(speed_ratio)
    arc = np.linspace(0.0, 4.0 * alpha, samples, endpoint=False)
    step = arc[1] - arc[0]
    segment = np.minimum((arc / alpha).astype(int), 3)
    u = arc - segment * alpha
    heading = np.choose(segment, [u, alpha - u, -u, -alpha + u])
    along = np.cumsum(np.cos(heading)) * step
    lateral = np.cumsum(np.sin(heading)) * step
    lateral -= 0.5 * (lateral.max() + lateral.min())
    gap = speed_ratio * arc - along
    def mean_distance(shift):
        return float(np.mean(np.hypot(shift + gap, lateral))) - standoff_over_r
    low = -gap.min()
    shift = brentq(mean_distance, low, low + 10.0 * standoff_over_r + 10.0) if mean_distance(low) < 0 else low
    return np.hypot(shift + gap, lateral)


def predicted_convoy_deviation(speed_ratio: float, standoff_over_r: float) -> float:
    """Largest |R − mean R|/R_d of the ideal weave: the error convoy mode should be expected to
    have (Table 1's measure). Inputs are rounded to 1e-4 and the answer cached (auto mode asks
    every step)."""
    return _cached_deviation(round(float(speed_ratio), 4), round(float(standoff_over_r), 4))


@functools.lru_cache(maxsize=4096)
def _cached_deviation(speed_ratio: float, standoff_over_r: float) -> float:
    distance = ideal_weave_distance(speed_ratio, standoff_over_r)
    return float(np.max(np.abs(distance - standoff_over_r)) / standoff_over_r)
