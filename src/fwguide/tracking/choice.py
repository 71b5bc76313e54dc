"""Choosing the tracking mode, THESIS §10: loiter when the circle is flyable (`loiter.feasible_exact`,
the condition the simulations support — docs/tracking.md), else convoy when its predicted
deviation (the ideal weave, `weave.predicted_convoy_deviation`) is within the allowed error
fraction, else neither — with the reason. The controller that runs a mode is `tracking.modes`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import elementwise, njit
from fwguide.tracking.loiter import feasible_exact
from fwguide.tracking.weave import predicted_convoy_deviation, ratio_key, weave_key

NONE, LOITER, CONVOY, APPROACH = 0, 1, 2, 3
"""Mode codes (auto's APPROACH: before its first choice)."""
MODE_NAMES = {NONE: "none", LOITER: "loiter", CONVOY: "convoy", APPROACH: "approach"}


def choose_mode(speed_ratio: float, standoff_over_r: float, allowed_error_fraction: float) -> tuple[int, str]:
    """(mode, reason) for a target at ρ = v_t/v_a and a standoff R_d/r."""
    rho = float(speed_ratio)
    if feasible_exact(rho, 1.0, standoff_over_r, 1.0):
        return LOITER, f"loiter feasible: R_d/r = {standoff_over_r:.3g} ≥ (1 + ρ)² = {(1 + rho) ** 2:.3g}"
    if not 0.0 < rho < 1.0:
        return NONE, (f"neither feasible: the target ({rho:.3g}·v_a) is not slower than the UAV, so it can "
                      "neither circle nor follow it")
    deviation = predicted_convoy_deviation(rho, standoff_over_r)
    if deviation <= allowed_error_fraction:
        return CONVOY, (f"loiter infeasible (R_d/r = {standoff_over_r:.3g} < (1 + ρ)² = {(1 + rho) ** 2:.3g}); "
                        f"convoy deviation {deviation:.3g}·R_d within the allowed {allowed_error_fraction:.3g}")
    return NONE, (f"neither feasible: loiter needs R_d/r ≥ (1 + ρ)² = {(1 + rho) ** 2:.3g} (have "
                  f"{standoff_over_r:.3g}); convoy's expected deviation {deviation:.3g}·R_d exceeds the allowed "
                  f"{allowed_error_fraction:.3g}")


@njit
def mode_for_at(loiter_feasible: bool, speed_ratio: float, deviation: float, allowed_error_fraction: float) -> float:
    """LOITER where the circle is flyable; else CONVOY for a slower target (0 < ρ < 1) whose
    predicted deviation is within the allowed error; else NONE."""
    if loiter_feasible:
        return float(LOITER)
    if 0.0 < speed_ratio < 1.0 and deviation <= allowed_error_fraction:
        return float(CONVOY)
    return float(NONE)


def choose_modes(speed_ratio: ArrayLike, standoff_over_r: ArrayLike,
                 allowed_error_fraction: np.ndarray | float, loiter_feasible: np.ndarray | None = None) -> np.ndarray:
    """`choose_mode`'s mode for arrays (N,) (`mode_for_at`): the convoy's predicted deviation is
    evaluated once per distinct (ρ, R_d/r) rounded as `predicted_convoy_deviation` rounds them.
    `loiter_feasible` (N,) replaces the constant-airspeed loiter test (with an airspeed range:
    `speed_range.loiter_feasible_with_range`; ρ is then convoy's)."""
    ratio = np.asarray(speed_ratio, dtype=float)
    over = np.broadcast_to(np.asarray(standoff_over_r, dtype=float), ratio.shape)
    loiter = feasible_exact(ratio, 1.0, over, 1.0) if loiter_feasible is None else np.asarray(loiter_feasible)
    candidates = (ratio > 0.0) & (ratio < 1.0) & ~loiter
    deviation = np.full(ratio.shape, np.inf)
    if np.any(candidates):
        pairs = sorted({(ratio_key(rho), weave_key(c)) for rho, c in zip(ratio[candidates].tolist(),
                                                                          over[candidates].tolist())})
        values = {pair: predicted_convoy_deviation(*pair) for pair in pairs}
        deviation[candidates] = [values[(ratio_key(rho), weave_key(c))] for rho, c in
                                 zip(ratio[candidates].tolist(), over[candidates].tolist())]
    return np.asarray(elementwise(mode_for_at, loiter, ratio, deviation, allowed_error_fraction))


def expected_error(mode: str, speed_ratio: float, standoff_over_r: float) -> tuple[bool, str]:
    """(feasible, message) for an operator's choice."""
    rho = float(speed_ratio)
    if mode == "loiter":
        ok = bool(feasible_exact(rho, 1.0, standoff_over_r, 1.0))
        if ok:
            return True, "loiter feasible"
        return False, (f"loiter infeasible for ρ = {rho:.3g}: R_d/r = {standoff_over_r:.3g} < (1 + ρ)² = "
                       f"{(1 + rho) ** 2:.3g}; the distance will not hold (it widens where the UAV flies against "
                       "the target)")
    if not 0.0 < rho < 1.0:
        return False, f"convoy infeasible: the target ({rho:.3g}·v_a) is not slower than the UAV"
    deviation = predicted_convoy_deviation(rho, standoff_over_r)
    return True, f"convoy: expect a distance deviation of about {deviation:.3g}·R_d"
