"""LQR path following (THESIS §2 item 5): a linear-quadratic regulator on the path errors
linearised about the path, ẏ_e = v·χ_e, χ̇_e = ω − χ̇_p, state x = (y_e, χ_e), input
u = ω − χ̇_p. Weights by Bryson's rule: Q = diag(1/y_s², 1/χ_s²), R = 1/ω_s². The gain
K = R⁻¹BᵀP of the Riccati equation has a closed form here: with z = y_e/v the system is a double
integrator (ż = χ_e, χ̇_e = u) of weights diag(v²/y_s², 1/χ_s²), whose gains are
√(q_z/r) and √(q_χ/r + 2√(q_z/r)), so k₁ = ω_s/y_s and k₂ = √(ω_s²/χ_s² + 2·v·ω_s/y_s) — per
UAV and per step at the airspeed flown, no solver in the loop (tests/guidance check it against
scipy's `solve_continuous_are`).

Far from the path the linear law −k₁·y_e would command a spiral; the command is written as a
course target, ω = χ̇_p − k₂·(χ_e + sat((k₁/k₂)·y_e, 90°)), which equals −K·x wherever
|k₁·y_e/k₂| < 90° and approaches perpendicularly beyond.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fwguide.compiled import AIRSPEED, COURSE_ERROR, CROSS_TRACK, PATH_COURSE_RATE, njit, wrap
from fwguide.guidance.base import DEG, KernelParameters, StatelessLaw, bank_for_rate, law_param


@njit
def lqr_gains(speed_mps: float, cross_track_scale_m: float, course_scale_rad: float,
              rate_scale_rps: float) -> tuple[float, float]:
    """(k₁, k₂) of u = −k₁·y_e − k₂·χ_e, the Riccati solution in closed form (module docstring)."""
    k1 = rate_scale_rps / cross_track_scale_m
    return k1, math.sqrt(rate_scale_rps * rate_scale_rps / (course_scale_rad * course_scale_rad)
                         + 2.0 * speed_mps * k1)


@njit
def lqr_command(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, i: int,
                dt_s: float) -> tuple[float, float]:
    """ω = χ̇_p − k₂·wrap(χ_e + sat((k₁/k₂)·y_e, 90°)). p rows: y_s, χ_s, ω_s."""
    k1, k2 = lqr_gains(kinematics[AIRSPEED, i], p[0, i], p[1, i], p[2, i])
    target = -min(max(k1 / k2 * errors[CROSS_TRACK, i], -0.5 * math.pi), 0.5 * math.pi)
    course_rate = errors[PATH_COURSE_RATE, i] - k2 * wrap(errors[COURSE_ERROR, i] - target)
    return bank_for_rate(course_rate, kinematics, i), math.nan


@njit
def lqr_commands(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, dt_s: float,
                 bank_out: np.ndarray, airspeed_out: np.ndarray) -> None:
    for i in range(bank_out.size):
        bank_out[i], airspeed_out[i] = lqr_command(p, memory, errors, kinematics, i, dt_s)


@dataclass(frozen=True)
class LQRLaw(StatelessLaw):
    name = "lqr"
    summary = "LQR on the linearised (y_e, χ_e) dynamics, Riccati gains, bounded far field (THESIS §2.5)"
    kernel = "lqr"
    kernel_loop = lqr_commands

    cross_track_scale_m: float = law_param(30.0, key="cross_track_scale_m", gt=0.0, doc="y_s: Bryson scale of y_e, m")
    course_scale_rad: float = law_param(
        30.0, key="course_scale_deg", scale=DEG, gt=0.0, le=180.0, doc="χ_s: Bryson scale of χ_e, degrees",
    )
    rate_scale_rps: float = law_param(
        15.0, key="turn_rate_scale_dps", scale=DEG, gt=0.0, doc="ω_s: Bryson scale of the course-rate input, deg/s",
    )

    def gains(self, speed_mps: float) -> tuple[float, float]:
        return lqr_gains(float(speed_mps), self.cross_track_scale_m, self.course_scale_rad, self.rate_scale_rps)

    def kernel_parameters(self) -> KernelParameters:
        return self.cross_track_scale_m, self.course_scale_rad, self.rate_scale_rps
