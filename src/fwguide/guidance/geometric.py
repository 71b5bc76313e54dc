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

from fwguide.frames import wrap_angle
from fwguide.guidance.base import StatelessLaw, bank_for_course_rate, law_param
from fwguide.messages import PathErrors
from fwguide.messages import Kinematics


def point_ahead(curvature: np.ndarray | float,
                arc_length: np.ndarray | float) -> tuple[np.ndarray | float, np.ndarray | float]:
    """S(s) in path-frame coordinates (along, right), finite as κ → 0."""
    angle = curvature * arc_length
    half = 0.5 * angle
    # sin(κs)/κ = s·sinc(κs), (1 − cos κs)/κ = (κs²/2)·sinc²(κs/2), np.sinc(x) = sin(πx)/(πx)
    along = arc_length * np.sinc(angle / math.pi)
    right = 0.5 * curvature * arc_length * arc_length * np.sinc(half / math.pi) ** 2
    return along, right


def bearing_error_to(errors: PathErrors, along: np.ndarray | float, right: np.ndarray | float) -> np.ndarray:
    """wrap(bearing of S − χ): how far the ground velocity must turn to point at S."""
    bearing_in_path = np.arctan2(right - errors.cross_track_m, along)
    return wrap_angle(bearing_in_path - errors.course_error_rad)


@dataclass(frozen=True)
class CarrotLaw(StatelessLaw):
    """Virtual target / carrot chasing: S a fixed arc length δ ahead of the projection; the course
    loop turns towards it, χ̇_c = k_χ·wrap(χ_PS − χ) (THESIS §2 item 1)."""

    name = "carrot"
    summary = "virtual target (carrot chasing) a fixed distance ahead of the projection (THESIS §2.1)"

    lookahead_m: float = law_param(80.0, key="lookahead_m", gt=0.0, doc="δ: arc length from the projection to S, m")
    course_gain_per_s: float = law_param(1.0, key="course_gain_per_s", gt=0.0, doc="k_χ: course-loop gain, 1/s")

    def bank_command(self, errors: PathErrors, kinematics: Kinematics) -> np.ndarray:
        along, right = point_ahead(errors.curvature_1pm, self.lookahead_m)
        return bank_for_course_rate(self.course_gain_per_s * bearing_error_to(errors, along, right), kinematics)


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

    l1_distance_m: float = law_param(100.0, key="l1_distance_m", gt=0.0, doc="L₁: look-ahead radius about the UAV, m")

    def bank_command(self, errors: PathErrors, kinematics: Kinematics) -> np.ndarray:
        y = errors.cross_track_m
        kappa = errors.curvature_1pm
        reach = self.l1_distance_m * self.l1_distance_m - y * y
        scale = np.maximum(1.0 - kappa * y, 1e-9)  # d/R on an orbit: 0 only at its centre
        half_chord_sq = 0.25 * kappa * kappa * reach / scale  # = sin²(κs/2)
        meets = (reach >= 0.0) & (half_chord_sq <= 1.0)
        abs_kappa = np.abs(kappa)
        arc = np.where(
            abs_kappa > 1e-12,
            2.0 * np.arcsin(np.sqrt(np.clip(half_chord_sq, 0.0, 1.0))) / np.maximum(abs_kappa, 1e-12),
            np.sqrt(np.maximum(reach, 0.0) / scale),
        )
        along, right = point_ahead(kappa, arc)
        eta = bearing_error_to(errors, along, right)
        # No intersection: aim at the projection Q (perpendicular to the path, towards it).
        eta = np.where(meets, eta, bearing_error_to(errors, 0.0, 0.0 * y))
        eta = np.clip(eta, -0.5 * math.pi, 0.5 * math.pi)  # beyond 90° hold the largest demand
        speed = kinematics.ground_speed_mps
        acceleration = 2.0 * speed * speed * np.sin(eta) / self.l1_distance_m
        return bank_for_course_rate(acceleration / np.maximum(speed, 1e-9), kinematics)


@dataclass(frozen=True)
class PursuitLineOfSightLaw(StatelessLaw):
    """Pure pursuit + line of sight (THESIS §2 item 3; Sujit, Saripalli & Sousa 2014): pure
    pursuit turns towards a point D ahead on the path (a leg's next waypoint), line of sight
    towards the line (the course χ_p − atan(y_e/Δ) that makes the UAV's sight line from the
    projection point meet the path Δ ahead); the command blends both course errors:
    χ̇_c = k₁·wrap(χ_PS − χ) + k₂·wrap(χ_LOS − χ)."""

    name = "plos"
    summary = "pure pursuit of a point ahead blended with line-of-sight guidance (THESIS §2.3)"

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

    def bank_command(self, errors: PathErrors, kinematics: Kinematics) -> np.ndarray:
        along, right = point_ahead(errors.curvature_1pm, self.pursuit_distance_m)
        pursuit = bearing_error_to(errors, along, right)
        along, right = point_ahead(errors.curvature_1pm, self.line_of_sight_distance_m)
        sight = bearing_error_to(errors, along, right)
        return bank_for_course_rate(self.pursuit_gain_per_s * pursuit + self.line_of_sight_gain_per_s * sight, kinematics)
