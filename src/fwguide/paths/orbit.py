"""Circular orbit, THESIS §3."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fwguide.messages import PathErrors

CENTRE_FLOOR_FRACTION = 1e-3
"""Within this fraction of R from the centre the projection is undefined (THESIS §3); the UAV is
treated as being this far due north of the centre, so every error stays finite."""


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

    def errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
               ground_east_mps: np.ndarray) -> PathErrors:
        """d = |p − c|, γ = bearing c→p, χ_p = γ + λπ/2, y_e = λ(R − d), THESIS §3.

        ẏ_e = −λ·ḋ and χ̇_p = γ̇ = (Δn·v_e − Δe·v_n)/d² come from the ground velocity; χ_e is the
        angle from the path tangent λ·(−Δe, Δn)/d to the ground velocity. Within
        CENTRE_FLOOR_FRACTION·R of the centre the directions and rates are taken as if the UAV
        were that far due north of it (γ = 0), so every output stays finite; y_e stays exact.
        """
        lam = self.direction
        d_north = north_m - self.north_m
        d_east = east_m - self.east_m
        distance = np.sqrt(d_north * d_north + d_east * d_east)
        cross_track = lam * (self.radius_m - distance)
        floor = CENTRE_FLOOR_FRACTION * self.radius_m
        near_centre = distance < floor
        if np.any(near_centre):
            d_north = np.where(near_centre, floor, d_north)
            d_east = np.where(near_centre, 0.0, d_east)
            distance = np.where(near_centre, floor, distance)
        inverse_distance = 1.0 / distance
        tangent_north = -lam * d_east
        tangent_east = lam * d_north
        along_speed = (tangent_north * ground_north_mps + tangent_east * ground_east_mps) * inverse_distance
        course_error = np.arctan2(
            (tangent_north * ground_east_mps - tangent_east * ground_north_mps) * inverse_distance, along_speed
        )
        np.putmask(course_error, course_error == -math.pi, math.pi)  # (−π, π] convention
        return PathErrors(
            cross_track_m=cross_track,
            cross_track_rate_mps=-lam * (d_north * ground_north_mps + d_east * ground_east_mps) * inverse_distance,
            along_path_speed_mps=along_speed,
            course_error_rad=course_error,
            path_course_rad=np.arctan2(tangent_east, tangent_north),
            curvature_1pm=lam / self.radius_m,
            path_course_rate_rps=(d_north * ground_east_mps - d_east * ground_north_mps) * (inverse_distance * inverse_distance),
            along_track_m=np.arctan2(d_east, d_north) * (lam * self.radius_m),
        )

    @property
    def period_m(self) -> float:
        return 2.0 * math.pi * self.radius_m

    def at(self, arc_m: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(north, east, course, curvature) at arc length s, measured from the circle's northern
        point in the direction of travel."""
        bearing = self.direction * np.asarray(arc_m, dtype=float) / self.radius_m
        return (self.north_m + self.radius_m * np.cos(bearing), self.east_m + self.radius_m * np.sin(bearing),
                bearing + self.direction * 0.5 * math.pi, np.full(bearing.shape, self.direction / self.radius_m))

    def nearest_arc(self, north_m: ArrayLike, east_m: ArrayLike) -> np.ndarray:
        """Arc length of the projection (at the centre: the northern point)."""
        bearing = np.arctan2(np.asarray(east_m) - self.east_m, np.asarray(north_m) - self.north_m)
        return np.mod(self.direction * bearing * self.radius_m, self.period_m)

    def sample(self, north_m: ArrayLike | None = None, east_m: ArrayLike | None = None,
               points: int = 361) -> tuple[np.ndarray, np.ndarray]:
        angle = np.linspace(0.0, 2.0 * math.pi, points)
        return self.north_m + self.radius_m * np.cos(angle), self.east_m + self.radius_m * np.sin(angle)
