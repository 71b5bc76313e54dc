"""Scenario files (TOML), validated with pydantic v2 (`fwguide.build` turns them into engine objects).

Every table rejects unknown keys; values are strict (a string is never read as a number) and
finite. `load_scenario` raises `ScenarioError` with a one-line message naming the field, the
value and what is allowed. Degrees appear only here, in keys named `*_deg`.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, TypeAlias, Union

from pydantic import BaseModel, Field, ValidationError, create_model, model_validator
from pydantic_core import ErrorDetails

from fwguide.frames import min_turn_radius
from fwguide.guidance import AIRSPEED_KEYS, LAWS, GuidanceLaw
from fwguide.plants.kinematic import check_airspeed_range
from fwguide.scenario_paths import PATH_MODELS, BuiltPath, PathConfig, PathContext, build_path, default_turn_radius
from fwguide.scenario_plant import PlantConfig, check_jsbsim_envelope
from fwguide.scenario_ranges import (MAX_AIRSPEED_MPS, MAX_BANK_LIMIT_DEG, MIN_BANK_LIMIT_DEG, MIN_RADIUS_M,
                                     Position, ScenarioError, Table, WindComponent, check_wind, one_line)
from fwguide.scenario_tracking import TARGET_MODELS, CameraConfig, TargetConfig, TrackingConfig

if TYPE_CHECKING:
    from fwguide.maps import GeoOrigin

MAX_STEPS = 10_000_000


class SimulationConfig(Table):
    duration_s: float = Field(gt=0.0, le=86400.0, description="simulated time, s, in (0, 86400]")
    dt_s: float = Field(gt=0.0, le=0.1, description="integration step, s, in (0, 0.1]")
    record_every: int = Field(1, ge=1, description="record every k-th step in the trace (metrics use every step)")
    seed: int = Field(0, ge=0, description="every random element of a run derives from it")
    origin_lat_deg: float | None = Field(None, ge=-90.0, le=90.0, description="WGS-84 latitude of the local origin")
    origin_lon_deg: float | None = Field(None, ge=-180.0, le=180.0, description="WGS-84 longitude of the local origin")
    origin_height_m: float = Field(0.0, ge=-1e4, le=1e5, description="ellipsoidal height of the local origin, m")

    @property
    def origin(self) -> GeoOrigin | None:
        """The GeoOrigin (maps.GeoOrigin) when the scenario places itself on the earth, else None."""
        if self.origin_lat_deg is None:
            return None
        from fwguide.maps import GeoOrigin

        assert self.origin_lon_deg is not None  # _origin_pair: both or neither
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


class UAVConfig(Table):
    airspeed_mps: float = Field(gt=0.0, le=MAX_AIRSPEED_MPS, description="constant airspeed v_a, m/s, in (0, 300]")
    bank_limit_deg: float = Field(ge=MIN_BANK_LIMIT_DEG, lt=MAX_BANK_LIMIT_DEG,
                                  description="bank limit φ_max, degrees, in [1, 80)")
    roll_time_constant_s: float = Field(0.0, ge=0.0, description="inner-loop time constant τ_φ, s; 0 = ideal")
    bank_rate_limit_dps: float | None = Field(None, gt=0.0, description="bank-rate limit, deg/s; absent = unlimited")
    north_m: Position = Field(description="start position north, m")
    east_m: Position = Field(description="start position east, m")
    heading_deg: float = Field(description="start heading, degrees clockwise from north")
    altitude_m: float = Field(100.0, ge=-500.0, le=30000.0,
                              description="altitude, m (held constant), in [-500, 30000]")
    min_airspeed_mps: float | None = Field(None, gt=0.0, le=MAX_AIRSPEED_MPS,
                                           description="with max_airspeed_mps: the airspeed range a command is flown "
                                                       "in, m/s; absent = constant airspeed_mps")
    max_airspeed_mps: float | None = Field(None, gt=0.0, le=MAX_AIRSPEED_MPS,
                                           description="top of the airspeed range, m/s")
    airspeed_time_constant_s: float = Field(0.0, ge=0.0, le=600.0,
                                            description="airspeed response time constant τ_v, s; 0 = at once")

    @model_validator(mode="after")
    def _airspeed_range(self) -> "UAVConfig":
        check_airspeed_range(self.airspeed_mps, self.min_airspeed_mps, self.max_airspeed_mps,
                             self.airspeed_time_constant_s)
        return self

    @model_validator(mode="after")
    def _turn_radius(self) -> "UAVConfig":
        radius = float(min_turn_radius(self.airspeed_mps, math.radians(self.bank_limit_deg)))
        if radius < MIN_RADIUS_M:
            raise ValueError(f"airspeed_mps = {self.airspeed_mps!r} at bank_limit_deg = {self.bank_limit_deg!r} turns "
                             f"on a radius of {radius:.3g} m; at least {MIN_RADIUS_M:g} m allowed (a faster UAV or a "
                             "smaller bank limit)")
        return self


class WindConfig(Table):
    north_mps: WindComponent = Field(0.0, description="air-mass velocity towards north, m/s")
    east_mps: WindComponent = Field(0.0, description="air-mass velocity towards east, m/s")
    turbulence: Literal["none", "light", "moderate", "severe"] = Field(
        "none", description="Dryden gusts (MIL-HDBK-1797), seeded from [simulation] seed"
    )

    @model_validator(mode="after")
    def _speed(self) -> "WindConfig":
        check_wind(self.north_mps, self.east_mps)
        return self


class NavigationConfig(Table):
    position_sigma_m: float = Field(0.0, ge=0.0, description="navigation position error σ per axis, m")
    course_sigma_deg: float = Field(0.0, ge=0.0, le=180.0, description="navigation course error σ, degrees")
    correlation_time_s: float = Field(0.0, ge=0.0, description="Gauss–Markov correlation time; 0 = white")


class MetricsConfig(Table):
    reach_band_m: float = Field(1.0, gt=0.0, description="|cross-track| band that counts as reached, m")


def _guidance_model(law: type[GuidanceLaw]) -> type[BaseModel]:
    """The [guidance] table of one law, generated from the law's own parameter specs."""
    fields: dict[str, Any] = {
        "law": (Literal[law.name], Field(description="guidance law")),
        "frame": (Literal["projection", "serret-frenet"], Field("projection", description="where errors are measured")),
        "virtual_point_gain_per_s": (float, Field(1.0, gt=0.0, description="k of the Serret–Frenet virtual point")),
    }
    for spec in law.parameter_specs():
        kind = float if spec.default is not None else float | None
        bounds: dict[str, Any] = spec.bounds  # gt/ge/lt/le only: Field's keyword bounds
        fields[spec.key] = (kind, Field(spec.default, description=spec.doc, **bounds))
    return create_model(f"Guidance_{law.name.replace('-', '_')}", __base__=Table, **fields)


GUIDANCE_MODELS = {name: _guidance_model(law) for name, law in LAWS.items()}
if TYPE_CHECKING:
    class GuidanceTable(Table):
        """What the type checker knows of a [guidance] table: the keys every law's generated model
        has (the law's own keys, `parameter_specs`, are read by name)."""

        law: str
        frame: Literal["projection", "serret-frenet"]
        virtual_point_gain_per_s: float

    GuidanceConfig: TypeAlias = GuidanceTable
    _PathField: TypeAlias = PathConfig | None
else:
    # Generated at import from LAWS, so a union the type checker cannot spell.
    GuidanceConfig = Annotated[Union[tuple(GUIDANCE_MODELS.values())], Field(discriminator="law")]
    _PathField = PathConfig  # Scenario.path's annotation: see there


class Scenario(Table):
    simulation: SimulationConfig
    uav: UAVConfig
    wind: WindConfig = WindConfig()
    navigation: NavigationConfig = NavigationConfig()
    metrics: MetricsConfig = MetricsConfig()
    plant: PlantConfig = PlantConfig()
    # Absent (None) in tracking scenarios; the default is never validated, so the union needs no
    # None member (whose Union would have to hash the discriminator's context dict): PathConfig at
    # run time, PathConfig | None to the type checker.
    path: _PathField = None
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
        if self.target.hidden_intervals_s and self.camera is None:
            raise ValueError("[target] hidden_intervals_s hides the target from the camera: it needs a [camera] table")
        if self.guidance is not None and self.guidance.frame != "projection":
            raise ValueError("[guidance] frame: tracking measures its errors itself; drop frame")
        return self

    @model_validator(mode="after")
    def _law_airspeeds(self) -> "Scenario":
        """A law's airspeed keys (npfg's nominal and max airspeed) need, and lie within, the [uav] range."""
        guidance, uav = self.guidance, self.uav
        if guidance is None:
            return self
        given = {key: getattr(guidance, key) for key in AIRSPEED_KEYS if getattr(guidance, key, None) is not None}
        if not given:
            return self
        if uav.min_airspeed_mps is None or uav.max_airspeed_mps is None:
            key, value = next(iter(given.items()))
            raise ValueError(f"[guidance] {key} = {value:g}: the law's airspeed reference needs an airspeed range; set "
                             "[uav] min_airspeed_mps and max_airspeed_mps")
        for key, value in given.items():
            if not uav.min_airspeed_mps <= value <= uav.max_airspeed_mps:
                raise ValueError(f"[guidance] {key} = {value:g} m/s is outside the [uav] airspeed range "
                                 f"[{uav.min_airspeed_mps:g}, {uav.max_airspeed_mps:g}] m/s")
        nominal = given.get("nominal_airspeed_mps", uav.airspeed_mps)
        ceiling = given.get("max_airspeed_mps", uav.max_airspeed_mps)
        if ceiling < nominal:
            raise ValueError(f"[guidance] max_airspeed_mps = {ceiling:g} is below the nominal airspeed {nominal:g} m/s; "
                             "allowed: max ≥ nominal")
        return self

    @model_validator(mode="after")
    def _jsbsim_envelope(self) -> "Scenario":
        check_jsbsim_envelope(self)
        return self


TAGGED_TABLES = {"path": "type", "guidance": "law", "target": "motion"}


def _format_location(loc: tuple[int | str, ...]) -> tuple[str, str | None]:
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


def allowed_keys(table: str, tag: str | None) -> list[str]:
    """The keys table `table` (with its tag's model for [path], [guidance] and [target]) allows."""
    model: type[BaseModel] | None
    if table == "path" and tag is not None:
        model = PATH_MODELS.get(tag)
    elif table == "guidance" and tag is not None:
        model = GUIDANCE_MODELS.get(tag)
    elif table == "target" and tag is not None:
        model = TARGET_MODELS.get(tag)
    else:
        tables: dict[str, type[BaseModel]] = {
            "simulation": SimulationConfig, "uav": UAVConfig, "wind": WindConfig, "metrics": MetricsConfig,
            "navigation": NavigationConfig, "plant": PlantConfig, "tracking": TrackingConfig, "camera": CameraConfig}
        model = tables.get(table)
    return list(model.model_fields) if model is not None else []


def _describe(error: ErrorDetails) -> str:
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
        allowed = ", ".join(allowed_keys(table, tag))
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


def path_context(scenario: Scenario) -> PathContext:
    """What the scenario's path needs of the rest of it (a mission's turn radius, origin, airspeeds)."""
    uav, wind = scenario.uav, scenario.wind
    tau = uav.roll_time_constant_s
    mission = scenario.path is not None and scenario.path.type == "mission"
    if scenario.plant.type == "jsbsim" and mission and getattr(scenario.path, "turn_radius_m", None) is None:
        from fwguide.plants.identification import identify_bank_response

        assert scenario.plant.aircraft is not None  # PlantConfig requires it with type = 'jsbsim'
        tau = float(identify_bank_response(scenario.plant.aircraft, uav.airspeed_mps).roll_time_constant_s)
    radius = default_turn_radius(uav.airspeed_mps, math.radians(uav.bank_limit_deg),
                                 math.hypot(wind.north_mps, wind.east_mps), tau)
    airspeed_range = None if uav.min_airspeed_mps is None or uav.max_airspeed_mps is None else \
        (uav.min_airspeed_mps, uav.max_airspeed_mps)
    return PathContext(radius, uav.airspeed_mps, scenario.simulation.origin, airspeed_range,
                       math.radians(uav.bank_limit_deg), math.hypot(wind.north_mps, wind.east_mps), tau)


def path_of(scenario: Scenario) -> BuiltPath:
    """The path of a path-following scenario, built (ScenarioError, one line, if it cannot be)."""
    assert scenario.path is not None  # a path-following scenario
    return build_path(scenario.path, path_context(scenario))


def scenario_origin(scenario: Scenario) -> GeoOrigin | None:
    """Where the run is on the earth: [simulation]'s origin, or a mission's planned home."""
    if scenario.simulation.origin is not None or scenario.path is None or scenario.path.type != "mission":
        return scenario.simulation.origin
    from fwguide.missions.files import read_mission
    from fwguide.missions.route import mission_origin

    return mission_origin(read_mission(scenario.path.file), None)


def scenario_from_mapping(data: dict[str, Any], source: str = "scenario", base_dir: str | Path | None = None) -> Scenario:
    """Validate a parsed scenario, its path's geometry included; ScenarioError (one line) on any
    problem. Files a scenario names (a mission) are relative to `base_dir` (the scenario's folder)."""
    try:
        scenario = Scenario.model_validate(data, context={"base_dir": None if base_dir is None else str(base_dir)})
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        first = _describe(errors[0])
        more = f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})" if len(errors) > 1 else ""
        raise ScenarioError(one_line(f"{source}: {first}{more}")) from None
    if scenario.path is not None:
        try:
            path_of(scenario)
        except ScenarioError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
    if scenario.target is not None and scenario.target.motion == "random":
        if scenario.target.speed_min_mps > scenario.target.speed_max_mps:
            raise ScenarioError(f"{source}: [target] speed_min_mps = {scenario.target.speed_min_mps!r} exceeds "
                                f"speed_max_mps = {scenario.target.speed_max_mps!r}")
    return scenario


def parse_scenario_text(text: str, source: str = "scenario", base_dir: str | Path | None = None) -> Scenario:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(one_line(f"{source}: not valid TOML: {exc}")) from None
    except RecursionError:
        raise ScenarioError(f"{source}: TOML nested too deeply") from None
    return scenario_from_mapping(data, source, base_dir)


def load_scenario(path: str | Path) -> Scenario:
    from fwguide.files import InputFileError, read_text_capped

    try:
        text = read_text_capped(path, "scenario")
    except InputFileError as exc:
        raise ScenarioError(one_line(str(exc))) from None
    return parse_scenario_text(text, str(path), Path(path).parent)


