"""[path] tables of a scenario (pydantic v2, strict): line, orbit, waypoints and the curve shapes.

The union `PathConfig` is told apart by `type` and, for curves, `shape` (tag "curve/<shape>"), so
an error names the one table it is about. `build_path` turns a table into a path.
"""

from __future__ import annotations

import math

from typing import Annotated, Any, Literal, TypeAlias, Union, get_args

from pydantic import Discriminator, Field, Tag, model_validator

from fwguide.paths import LinePath, OrbitPath, shapes
from fwguide.paths.curve import SampledCurve
from fwguide.scenario_ranges import Point, Position, Radius, ScenarioError, Table, check_legs, one_line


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
    turn_radius_m: Radius = Field(description="radius of the fillet turns joining the legs, m")
    loop: bool = Field(False, description="fly back to the first waypoint and repeat")

    @model_validator(mode="after")
    def _legs(self) -> "WaypointsConfig":
        check_legs(self.points_m, self.loop, "points_m")
        return self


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
          Annotated[WaypointsConfig, Tag("waypoints")], Annotated[EllipseConfig, Tag("curve/ellipse")],
          Annotated[LemniscateConfig, Tag("curve/lemniscate")], Annotated[SpiralConfig, Tag("curve/spiral")],
          Annotated[VaryingLoopConfig, Tag("curve/varying-radius-loop")], Annotated[SplineConfig, Tag("curve/spline")]],
    Discriminator(_path_tag, custom_error_type="path_type",
                  custom_error_message="unknown path type or curve shape",
                  custom_error_context={"allowed": "line, orbit, waypoints, curve (shape = " + ", ".join(CURVE_SHAPES) + ")"}),
]

PATH_MODELS: dict[str, type[Table]] = {meta.tag: model for model, meta in
                                       (get_args(member) for member in get_args(get_args(PathConfig)[0]))}
"""[path] tables by their tag ("line", "curve/ellipse", ...), read off the union itself."""


def build_path(config: PathConfig) -> LinePath | OrbitPath | SampledCurve:
    """The path object of a [path] table; ScenarioError (one line) when its geometry is impossible."""
    try:
        if config.type == "line":
            return LinePath(config.north_m, config.east_m, math.radians(config.course_deg))
        if config.type == "orbit":
            return OrbitPath(config.north_m, config.east_m, config.radius_m, 1 if config.direction == "cw" else -1)
        if config.type == "waypoints":
            return shapes.waypoints(0.0, 0.0, config.points_m, config.turn_radius_m, config.loop)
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
