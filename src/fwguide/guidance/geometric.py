"""Geometric baseline laws surveyed by the thesis (§2, section 1.4): virtual target (carrot),
nonlinear guidance law (Park–Deyst–How 2004) and pure pursuit + line of sight (PLOS).

All three steer at a point S on the path. They are written in the path frame at the UAV's
projection Q (x along the tangent, y to the right, so the UAV is at (0, y_e)): a path of signed
curvature κ (a line is κ = 0, an orbit κ = λ/R) passes through Q with its centre at (0, 1/κ),
and its point at arc length s ahead of Q is

    S(s) = (sin(κs)/κ, (1 − cos κs)/κ)   (→ (s, 0) as κ → 0).

The bearing of S from the UAV, relative to the path course, is atan2(S_y − y_e, S_x).

Each has its own tuning in metres and seconds (the thesis's point is that such laws need
re-tuning per case); the defaults suit a small UAV at 15–30 m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fwguide.compiled import COURSE_ERROR, CROSS_TRACK, CURVATURE, atan2, njit, sin_cos, wrap
from fwguide.guidance.base import (
    KernelParameters,
    StatelessLaw,
    bank_for_rate,
    ground_speed_squared_at,
    law_param,
)


@njit
def point_ahead(curvature: float, arc_length: float) -> tuple[float, float]:
    """S(s) in path-frame coordinates (along, right), finite as κ → 0:
    sin(κs)/κ = s·sinc(κs), (1 − cos κs)/κ = (κs²/2)·sinc²(κs/2), with sinc(κs) = sinc(κs/2)·cos(κs/2):
    one `sin_cos` (no libm call, so the law's loop over UAVs vectorises)."""
    half_angle = 0.5 * curvature * arc_length
    sin_half, cos_half = sin_cos(half_angle)
    half_sinc = 1.0 if half_angle == 0.0 else sin_half / half_angle
    return arc_length * half_sinc * cos_half, 0.5 * curvature * arc_length * arc_length * half_sinc * half_sinc


@njit
def bearing_error_to(errors: np.ndarray, i: int, along: float, right: float) -> float:
    """wrap(bearing of S − χ): how far the ground velocity must turn to point at S."""
    return wrap(atan2(right - errors[CROSS_TRACK, i], along) - errors[COURSE_ERROR, i])


@njit
def carrot_command(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, i: int,
                   dt_s: float) -> tuple[float, float]:
    """χ̇_c = k_χ·wrap(χ_PS − χ), S the arc length δ ahead of the projection. p rows: δ, k_χ."""
    along, right = point_ahead(errors[CURVATURE, i], p[0, i])
    return bank_for_rate(p[1, i] * bearing_error_to(errors, i, along, right), kinematics, i), math.nan


@njit
def nonlinear_guidance_command(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray,
                               i: int, dt_s: float) -> tuple[float, float]:
    """a = 2·v_g²·sin η / L₁ towards where the circle of radius L₁ cuts the path (else the
    projection); η clipped to ±90°. p rows: L₁."""
    l1 = p[0, i]
    y, kappa = errors[CROSS_TRACK, i], errors[CURVATURE, i]
    reach = l1 * l1 - y * y
    scale = max(1.0 - kappa * y, 1e-9)  # d/R on an orbit: 0 only at its centre
    half_chord_sq = 0.25 * kappa * kappa * reach / scale  # = sin²(κs/2)
    if abs(kappa) > 1e-12:
        # 2·asin(√h) as 2·atan2(√h, √(1 − h)): no libm call, and no cancellation near h = 1
        half_chord = min(max(half_chord_sq, 0.0), 1.0)
        arc = 2.0 * atan2(math.sqrt(half_chord), math.sqrt(1.0 - half_chord)) / abs(kappa)
    else:
        arc = math.sqrt(max(reach, 0.0) / scale)
    along, right = point_ahead(kappa, arc)
    # No intersection: aim at the projection Q (perpendicular to the path, towards it).
    intersects = reach >= 0.0 and half_chord_sq <= 1.0
    eta = bearing_error_to(errors, i, along if intersects else 0.0, right if intersects else 0.0)
    eta = min(max(eta, -0.5 * math.pi), 0.5 * math.pi)  # beyond 90° hold the largest demand
    speed = math.sqrt(ground_speed_squared_at(kinematics, i))
    acceleration = 2.0 * speed * speed * sin_cos(eta)[0] / l1
    return bank_for_rate(acceleration / max(speed, 1e-9), kinematics, i), math.nan


@njit
def pursuit_line_of_sight_command(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray,
                                  i: int, dt_s: float) -> tuple[float, float]:
    """χ̇_c = k₁·wrap(χ_PS − χ) + k₂·wrap(χ_LOS − χ). p rows: D, Δ, k₁, k₂."""
    kappa = errors[CURVATURE, i]
    along, right = point_ahead(kappa, p[0, i])
    pursuit = bearing_error_to(errors, i, along, right)
    along, right = point_ahead(kappa, p[1, i])
    sight = bearing_error_to(errors, i, along, right)
    return bank_for_rate(p[2, i] * pursuit + p[3, i] * sight, kinematics, i), math.nan


@njit
def carrot_commands(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, dt_s: float,
                    bank_out: np.ndarray, airspeed_out: np.ndarray) -> None:
    for i in range(bank_out.size):
        bank_out[i], airspeed_out[i] = carrot_command(p, memory, errors, kinematics, i, dt_s)


@njit
def nonlinear_guidance_commands(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, dt_s: float,
                                bank_out: np.ndarray, airspeed_out: np.ndarray) -> None:
    for i in range(bank_out.size):
        bank_out[i], airspeed_out[i] = nonlinear_guidance_command(p, memory, errors, kinematics, i, dt_s)


@njit
def pursuit_line_of_sight_commands(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, dt_s: float,
                                   bank_out: np.ndarray, airspeed_out: np.ndarray) -> None:
    for i in range(bank_out.size):
        bank_out[i], airspeed_out[i] = pursuit_line_of_sight_command(p, memory, errors, kinematics, i, dt_s)


@dataclass(frozen=True)
class CarrotLaw(StatelessLaw):
    """Virtual target / carrot chasing: S a fixed arc length δ ahead of the projection; the course
    loop turns towards it, χ̇_c = k_χ·wrap(χ_PS − χ) (THESIS §2 item 1)."""

    name = "carrot"
    summary = "virtual target (carrot chasing) a fixed distance ahead of the projection (THESIS §2.1)"
    kernel = "carrot"
    kernel_loop = carrot_commands

    lookahead_m: float = law_param(80.0, key="lookahead_m", gt=0.0, doc="δ: arc length from the projection to S, m")
    course_gain_per_s: float = law_param(1.0, key="course_gain_per_s", gt=0.0, doc="k_χ: course-loop gain, 1/s")

    def kernel_parameters(self) -> KernelParameters:
        return self.lookahead_m, self.course_gain_per_s


@dataclass(frozen=True)
class NonlinearGuidanceLaw(StatelessLaw):
    """Park–Deyst–How nonlinear guidance (THESIS §2 item 2): S is where a circle of radius L₁
    about the UAV cuts the path ahead; lateral acceleration a = 2·v_g²·sin η / L₁, η the angle
    from the ground velocity to the line UAV→S. Where the circle does not reach the path the UAV
    steers at its projection (perpendicular to the path).

    Intersection on a path of curvature κ: |S(s) − P|² = L₁² gives
    1 − cos κs = κ²(L₁² − y_e²) / (2(1 − κ·y_e)).
    """

    name = "nlgl"
    summary = "Park–Deyst–How nonlinear guidance law, a = 2v²·sin η / L1 (THESIS §2.2)"
    kernel = "nlgl"
    kernel_loop = nonlinear_guidance_commands

    l1_distance_m: float = law_param(100.0, key="l1_distance_m", gt=0.0, doc="L₁: look-ahead radius about the UAV, m")

    def kernel_parameters(self) -> KernelParameters:
        return (self.l1_distance_m,)


@dataclass(frozen=True)
class PursuitLineOfSightLaw(StatelessLaw):
    """Pure pursuit + line of sight (THESIS §2 item 3; Sujit, Saripalli & Sousa 2014): pure
    pursuit turns towards a point D ahead on the path (a leg's next waypoint), line of sight
    towards the line (the course χ_p − atan(y_e/Δ) that makes the UAV's sight line from the
    projection point meet the path Δ ahead); the command blends both course errors:
    χ̇_c = k₁·wrap(χ_PS − χ) + k₂·wrap(χ_LOS − χ)."""

    name = "plos"
    summary = "pure pursuit of a point ahead blended with line-of-sight guidance (THESIS §2.3)"
    kernel = "plos"
    kernel_loop = pursuit_line_of_sight_commands

    pursuit_distance_m: float = law_param(
        300.0, key="pursuit_distance_m", gt=0.0, doc="D: arc length from the projection to the pursued point, m",
    )
    line_of_sight_distance_m: float = law_param(
        60.0, key="line_of_sight_distance_m", gt=0.0, doc="Δ: line-of-sight look-ahead, m",
    )
    pursuit_gain_per_s: float = law_param(0.3, key="pursuit_gain_per_s", ge=0.0, doc="k₁: pure-pursuit gain, 1/s")
    line_of_sight_gain_per_s: float = law_param(
        1.0, key="line_of_sight_gain_per_s", ge=0.0, doc="k₂: line-of-sight gain, 1/s",
    )

    def kernel_parameters(self) -> KernelParameters:
        return self.pursuit_distance_m, self.line_of_sight_distance_m, self.pursuit_gain_per_s, \
            self.line_of_sight_gain_per_s
