"""Circular orbit, THESIS §3."""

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
    HALF_PI,
    MOVING_PATH_RATE,
    PATH_COURSE,
    PATH_COURSE_RATE,
    angle_of,
    atan2,
    njit,
    wrap,
)
from fwguide.messages import PathErrors
from fwguide.paths.base import errors_from_block, uav_columns

CENTRE_FLOOR_FRACTION = 1e-3
"""Within this fraction of R from the centre the projection is undefined (THESIS §3); the UAV is
treated as being this far due north of the centre, so every error stays finite."""


@njit
def orbit_at(path: np.ndarray, arc_m: float) -> tuple[float, float, float, float]:
    """(north, east, course, curvature) of the orbit (`OrbitPath.kernel_parameters`) at arc length
    s, measured from the circle's northern point in the direction of travel."""
    north, east, radius, direction = path[0], path[1], path[2], path[3]
    bearing = direction * arc_m / radius
    return (north + radius * math.cos(bearing), east + radius * math.sin(bearing), bearing + direction * 0.5 * math.pi,
            direction / radius)


@njit
def _orbit_points(path: np.ndarray, arc_m: np.ndarray, out: np.ndarray) -> None:
    for j in range(arc_m.size):
        out[0, j], out[1, j], out[2, j], out[3, j] = orbit_at(path, arc_m[j])


@njit
def orbit_errors_at(path: np.ndarray, north_m: float, east_m: float, ground_north_mps: float, ground_east_mps: float,
                    errors: np.ndarray, i: int) -> None:
    """Column i of an ERROR_ROWS block: d = |p − c|, γ = bearing c→p, χ_p = γ + λπ/2,
    y_e = λ(R − d), THESIS §3 (`OrbitPath.errors`). `path`: (north, east, R, λ)."""
    radius, lam = path[2], path[3]
    d_north, d_east = north_m - path[0], east_m - path[1]
    distance = math.sqrt(d_north * d_north + d_east * d_east)
    errors[CROSS_TRACK, i] = lam * (radius - distance)
    floor = CENTRE_FLOOR_FRACTION * radius
    if distance < floor:
        d_north, d_east, distance = floor, 0.0, floor
    inverse_distance = 1.0 / distance
    tangent_north, tangent_east = -lam * d_east, lam * d_north
    along_speed = (tangent_north * ground_north_mps + tangent_east * ground_east_mps) * inverse_distance
    errors[CROSS_TRACK_RATE, i] = -lam * (d_north * ground_north_mps + d_east * ground_east_mps) * inverse_distance
    errors[ALONG_PATH_SPEED, i] = along_speed
    errors[COURSE_ERROR, i] = angle_of((tangent_north * ground_east_mps - tangent_east * ground_north_mps)
                                       * inverse_distance, along_speed)
    bearing = atan2(d_east, d_north)
    errors[PATH_COURSE, i] = wrap(bearing + lam * HALF_PI)  # the tangent's course, (−π, π]
    errors[CURVATURE, i] = lam / radius
    errors[PATH_COURSE_RATE, i] = (d_north * ground_east_mps - d_east * ground_north_mps) \
        * (inverse_distance * inverse_distance)
    errors[ALONG_TRACK, i] = bearing * (lam * radius)
    errors[ALONG_TRACK_ERROR, i] = 0.0
    errors[MOVING_PATH_RATE, i] = 0.0


@njit
def orbit_errors(path: np.ndarray, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
                 ground_east_mps: np.ndarray, errors: np.ndarray) -> None:
    for i in range(north_m.size):
        orbit_errors_at(path, north_m[i], east_m[i], ground_north_mps[i], ground_east_mps[i], errors, i)


@dataclass(frozen=True)
class OrbitPath:
    """Circle of `radius_m` about (north_m, east_m); direction +1 clockwise, −1 counter-clockwise
    seen from above (north up)."""

    north_m: float
    east_m: float
    radius_m: float
    direction: int = 1

    def __post_init__(self) -> None:
        if not self.radius_m > 0.0:
            raise ValueError(f"radius_m must be > 0, got {self.radius_m!r}")
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be +1 (cw) or -1 (ccw), got {self.direction!r}")

    @property
    def min_radius_m(self) -> float:
        return self.radius_m

    @functools.cached_property
    def kernel_parameters(self) -> np.ndarray:
        """(north, east, R, λ): the parameters of `orbit_errors_at`."""
        return np.array([self.north_m, self.east_m, self.radius_m, float(self.direction)])

    def errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
               ground_east_mps: np.ndarray) -> PathErrors:
        """d = |p − c|, γ = bearing c→p, χ_p = γ + λπ/2, y_e = λ(R − d), THESIS §3 (`orbit_errors_at`).

        ẏ_e = −λ·ḋ and χ̇_p = γ̇ = (Δn·v_e − Δe·v_n)/d² come from the ground velocity; χ_e is the
        angle from the path tangent λ·(−Δe, Δn)/d to the ground velocity. Within
        CENTRE_FLOOR_FRACTION·R of the centre the directions and rates are taken as if the UAV
        were that far due north of it (γ = 0), so every output stays finite; y_e stays exact.
        """
        shape, (north, east, ground_north, ground_east) = uav_columns(north_m, east_m, ground_north_mps, ground_east_mps)
        block = np.empty((len(ERROR_ROWS), north.size))
        orbit_errors(self.kernel_parameters, north, east, ground_north, ground_east, block)
        return errors_from_block(block, shape, curvature_1pm=self.direction / self.radius_m, along_track_error_m=0.0,
                                 moving_path_rate_rps=0.0)

    @property
    def period_m(self) -> float:
        return 2.0 * math.pi * self.radius_m

    def at(self, arc_m: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(north, east, course, curvature) at arc length s, measured from the circle's northern
        point in the direction of travel (`orbit_at` of each)."""
        s = np.asarray(arc_m, dtype=float)
        flat = np.ascontiguousarray(np.atleast_1d(s).ravel())
        out = np.empty((4, flat.size))
        _orbit_points(self.kernel_parameters, flat, out)
        return out[0].reshape(s.shape), out[1].reshape(s.shape), out[2].reshape(s.shape), out[3].reshape(s.shape)

    def nearest_arc(self, north_m: ArrayLike, east_m: ArrayLike) -> np.ndarray:
        """Arc length of the projection (at the centre: the northern point)."""
        bearing = np.arctan2(np.asarray(east_m) - self.east_m, np.asarray(north_m) - self.north_m)
        return np.mod(self.direction * bearing * self.radius_m, self.period_m)

    def sample(self, north_m: ArrayLike | None = None, east_m: ArrayLike | None = None,
               points: int = 361) -> tuple[np.ndarray, np.ndarray]:
        angle = np.linspace(0.0, 2.0 * math.pi, points)
        return self.north_m + self.radius_m * np.cos(angle), self.east_m + self.radius_m * np.sin(angle)
