"""The message every path produces for the guidance laws.

Every path implements `errors(north_m, east_m, ground_north_mps, ground_east_mps)`: positions
and ground velocities of N UAVs in, PathErrors out. Rates come from the ground
velocity components directly (no trigonometry), which keeps the engine's step cheap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fwguide.messages import PathErrors
from fwguide.frames import wrap_angle


ERROR_FIELDS = ("cross_track_m", "cross_track_rate_mps", "along_path_speed_mps", "course_error_rad", "path_course_rad",
                "curvature_1pm", "path_course_rate_rps", "along_track_m", "along_track_error_m", "moving_path_rate_rps")


def select_errors(mask: np.ndarray, a: PathErrors, b: PathErrors) -> PathErrors:
    """PathErrors taking a's values where `mask` (N,), else b's (e.g. UAVs of one batch flying
    different patterns). Reference points are dropped."""
    return PathErrors(**{name: np.where(mask, getattr(a, name), getattr(b, name)) for name in ERROR_FIELDS})


def errors_in_frame(arc_m: ArrayLike, reference: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                    north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray, ground_east_mps: np.ndarray,
                    point_speed_mps: np.ndarray | float | None = None) -> PathErrors:
    """Errors of UAVs in the frame of reference points P(s) = (north, east, course χ_p, κ).

    x (along the tangent) and y (to the right) locate the UAV relative to P. With the reference
    point moving along the path at ṡ (`point_speed_mps`, the Serret–Frenet virtual point), the
    frame turns at κ·ṡ: χ̇_p = κ·ṡ and ẏ = v_g·sin χ_e − κ·ṡ·x. Without it (a projection)
    χ̇_p = κ·v_g·cos χ_e/(1 − κ·y), with 1 − κ·y floored at 0.05 so it stays finite near the
    centre of curvature.
    """
    n, e, chi, kappa = reference
    sin_p, cos_p = np.sin(chi), np.cos(chi)
    dn, de = north_m - n, east_m - e
    along_error = dn * cos_p + de * sin_p
    cross = de * cos_p - dn * sin_p
    cross_rate = ground_east_mps * cos_p - ground_north_mps * sin_p
    along_speed = ground_north_mps * cos_p + ground_east_mps * sin_p
    course_error = np.arctan2(cross_rate, along_speed)
    np.putmask(course_error, course_error == -np.pi, np.pi)
    if point_speed_mps is None:
        path_rate = kappa * along_speed / np.maximum(1.0 - kappa * cross, 0.05)
    else:
        path_rate = kappa * point_speed_mps
        cross_rate = cross_rate - kappa * point_speed_mps * along_error
    return PathErrors(
        cross_track_m=cross,
        cross_track_rate_mps=cross_rate,
        along_path_speed_mps=along_speed,
        course_error_rad=course_error,
        path_course_rad=wrap_angle(chi),  # (−π, π], the package's one convention
        curvature_1pm=kappa,
        path_course_rate_rps=path_rate,
        along_track_m=np.asarray(arc_m, dtype=float) + 0.0 * cross,
        along_track_error_m=along_error,
        reference_north_m=n,
        reference_east_m=e,
    )
