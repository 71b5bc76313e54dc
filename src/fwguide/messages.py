"""The plain messages every layer passes, arrays of shape (N,) for N UAVs (or targets): what a
plant's state is (`UAVState`), what a guidance law may know of the UAVs' motion (`Kinematics`),
the errors to a path (`PathErrors`) and a ground target's state (`TargetState`). They sit at the
bottom of the package (geometry layer), so plants, paths, laws, sensing and tracking share them
without importing one another. SI units, radians. `take_rows` selects some UAVs of a message.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields, replace
from typing import Any, TypeVar

import numpy as np

from fwguide.compiled import atan2_of


@dataclass(frozen=True)
class UAVState:
    """Plain state message, arrays of shape (N,). Angles in radians, wrapped to (−π, π]."""

    north_m: np.ndarray
    east_m: np.ndarray
    heading_rad: np.ndarray
    bank_rad: np.ndarray
    altitude_m: np.ndarray
    gust: np.ndarray | None = None
    """Turbulence filter states (3, N) when the plant has turbulence, else None."""
    airspeed_mps: np.ndarray | None = None
    """Airspeed v_a (N,) on a plant with an airspeed range; None: the plant's constant airspeed."""
    carried: np.ndarray | None = None
    """(6, N): sin ψ, cos ψ, tan φ, the steps since they were last computed from ψ and φ, and the ψ
    and φ they belong to, which the kinematic plant carries from step to step (a turn rotates
    them) so that a step needs no trigonometry of its own; used only while ψ and φ are still those;
    None: computed from ψ and φ when needed."""

    @property
    def count(self) -> int:
        return int(self.north_m.shape[0])


@dataclass(frozen=True)
class Kinematics:
    """What a guidance law may know about the UAVs' motion, arrays of shape (N,) (or scalars
    broadcasting to it): ground velocity, heading ψ (with its sine and cosine), bank φ, and the
    plant's airspeed v_a, bank limit φ_max and gravity. Course χ and ground speed v_g are
    derived on first use (many laws and paths never need them in the hot loop)."""

    ground_north_mps: np.ndarray
    ground_east_mps: np.ndarray
    heading_rad: np.ndarray
    cos_heading: np.ndarray
    sin_heading: np.ndarray
    bank_rad: np.ndarray
    airspeed_mps: np.ndarray | float
    bank_limit_rad: np.ndarray | float
    gravity_mps2: float
    wind_north_mps: np.ndarray | float = 0.0
    wind_east_mps: np.ndarray | float = 0.0
    bank_tangent: np.ndarray | None = None
    """(2, N): φ and tan φ as the plant carries them (the kinematic plant's state has tan φ); used
    while its φ is `bank_rad` (a copy with another bank computes np.tan afresh); None: np.tan."""

    @functools.cached_property
    def tan_bank(self) -> np.ndarray:
        """tan φ: a row of the kernels' block, so a law's lead (`course_rate_of_bank_at`) calls no tan per step."""
        carried = self.bank_tangent
        if carried is not None and np.array_equal(carried[0], self.bank_rad):
            return carried[1]
        return np.tan(self.bank_rad)

    @functools.cached_property
    def tan_bank_limit(self) -> np.ndarray | float:
        """tan φ_max: the kernels read it as a row, not recomputing it every step (ω_max, r_min)."""
        value = np.tan(self.bank_limit_rad)
        return float(value) if np.ndim(value) == 0 else value

    @functools.cached_property
    def still_air(self) -> bool:
        return np.ndim(self.wind_north_mps) == 0 and np.ndim(self.wind_east_mps) == 0 \
            and self.wind_north_mps == 0.0 and self.wind_east_mps == 0.0

    @functools.cached_property
    def along_nose_mps(self) -> np.ndarray | float:
        """v_g·cos N = v_a + w·(cos ψ, sin ψ): the ground velocity along the nose."""
        if self.still_air:
            return self.airspeed_mps
        return self.airspeed_mps + self.wind_north_mps * self.cos_heading + self.wind_east_mps * self.sin_heading

    @functools.cached_property
    def ground_speed_squared(self) -> np.ndarray | float:
        if self.still_air:
            return self.airspeed_mps * self.airspeed_mps
        return self.ground_north_mps * self.ground_north_mps + self.ground_east_mps * self.ground_east_mps

    @functools.cached_property
    def ground_speed_mps(self) -> np.ndarray:
        return np.sqrt(self.ground_speed_squared)

    @functools.cached_property
    def course_rad(self) -> np.ndarray:
        """χ = atan2(v_e, v_n); 0 where the ground speed is 0 (`compiled.atan2`, as the compiled loops record it)."""
        return atan2_of(self.ground_east_mps, self.ground_north_mps)


@dataclass(frozen=True)
class PathErrors:
    """Errors of N UAVs to a path, arrays of shape (N,), THESIS §3 signs. A quantity that is the
    same for every UAV (a line's course, an orbit's curvature) may be a float instead.

    cross_track_m      y_e, positive when the UAV is right of the path direction
    cross_track_rate_mps  ẏ_e = v_g·sin χ_e, THESIS (1.21)
    along_path_speed_mps  v_g·cos χ_e, the ground speed along the path direction
    course_error_rad   χ_e = wrap(χ − χ_p), in (−π, π]
    path_course_rad    χ_p, the path's course at the UAV's projection, in (−π, π]
    curvature_1pm      κ of the path at the projection, positive for a right (clockwise) turn
    path_course_rate_rps  χ̇_p = κ·v_g·cos χ_e / (1 − κ·y_e), the rate at which the projected
                       path course turns as the UAV moves (THESIS (1.21) feed-forward u₂)
    along_track_m      arc length of the projection from the path's reference point
    along_track_error_m   x_s, the UAV's distance ahead of its reference point along the tangent
                       (0 for a projection; the Serret–Frenet frame drives it to 0)
    moving_path_rate_rps  the part of χ̇_p due to the path's own motion (a loiter circle about a
                       moving target turns faster or slower than a fixed circle of its radius);
                       0 for a fixed path
    reference_north_m, reference_east_m   the reference point (projection or virtual point) where
                       a frame computes it, else None (lines and orbits skip it in the hot loop)
    """

    cross_track_m: np.ndarray
    cross_track_rate_mps: np.ndarray
    along_path_speed_mps: np.ndarray
    course_error_rad: np.ndarray
    path_course_rad: np.ndarray | float
    curvature_1pm: np.ndarray | float
    path_course_rate_rps: np.ndarray | float
    along_track_m: np.ndarray
    along_track_error_m: np.ndarray | float = 0.0
    moving_path_rate_rps: np.ndarray | float = 0.0
    reference_north_m: np.ndarray | None = None
    reference_east_m: np.ndarray | None = None


@dataclass(frozen=True)
class TargetState:
    """Arrays (N,) of north, east, ground velocity north/east, course and turn rate."""

    north_m: np.ndarray
    east_m: np.ndarray
    north_mps: np.ndarray
    east_mps: np.ndarray
    turn_rate_rps: np.ndarray

    @property
    def speed_mps(self) -> np.ndarray:
        return np.hypot(self.north_mps, self.east_mps)


MessageT = TypeVar("MessageT", UAVState, Kinematics, PathErrors, TargetState)


def take_rows(message: MessageT, index: np.ndarray, count: int) -> MessageT:
    """`message` for the UAVs `index` of `count`: its arrays along the UAVs (last axis of length
    `count`) taken at `index`; scalars and other arrays kept."""
    taken: dict[str, Any] = {}
    for f in fields(message):
        value = getattr(message, f.name)
        if np.ndim(value) >= 1 and np.shape(value)[-1] == count:
            taken[f.name] = np.asarray(value)[..., index]
    return replace(message, **taken)
