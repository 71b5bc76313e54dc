"""LQR path following (THESIS §2 item 5): a linear-quadratic regulator on the path errors
linearised about the path, ẏ_e = v·χ_e, χ̇_e = ω − χ̇_p, state x = (y_e, χ_e), input
u = ω − χ̇_p. Weights by Bryson's rule: Q = diag(1/y_s², 1/χ_s²), R = 1/ω_s². The gain
K = R⁻¹BᵀP comes from scipy's continuous algebraic Riccati solver (computed once per airspeed).

Far from the path the linear law −k₁·y_e would command a spiral; the command is written as a
course target, ω = χ̇_p − k₂·(χ_e + sat((k₁/k₂)·y_e, 90°)), which equals −K·x wherever
|k₁·y_e/k₂| < 90° and approaches perpendicularly beyond.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are

from fwguide.frames import wrap_angle
from fwguide.guidance.base import DEG, StatelessLaw, bank_for_course_rate, law_param
from fwguide.messages import PathErrors
from fwguide.messages import Kinematics


@functools.lru_cache(maxsize=256)
def lqr_gains(speed_mps: float, cross_track_scale_m: float, course_scale_rad: float,
              rate_scale_rps: float) -> tuple[float, float]:
    """(k₁, k₂) of u = −k₁·y_e − k₂·χ_e from the Riccati equation."""
    a = np.array([[0.0, speed_mps], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    q = np.diag([1.0 / cross_track_scale_m**2, 1.0 / course_scale_rad**2])
    r = np.array([[1.0 / rate_scale_rps**2]])
    p = solve_continuous_are(a, b, q, r)
    k = np.linalg.solve(r, b.T @ p)
    return float(k[0, 0]), float(k[0, 1])


@dataclass(frozen=True)
class LQRLaw(StatelessLaw):
    name = "lqr"
    summary = "LQR on the linearised (y_e, χ_e) dynamics, Riccati gains, bounded far field (THESIS §2.5)"

    cross_track_scale_m: float = law_param(30.0, key="cross_track_scale_m", gt=0.0, doc="y_s: Bryson scale of y_e, m")
    course_scale_rad: float = law_param(
        30.0, key="course_scale_deg", scale=DEG, gt=0.0, le=180.0, doc="χ_s: Bryson scale of χ_e, degrees",
    )
    rate_scale_rps: float = law_param(
        15.0, key="turn_rate_scale_dps", scale=DEG, gt=0.0, doc="ω_s: Bryson scale of the course-rate input, deg/s",
    )

    def gains(self, speed_mps: float) -> tuple[float, float]:
        return lqr_gains(float(speed_mps), self.cross_track_scale_m, self.course_scale_rad, self.rate_scale_rps)

    def bank_command(self, errors: PathErrors, kinematics: Kinematics) -> np.ndarray:
        speeds = np.asarray(kinematics.airspeed_mps, dtype=float)
        if speeds.ndim == 0:
            k1, k2 = self.gains(float(speeds))
        else:
            unique, inverse = np.unique(speeds, return_inverse=True)
            pairs = np.array([self.gains(v) for v in unique])
            k1, k2 = pairs[inverse, 0], pairs[inverse, 1]
        target = -np.clip(k1 / k2 * errors.cross_track_m, -0.5 * math.pi, 0.5 * math.pi)
        course_rate = errors.path_course_rate_rps - k2 * wrap_angle(errors.course_error_rad - target)
        return bank_for_course_rate(course_rate, kinematics)
