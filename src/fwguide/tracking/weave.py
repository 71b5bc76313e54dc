"""The ideal weave behind a straight target, THESIS §9 (3.64)–(3.75), Fig 3.7: its chord angle,
line offset, period, entry gap and the distance deviation it predicts (the model convoy mode flies to).

Geometry. Lines l₊ and l₋ run parallel to the target's course through T ± q·n̂ (n̂ to the right of
the target's course). The UAV follows one with the Dubins sliding law; on reaching it (|y_e| ≤
the switch band and |χ_e| ≤ 5°) it switches to the other. Going from one line to the other is two
arcs of chord angle α (radius r), so 2q = 2r(1 − cos α) (3.68); one period (l₋ → l₊ → l₋) is four
arcs: the UAV flies L_u = 4rα (3.66), advances L_Tu = 4r·sin α along the track (3.67), the target
L_T = 4rα·v_t/v_a (3.69), and the gap changes by ΔL = L_T − L_Tu = 4r(α·ρ − sin α), ρ = v_t/v_a
(3.70). The gap holds when sin α/α = ρ: `chord_angle_exact` solves it (brentq); (3.74) is its
Taylor start α₀ ≈ √(6(1 − ρ)) and (3.75) q₀ ≈ r·α₀²/2.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike


def brentq(function: Callable[[float], float], low: float, high: float, **options: float) -> float:
    """scipy.optimize.brentq, imported on first use (scipy costs every command's start)."""
    from scipy.optimize import brentq as root

    return float(root(function, low, high, **options))


ALPHA_MIN_RAD, ALPHA_MAX_RAD = 0.15, 3.0
"""The adaptive law's clamp on the chord angle α."""


def chord_angle_exact(speed_ratio: float) -> float:
    """α with sin α/α = ρ (the gap-holding weave), 0 < ρ < 1."""
    if not 0.0 < speed_ratio < 1.0:
        raise ValueError(f"speed ratio v_t/v_a = {speed_ratio!r}: convoy needs 0 < ρ < 1")
    return float(brentq(lambda a: math.sin(a) / a - speed_ratio, 1e-9, math.pi - 1e-12, xtol=1e-14))


def chord_angle_start(speed_ratio: float) -> float:
    """THESIS (3.74): α₀ ≈ √(6(v_a − v_t)/v_a), the Taylor root of sin α/α = ρ."""
    return math.sqrt(6.0 * (1.0 - speed_ratio))


def gap_change(alpha_rad: np.ndarray | float, speed_ratio: np.ndarray | float,
               radius_m: np.ndarray | float) -> np.ndarray | float:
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


def line_offset(alpha_rad: np.ndarray | float, radius_m: np.ndarray | float) -> np.ndarray | float:
    """q = r(1 − cos α), THESIS (3.68) (its Taylor form r·α²/2 is (3.86))."""
    return radius_m * (1.0 - np.cos(alpha_rad))



def weave_period_s(speed_ratio: ArrayLike, radius_m: ArrayLike, airspeed_mps: ArrayLike) -> np.ndarray | float:
    """One full cycle of the ideal weave (four arcs of the exact α): 4rα/v_a (3.66)."""
    ratio = np.atleast_1d(np.asarray(speed_ratio, dtype=float))
    alpha = np.array([chord_angle_exact(min(max(rho, 1e-3), 0.999)) for rho in ratio])
    period = 4.0 * np.asarray(radius_m, dtype=float) * alpha / np.asarray(airspeed_mps, dtype=float)
    return period if np.ndim(speed_ratio) else float(period[0])



def _ideal_weave(speed_ratio: float, standoff_over_r: float, samples: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """(along-track gap/r, lateral/r) over one period of the ideal weave (four arcs of the exact
    α, radius r, the target straight at ρ·v_a), the gap shifted so the mean distance is R_d,
    starting at an arrival on a line."""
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
    def mean_distance(shift: float) -> float:
        return float(np.mean(np.hypot(shift + gap, lateral))) - standoff_over_r
    low = -gap.min()
    shift = brentq(mean_distance, low, low + 10.0 * standoff_over_r + 10.0) if mean_distance(low) < 0 else low
    return shift + gap, lateral


def ideal_weave_distance(speed_ratio: float, standoff_over_r: float, samples: int = 4000) -> np.ndarray:
    """Distance/r over one period of the ideal weave, its mean set to R_d: the model behind the
    predictions."""
    gap, lateral = _ideal_weave(speed_ratio, standoff_over_r, samples)
    return np.hypot(gap, lateral)


@functools.lru_cache(maxsize=4096)
def _cached_entry_gap(speed_ratio: float, standoff_over_r: float) -> float:
    gap, _ = _ideal_weave(speed_ratio, standoff_over_r)
    return float(gap[0])


def weave_entry_gap(speed_ratio: float, standoff_over_r: float) -> float:
    """g_e/r: the along-track gap behind the target at a line arrival of the ideal weave whose
    mean distance is R_d — where convoy capture hands over to the weave."""
    return _cached_entry_gap(round(float(speed_ratio), 4), round(float(standoff_over_r), 4))


def predicted_convoy_deviation(speed_ratio: float, standoff_over_r: float) -> float:
    """Largest |R − mean R|/R_d of the ideal weave: the error convoy mode should be expected to
    have (Table 1's measure). Inputs are rounded to 1e-4 and the answer cached (auto mode asks
    every step)."""
    return _cached_deviation(round(float(speed_ratio), 4), round(float(standoff_over_r), 4))


@functools.lru_cache(maxsize=4096)
def _cached_deviation(speed_ratio: float, standoff_over_r: float) -> float:
    distance = ideal_weave_distance(speed_ratio, standoff_over_r)
    return float(np.max(np.abs(distance - standoff_over_r)) / standoff_over_r)
