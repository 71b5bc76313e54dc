"""Angles and constants shared by every layer (THESIS §0 conventions).

NED frame: x north, y east, z down. Course χ and heading ψ clockwise from north, wrapped to
(−π, π]. Positive bank turns right.
"""

from __future__ import annotations

from typing import overload

import numpy as np
from numpy.typing import ArrayLike

GRAVITY_MPS2 = 9.80665
"""Standard gravity g, THESIS §0."""


TWO_PI = 2.0 * np.pi


@overload
def wrap_angle(angle_rad: float) -> float: ...
@overload
def wrap_angle(angle_rad: np.ndarray) -> np.ndarray: ...
@overload
def wrap_angle(angle_rad: ArrayLike) -> np.ndarray | float: ...
def wrap_angle(angle_rad: ArrayLike) -> np.ndarray | float:
    """Wrap angles to (−π, π]; exactly π and −π both map to π (so a 180° course error has one
    defined sign). Finite for finite input; scalars in, float out.

    x − 2π·ceil((x − π)/2π) instead of np.mod: ceil is vectorised in SIMD on every NumPy build,
    np.mod is ~70× slower here and this runs several times per step.
    """
    angle = np.asarray(angle_rad, dtype=float)
    if np.ndim(angle) and angle.size and angle.max() <= np.pi and angle.min() > -np.pi:
        return angle  # already wrapped: two reductions are cheaper than the arithmetic
    wrapped = angle - TWO_PI * np.ceil((angle - np.pi) * (1.0 / TWO_PI))
    # Rounding of the quotient can leave a value a hair outside (−π, π] for large |x|: fold back.
    if np.ndim(wrapped) == 0:
        value = float(wrapped)
        return value + TWO_PI if value <= -np.pi else (value - TWO_PI if value > np.pi else value)
    if wrapped.min(initial=0.0) <= -np.pi or wrapped.max(initial=0.0) > np.pi:
        outside = (wrapped <= -np.pi) | (wrapped > np.pi)
        wrapped[outside] -= TWO_PI * np.ceil((wrapped[outside] - np.pi) * (1.0 / TWO_PI))
        wrapped[wrapped <= -np.pi] += TWO_PI
        wrapped[wrapped > np.pi] -= TWO_PI  # beyond |x| ≈ 1e31 the fold can miss by a turn either way
    return wrapped


@overload
def sin_cos(angle_rad: float) -> tuple[float, float]: ...
@overload
def sin_cos(angle_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...
@overload
def sin_cos(angle_rad: ArrayLike) -> tuple[np.ndarray | float, np.ndarray | float]: ...
def sin_cos(angle_rad: ArrayLike) -> tuple[np.ndarray | float, np.ndarray | float]:
    """(sin x, cos x) from t = tan(x/2): sin = 2t/(1+t²), cos = (1−t²)/(1+t²).

    Same values as np.sin/np.cos to ~1e-15 (absolute) for |x| ≤ π, finite everywhere (at x = ±π,
    t ≈ 1.6e16 and the formulas still give (≈0, −1)). Used in the hot path because NumPy's
    float64 tan is vectorised on every build while sin/cos are not on some (10× slower here).
    """
    t = np.tan(0.5 * np.asarray(angle_rad, dtype=float))
    t2 = t * t
    inv = 1.0 / (1.0 + t2)
    return 2.0 * t * inv, (1.0 - t2) * inv


def sinc_half(half_angle_rad: ArrayLike) -> np.ndarray:
    """sin(h)/h for the chord of a constant-rate arc, finite at h = 0.

    Taylor series where every |h| is small (the usual case, h = ψ̇·dt/2): through h⁴ below
    |h| = 0.01 (relative error < 2e-16), through h⁸ below 0.3 (< 2e-13); the exact quotient
    elsewhere.
    """
    h = np.asarray(half_angle_rad, dtype=float)
    h2 = h * h
    largest = float(h2.max(initial=0.0))
    if largest < 1e-4:
        return 1.0 - h2 * (1.0 / 6.0) * (1.0 - h2 * (1.0 / 20.0))
    if largest < 0.09:
        return 1.0 - h2 * (1.0 / 6.0 - h2 * (1.0 / 120.0 - h2 * (1.0 / 5040.0 - h2 * (1.0 / 362880.0))))
    safe = np.where(h == 0.0, 1.0, h)
    return np.where(h == 0.0, 1.0, np.sin(safe) / safe)


def min_turn_radius(airspeed_mps: ArrayLike, bank_limit_rad: ArrayLike, gravity_mps2: float = GRAVITY_MPS2) -> np.ndarray:
    """r_min = v² / (g·tan φ_max), THESIS (1.19)."""
    return np.asarray(airspeed_mps) ** 2 / (gravity_mps2 * np.tan(bank_limit_rad))
