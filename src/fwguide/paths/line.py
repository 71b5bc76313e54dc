"""Straight line through a point with a course, THESIS (2.22)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import (
    ALONG_PATH_SPEED,
    ALONG_TRACK,
    ALONG_TRACK_ERROR,
    COURSE_ERROR,
    CROSS_TRACK,
    CROSS_TRACK_RATE,
    CURVATURE,
    ERROR_ROWS,
    MOVING_PATH_RATE,
    PATH_COURSE,
    PATH_COURSE_RATE,
    angle_of,
    njit,
)
from fwguide.messages import PathErrors
from fwguide.paths.base import errors_from_block, uav_columns


@njit
def line_at(path: np.ndarray, arc_m: float) -> tuple[float, float, float, float]:
    """(north, east, course, curvature) of the line (`LinePath.kernel_parameters`) at arc length s
    from its reference point."""
    return path[0] + arc_m * path[4], path[1] + arc_m * path[3], path[2], 0.0


@njit
def _line_points(path: np.ndarray, arc_m: np.ndarray, out: np.ndarray) -> None:
    for j in range(arc_m.size):
        out[0, j], out[1, j], out[2, j], out[3, j] = line_at(path, arc_m[j])


@njit
def line_errors_at(path: np.ndarray, north_m: float, east_m: float, ground_north_mps: float, ground_east_mps: float,
                   errors: np.ndarray, i: int) -> None:
    """Column i of an ERROR_ROWS block: y_e = −(x − x_i) sin χ_p + (y − y_i) cos χ_p and
    χ_e = atan2(ẏ_e, ṡ), THESIS (2.22). `path`: (north, east, χ_p, sin χ_p, cos χ_p)."""
    sin_p, cos_p = path[3], path[4]
    d_north, d_east = north_m - path[0], east_m - path[1]
    cross_rate = ground_east_mps * cos_p - ground_north_mps * sin_p
    along_rate = ground_north_mps * cos_p + ground_east_mps * sin_p
    errors[CROSS_TRACK, i] = d_east * cos_p - d_north * sin_p
    errors[CROSS_TRACK_RATE, i] = cross_rate
    errors[ALONG_PATH_SPEED, i] = along_rate
    errors[COURSE_ERROR, i] = angle_of(cross_rate, along_rate)
    errors[PATH_COURSE, i] = path[2]
    errors[CURVATURE, i] = 0.0
    errors[PATH_COURSE_RATE, i] = 0.0
    errors[ALONG_TRACK, i] = d_north * cos_p + d_east * sin_p
    errors[ALONG_TRACK_ERROR, i] = 0.0
    errors[MOVING_PATH_RATE, i] = 0.0


@njit
def line_errors(path: np.ndarray, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
                ground_east_mps: np.ndarray, errors: np.ndarray) -> None:
    for i in range(north_m.size):
        line_errors_at(path, north_m[i], east_m[i], ground_north_mps[i], ground_east_mps[i], errors, i)


@dataclass(frozen=True)
class LinePath:
    """Infinite straight line through (north_m, east_m) flown along `course_rad`."""

    north_m: float
    east_m: float
    course_rad: float

    min_radius_m = math.inf

    @functools.cached_property
    def kernel_parameters(self) -> np.ndarray:
        """(north, east, χ_p, sin χ_p, cos χ_p): the parameters of `line_errors_at`."""
        return np.array([self.north_m, self.east_m, self.course_rad, math.sin(self.course_rad),
                         math.cos(self.course_rad)])

    def errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
               ground_east_mps: np.ndarray) -> PathErrors:
        """y_e = −(x − x_i) sin χ_p + (y − y_i) cos χ_p, χ_e = χ − χ_p, THESIS (2.22) (`line_errors_at`).

        χ_e is the angle of the ground velocity in path axes, atan2(ẏ_e, ṡ): the same as
        wrap(χ − χ_p) without needing χ.
        """
        shape, (north, east, ground_north, ground_east) = uav_columns(north_m, east_m, ground_north_mps, ground_east_mps)
        block = np.empty((len(ERROR_ROWS), north.size))
        line_errors(self.kernel_parameters, north, east, ground_north, ground_east, block)
        return errors_from_block(block, shape, path_course_rad=self.course_rad, curvature_1pm=0.0,
                                 path_course_rate_rps=0.0, along_track_error_m=0.0, moving_path_rate_rps=0.0)

    period_m = None

    def at(self, arc_m: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(north, east, course, curvature) of the point at arc length s from the reference point
        (`line_at` of each)."""
        s = np.asarray(arc_m, dtype=float)
        flat = np.ascontiguousarray(np.atleast_1d(s).ravel())
        out = np.empty((4, flat.size))
        _line_points(self.kernel_parameters, flat, out)
        return out[0].reshape(s.shape), out[1].reshape(s.shape), out[2].reshape(s.shape), out[3].reshape(s.shape)

    def nearest_arc(self, north_m: ArrayLike, east_m: ArrayLike) -> np.ndarray:
        return (np.asarray(north_m) - self.north_m) * math.cos(self.course_rad) + (np.asarray(east_m) - self.east_m) * math.sin(self.course_rad)

    def sample(self, north_m: ArrayLike, east_m: ArrayLike, margin_m: float = 50.0) -> tuple[np.ndarray, np.ndarray]:
        """Points of the line spanning the projections of the given positions (for plots)."""
        sin_p, cos_p = math.sin(self.course_rad), math.cos(self.course_rad)
        along = (np.asarray(north_m) - self.north_m) * cos_p + (np.asarray(east_m) - self.east_m) * sin_p
        s = np.linspace(float(np.min(along)) - margin_m, float(np.max(along)) + margin_m, 2)
        return self.north_m + s * cos_p, self.east_m + s * sin_p
