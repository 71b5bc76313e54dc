"""The ideal weave behind a straight target, THESIS §9 (3.64)–(3.75), Fig 3.7: its chord angle,
line offset, period, entry gap and the distance deviation it predicts (the model convoy mode flies to).

Geometry. Lines l₊ and l₋ run parallel to the target's course through T ± q·n̂ (n̂ to the right of
the target's course). The UAV follows one with the Dubins sliding law; on reaching it (|y_e| ≤
the switch band and |χ_e| ≤ 5°) it switches to the other. Going from one line to the other is two
arcs of chord angle α (radius r), so 2q = 2r(1 − cos α) (3.68); one period (l₋ → l₊ → l₋) is four
arcs: the UAV flies L_u = 4rα (3.66), advances L_Tu = 4r·sin α along the track (3.67), the target
L_T = 4rα·v_t/v_a (3.69), and the gap changes by ΔL = L_T − L_Tu = 4r(α·ρ − sin α), ρ = v_t/v_a
(3.70). The gap holds when sin α/α = ρ: `chord_angle_exact` solves it (Brent's method,
`fwguide.numerics`, SciPy's brentq step for step); (3.74) is its Taylor start α₀ ≈ √(6(1 − ρ)) and
(3.75) q₀ ≈ r·α₀²/2. The solvers and the ideal weave are scalar kernels (`*_at`, `ideal_weave_into`)
that the compiled tracking step calls; the functions of floats and arrays run the same kernels.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable

import numba
import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import elementwise, maximum, njit
from fwguide.numerics import (BRENT_CONTINUE, BRENT_RTOL, BRENT_XTOL, array_sum, brent_begin, brent_next, brent_point,
                              brent_root)


def brentq(function: Callable[[float], float], low: float, high: float, **options: float) -> float:
    """scipy.optimize.brentq, imported on first use (scipy costs every command's start)."""
    from scipy.optimize import brentq as root

    return float(root(function, low, high, **options))


ALPHA_MIN_RAD, ALPHA_MAX_RAD = 0.15, 3.0
"""The adaptive law's clamp on the chord angle α."""
IDEAL_WEAVE_SAMPLES = 4000
"""Samples over one period of the ideal weave (its entry gap and predicted deviation)."""
CHORD_ANGLE_XTOL = 1e-14
GAP_CHANGE_XTOL = 1e-12


@njit
def chord_angle_at(speed_ratio: float) -> float:
    """α with sin α/α = ρ, 0 < ρ < 1 (NaN outside): Brent's method on [1e-9, π − 1e-12]."""
    if not 0.0 < speed_ratio < 1.0:
        return math.nan
    low, high = 1e-9, math.pi - 1e-12
    state, status = brent_begin(low, high, math.sin(low) / low - speed_ratio, math.sin(high) / high - speed_ratio,
                                CHORD_ANGLE_XTOL, BRENT_RTOL)
    while status == BRENT_CONTINUE:
        alpha = brent_point(state)
        state, status = brent_next(state, math.sin(alpha) / alpha - speed_ratio, CHORD_ANGLE_XTOL, BRENT_RTOL)
    return brent_root(state, status)


def chord_angle_exact(speed_ratio: float) -> float:
    """α with sin α/α = ρ (the gap-holding weave), 0 < ρ < 1."""
    if not 0.0 < speed_ratio < 1.0:
        raise ValueError(f"speed ratio v_t/v_a = {speed_ratio!r}: convoy needs 0 < ρ < 1")
    return float(chord_angle_at(float(speed_ratio)))


def chord_angle_start(speed_ratio: float) -> float:
    """THESIS (3.74): α₀ ≈ √(6(v_a − v_t)/v_a), the Taylor root of sin α/α = ρ."""
    return math.sqrt(6.0 * (1.0 - speed_ratio))


@njit
def gap_change_at(alpha_rad: float, speed_ratio: float, radius_m: float) -> float:
    """ΔL = 4r(α·ρ − sin α): how much the gap to the target grows over one period (3.70)."""
    return 4.0 * radius_m * (alpha_rad * speed_ratio - math.sin(alpha_rad))


def gap_change(alpha_rad: ArrayLike, speed_ratio: ArrayLike, radius_m: ArrayLike) -> np.ndarray | float:
    """`gap_change_at` of each value."""
    return elementwise(gap_change_at, alpha_rad, speed_ratio, radius_m)


@njit
def chord_angle_for_gap_change_at(speed_ratio: float, radius_m: float, wanted_m: float) -> float:
    """α whose period changes the gap by `wanted_m` (clamped to what [α_min, α_max] can do)."""
    low = gap_change_at(ALPHA_MIN_RAD, speed_ratio, radius_m)
    high = gap_change_at(ALPHA_MAX_RAD, speed_ratio, radius_m)
    if wanted_m <= low:
        return ALPHA_MIN_RAD
    if wanted_m >= high:
        return ALPHA_MAX_RAD
    state, status = brent_begin(ALPHA_MIN_RAD, ALPHA_MAX_RAD, low - wanted_m, high - wanted_m, GAP_CHANGE_XTOL,
                                BRENT_RTOL)
    while status == BRENT_CONTINUE:
        alpha = brent_point(state)
        state, status = brent_next(state, gap_change_at(alpha, speed_ratio, radius_m) - wanted_m, GAP_CHANGE_XTOL,
                                   BRENT_RTOL)
    return brent_root(state, status)


@njit
def line_offset_at(alpha_rad: float, radius_m: float) -> float:
    """q = r(1 − cos α), THESIS (3.68) (its Taylor form r·α²/2 is (3.86))."""
    return radius_m * (1.0 - math.cos(alpha_rad))


def line_offset(alpha_rad: ArrayLike, radius_m: ArrayLike) -> np.ndarray | float:
    """`line_offset_at` of each value."""
    return elementwise(line_offset_at, alpha_rad, radius_m)


@njit
def weave_period_at(alpha_rad: float, radius_m: float, speed_mps: float) -> float:
    """One period of the weave of chord angle α flown at `speed_mps`: four arcs, 4rα/v (3.66)."""
    return 4.0 * radius_m * alpha_rad / speed_mps


def weave_period_s(speed_ratio: ArrayLike, radius_m: ArrayLike, airspeed_mps: ArrayLike) -> np.ndarray | float:
    """One full cycle of the ideal weave (four arcs of the exact α): 4rα/v_a (3.66)."""
    ratio = np.atleast_1d(np.asarray(speed_ratio, dtype=float))
    alpha = np.array([chord_angle_exact(min(max(rho, 1e-3), 0.999)) for rho in ratio])
    period = np.asarray(elementwise(weave_period_at, alpha, radius_m, airspeed_mps))
    return period if np.ndim(speed_ratio) else float(np.ravel(period)[0])


@njit
def _mean_distance_error(shift: float, gap: np.ndarray, lateral: np.ndarray, distance: np.ndarray,
                         standoff_over_r: float) -> float:
    for i in range(gap.shape[0]):
        distance[i] = math.hypot(shift + gap[i], lateral[i])
    return array_sum(distance) / gap.shape[0] - standoff_over_r


@njit
def ideal_weave_into(speed_ratio: float, standoff_over_r: float, gap: np.ndarray, lateral: np.ndarray,
                     distance: np.ndarray) -> None:
    """Fill (gap, lateral, distance) with the ideal weave of `_ideal_weave` (its samples: the arrays'
    length; every array /r), as NumPy computes it there (linspace, cumsum, a pairwise mean)."""
    samples = gap.shape[0]
    alpha = chord_angle_at(speed_ratio)
    step = 4.0 * alpha / samples
    along = 0.0
    across = 0.0
    for i in range(samples):
        arc = i * step + 0.0
        segment = min(int(arc / alpha), 3)
        u = arc - segment * alpha
        heading = u if segment == 0 else (alpha - u if segment == 1 else (-u if segment == 2 else -alpha + u))
        along += math.cos(heading)
        across += math.sin(heading)
        gap[i] = speed_ratio * arc - along * step
        lateral[i] = across * step
    highest, lowest = lateral[0], lateral[0]
    for i in range(samples):
        highest = max(highest, lateral[i])
        lowest = min(lowest, lateral[i])
    middle = 0.5 * (highest + lowest)
    smallest_gap = gap[0]
    for i in range(samples):
        lateral[i] -= middle
        smallest_gap = min(smallest_gap, gap[i])
    low = -smallest_gap
    shift = low
    f_low = _mean_distance_error(low, gap, lateral, distance, standoff_over_r)
    if f_low < 0.0:
        high = low + 10.0 * standoff_over_r + 10.0
        state, status = brent_begin(low, high, f_low, _mean_distance_error(high, gap, lateral, distance,
                                                                           standoff_over_r), BRENT_XTOL, BRENT_RTOL)
        while status == BRENT_CONTINUE:
            point = brent_point(state)
            state, status = brent_next(state, _mean_distance_error(point, gap, lateral, distance, standoff_over_r),
                                       BRENT_XTOL, BRENT_RTOL)
        shift = brent_root(state, status)
    for i in range(samples):
        gap[i] += shift
        distance[i] = math.hypot(gap[i], lateral[i])


@njit
def ideal_weave_summary(speed_ratio: float, standoff_over_r: float) -> tuple[float, float]:
    """(entry gap g_e/r, predicted deviation) of the ideal weave (`weave_entry_gap`,
    `predicted_convoy_deviation`, unrounded)."""
    gap = np.empty(IDEAL_WEAVE_SAMPLES)
    lateral = np.empty(IDEAL_WEAVE_SAMPLES)
    distance = np.empty(IDEAL_WEAVE_SAMPLES)
    ideal_weave_into(speed_ratio, standoff_over_r, gap, lateral, distance)
    largest = 0.0
    for i in range(IDEAL_WEAVE_SAMPLES):
        largest = maximum(abs(distance[i] - standoff_over_r), largest)  # NaN-propagating: no weave, no zero
    return gap[0], largest / standoff_over_r


@njit
def weave_key(value: float) -> float:
    """`value` rounded to 1e-4 as np.round rounds (rint(x·10⁴)/10⁴): the ideal weave is looked up
    (and cached) by its rounded inputs."""
    return np.rint(value * 10000.0) / 10000.0


@njit
def ratio_key(speed_ratio: float) -> float:
    """ρ's key (`weave_key`), kept inside the weave's domain 0 < ρ < 1: ρ in (0, 5e-5) looks up
    1e-4, ρ in [0.99995, 1) 0.9999 (rounded to 0 or 1 they had no weave: auto mode used to stop
    there with a ValueError, found by a differential fuzz on a random target)."""
    return min(max(weave_key(speed_ratio), 1e-4), 0.9999)


RATIO_KEYS = 10_000
"""ρ's keys, k = ρ·10⁴ for ρ in [1e-4, 0.9999] (`ratio_key`)."""


def weave_memo() -> np.ndarray:
    """An empty memo of ideal weaves: per thread of numba's pool and ρ key, (R_d/r key, g_e/r,
    deviation), NaN keys (`memo_summary_at`)."""
    return np.full((int(getattr(numba.config, "NUMBA_NUM_THREADS")), RATIO_KEYS, 3), np.nan)


MEMO = weave_memo()
"""The process's memo. The tracking kernels are handed one thread's part, `MEMO[t]`: the NumPy
API's (one thread) `MEMO[0]`, the compiled loop's blocks their thread's (`numba.get_thread_id`),
so two threads of one call never write one entry. A sweep's runs share it. Calls from several
Python threads at once would share the parts (numba numbers each call's threads from 0), so every
call that hands the kernels the memo holds `MEMO_LOCK`."""

MEMO_LOCK = threading.RLock()
"""Held around each call of the tracking kernels with `MEMO`: Python threads that track at the
same time take turns at the memo (an entry is a key and two values, written one after another)."""


@njit
def memo_summary_at(W: np.ndarray, speed_key: float, standoff_key: float) -> tuple[float, float]:
    """`ideal_weave_summary` of keys (`ratio_key`, `weave_key`), looked up first in W, one thread's
    memo (RATIO_KEYS, 3) (`MEMO`). An estimate that moves between keys (a camera's, a target
    changing speed) needs each weave once: 0.3 ms a weave, and a run with a camera in auto mode
    needed about one per step before the memo."""
    k = int(np.rint(speed_key * 10000.0))
    if not 0 <= k < W.shape[0]:
        return ideal_weave_summary(speed_key, standoff_key)
    if W[k, 0] == standoff_key:
        return W[k, 1], W[k, 2]
    entry, deviation = ideal_weave_summary(speed_key, standoff_key)
    W[k, 1], W[k, 2] = entry, deviation
    W[k, 0] = standoff_key
    return entry, deviation


def memo_summary(speed_ratio: float, standoff_over_r: float) -> tuple[float, float]:
    """(g_e/r, deviation) of the ideal weave at ρ and R_d/r rounded to their keys (`ratio_key`,
    `weave_key`), from the process's memo as the kernels look it up (`memo_summary_at`)."""
    speed_key = ratio_key(float(speed_ratio))
    chord_angle_exact(speed_key)  # its ValueError for a ρ without a key (NaN)
    with MEMO_LOCK:
        entry, deviation = memo_summary_at(MEMO[0], speed_key, weave_key(float(standoff_over_r)))
    return float(entry), float(deviation)


def weave_entry_gap(speed_ratio: float, standoff_over_r: float) -> float:
    """g_e/r: the along-track gap behind the target at a line arrival of the ideal weave whose
    mean distance is R_d — where convoy capture hands over to the weave."""
    return memo_summary(speed_ratio, standoff_over_r)[0]


def predicted_convoy_deviation(speed_ratio: float, standoff_over_r: float) -> float:
    """Largest |R − mean R|/R_d of the ideal weave: the error convoy mode should be expected to
    have (Table 1's measure). Inputs are rounded to 1e-4 (`ratio_key`, `weave_key`) and the answer
    remembered (`MEMO`)."""
    return memo_summary(speed_ratio, standoff_over_r)[1]
