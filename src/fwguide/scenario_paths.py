"""[path] tables of a scenario (pydantic v2, strict): line, orbit, waypoints and the curve shapes.

The union `PathConfig` is told apart by `type` and, for curves, `shape` (tag "curve/<shape>"), so
an error names the one table it is about. `build_path` turns a table into a path.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, TypeAlias, Union, get_args

from pydantic import Discriminator, Field, Tag, ValidationInfo, field_validator, model_validator

from fwguide.paths import LinePath, OrbitPath, shapes
from fwguide.paths.curve import SampledCurve
from fwguide.paths.route import RoutePath
from fwguide.paths.route_plan import RoutePoint, plan_route
from fwguide.scenario_ranges import Point, Position, Radius, ScenarioError, Table, check_legs, one_line

if TYPE_CHECKING:
    from fwguide.maps import GeoOrigin


class LinePathConfig(Table):
    type: Literal["line"]
    north_m: Position = Field(description="a point on the line, north, m")
    east_m: Position = Field(description="a point on the line, east, m")
    course_deg: float = Field(description="direction of travel, degrees clockwise from north")


class OrbitPathConfig(Table):
    type: Literal["orbit"]
    north_m: Position = Field(description="centre, north, m")
    east_m: Position = Field(description="centre, east, m")
    radius_m: Radius = Field(description="radius R, m")
    direction: Literal["cw", "ccw"] = Field("cw", description="cw (clockwise seen from above) or ccw")


class _CurveBase(Table):
    type: Literal["curve"]
    north_m: Position = Field(0.0, description="centre (or offset of the points), north, m")
    east_m: Position = Field(0.0, description="centre (or offset of the points), east, m")


class _Oriented(_CurveBase):
    direction: Literal["cw", "ccw"] = Field("cw", description="cw (clockwise seen from above) or ccw")


class EllipseConfig(_Oriented):
    shape: Literal["ellipse"]
    semi_major_m: Radius = Field(description="semi-axis along north, m")
    semi_minor_m: Radius = Field(description="semi-axis along east, m")


class LemniscateConfig(_Oriented):
    shape: Literal["lemniscate"]
    size_m: Radius = Field(description="half-width A of the figure-eight (along north), m")


class SpiralConfig(_Oriented):
    shape: Literal["spiral"]
    radius_m: Radius = Field(description="starting radius R0, m")
    growth_m_per_turn: float = Field(gt=0.0, le=1e6, description="radius gained per turn, m")
    turns: float = Field(gt=0.0, le=50.0, description="number of turns")


class VaryingLoopConfig(_Oriented):
    shape: Literal["varying-radius-loop"]
    radius_m: Radius = Field(description="mean radius R0, m")
    amplitude: float = Field(ge=0.0, lt=1.0, description="a in r(θ) = R0·(1 + a·sin kθ)")
    lobes: int = Field(ge=1, le=50, description="k, whole lobes per loop")


class SplineConfig(_CurveBase):
    shape: Literal["spline"]
    points_m: list[Point] = Field(min_length=3, max_length=10_000,
                                  description="[[north, east], ...] the curve passes through, m")
    closed: bool = Field(True, description="closed loop (periodic) or open")

    @model_validator(mode="after")
    def _legs(self) -> "SplineConfig":
        check_legs(self.points_m, self.closed, "points_m")
        return self


class WaypointsConfig(Table):
    type: Literal["waypoints"]
    points_m: list[Point] = Field(min_length=2, max_length=10_000, description="[[north, east], ...] waypoints, m")
    turn_radius_m: Radius = Field(description="radius of the turns joining the legs (fillets where they fit, "
                                              "Dubins turns where not), m")
    loop: bool = Field(False, description="fly back to the first waypoint and repeat")

    @model_validator(mode="after")
    def _legs(self) -> "WaypointsConfig":
        check_legs(self.points_m, self.loop, "points_m")
        return self


class MissionPathConfig(Table):
    type: Literal["mission"]
    file: str = Field(description="QGroundControl .plan or QGC WPL 110 file, relative to the scenario file")
    turn_radius_m: Radius | None = Field(None, description="radius of the turns, m; absent = the worst-case-wind "
                                                             "turn radius (docs/missions.md)")
    loop: bool = Field(False, description="fly back to the first waypoint and repeat")

    @field_validator("file")
    @classmethod
    def _resolve(cls, value: str, info: ValidationInfo) -> str:
        """The file relative to the scenario's folder (`scenario_from_mapping`'s base_dir)."""
        if not value.strip():
            raise ValueError("is empty; give the mission file's path")
        base = (info.context or {}).get("base_dir")
        path = Path(value)
        # lexically: mission.toml may name its mission from a folder that is still being written
        return str(path if path.is_absolute() or base is None else Path(os.path.normpath(Path(base) / path)))


@dataclass(frozen=True)
class PathContext:
    """What a route needs from the rest of its scenario."""

    turn_radius_m: float
    """The default turn radius (`default_turn_radius`) at the cruise airspeed."""
    airspeed_mps: float
    origin: GeoOrigin | None = None
    airspeed_range_mps: tuple[float, float] | None = None
    bank_limit_rad: float = math.radians(30.0)
    wind_mps: float = 0.0
    roll_time_constant_s: float = 0.0

    def turn_radius_at(self, airspeed_mps: float) -> float:
        """The default turn radius at another airspeed (a mission's fastest speed change)."""
        return default_turn_radius(airspeed_mps, self.bank_limit_rad, self.wind_mps, self.roll_time_constant_s)


MAX_BANK_FRACTION = 0.9
"""A route's turns ask for at most this fraction of tan φ_max, as smc-dubins' own default does."""
MIN_BANK_FRACTION = 0.1
"""However slow the inner loop, a route's turns are at most 10 turn radii wide."""
LAG_OVERSHOOT_M = 1.0
"""What the inner loop's lag may cost at a reversal of the turn (`default_turn_radius`)."""


def bank_fraction(bank_limit_rad: float, roll_time_constant_s: float) -> float:
    """m, the fraction of tan φ_max a route's turns ask for, so that the inner loop's lag costs at
    most LAG_OVERSHOOT_M where the turn reverses (a Dubins bulb's R→L).

    At a reversal the curvature steps by 2/r; a first-order bank loop of time constant τ_φ lags
    the course by Δχ ≈ 2·v·τ_φ/r, and the law recovers it with the bank headroom left, a curvature
    (1 − m)/r_min, over y ≈ Δχ²·r_min/(2·(1 − m)) = 2·g·tan φ_max·τ_φ²·m²/(1 − m), independent of
    the speed (r = r_min/m, r_min = v²/(g·tan φ_max)). m solves K·m² = Y·(1 − m) with
    K = 2·g·tan φ_max·τ_φ² and Y = LAG_OVERSHOOT_M, capped at MAX_BANK_FRACTION. Measured (20 m/s,
    30°, τ_φ 0.3 s, smc-dubins, benchmarks/missions.py): m 0.9 → 8.7 and 7.7 m at the bulbs, 0.6 →
    1.08 and 0.97 m."""
    from fwguide.frames import GRAVITY_MPS2

    tau = min(roll_time_constant_s, 1e3)  # beyond, m is at its floor anyway (and τ² stays finite)
    k = 2.0 * GRAVITY_MPS2 * math.tan(bank_limit_rad) * tau * tau
    y = LAG_OVERSHOOT_M
    # the root 2Y/(Y + √(Y² + 4KY)) of K·m² + Y·m − Y: finite for K = 0 and for K large
    return min(MAX_BANK_FRACTION, max(MIN_BANK_FRACTION, 2.0 * y / (y + math.sqrt(y * y + 4.0 * k * y))))


def default_turn_radius(airspeed_mps: float, bank_limit_rad: float, wind_mps: float,
                        roll_time_constant_s: float = 0.0) -> float:
    """A route's turn radius when the scenario gives none: the turn radius at the worst-case
    (downwind) ground speed, r = (v_a + |w|)²/(g·tan φ_max), over the bank fraction m that leaves
    headroom for the inner loop (`bank_fraction`)."""
    from fwguide.frames import min_turn_radius

    return float(min_turn_radius(airspeed_mps + wind_mps, bank_limit_rad)) / bank_fraction(bank_limit_rad,
                                                                                          roll_time_constant_s)


CURVE_SHAPES: dict[str, type[_CurveBase]] = {
    "ellipse": EllipseConfig, "lemniscate": LemniscateConfig, "spiral": SpiralConfig,
    "varying-radius-loop": VaryingLoopConfig, "spline": SplineConfig}
def _path_tag(value: Any) -> str | None:
    if isinstance(value, dict):
        kind, shape = value.get("type"), value.get("shape")
    else:
        kind, shape = getattr(value, "type", None), getattr(value, "shape", None)
    if kind == "curve":
        return f"curve/{shape}" if isinstance(shape, str) else "curve/?"
    return kind if isinstance(kind, str) else None


PathConfig: TypeAlias = Annotated[
    # Every curve shape of CURVE_SHAPES once (tests/test_scenario.py checks it).
    Union[Annotated[LinePathConfig, Tag("line")], Annotated[OrbitPathConfig, Tag("orbit")],
          Annotated[WaypointsConfig, Tag("waypoints")], Annotated[MissionPathConfig, Tag("mission")], Annotated[EllipseConfig, Tag("curve/ellipse")],
          Annotated[LemniscateConfig, Tag("curve/lemniscate")], Annotated[SpiralConfig, Tag("curve/spiral")],
          Annotated[VaryingLoopConfig, Tag("curve/varying-radius-loop")], Annotated[SplineConfig, Tag("curve/spline")]],
    Discriminator(_path_tag, custom_error_type="path_type",
                  custom_error_message="unknown path type or curve shape",
                  custom_error_context={"allowed": "line, orbit, waypoints, mission, curve (shape = " + ", ".join(CURVE_SHAPES) + ")"}),
]

PATH_MODELS: dict[str, type[Table]] = {meta.tag: model for model, meta in
                                       (get_args(member) for member in get_args(get_args(PathConfig)[0]))}
"""[path] tables by their tag ("line", "curve/ellipse", ...), read off the union itself."""


BuiltPath: TypeAlias = LinePath | OrbitPath | SampledCurve | RoutePath


def build_path(config: PathConfig, context: PathContext | None = None) -> BuiltPath:
    """The path object of a [path] table; ScenarioError (one line) when its geometry is impossible.
    A mission needs `context` (its turn radius, origin and airspeeds)."""
    try:
        if config.type == "line":
            return LinePath(config.north_m, config.east_m, math.radians(config.course_deg))
        if config.type == "orbit":
            return OrbitPath(config.north_m, config.east_m, config.radius_m, 1 if config.direction == "cw" else -1)
        if config.type == "waypoints":
            return RoutePath(plan_route([RoutePoint(float(n), float(e)) for n, e in config.points_m],
                                        config.turn_radius_m, config.loop))
        if config.type == "mission":
            if context is None:
                raise ValueError("a mission path needs its scenario (the turn radius, origin and airspeed)")
            from fwguide.missions.build import mission_path

            return mission_path(config.file, config.turn_radius_m, config.loop, context)
        cw = getattr(config, "direction", "cw") == "cw"
        if config.shape == "ellipse":
            return shapes.ellipse(config.north_m, config.east_m, config.semi_major_m, config.semi_minor_m, cw)
        if config.shape == "lemniscate":
            return shapes.lemniscate(config.north_m, config.east_m, config.size_m, cw)
        if config.shape == "spiral":
            return shapes.spiral(config.north_m, config.east_m, config.radius_m, config.growth_m_per_turn, config.turns, cw)
        if config.shape == "varying-radius-loop":
            return shapes.varying_radius_loop(config.north_m, config.east_m, config.radius_m, config.amplitude,
                                              config.lobes, cw)
        return shapes.spline(config.north_m, config.east_m, config.points_m, config.closed)
    except ValueError as exc:
        raise ScenarioError(one_line(f"[path] {exc}")) from None
