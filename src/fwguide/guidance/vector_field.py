"""Vector-field path following (Nelson, Beard, McLain 2007; Beard & McLain ch. 10), THESIS §2 item 4.

Desired course, written on the path errors so one law serves lines and orbits:

    line  (κ = 0):  χ_d = χ_p − χ_∞·(2/π)·atan(k·y_e)
    orbit (κ ≠ 0):  χ_d = γ + λ(π/2 + atan(k_o (d − R)/R)) = χ_p − atan(k_o·|κ|·y_e)

(the second form follows from χ_p = γ + λπ/2 and y_e = λ(R − d)). The course loop commands the
course rate

    χ̇_c = χ̇_p + (dδ/dy_e)·ẏ_e + k_χ·wrap(δ − χ_e),   δ(y_e) = χ_d − χ_p,  ẏ_e = v_g·sin χ_e,

i.e. the field's own rate along the motion (feed-forward) plus a proportional correction, and
turns it into bank with `bank_for_course_rate` (wind and crab included).

Fails when: k is too large for the turn radius (the field turns faster than φ_max allows and the
UAV overshoots), or χ_∞ is small (slow, shallow approaches).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fwguide.frames import wrap_angle
from fwguide.guidance.base import DEG, StatelessLaw, bank_for_course_rate, law_param
from fwguide.messages import PathErrors
from fwguide.messages import Kinematics


@dataclass(frozen=True)
class VectorFieldLaw(StatelessLaw):
    name = "vector-field"
    summary = "Nelson–Beard–McLain vector field with course-rate feed-forward (THESIS §2.4)"

    entry_angle_rad: float = law_param(
        60.0, key="entry_angle_deg", scale=DEG, gt=0.0, le=90.0,
        doc="χ_∞: approach angle to a line far from it, degrees",
    )
    line_gain_per_m: float = law_param(
        0.02, key="line_gain_per_m", gt=0.0,
        doc="k: how sharply the line field bends towards the path, 1/m",
    )
    orbit_gain: float = law_param(
        4.0, key="orbit_gain", gt=0.0,
        doc="k_o: orbit field gain on the relative radial error (d − R)/R, dimensionless",
    )
    course_gain_per_s: float = law_param(
        1.0, key="course_gain_per_s", gt=0.0,
        doc="k_χ: proportional gain of the course loop, 1/s",
    )

    def bank_command(self, errors: PathErrors, kinematics: Kinematics) -> np.ndarray:
        y = errors.cross_track_m
        curvature = errors.curvature_1pm
        abs_curvature: np.ndarray | float
        gain: np.ndarray | float
        far_angle: np.ndarray | float
        if np.ndim(curvature) == 0:
            # One path shape for all UAVs (the usual case): no per-element selection needed.
            abs_curvature = abs(float(curvature))
            gain = self.orbit_gain * abs_curvature if abs_curvature > 0.0 else self.line_gain_per_m
            far_angle = 0.5 * math.pi if abs_curvature > 0.0 else self.entry_angle_rad
        else:
            abs_curvature = np.abs(curvature)
            is_curved = abs_curvature > 0.0
            gain = np.where(is_curved, self.orbit_gain * abs_curvature, self.line_gain_per_m)
            far_angle = np.where(is_curved, 0.5 * math.pi, self.entry_angle_rad)
        scaled = gain * y
        field_scale = far_angle * (2.0 / math.pi)
        course_offset = -field_scale * np.arctan(scaled)
        offset_slope = -field_scale * gain / (1.0 + scaled * scaled)
        course_rate = offset_slope * errors.cross_track_rate_mps + self.course_gain_per_s * wrap_angle(
            course_offset - errors.course_error_rad
        )
        if np.ndim(errors.path_course_rate_rps) or errors.path_course_rate_rps != 0.0:
            course_rate = course_rate + errors.path_course_rate_rps
        return bank_for_course_rate(course_rate, kinematics)
