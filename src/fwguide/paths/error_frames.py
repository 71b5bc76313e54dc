"""Path frames: where on the path a UAV's errors are measured.

`projection` (the default) measures them at the nearest point of the path (paths' own `errors`).
`SerretFrenetFrame` (THESIS §6, Lapierre & Soetanto) measures them at a virtual point P(s) that
moves along the path with its own law; its arc length s is the frame's memory, one per UAV.
In the frame at P (x along the tangent, y to the right, κ > 0 turning right)

    ẋ_s = v_g·cos χ_e − ṡ·(1 − κ·y_s),     ẏ_s = v_g·sin χ_e − κ·ṡ·x_s.

The thesis's ṡ = v cos χ_e + k·x_s leaves the lateral motion in ẋ_s; we use the "better" law

    ṡ = sat((v_g·cos χ_e + k·x_s) / max(1 − κ·y_s, 0.1), 0, 2·v_g + 1 m/s),

which gives ẋ_s = −k·x_s exactly wherever the bounds are inactive: the along-track error decays at
rate k whatever the lateral law does, and the lateral law then works on y_s alone (claim C5). The
floor keeps ṡ finite at the centre of curvature (1 − κ·y = 0, e.g. an orbit's centre); the point
never runs backwards and never outruns the UAV by more than twice its speed. It starts at the UAV's projection (at an
orbit's centre: its northern point); from then on it moves continuously, so a curve that comes
close to itself (a lemniscate's crossing) cannot make it jump.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import ERROR_ROWS, maximum, njit
from fwguide.messages import PathErrors
from fwguide.paths.base import errors_from_block, frame_at, store_frame_errors_at, uav_columns
from fwguide.paths.line import LinePath

if TYPE_CHECKING:
    from fwguide.paths.curve import SampledCurve
    from fwguide.paths.orbit import OrbitPath
    from fwguide.paths.route import RoutePath
    from fwguide.messages import UAVState

FRAMES = ("projection", "serret-frenet")


@dataclass(frozen=True)
class SerretFrenetFrame:
    path: LinePath | OrbitPath | SampledCurve | RoutePath
    gain_per_s: float = 1.0
    start_offset_m: float = 0.0
    """The virtual point starts this far along the path from the UAV's projection (0: at it)."""

    @property
    def min_radius_m(self) -> float:
        return self.path.min_radius_m

    @property
    def period_m(self) -> float | None:
        return self.path.period_m

    def sample(self, north_m: ArrayLike | None = None, east_m: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
        path = self.path
        if isinstance(path, LinePath):
            if north_m is None or east_m is None:
                raise TypeError("sampling a line needs the positions it should span (north_m, east_m)")
            return path.sample(north_m, east_m)
        return path.sample(north_m, east_m)

    def initial_frame_memory(self, state: UAVState) -> np.ndarray:
        return np.array(self.path.nearest_arc(state.north_m, state.east_m), dtype=float) + self.start_offset_m

    def frame_errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
                     ground_east_mps: np.ndarray, arc_m: np.ndarray) -> tuple[PathErrors, np.ndarray]:
        """Errors at the virtual points and their next arc lengths' rates ṡ (`frame_errors_at`
        per UAV)."""
        n, e, chi, kappa = self.path.at(arc_m)
        shape, columns = uav_columns(arc_m, n, e, chi, kappa, north_m, east_m, ground_north_mps, ground_east_mps,
                                     self.gain_per_s)
        block = np.empty((len(ERROR_ROWS), columns.shape[1]))
        rate = np.empty(columns.shape[1])
        _frame_errors(columns, block, rate)
        errors = errors_from_block(block, shape, moving_path_rate_rps=0.0)
        return replace(errors, reference_north_m=np.broadcast_to(np.asarray(n, dtype=float), shape),
                       reference_east_m=np.broadcast_to(np.asarray(e, dtype=float), shape)), rate.reshape(shape)


@njit
def point_speed_at(along_speed_mps: float, along_error_m: float, cross_track_m: float, curvature: float,
                   ground_speed_mps: float, gain_per_s: float) -> float:
    """ṡ = sat((v_g·cos χ_e + k·x_s)/max(1 − κ·y_s, 0.1), 0, 2·v_g + 1 m/s) (module docstring)."""
    scale = maximum(1.0 - curvature * cross_track_m, 0.1)
    return min(max((along_speed_mps + gain_per_s * along_error_m) / scale, 0.0), 2.0 * ground_speed_mps + 1.0)


@njit
def frame_errors_at(arc_m: float, north: float, east: float, course: float, curvature: float, north_m: float,
                    east_m: float, ground_north_mps: float, ground_east_mps: float, gain_per_s: float,
                    errors: np.ndarray, i: int) -> float:
    """Column i of an ERROR_ROWS block: the errors at the virtual point (north, east, χ_p, κ) at
    arc length s, moving at its ṡ, which is returned. ṡ needs only the frame's position errors
    and the along-track speed, which the point's motion does not change: the frame is solved once
    (`frame_at`), ṡ from it, and its two rates moved on by ṡ."""
    along_error, cross, still_rate, along_speed, course_error = frame_at(north, east, course, north_m, east_m,
                                                                         ground_north_mps, ground_east_mps)
    speed = math.sqrt(ground_north_mps * ground_north_mps + ground_east_mps * ground_east_mps)
    rate = point_speed_at(along_speed, along_error, cross, curvature, speed, gain_per_s)
    store_frame_errors_at(errors, i, arc_m, course, curvature, along_error, cross,
                          still_rate - curvature * rate * along_error, along_speed, course_error, curvature * rate)
    return rate


@njit
def _frame_errors(columns: np.ndarray, errors: np.ndarray, rate: np.ndarray) -> None:
    for i in range(columns.shape[1]):
        c = columns[:, i]
        rate[i] = frame_errors_at(c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], errors, i)
