"""The message every path produces for the guidance laws.

Every path implements `errors(north_m, east_m, ground_north_mps, ground_east_mps)`: positions
and ground velocities of N UAVs in, PathErrors out. Rates come from the ground
velocity components directly (no trigonometry), which keeps the engine's step cheap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PathErrors:
    """Errors of N UAVs to a path, arrays of shape (N,), THESIS §3 signs. A quantity that is the
    same for every UAV (a line's course, an orbit's curvature) may be a float instead.

    cross_track_m      y_e, positive when the UAV is right of the path direction
    cross_track_rate_mps  ẏ_e = v_g·sin χ_e, THESIS (1.21)
    along_path_speed_mps  v_g·cos χ_e, the ground speed along the path direction
    course_error_rad   χ_e = wrap(χ − χ_p), in (−π, π]
    path_course_rad    χ_p, the path's course at the UAV's projection
    curvature_1pm      κ of the path at the projection, positive for a right (clockwise) turn
    path_course_rate_rps  χ̇_p = κ·v_g·cos χ_e / (1 − κ·y_e), the rate at which the projected
                       path course turns as the UAV moves (THESIS (1.21) feed-forward u₂)
    along_track_m      arc length of the projection from the path's reference point
    """

    cross_track_m: np.ndarray
    cross_track_rate_mps: np.ndarray
    along_path_speed_mps: np.ndarray
    course_error_rad: np.ndarray
    path_course_rad: np.ndarray | float
    curvature_1pm: np.ndarray | float
    path_course_rate_rps: np.ndarray | float
    along_track_m: np.ndarray
