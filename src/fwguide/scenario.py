"""Scenario files (TOML), validated with pydantic v2, and their translation into engine objects.

Every table rejects unknown keys; values are strict (a string is never read as a number) and
finite. `load_scenario` raises `ScenarioError` with a one-line message naming the field, the
value and what is allowed. Degrees appear only here, in keys named `*_deg`.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationError, create_model, model_validator

from fwguide.frames import GRAVITY_MPS2, min_turn_radius
from fwguide.guidance import LAWS, GuidanceLaw, make_law
from fwguide.paths import LinePath, OrbitPath, shapes
from fwguide.paths.frames import SerretFrenetFrame
from fwguide.plants import KinematicPlant, UAVState
from fwguide.scenario_plant import PlantConfig, check_jsbsim_envelope
from fwguide.scenario_ranges import (MAX_AIRSPEED_MPS, MAX_BANK_LIMIT_DEG, MIN_BANK_LIMIT_DEG, MIN_RADIUS_M, Point,
                                     Position, Radius, WindComponent, check_legs, check_wind)
from fwguide.scenario_tracking import TARGET_MODELS, CameraConfig, TargetConfig, TrackingConfig, tracking_warnings
from fwguide.sensing import NavigationNoise
from fwguide.turbulence import DrydenTurbulence

MAX_STEPS = 10_000_000


class ScenarioError(ValueError):
    """A scenario that cannot be flown; the message is one line, fit for a CLI."""


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class SimulationConfig(_Table):
    duration_s: float = Field(gt=0.0, le=86400.0, description="simulated time, s, in (0, 86400]")
    dt_s: float = Field(gt=0.0, le=0.1, description="integration step, s, in (0, 0.1]")
    record_every: int = Field(1, ge=1, description="record every k-th step in the trace (metrics use every step)")
    seed: int = Field(0, ge=0, description="every random element of a run derives from it")
    origin_lat_deg: float | None = Field(None, ge=-90.0, le=90.0, description="WGS-84 latitude of the local origin")
    origin_lon_deg: float | None = Field(None, ge=-180.0, le=180.0, description="WGS-84 longitude of the local origin")
    origin_height_m: float = Field(0.0, ge=-1e4, le=1e5, description="ellipsoidal height of the local origin, m")

    @property
    def origin(self):
        """The GeoOrigin (maps.GeoOrigin) when the scenario places itself on the earth, else None."""
        if self.origin_lat_deg is None:
            return None
        from fwguide.maps import GeoOrigin

        return GeoOrigin(self.origin_lat_deg, self.origin_lon_deg, self.origin_height_m)

    @model_validator(mode="after")
    def _origin_pair(self) -> "SimulationConfig":
        if (self.origin_lat_deg is None) != (self.origin_lon_deg is None):
            raise ValueError("origin_lat_deg and origin_lon_deg: give both (or neither)")
        if self.origin_lat_deg is None and "origin_height_m" in self.model_fields_set:
            raise ValueError("origin_height_m needs origin_lat_deg and origin_lon_deg")
        return self

    @model_validator(mode="after")
    def _bounded_steps(self) -> "SimulationConfig":
        if self.duration_s / self.dt_s > MAX_STEPS:
            raise ValueError(
                f"duration_s/dt_s = {self.duration_s / self.dt_s:.6g} steps; at most {MAX_STEPS:.0e} allowed"
            )
        if self.duration_s < self.dt_s:
            raise ValueError(f"duration_s = {self.duration_s!r} is shorter than one step (dt_s = {self.dt_s!r})")
        return self


class UAVConfig(_Table):
    airspeed_mps: float = Field(gt=0.0, le=MAX_AIRSPEED_MPS, description="constant airspeed v_a, m/s, in (0, 300]")
    bank_limit_deg: float = Field(ge=MIN_BANK_LIMIT_DEG, lt=MAX_BANK_LIMIT_DEG,
                                  description="bank limit φ_max, degrees, in [1, 80)")
    roll_time_constant_s: float = Field(0.0, ge=0.0, description="inner-loop time constant τ_φ, s; 0 = ideal")
    bank_rate_limit_dps: float | None = Field(None, gt=0.0, description="bank-rate limit, deg/s; absent = unlimited")
    north_m: Position = Field(description="start position north, m")
    east_m: Position = Field(description="start position east, m")
    heading_deg: float = Field(description="start heading, degrees clockwise from north")
    altitude_m: float = Field(100.0, description="altitude, m (held constant)")

    @model_validator(mode="after")
    def _turn_radius(self) -> "UAVConfig":
        radius = float(min_turn_radius(self.airspeed_mps, math.radians(self.bank_limit_deg)))
        if radius < MIN_RADIUS_M:
            raise ValueError(f"airspeed_mps = {self.airspeed_mps!r} at bank_limit_deg = {self.bank_limit_deg!r} turns "
                             f"on a radius of {radius:.3g} m; at least {MIN_RADIUS_M:g} m allowed (a faster UAV or a "
                             "smaller bank limit)")
        return self


class WindConfig(_Table):
    north_mps: WindComponent = Field(0.0, description="air-mass velocity towards north, m/s")
    east_mps: WindComponent = Field(0.0, description="air-mass velocity towards east, m/s")
    turbulence: Literal["none", "light", "moderate", "severe"] = Field(
        "none", description="Dryden gusts (MIL-HDBK-1797), seeded from [simulation] seed"
    )

    @model_validator(mode="after")
    def _speed(self) -> "WindConfig":
        check_wind(self.north_mps, self.east_mps)
        return self


class NavigationConfig(_Table):
    position_sigma_m: float = Field(0.0, ge=0.0, description="navigation position error σ per axis, m")
    course_sigma_deg: float = Field(0.0, ge=0.0, le=180.0, description="navigation course error σ, degrees")
    correlation_time_s: float = Field(0.0, ge=0.0, description="Gauss–Markov correlation time; 0 = white")


class MetricsConfig(_Table):
    reach_band_m: float = Field(1.0, gt=0.0, description="|cross-track| band that counts as reached, m")


class LinePathConfig(_Table):
    type: Literal["line"]
    north_m: Position = Field(description="a point on the line, north, m")
    east_m: Position = Field(description="a point on the line, east, m")
    course_deg: float = Field(description="direction of travel, degrees clockwise from north")


class OrbitPathConfig(_Table):
    type: Literal["orbit"]
    north_m: Position = Field(description="centre, north, m")
    east_m: Position = Field(description="centre, east, m")
    radius_m: Radius = Field(description="radius R, m")
    direction: Literal["cw", "ccw"] = Field("cw", description="cw (clockwise seen from above) or ccw")


class _CurveBase(_Table):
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


class WaypointsConfig(_Table):
    type: Literal["waypoints"]
    points_m: list[Point] = Field(min_length=2, max_length=10_000, description="[[north, east], ...] waypoints, m")
    turn_radius_m: Radius = Field(description="radius of the fillet turns joining the legs, m")
    loop: bool = Field(False, description="fly back to the first waypoint and repeat")

    @model_validator(mode="after")
    def _legs(self) -> "WaypointsConfig":
        check_legs(self.points_m, self.loop, "points_m")
        return self


CURVE_SHAPES = {"ellipse": EllipseConfig, "lemniscate": LemniscateConfig, "spiral": SpiralConfig,
                "varying-radius-loop": VaryingLoopConfig, "spline": SplineConfig}
PATH_MODELS = {"line": LinePathConfig, "orbit": OrbitPathConfig, "waypoints": WaypointsConfig,
               **{f"curve/{name}": model for name, model in CURVE_SHAPES.items()}}


def _path_tag(value) -> str | None:
    if isinstance(value, dict):
        kind, shape = value.get("type"), value.get("shape")
    else:
        kind, shape = getattr(value, "type", None), getattr(value, "shape", None)
    if kind == "curve":
        return f"curve/{shape}" if isinstance(shape, str) else "curve/?"
    return kind if isinstance(kind, str) else None


PathConfig = Annotated[
    Union[tuple(Annotated[model, Tag(tag)] for tag, model in PATH_MODELS.items())],  # type: ignore[valid-type]
    Discriminator(_path_tag, custom_error_type="path_type",
                  custom_error_message="unknown path type or curve shape",
                  custom_error_context={"allowed": "line, orbit, waypoints, curve (shape = " + ", ".join(CURVE_SHAPES) + ")"}),
]


def _guidance_model(law: type[GuidanceLaw]) -> type[BaseModel]:
    """The [guidance] table of one law, generated from the law's own parameter specs."""
    fields: dict[str, Any] = {
        "law": (Literal[law.name], Field(description="guidance law")),
        "frame": (Literal["projection", "serret-frenet"], Field("projection", description="where errors are measured")),
        "virtual_point_gain_per_s": (float, Field(1.0, gt=0.0, description="k of the Serret–Frenet virtual point")),
    }
    for spec in law.parameter_specs():
        kind = float if spec.default is not None else float | None
        fields[spec.key] = (kind, Field(spec.default, description=spec.doc, **spec.bounds))
    return create_model(f"Guidance_{law.name.replace('-', '_')}", __base__=_Table, **fields)


GUIDANCE_MODELS = {name: _guidance_model(law) for name, law in LAWS.items()}
GuidanceConfig = Annotated[Union[tuple(GUIDANCE_MODELS.values())], Field(discriminator="law")]  # type: ignore[valid-type]


class Scenario(_Table):
    simulation: SimulationConfig
    uav: UAVConfig
    wind: WindConfig = WindConfig()
    navigation: NavigationConfig = NavigationConfig()
    metrics: MetricsConfig = MetricsConfig()
    plant: PlantConfig = PlantConfig()
    # Absent (None) in tracking scenarios; the default is never validated, so the union needs no
    # None member (whose Union would have to hash the discriminator's context dict).
    path: PathConfig = None  # type: ignore[assignment]
    guidance: GuidanceConfig | None = None
    target: TargetConfig | None = None
    tracking: TrackingConfig | None = None
    camera: CameraConfig | None = None

    @property
    def is_tracking(self) -> bool:
        return self.target is not None

    @model_validator(mode="after")
    def _path_or_target(self) -> "Scenario":
        if self.target is None and self.tracking is None:
            if self.path is None:
                raise ValueError("[path] is missing (required; or [target] and [tracking] for a tracking scenario)")
            if self.guidance is None:
                raise ValueError("[guidance] is missing (required with [path])")
            if self.camera is not None:
                raise ValueError("[camera] applies to tracking scenarios ([target] and [tracking])")
            return self
        if self.target is None or self.tracking is None:
            missing = "[target]" if self.target is None else "[tracking]"
            raise ValueError(f"{missing} is missing: a tracking scenario needs both [target] and [tracking]")
        if self.path is not None:
            raise ValueError("[path] and [target] exclude each other: a tracking scenario follows its target")
        if self.guidance is not None and self.guidance.law != "smc-dubins":
            raise ValueError(f"[guidance] law = {self.guidance.law!r}: tracking flies the Dubins law; use 'smc-dubins'")
        if self.guidance is not None and self.guidance.frame != "projection":
            raise ValueError("[guidance] frame: tracking measures its errors itself; drop frame")
        return self

    @model_validator(mode="after")
    def _jsbsim_envelope(self) -> "Scenario":
        check_jsbsim_envelope(self)
        return self


TAGGED_TABLES = {"path": "type", "guidance": "law", "target": "motion"}


def _format_location(loc: tuple) -> tuple[str, str | None]:
    """('uav', 'airspeed_mps') → ('[uav] airspeed_mps', None); drops union tags from the path."""
    parts = [str(p) for p in loc]
    if not parts:
        return "scenario", None
    table = parts[0]
    rest = parts[1:]
    tag = None
    if table in TAGGED_TABLES and rest and (rest[0] in PATH_MODELS or rest[0] in LAWS or rest[0] in TARGET_MODELS):
        tag, rest = rest[0], rest[1:]
    where = f"[{table}]" + (f" {'.'.join(rest)}" if rest else "")
    return where, tag


def _allowed_keys(table: str, tag: str | None) -> list[str]:
    if table == "path" and tag is not None:
        model = PATH_MODELS.get(tag)
    elif table == "guidance" and tag is not None:
        model = GUIDANCE_MODELS.get(tag)
    elif table == "target" and tag is not None:
        model = TARGET_MODELS.get(tag)
    else:
        model = {"simulation": SimulationConfig, "uav": UAVConfig, "wind": WindConfig, "metrics": MetricsConfig,
                 "navigation": NavigationConfig, "plant": PlantConfig, "tracking": TrackingConfig,
                 "camera": CameraConfig}.get(table)
    return list(model.model_fields) if model is not None else []


def _describe(error: dict) -> str:
    kind = error["type"]
    loc = error["loc"]
    where, tag = _format_location(loc)
    value = error.get("input")
    message = str(error["msg"]).replace("Input should be", "must be").replace("Value error, ", "")
    table = str(loc[0]) if loc else ""
    if kind == "missing":
        return f"{where} is missing (required)"
    if kind == "extra_forbidden":
        if len(loc) == 1:
            return f"[{table}] is not a known table (allowed: {', '.join(Scenario.model_fields)})"
        allowed = ", ".join(_allowed_keys(table, tag))
        owner = f" of {TAGGED_TABLES[table]} '{tag}'" if tag else ""
        return f"{where} = {value!r} is not a key{owner} (allowed: {allowed})"
    if kind == "union_tag_invalid":
        return f"{where} {TAGGED_TABLES.get(table, '')} = {error['ctx']['tag']!r}: must be one of {error['ctx']['expected_tags']}"
    if kind == "union_tag_not_found":
        return f"{where} {TAGGED_TABLES.get(table, '')} is missing (required)"
    if kind == "path_type":
        shown = {k: value.get(k) for k in ("type", "shape") if isinstance(value, dict) and k in value}
        got = ", ".join(f"{k} = {v!r}" for k, v in shown.items()) or "no type"
        return f"[path] {got}: allowed: {error['ctx']['allowed']}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return f"{where} must be a table, got {value!r}"
    if kind == "value_error" and isinstance(value, dict):
        return f"{where}: {message}"
    return f"{where} = {value!r}: {message}"


def scenario_from_mapping(data: dict[str, Any], source: str = "scenario") -> Scenario:
    """Validate a parsed scenario, its path's geometry included; ScenarioError (one line) on any problem."""
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        first = _describe(errors[0])
        more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})" if len(errors) > 1 else ""
        raise ScenarioError(_one_line(f"{source}: {first}{more}")) from None
    if scenario.path is not None:
        try:
            build_path(scenario.path)
        except ScenarioError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
    if scenario.target is not None and scenario.target.motion == "random":
        if scenario.target.speed_min_mps > scenario.target.speed_max_mps:
            raise ScenarioError(f"{source}: [target] speed_min_mps = {scenario.target.speed_min_mps!r} exceeds "
                                f"speed_max_mps = {scenario.target.speed_max_mps!r}")
    return scenario


def parse_scenario_text(text: str, source: str = "scenario") -> Scenario:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(_one_line(f"{source}: not valid TOML: {exc}")) from None
    except RecursionError:
        raise ScenarioError(f"{source}: TOML nested too deeply") from None
    return scenario_from_mapping(data, source)


def load_scenario(path: str | Path) -> Scenario:
    from fwguide.files import InputFileError, read_text_capped

    try:
        text = read_text_capped(path, "scenario")
    except InputFileError as exc:
        raise ScenarioError(_one_line(str(exc))) from None
    return parse_scenario_text(text, str(path))


def _one_line(message: str) -> str:
    return " ".join(message.split())


# --- from a validated scenario to engine objects ------------------------------------------


@dataclass(frozen=True)
class FlightSetup:
    """Everything the engine needs for one scenario (N = 1 unless replicated)."""

    plant: KinematicPlant
    path: object  # a path, or a frame around one (SerretFrenetFrame)
    law: GuidanceLaw
    initial_state: UAVState
    duration_s: float
    dt_s: float
    record_every: int
    reach_band_m: float
    warnings: tuple[str, ...]
    seed: int = 0
    navigation: NavigationNoise | None = None


def build_path(config):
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
        raise ScenarioError(_one_line(f"[path] {exc}")) from None


def build_frame(path, guidance):
    if guidance.frame == "serret-frenet":
        return SerretFrenetFrame(path, guidance.virtual_point_gain_per_s)
    return path


def build_law(config, roll_time_constant_s: float = 0.0) -> GuidanceLaw:
    values = config.model_dump(exclude={"frame", "virtual_point_gain_per_s"})
    return make_law(values.pop("law"), values, roll_time_constant_s=roll_time_constant_s)


def feasibility_warnings(scenario: Scenario) -> list[str]:
    """Warnings a user should see before trusting a run's numbers."""
    uav, wind = scenario.uav, scenario.wind
    warnings = []
    wind_speed = math.hypot(wind.north_mps, wind.east_mps)
    tan_limit = math.tan(math.radians(uav.bank_limit_deg))
    r_min = uav.airspeed_mps**2 / (GRAVITY_MPS2 * tan_limit)
    if wind_speed >= uav.airspeed_mps:
        warnings.append(
            f"wind {wind_speed:.3g} m/s is not below the airspeed {uav.airspeed_mps:.3g} m/s: "
            "some courses cannot be flown and the UAV drifts downwind"
        )
    path = scenario.path
    if path is None:
        return warnings + tracking_warnings(scenario, r_min)
    if path.type != "line":
        if path.type == "orbit":
            radius, where = path.radius_m, ""
        else:
            built = build_path(path)
            radius, north, east, arc = built.tightest()
            where = f" at north {north:.0f} m, east {east:.0f} m ({arc:.0f} m along it)"
        worst = (uav.airspeed_mps + wind_speed) ** 2 / (GRAVITY_MPS2 * tan_limit)
        kind = "orbit radius" if path.type == "orbit" else "tightest radius"
        if radius < r_min:
            warnings.append(
                f"path: {kind} {radius:.4g} m{where} is tighter than the minimum turn radius "
                f"{r_min:.4g} m at bank limit {uav.bank_limit_deg:g} deg ({radius / r_min:.2f}·r_min); not flyable there"
            )
        elif radius < worst:
            warnings.append(
                f"path: {kind} {radius:.4g} m{where} is tighter than the downwind turn radius "
                f"{worst:.4g} m (ground speed {uav.airspeed_mps + wind_speed:.3g} m/s); expect "
                "cross-track error on the downwind side"
            )
    return warnings


def build_plant(scenario: Scenario):
    """The plant of a scenario: KinematicPlant, or JSBSimPlant (physics at [simulation] dt_s)."""
    uav, wind = scenario.uav, scenario.wind
    if scenario.plant.type == "jsbsim":
        from fwguide.plants.jsbsim_plant import JSBSimPlant

        origin = scenario.simulation.origin
        extra = {} if origin is None else {"origin_deg": (origin.lat_deg, origin.lon_deg)}
        return JSBSimPlant(scenario.plant.aircraft, uav.airspeed_mps, math.radians(uav.bank_limit_deg),
                           wind.north_mps, wind.east_mps, physics_dt_s=scenario.simulation.dt_s, **extra)
    rate = None if uav.bank_rate_limit_dps is None else math.radians(uav.bank_rate_limit_dps)
    turbulence = None
    if wind.turbulence != "none":
        turbulence = DrydenTurbulence(wind.turbulence, uav.altitude_m, uav.airspeed_mps)
    return KinematicPlant(
        airspeed_mps=uav.airspeed_mps,
        bank_limit_rad=math.radians(uav.bank_limit_deg),
        roll_time_constant_s=uav.roll_time_constant_s,
        bank_rate_limit_rps=rate,
        wind_north_mps=wind.north_mps,
        wind_east_mps=wind.east_mps,
        turbulence=turbulence,
    )


def inner_loop_time_constant(scenario: Scenario) -> float:
    """τ_φ the laws may model: [uav] roll_time_constant_s, or the JSBSim bank loop's, identified."""
    if scenario.plant.type == "jsbsim":
        return float(build_plant(scenario).roll_time_constant_s)
    return scenario.uav.roll_time_constant_s


def guidance_step_s(scenario: Scenario) -> float:
    """The engine's step: [simulation] dt_s on the kinematic plant, 1/guidance_rate_hz on JSBSim."""
    if scenario.plant.type == "jsbsim":
        return 1.0 / scenario.plant.guidance_rate_hz
    return scenario.simulation.dt_s


def navigation_noise(scenario: Scenario) -> NavigationNoise:
    """The [navigation] errors the laws see (`.active` False when there are none)."""
    nav = scenario.navigation
    return NavigationNoise(nav.position_sigma_m, math.radians(nav.course_sigma_deg), nav.correlation_time_s)


def build_setup(scenario: Scenario, count: int = 1) -> FlightSetup:
    """Engine objects for `count` identical UAVs of the scenario."""
    uav = scenario.uav
    plant = build_plant(scenario)
    sim = scenario.simulation
    ones = np.ones(count)
    # The gusts' starting draw has its own stream, so it does not depend on the engine's streams.
    start_rng = np.random.default_rng(np.random.SeedSequence([sim.seed, 1]))
    try:
        state = plant.initial_state(
            uav.north_m * ones, uav.east_m * ones, math.radians(uav.heading_deg) * ones, uav.altitude_m * ones,
            rng=start_rng,
        )
    except ValueError as exc:  # JSBSimError: trim failure
        raise ScenarioError(_one_line(f"[plant] {exc}")) from None
    navigation = navigation_noise(scenario)
    return FlightSetup(
        plant=plant,
        path=build_frame(build_path(scenario.path), scenario.guidance),
        law=build_law(scenario.guidance, inner_loop_time_constant(scenario)),
        initial_state=state,
        duration_s=sim.duration_s,
        dt_s=guidance_step_s(scenario),
        record_every=sim.record_every,
        reach_band_m=scenario.metrics.reach_band_m,
        warnings=tuple(feasibility_warnings(scenario)),
        seed=sim.seed,
        navigation=navigation if navigation.active else None,
    )
