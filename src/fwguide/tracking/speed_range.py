"""Tracking with an airspeed range [v_min, v_max]: the airspeed each pattern flies, and loiter's
feasibility condition generalised from R ≥ r(1 + ρ)² (THESIS (3.56)).

Loiter, derived (docs/tracking.md, "Airspeed as a control"). In the air mass the target moves at
u = v_t − w; holding the circle of radius R about it means flying a = u + μτ̂ (τ̂ the circle's
tangent in the circulation direction, μ ≥ 0 the speed round the target), with |a| = v_a. The
lateral acceleration needed is |a × ȧ|/|a|, ȧ = μ̇τ̂ − (μ²/R)n̂. Where the UAV flies against the
target, τ̂ = −û: a = (u − μ)û is parallel to τ̂, so the term in μ̇ drops out whatever the speed
schedule, and the UAV needs μ²/R with μ = |u| + v_a. The bank limit gives g·tan φ_max at any
airspeed, so every schedule needs
    R·g·tan φ_max ≥ (v_a + |u|)²   at that point, hence at least (v_min + |u|)².
A constant airspeed v meets it everywhere once it holds there (the constant-speed peak is there,
(3.56)), so for |u| < v_min the condition is exact: loiter is feasible with the range iff
    R ≥ (v_min + |u|)²/(g·tan φ_max) = r(v_min)·(1 + |u|/v_min)²,
flown at constant v_min. It is R ≥ r(1 + ρ)² with ρ and r taken at v_min. For |u| ≥ v_min a
constant airspeed must exceed |u| (μ = v − |u| ≥ 0 where the UAV flies with the target); fwguide
flies v* = min(|u|/LOITER_SPEED_RATIO, v_max) there and judges R ≥ (v* + |u|)²/(g·tan φ_max), the
best constant-speed circle within the ratio's margin (a speed schedule might do better; that is
not derived here).

Convoy flies v* = clip(|u|/CONVOY_SPEED_RATIO, v_min, v_max): where the target is at least
0.95·v_min through the air the UAV nearly matches its speed and the weave is narrow (sin α/α =
0.95); below, the weave at v_min, at ρ = |u|/v_min.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import clip, elementwise, njit
from fwguide.frames import GRAVITY_MPS2

LOITER_SPEED_RATIO = 0.9
"""Loiter at |u| ≥ v_min flies |u|/0.9: the circle needs the UAV faster than the target through the
air everywhere, with a margin for the speed estimate."""
CONVOY_SPEED_RATIO = 0.95
"""Convoy flies |u|/0.95: a weave of sin α/α = 0.95 (α = 31°) holds the gap."""


@njit
def pattern_airspeed_at(target_speed_mps: float, min_airspeed_mps: float, max_airspeed_mps: float,
                        speed_ratio: float) -> float:
    """v* = clip(|u|/ratio, v_min, v_max): the airspeed a pattern flies for a target at |u|
    through the air."""
    return clip(target_speed_mps / speed_ratio, min_airspeed_mps, max_airspeed_mps)


@njit
def loiter_feasible_with_range_at(target_speed_mps: float, standoff_m: float, bank_limit_rad: float,
                                  min_airspeed_mps: float, max_airspeed_mps: float,
                                  gravity_mps2: float = GRAVITY_MPS2) -> bool:
    """|u| < v* and R ≥ (v* + |u|)²/(g·tan φ_max), v* the loiter airspeed (`pattern_airspeed_at`);
    for |u| < v_min exactly the condition of the module docstring."""
    flown = pattern_airspeed_at(target_speed_mps, min_airspeed_mps, max_airspeed_mps, LOITER_SPEED_RATIO)
    reach = flown + target_speed_mps
    return target_speed_mps < flown and standoff_m * (gravity_mps2 * math.tan(bank_limit_rad)) >= reach * reach


def pattern_airspeed(target_speed_mps: ArrayLike, min_airspeed_mps: float, max_airspeed_mps: float,
                     speed_ratio: float) -> np.ndarray:
    """`pattern_airspeed_at` of each speed."""
    return np.asarray(elementwise(pattern_airspeed_at, target_speed_mps, min_airspeed_mps, max_airspeed_mps,
                                  speed_ratio))


def loiter_feasible_with_range(target_speed_mps: ArrayLike, standoff_m: ArrayLike, bank_limit_rad: float,
                               min_airspeed_mps: float, max_airspeed_mps: float,
                               gravity_mps2: float = GRAVITY_MPS2) -> np.ndarray:
    """`loiter_feasible_with_range_at` of each speed and standoff."""
    return np.asarray(elementwise(loiter_feasible_with_range_at, target_speed_mps, standoff_m, bank_limit_rad,
                                  min_airspeed_mps, max_airspeed_mps, gravity_mps2))
