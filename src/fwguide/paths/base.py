"""The message every path produces for the guidance laws.

Every path implements `errors(north_m, east_m, ground_north_mps, ground_east_mps)`: positions
and ground velocities of N UAVs in, PathErrors out. Rates come from the ground
velocity components directly (no trigonometry), which keeps the engine's step cheap.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import (ALONG_PATH_SPEED, ALONG_TRACK, ALONG_TRACK_ERROR, COURSE_ERROR, CROSS_TRACK,
                              CROSS_TRACK_RATE, CURVATURE, ERROR_ROWS, MOVING_PATH_RATE, PATH_COURSE, PATH_COURSE_RATE,
                              angle_of, maximum, njit, sin_cos, wrap)
from fwguide.messages import PathErrors


def uav_columns(*values: ArrayLike) -> tuple[tuple[int, ...], np.ndarray]:
    """(the shape the values broadcast to, a (len(values), N) float64 block of them flattened): the
    rows a kernel loop takes, one column per UAV; its results reshape to that shape."""
    shape = np.broadcast_shapes(*(np.shape(v) for v in values))
    arrays = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=float)) for v in values))
    return shape, np.stack([a.ravel() for a in arrays])


def errors_from_block(block: np.ndarray, shape: tuple[int, ...], **constant: float) -> PathErrors:
    """PathErrors of an ERROR_ROWS block, shaped as the positions were; `constant` fields kept as floats."""
    fields: dict[str, Any] = {name: (constant[name] if name in constant else block[row].reshape(shape))
                              for row, name in enumerate(ERROR_ROWS)}
    return PathErrors(**fields)


@njit
def frame_at(north: float, east: float, course: float, north_m: float, east_m: float, ground_north_mps: float,
             ground_east_mps: float) -> tuple[float, float, float, float, float]:
    """(x, y, v_g·sin χ_e, v_g·cos χ_e, χ_e) of one UAV in the frame of the point (north, east)
    with tangent course χ_p: x along the tangent, y to the right (`errors_in_frame`)."""
    sin_p, cos_p = sin_cos(course)
    dn, de = north_m - north, east_m - east
    cross_rate = ground_east_mps * cos_p - ground_north_mps * sin_p
    along_speed = ground_north_mps * cos_p + ground_east_mps * sin_p
    return dn * cos_p + de * sin_p, de * cos_p - dn * sin_p, cross_rate, along_speed, angle_of(cross_rate, along_speed)


@njit
def store_frame_errors_at(errors: np.ndarray, i: int, arc_m: float, course: float, curvature: float,
                          along_error: float, cross: float, cross_rate: float, along_speed: float, course_error: float,
                          path_rate: float) -> None:
    """Column i of an ERROR_ROWS block from a frame's numbers, each row written once (a loop that
    reads none back needs no check that the rows do not overlap)."""
    errors[CROSS_TRACK, i] = cross
    errors[CROSS_TRACK_RATE, i] = cross_rate
    errors[ALONG_PATH_SPEED, i] = along_speed
    errors[COURSE_ERROR, i] = course_error
    errors[PATH_COURSE, i] = wrap(course)  # (−π, π], the package's one convention
    errors[CURVATURE, i] = curvature
    errors[PATH_COURSE_RATE, i] = path_rate
    errors[ALONG_TRACK, i] = arc_m + 0.0 * cross
    errors[ALONG_TRACK_ERROR, i] = along_error
    errors[MOVING_PATH_RATE, i] = 0.0


@njit
def errors_in_frame_at(arc_m: float, north: float, east: float, course: float, curvature: float, north_m: float,
                       east_m: float, ground_north_mps: float, ground_east_mps: float, point_speed_mps: float,
                       errors: np.ndarray, i: int) -> float:
    """Column i of an ERROR_ROWS block: `errors_in_frame` of one UAV at the reference point
    (north, east, χ_p, κ) at arc length `arc_m`; `point_speed_mps` NaN for a projection. Returns
    ẏ before the frame's own turning, v_g·sin χ_e (a moving frame's rate is that less κ·ṡ·x)."""
    along_error, cross, still_rate, along_speed, course_error = frame_at(north, east, course, north_m, east_m,
                                                                         ground_north_mps, ground_east_mps)
    cross_rate = still_rate
    if point_speed_mps != point_speed_mps:
        path_rate = curvature * along_speed / maximum(1.0 - curvature * cross, 0.05)
    else:
        path_rate = curvature * point_speed_mps
        cross_rate = cross_rate - curvature * point_speed_mps * along_error
    store_frame_errors_at(errors, i, arc_m, course, curvature, along_error, cross, cross_rate, along_speed,
                          course_error, path_rate)
    return still_rate


@njit
def _frame_errors(columns: np.ndarray, errors: np.ndarray) -> None:
    for i in range(columns.shape[1]):
        c = columns[:, i]
        errors_in_frame_at(c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], errors, i)


def errors_in_frame(arc_m: ArrayLike, reference: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                    north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray, ground_east_mps: np.ndarray,
                    point_speed_mps: np.ndarray | float | None = None) -> PathErrors:
    """Errors of UAVs in the frame of reference points P(s) = (north, east, course χ_p, κ)
    (`errors_in_frame_at` per UAV).

    x (along the tangent) and y (to the right) locate the UAV relative to P. With the reference
    point moving along the path at ṡ (`point_speed_mps`, the Serret–Frenet virtual point), the
    frame turns at κ·ṡ: χ̇_p = κ·ṡ and ẏ = v_g·sin χ_e − κ·ṡ·x. Without it (a projection)
    χ̇_p = κ·v_g·cos χ_e/(1 − κ·y), with 1 − κ·y floored at 0.05 so it stays finite near the
    centre of curvature.
    """
    n, e, chi, kappa = reference
    speed = math.nan if point_speed_mps is None else point_speed_mps
    shape, columns = uav_columns(arc_m, n, e, chi, kappa, north_m, east_m, ground_north_mps, ground_east_mps, speed)
    block = np.empty((len(ERROR_ROWS), columns.shape[1]))
    _frame_errors(columns, block)
    errors = errors_from_block(block, shape, moving_path_rate_rps=0.0)
    return replace(errors, reference_north_m=np.broadcast_to(np.asarray(n, dtype=float), shape),
                   reference_east_m=np.broadcast_to(np.asarray(e, dtype=float), shape))
