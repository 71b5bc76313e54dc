"""Straight line through a point with a course, THESIS (2.22)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fwguide.messages import PathErrors


@dataclass(frozen=True)
class LinePath:
    """Infinite straight line through (north_m, east_m) flown along `course_rad`."""

    north_m: float
    east_m: float
    course_rad: float

    min_radius_m = math.inf

    def errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
               ground_east_mps: np.ndarray) -> PathErrors:
        """y_e = −(x − x_i) sin χ_p + (y − y_i) cos χ_p, χ_e = χ − χ_p, THESIS (2.22).

        χ_e is the angle of the ground velocity in path axes, atan2(ẏ_e, ṡ): the same as
        wrap(χ − χ_p) without needing χ.
        """
        sin_p, cos_p = math.sin(self.course_rad), math.cos(self.course_rad)
        d_north = north_m - self.north_m
        d_east = east_m - self.east_m
        cross_rate = ground_east_mps * cos_p - ground_north_mps * sin_p
        along_rate = ground_north_mps * cos_p + ground_east_mps * sin_p
        course_error = np.arctan2(cross_rate, along_rate)
        if np.ndim(course_error):
            # atan2 returns −π for (−0, negative); the project's convention is (−π, π]
            np.putmask(course_error, course_error == -math.pi, math.pi)
        elif course_error == -math.pi:
            # 0-d input: arctan2 gave a NumPy scalar, which NumPy's stubs type as ndarray
            course_error = math.pi  # type: ignore[assignment]
        return PathErrors(
            cross_track_m=d_east * cos_p - d_north * sin_p,
            cross_track_rate_mps=cross_rate,
            along_path_speed_mps=along_rate,
            course_error_rad=course_error,
            path_course_rad=self.course_rad,
            curvature_1pm=0.0,
            path_course_rate_rps=0.0,
            along_track_m=d_north * cos_p + d_east * sin_p,
        )

    period_m = None

    def at(self, arc_m: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(north, east, course, curvature) of the point at arc length s from the reference point."""
        s = np.asarray(arc_m, dtype=float)
        return (self.north_m + s * math.cos(self.course_rad), self.east_m + s * math.sin(self.course_rad),
                np.full(s.shape, self.course_rad), np.zeros(s.shape))

    def nearest_arc(self, north_m: ArrayLike, east_m: ArrayLike) -> np.ndarray:
        return (np.asarray(north_m) - self.north_m) * math.cos(self.course_rad) + (np.asarray(east_m) - self.east_m) * math.sin(self.course_rad)

    def sample(self, north_m: ArrayLike, east_m: ArrayLike, margin_m: float = 50.0) -> tuple[np.ndarray, np.ndarray]:
        """Points of the line spanning the projections of the given positions (for plots)."""
        sin_p, cos_p = math.sin(self.course_rad), math.cos(self.course_rad)
        along = (np.asarray(north_m) - self.north_m) * cos_p + (np.asarray(east_m) - self.east_m) * sin_p
        s = np.linspace(float(np.min(along)) - margin_m, float(np.max(along)) + margin_m, 2)
        return self.north_m + s * cos_p, self.east_m + s * sin_p
