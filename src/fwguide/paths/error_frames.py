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

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from fwguide.messages import PathErrors
from fwguide.paths.base import errors_in_frame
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

    def point_speed(self, along_speed_mps: np.ndarray, along_error_m: np.ndarray | float, cross_track_m: np.ndarray,
                    curvature: np.ndarray | float, ground_speed_mps: np.ndarray) -> np.ndarray:
        scale = np.maximum(1.0 - curvature * cross_track_m, 0.1)
        return np.clip((along_speed_mps + self.gain_per_s * along_error_m) / scale, 0.0, 2.0 * ground_speed_mps + 1.0)

    def frame_errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
                     ground_east_mps: np.ndarray, arc_m: np.ndarray) -> tuple[PathErrors, np.ndarray]:
        """Errors at the virtual points and their next arc lengths' rates ṡ."""
        reference = self.path.at(arc_m)
        still = errors_in_frame(arc_m, reference, north_m, east_m, ground_north_mps, ground_east_mps, 0.0)
        speed = np.sqrt(ground_north_mps * ground_north_mps + ground_east_mps * ground_east_mps)
        rate = self.point_speed(still.along_path_speed_mps, still.along_track_error_m, still.cross_track_m,
                                still.curvature_1pm, speed)
        moving = errors_in_frame(arc_m, reference, north_m, east_m, ground_north_mps, ground_east_mps, rate)
        return moving, rate
