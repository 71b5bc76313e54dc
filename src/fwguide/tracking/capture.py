"""Capture: how soon a UAV can reach its tracking pattern, and the band that says it has.

Capture is declared at the first time from which the UAV–target distance R stays inside the
band R_d·(1 ± b) for one full pattern period (in convoy also with the UAV not ahead of the
target), b = max(allowed error fraction, 1.5 × the mode's predicted deviation)
(`capture_band_fraction`). `capture_time_bound_s` is a lower bound on that time from a given
start, in closed form, computed before flying. Derivation (docs/tracking.md, "Capture"):

Relative frame. With p = P − T the UAV's position relative to the target, u = v_t − w the
target's velocity relative to the air (steady wind w), and ĥ the UAV's heading,
ṗ = v_a·ĥ − u, so p(t) = c(t) + x(t) with c(t) = p₀ − u·t and x(t) = ∫v_a·ĥ dτ the UAV's
displacement in the air mass. x is what the UAV controls: a path of speed v_a and curvature
≤ 1/r starting at heading ĥ₀.

Support function. The largest displacement along a unit direction ê after time t is reached by
turning towards ê at the full rate and then flying straight:
    h(β, t) = r·(sin β − sin(β − v_a·t/r))      for v_a·t/r ≤ β,
    h(β, t) = r·sin β + v_a·t − β·r              after,
with β ∈ [0, π] the angle between ĥ₀ and ê (cos is decreasing in |θ| on [0, π], so reducing
the angle as fast as possible maximises ∫cos θ). h is convex in t (its slope v_a·cos(β − v_a t/r)
grows to v_a) and decreasing in β.

Outer edge. |p(t)| ≤ R_hi needs x·ê ≥ |c| − R_hi for ê = −c/|c| (|c + x| ≥ |c| − x·ê). As t
grows, −c(t) turns monotonically from −p₀ towards u, so every such ê lies on that arc and its β
is at least β_min, the angle from ĥ₀ to the arc. Capture by t therefore needs
h(β_min, t) ≥ |p₀ − u·t| − R_hi. h is replaced by the piecewise-linear U ≥ h (its chord from 0
to t_β = β_min·r/v_a, by convexity, then h itself, which is linear there): on each piece the
condition is |p₀ − u·t| = a·t + b, a quadratic, so the first time is a root in closed form.
Inner edge (start inside R_lo): |x| ≤ v_a·t gives |p₀ − u·t| + v_a·t ≥ R_lo, a quadratic again.
Convoy, "not ahead" (along-track a = p·û ≤ 0): x·(−û) ≥ a₀ − |u|·t with β the angle from ĥ₀ to
−û: the same piecewise-linear U against a line. The bound is the largest of these.

It is exact for a constant-velocity target in steady wind, and ignores the band's upper time
(staying in it for a period), so it is a true lower bound on capture_time_s (tested on every run
the tests fly). Distances are in metres, speeds in m/s, angles in radians.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import elementwise, maximum, njit

PREDICTED_DEVIATION_FACTOR = 1.5


@njit
def capture_band_at(allowed_error_fraction: float, predicted_deviation: float) -> float:
    """b = max(allowed, 1.5 × predicted deviation): the capture band is R_d·(1 ± b)."""
    return maximum(allowed_error_fraction, PREDICTED_DEVIATION_FACTOR * predicted_deviation)


def capture_band_fraction(allowed_error_fraction: ArrayLike, predicted_deviation: ArrayLike) -> np.ndarray | float:
    """`capture_band_at` of each value."""
    return elementwise(capture_band_at, allowed_error_fraction, predicted_deviation)


def _angle_between(a_n: float, a_e: float, b_n: float, b_e: float) -> float:
    return math.atan2(abs(a_n * b_e - a_e * b_n), a_n * b_n + a_e * b_e)


def _min_angle_to_arc(h_n: float, h_e: float, start_n: float, start_e: float, end_n: float, end_e: float) -> float:
    """Smallest angle from unit ĥ to the shorter arc of directions from `start` to `end`."""
    arc = _angle_between(start_n, start_e, end_n, end_e)
    to_start = _angle_between(h_n, h_e, start_n, start_e)
    to_end = _angle_between(h_n, h_e, end_n, end_e)
    if abs(to_start + to_end - arc) < 1e-9:
        return 0.0
    return min(to_start, to_end)


def _quadratic_roots(a2: float, a1: float, a0: float, low: float, high: float) -> list[float]:
    """Real roots of a2·t² + a1·t + a0 in [low, high], ascending."""
    roots = []
    if abs(a2) < 1e-15:
        if abs(a1) > 1e-15:
            roots = [-a0 / a1]
    else:
        disc = a1 * a1 - 4.0 * a2 * a0
        if disc >= 0.0:
            q = -0.5 * (a1 + math.copysign(math.sqrt(disc), a1))
            roots = [q / a2] + ([a0 / q] if q != 0.0 else [])
    return sorted(max(t, low) for t in roots if low - 1e-9 <= t <= high + 1e-9)


def _support_pieces(beta: float, airspeed: float, radius: float) -> list[tuple[float, float, float, float]]:
    """U(t) ≥ h(β, t) as [(t_from, t_to, slope, intercept)]: the chord, then the line."""
    t_beta = beta * radius / airspeed
    pieces = []
    if t_beta > 0.0:
        pieces.append((0.0, t_beta, radius * math.sin(beta) / t_beta, 0.0))
    pieces.append((t_beta, math.inf, airspeed, radius * math.sin(beta) - beta * radius))
    return pieces


def _first_time_reaching(p_n: float, p_e: float, u_n: float, u_e: float, reach: float,
                         pieces: list[tuple[float, float, float, float]]) -> float:
    """First t ≥ 0 with U(t) ≥ |p − u·t| − reach, U given by its linear pieces."""
    uu, pu, pp = u_n * u_n + u_e * u_e, p_n * u_n + p_e * u_e, p_n * p_n + p_e * p_e
    for t0, t1, slope, intercept in pieces:
        value = slope * t0 + intercept + reach
        if value >= 0.0 and value * value >= pp - 2.0 * pu * t0 + uu * t0 * t0:
            return t0
        # |p − u t|² = (slope·t + intercept + reach)², with the right side ≥ 0
        k = intercept + reach
        for root in _quadratic_roots(uu - slope * slope, -2.0 * pu - 2.0 * slope * k, pp - k * k, t0, t1):
            if slope * root + k >= -1e-9:
                return root
    return math.inf


def capture_time_bound_s(start_north_m: float, start_east_m: float, heading_rad: float, target_north_mps: float,
                         target_east_mps: float, airspeed_mps: float, turn_radius_m: float, standoff_m: float,
                         band_fraction: float, *, wind_north_mps: float = 0.0, wind_east_mps: float = 0.0,
                         convoy: bool = False) -> float:
    """Lower bound on capture_time_s for a UAV at (north, east) relative to the target, heading
    ψ, after a target moving at constant velocity (docstring of this module). inf if the target
    outruns the UAV through the air (|v_t − w| ≥ v_a) and the UAV starts outside the band."""
    p_n, p_e = float(start_north_m), float(start_east_m)
    u_n, u_e = float(target_north_mps) - float(wind_north_mps), float(target_east_mps) - float(wind_east_mps)
    v, r = float(airspeed_mps), float(turn_radius_m)
    h_n, h_e = math.cos(heading_rad), math.sin(heading_rad)
    low, high = standoff_m * (1.0 - band_fraction), standoff_m * (1.0 + band_fraction)
    distance = math.hypot(p_n, p_e)
    speed_u = math.hypot(u_n, u_e)
    bound = 0.0
    if distance > high:
        if speed_u >= v:
            return math.inf
        end_n, end_e = (u_n / speed_u, u_e / speed_u) if speed_u > 0.0 else (-p_n / distance, -p_e / distance)
        beta = _min_angle_to_arc(h_n, h_e, -p_n / distance, -p_e / distance, end_n, end_e)
        bound = _first_time_reaching(p_n, p_e, u_n, u_e, high, _support_pieces(beta, v, r))
    elif distance < low:
        # |p₀ − u t| + v_a t ≥ R_lo: the first root of (|u|² − v_a²)t² + 2(R_lo·v_a − p₀·u)t + |p₀|² − R_lo².
        roots = _quadratic_roots(speed_u * speed_u - v * v, 2.0 * (low * v - (p_n * u_n + p_e * u_e)),
                                 distance * distance - low * low, 0.0, math.inf)
        bound = roots[0] if roots else math.inf
    if convoy and speed_u > 0.0:
        t_n, t_e = u_n / speed_u, u_e / speed_u
        ahead = p_n * t_n + p_e * t_e
        if ahead > 0.0:
            beta = _angle_between(h_n, h_e, -t_n, -t_e)
            # U(t) ≥ a₀ − |u|·t on linear pieces: (slope + |u|)·t + intercept − a₀ ≥ 0.
            for t0, t1, slope, intercept in _support_pieces(beta, v, r):
                rate = slope + speed_u
                start_value = rate * t0 + intercept - ahead
                if start_value >= 0.0:
                    bound = max(bound, t0)
                    break
                if rate > 0.0 and (ahead - intercept) / rate <= t1:
                    bound = max(bound, (ahead - intercept) / rate)
                    break
    return float(bound)


def capture_time_bounds_s(start_north_m: ArrayLike, start_east_m: ArrayLike, heading_rad: ArrayLike,
                          target_north_mps: ArrayLike, target_east_mps: ArrayLike, airspeed_mps: ArrayLike,
                          turn_radius_m: ArrayLike, standoff_m: ArrayLike, band_fraction: ArrayLike, *,
                          wind_north_mps: ArrayLike = 0.0, wind_east_mps: ArrayLike = 0.0,
                          convoy: ArrayLike = False) -> np.ndarray:
    """`capture_time_bound_s` for arrays (N,) of starts (and per-UAV parameters)."""
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (
        start_north_m, start_east_m, heading_rad, target_north_mps, target_east_mps, airspeed_mps, turn_radius_m,
        standoff_m, band_fraction, wind_north_mps, wind_east_mps)), np.asarray(convoy, dtype=bool))
    return np.array([capture_time_bound_s(*row[:9], wind_north_mps=row[9], wind_east_mps=row[10],
                                          convoy=bool(row[11]))
                     for row in zip(*(a.ravel() for a in arrays))]).reshape(arrays[0].shape)
