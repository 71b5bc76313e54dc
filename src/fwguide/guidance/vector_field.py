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

from fwguide.compiled import COURSE_ERROR, CROSS_TRACK, CROSS_TRACK_RATE, CURVATURE, PATH_COURSE_RATE, atan, njit, wrap
from fwguide.guidance.base import DEG, KernelParameters, StatelessLaw, bank_for_rate, law_param


@njit
def vector_field_command(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, i: int,
                         dt_s: float) -> tuple[float, float]:
    """(bank command, no airspeed command): χ̇_c = χ̇_p + δ'(y_e)·ẏ_e + k_χ·wrap(δ − χ_e), δ the
    field's course offset on a line (κ = 0) or an orbit (module docstring).
    p rows: χ_∞, k, k_o, k_χ."""
    y, curvature = errors[CROSS_TRACK, i], errors[CURVATURE, i]
    abs_curvature = abs(curvature)
    if abs_curvature > 0.0:
        gain, far_angle = p[2, i] * abs_curvature, 0.5 * math.pi
    else:
        gain, far_angle = p[1, i], p[0, i]
    scaled = gain * y
    field_scale = far_angle * (2.0 / math.pi)
    course_offset = -field_scale * atan(scaled)
    offset_slope = -field_scale * gain / (1.0 + scaled * scaled)
    course_rate = offset_slope * errors[CROSS_TRACK_RATE, i] + p[3, i] * wrap(course_offset - errors[COURSE_ERROR, i])
    return bank_for_rate(course_rate + errors[PATH_COURSE_RATE, i], kinematics, i), math.nan


@njit
def vector_field_commands(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, dt_s: float,
                          bank_out: np.ndarray, airspeed_out: np.ndarray) -> None:
    for i in range(bank_out.size):
        bank_out[i], airspeed_out[i] = vector_field_command(p, memory, errors, kinematics, i, dt_s)


@dataclass(frozen=True)
class VectorFieldLaw(StatelessLaw):
    name = "vector-field"
    summary = "Nelson–Beard–McLain vector field with course-rate feed-forward (THESIS §2.4)"
    kernel = "vector_field"
    kernel_loop = vector_field_commands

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

    def kernel_parameters(self) -> KernelParameters:
        return self.entry_angle_rad, self.line_gain_per_m, self.orbit_gain, self.course_gain_per_s
