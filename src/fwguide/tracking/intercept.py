"""The collision course: the air velocity whose velocity relative to a moving point heads straight
at it, the fastest way to close on it (used by loiter and convoy capture far from their pattern).

With u the point's velocity through the air and ê the unit vector from the UAV to it, the air
velocity a = u + μ·ê with |a| = v_a gives the relative velocity a − u = μ·ê:
μ = −u·ê + √(v_a² − |u|² + (u·ê)²), positive whenever |u| < v_a (and taken as the real part
otherwise, so the output stays finite).
"""

from __future__ import annotations

import math

import numpy as np

from fwguide.compiled import maximum, njit
from fwguide.paths.base import uav_columns


@njit
def collision_course_at(to_north_m: float, to_east_m: float, point_north_mps: float, point_east_mps: float,
                        airspeed_mps: float, wind_north_mps: float, wind_east_mps: float) -> float:
    """`collision_course` of one UAV."""
    distance = maximum(math.hypot(to_north_m, to_east_m), 1e-9)
    unit_n, unit_e = to_north_m / distance, to_east_m / distance
    u_n, u_e = point_north_mps - wind_north_mps, point_east_mps - wind_east_mps
    u_along = u_n * unit_n + u_e * unit_e
    mu = -u_along + math.sqrt(maximum(airspeed_mps * airspeed_mps - (u_n * u_n + u_e * u_e) + u_along * u_along, 0.0))
    return math.atan2(u_e + mu * unit_e + wind_east_mps, u_n + mu * unit_n + wind_north_mps)


@njit
def _collision_courses(columns: np.ndarray, out: np.ndarray) -> None:
    """`collision_course_at` of each column of (to north, to east, point north, point east, v_a, w_n, w_e)."""
    for i in range(out.size):
        out[i] = collision_course_at(columns[0, i], columns[1, i], columns[2, i], columns[3, i], columns[4, i],
                                     columns[5, i], columns[6, i])


def collision_course(to_north_m: np.ndarray | float, to_east_m: np.ndarray | float,
                     point_north_mps: np.ndarray | float, point_east_mps: np.ndarray | float,
                     airspeed_mps: np.ndarray | float, wind_north_mps: np.ndarray | float = 0.0,
                     wind_east_mps: np.ndarray | float = 0.0) -> np.ndarray | float:
    """Ground course (rad) of the collision course to a point `to` away moving at `point` through
    the air (u = its ground velocity − wind): the air velocity u + μ·û whose velocity relative to
    the point is along û, the unit vector towards it (`collision_course_at` per UAV)."""
    arguments = (to_north_m, to_east_m, point_north_mps, point_east_mps, airspeed_mps, wind_north_mps, wind_east_mps)
    shape, columns = uav_columns(*arguments)
    out = np.empty(columns.shape[1])
    _collision_courses(columns, out)
    return out.reshape(shape) if shape else float(out[0])
