"""One builder: a validated scenario becomes one FlightSetup — plant, path (a path, a frame
around one, or a tracking mode as a path provider with its target and camera), law, starts,
navigation — that `fly_setup` runs through the one engine (`sim.engine.simulate`). `fwguide run`
(path following and tracking), `compare` and `sweep` (`build_batch`: N scenarios as one engine
call) build their runs here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Any, TypeVar, cast

import numpy as np

from fwguide.frames import min_turn_radius
from fwguide.guidance import GuidanceLaw, make_law
from fwguide.paths import LinePath, OrbitPath
from fwguide.paths.curve import SampledCurve
from fwguide.paths.error_frames import SerretFrenetFrame
from fwguide.messages import UAVState
from fwguide.plants import KinematicPlant
from fwguide.paths.route import RoutePath
from fwguide.scenario import GuidanceConfig, Scenario, UAVConfig, path_of
from fwguide.scenario_ranges import ScenarioError, one_line
from fwguide.scenario_tracking import ConstantVelocityConfig, build_target, dubins_radius, tracking_warnings
from fwguide.sensing import NavigationNoise
from fwguide.sim.engine import Plant, SimulationResult, simulate
from fwguide.targets import ConstantVelocityTargets
from fwguide.turbulence import DrydenTurbulence

if TYPE_CHECKING:
    from fwguide.plants.jsbsim_plant import JSBSimPlant
    from fwguide.tracking.camera_loop import CameraInTheLoop
    from fwguide.tracking.provider import TrackingProvider

T = TypeVar("T")


@dataclass(frozen=True)
class FlightSetup:
    """Everything the engine needs for one scenario (N = 1 unless replicated): `path` is a path,
    a frame around one, or (a tracking scenario) the tracking mode as a path provider."""

    plant: KinematicPlant | JSBSimPlant
    path: LinePath | OrbitPath | SampledCurve | RoutePath | SerretFrenetFrame | TrackingProvider
    law: GuidanceLaw
    initial_state: UAVState
    duration_s: float
    dt_s: float
    record_every: int
    reach_band_m: float
    warnings: tuple[str, ...]
    seed: int = 0
    navigation: NavigationNoise | None = None

    @classmethod
    def of(cls, plant: KinematicPlant | JSBSimPlant,
           path: LinePath | OrbitPath | SampledCurve | RoutePath | SerretFrenetFrame | TrackingProvider, law: GuidanceLaw,
           initial_state: UAVState, *, duration_s: float, dt_s: float, record_every: int = 1,
           reach_band_m: float = 1.0) -> FlightSetup:
        """A setup from engine objects (the thesis's programmatic experiments), no warnings."""
        return cls(plant, path, law, initial_state, duration_s, dt_s, record_every, reach_band_m, warnings=())

    @property
    def tracking(self) -> TrackingProvider | None:
        """The tracking provider of a tracking scenario, else None (a provider has `begin`, as the
        engine tells them apart: a path run need not import the tracking modules)."""
        return cast("TrackingProvider", self.path) if hasattr(self.path, "begin") else None

    @property
    def followed_path(self) -> LinePath | OrbitPath | SampledCurve | RoutePath | SerretFrenetFrame:
        """The path (or frame around one) of a path-following setup; ValueError for tracking."""
        if self.tracking is not None:
            raise ValueError("a tracking setup follows its target, not a path")
        return cast("LinePath | OrbitPath | SampledCurve | RoutePath | SerretFrenetFrame", self.path)


def build_frame(path: LinePath | OrbitPath | SampledCurve | RoutePath,
                guidance: GuidanceConfig) -> LinePath | OrbitPath | SampledCurve | RoutePath | SerretFrenetFrame:
    if guidance.frame == "serret-frenet":
        return SerretFrenetFrame(path, guidance.virtual_point_gain_per_s)
    return path


def build_law(config: GuidanceConfig, roll_time_constant_s: float = 0.0, uav: UAVConfig | None = None) -> GuidanceLaw:
    """The [guidance] law; with `uav` (its [uav]) a law with an airspeed part takes the UAV's
    cruise and maximum airspeed where an airspeed range is set."""
    values = config.model_dump(exclude={"frame", "virtual_point_gain_per_s"})
    return make_law(values.pop("law"), values, roll_time_constant_s=roll_time_constant_s,
                    airspeed_range_mps=None if uav is None else law_airspeeds(uav))


def law_airspeeds(uav: UAVConfig) -> tuple[float, float] | None:
    """(cruise, max airspeed) a law with an airspeed part takes from [uav]; None at constant airspeed."""
    return None if uav.max_airspeed_mps is None else (uav.airspeed_mps, uav.max_airspeed_mps)


def feasibility_warnings(scenario: Scenario,
                         built: LinePath | OrbitPath | SampledCurve | RoutePath | None = None) -> list[str]:
    """Warnings a user should see before trusting a run's numbers (`built`: the scenario's path,
    if the caller has built it already)."""
    uav, wind = scenario.uav, scenario.wind
    warnings = []
    wind_speed = math.hypot(wind.north_mps, wind.east_mps)
    bank_limit = math.radians(uav.bank_limit_deg)
    r_min = float(min_turn_radius(uav.airspeed_mps, bank_limit))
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
            built = path_of(scenario) if built is None else built
            assert isinstance(built, (SampledCurve, RoutePath))  # every path but a line or an orbit is sampled
            radius, north, east, arc = built.tightest()
            if isinstance(built, RoutePath):
                warnings.extend(built.warnings)
            where = f" at north {north:.0f} m, east {east:.0f} m ({arc:.0f} m along it)"
        worst = float(min_turn_radius(uav.airspeed_mps + wind_speed, bank_limit))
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


def build_plant(scenario: Scenario) -> KinematicPlant | JSBSimPlant:
    """The plant of a scenario: KinematicPlant, or JSBSimPlant (physics at [simulation] dt_s)."""
    uav, wind = scenario.uav, scenario.wind
    if scenario.plant.type == "jsbsim":
        from fwguide.plants.jsbsim_plant import ORIGIN, JSBSimPlant

        assert scenario.plant.aircraft is not None  # PlantConfig requires it with type = 'jsbsim'
        origin = scenario.simulation.origin
        origin_deg = ORIGIN if origin is None else (origin.lat_deg, origin.lon_deg)  # ORIGIN: JSBSimPlant's default
        return JSBSimPlant(scenario.plant.aircraft, uav.airspeed_mps, math.radians(uav.bank_limit_deg),
                           wind.north_mps, wind.east_mps, physics_dt_s=scenario.simulation.dt_s, origin_deg=origin_deg,
                           min_airspeed_mps=uav.min_airspeed_mps, max_airspeed_mps=uav.max_airspeed_mps)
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
        min_airspeed_mps=uav.min_airspeed_mps,
        max_airspeed_mps=uav.max_airspeed_mps,
        airspeed_time_constant_s=uav.airspeed_time_constant_s,
    )


def inner_loop_time_constant(scenario: Scenario) -> float:
    """τ_φ the laws may model: [uav] roll_time_constant_s, or the JSBSim bank loop's, identified."""
    if scenario.plant.type == "jsbsim":
        from fwguide.plants.identification import identify_bank_response

        assert scenario.plant.aircraft is not None  # PlantConfig requires it with type = 'jsbsim'
        return float(identify_bank_response(scenario.plant.aircraft, scenario.uav.airspeed_mps).roll_time_constant_s)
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
    """Engine objects for `count` identical UAVs of the scenario, path following or tracking."""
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
        raise ScenarioError(one_line(f"[plant] {exc}")) from None
    navigation = navigation_noise(scenario)
    tau = inner_loop_time_constant(scenario)
    path: LinePath | OrbitPath | SampledCurve | RoutePath | SerretFrenetFrame | TrackingProvider
    followed: LinePath | OrbitPath | SampledCurve | RoutePath | None = None  # built once: the warnings read it too
    if scenario.is_tracking:
        path = build_tracking(scenario, tau)
        law = tracking_law(scenario, path.controller.turn_radius_m, tau)
    else:
        assert scenario.path is not None and scenario.guidance is not None  # a path scenario has both (Scenario)
        followed = path_of(scenario)
        path = build_frame(followed, scenario.guidance)
        law = build_law(scenario.guidance, tau, uav)
    return FlightSetup(
        plant=plant,
        path=path,
        law=law,
        initial_state=state,
        duration_s=sim.duration_s,
        dt_s=guidance_step_s(scenario),
        record_every=sim.record_every,
        reach_band_m=scenario.metrics.reach_band_m,
        warnings=tuple(feasibility_warnings(scenario, followed)),
        seed=sim.seed,
        navigation=navigation if navigation.active else None,
    )


def build_batch(scenarios: Sequence[Scenario]) -> FlightSetup:
    """One setup for N scenarios on the kinematic plant that differ only in per-UAV numbers:
    UAV i flies scenario i. Path following: the [uav] start, airspeed and bank limit, the steady
    wind, the law's numeric keys. Tracking (a constant-velocity target, no camera): the [uav]
    start, the wind, the target's start, speed and course, the standoff and the law's numeric
    keys. The caller groups the scenarios (`sweep`); TypeError where they differ otherwise."""
    if not all(batchable(s) for s in scenarios):
        raise TypeError("a batch flies scenarios on the kinematic plant without random elements (turbulence, "
                        "navigation noise; each would draw from its own streams) and, tracking, a constant-velocity "
                        "target without a camera")
    first = build_setup(scenarios[0], count=1)
    assert isinstance(first.plant, KinematicPlant)  # batchable: the kinematic plant
    if first.tracking is not None:
        return _tracking_batch(first, scenarios)
    uavs = [s.uav for s in scenarios]
    plant = replace(first.plant, airspeed_mps=_stack([u.airspeed_mps for u in uavs]),
                    bank_limit_rad=_stack([math.radians(u.bank_limit_deg) for u in uavs]),
                    wind_north_mps=_stack([s.wind.north_mps for s in scenarios]),
                    wind_east_mps=_stack([s.wind.east_mps for s in scenarios]))
    state = plant.initial_state(np.array([u.north_m for u in uavs]), np.array([u.east_m for u in uavs]),
                                np.radians([u.heading_deg for u in uavs]), np.array([u.altitude_m for u in uavs]))
    laws = []
    for s in scenarios:
        assert s.guidance is not None  # path following, whose [guidance] is required
        laws.append(build_law(s.guidance, inner_loop_time_constant(s), s.uav))
    return replace(first, plant=plant, law=_stacked_law(laws), initial_state=state)


def batchable(scenario: Scenario) -> bool:
    """Whether `scenario` can fly as one UAV of a batch (`build_batch`): the kinematic plant,
    nothing random (turbulence, navigation noise) and, tracking, a constant-velocity target
    without a camera."""
    plain = scenario.plant.type == "kinematic" and scenario.wind.turbulence == "none" and \
        not navigation_noise(scenario).active
    if scenario.is_tracking:
        return plain and scenario.camera is None and scenario.target is not None and \
            scenario.target.motion == "constant-velocity"
    return plain


def is_number(value: object) -> bool:
    """An int or a float, not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _stacked_law(laws: Sequence[GuidanceLaw]) -> GuidanceLaw:
    """The first law with every numeric parameter that differs across `laws` as an (N,) array."""
    return replace(laws[0], **{f.name: _stack([getattr(x, f.name) for x in laws]) for f in fields(laws[0])
                               if f.init and not all(_same(getattr(x, f.name), getattr(laws[0], f.name))
                                                     for x in laws)})


def _tracking_batch(first: FlightSetup, scenarios: Sequence[Scenario]) -> FlightSetup:
    provider = first.tracking
    assert provider is not None and isinstance(first.plant, KinematicPlant)  # build_batch's caller checked both
    targets = [s.target for s in scenarios]  # batchable: constant-velocity targets, no camera
    uavs = [s.uav for s in scenarios]
    if any(u.airspeed_mps != uavs[0].airspeed_mps or u.bank_limit_deg != uavs[0].bank_limit_deg for u in uavs):
        raise TypeError("a tracking batch flies one airspeed and bank limit (they set the patterns' turn radius)")
    plant = replace(first.plant, wind_north_mps=_stack([s.wind.north_mps for s in scenarios]),
                    wind_east_mps=_stack([s.wind.east_mps for s in scenarios]))
    state = plant.initial_state(np.array([u.north_m for u in uavs]), np.array([u.east_m for u in uavs]),
                                np.radians([u.heading_deg for u in uavs]), np.array([u.altitude_m for u in uavs]))
    cv = [t for t in targets if isinstance(t, ConstantVelocityConfig)]
    target = ConstantVelocityTargets.from_speed_course([t.north_m for t in cv], [t.east_m for t in cv],
                                                       [t.speed_mps for t in cv],
                                                       np.radians([t.course_deg for t in cv]))
    radius = provider.controller.turn_radius_m
    if any(tracking_turn_radius(s) != radius for s in scenarios):
        raise TypeError("a tracking batch flies one pattern turn radius (smc-dubins's dubins_radius_m sets it)")
    standoff = _stack([s.tracking.standoff_m for s in scenarios if s.tracking is not None])
    controller = replace(provider.controller, standoff_m=standoff)
    laws = [tracking_law(s, radius, provider.roll_time_constant_s) for s in scenarios]
    return replace(first, plant=plant, path=replace(provider, controller=controller, target=target),
                   law=_stacked_law(laws), initial_state=state)


def _stack(values: Sequence[T]) -> T | np.ndarray:
    """One value if all are equal, else an (N,) array (numbers only)."""
    first = values[0]
    if all(_same(v, first) for v in values[1:]):
        return first
    if not all(is_number(v) or isinstance(v, np.floating) for v in values):
        raise TypeError("not a number: cannot fly these runs in one batch")
    return np.array(values, dtype=float)


def _same(a: object, b: object) -> bool:
    try:
        return bool(np.all(a == b))
    except Exception:  # noqa: BLE001 - values numpy cannot compare are the same only if identical
        return a is b


def fly_setup(setup: FlightSetup, *, record: bool = True) -> SimulationResult:
    """One engine call for a setup (every kind of run)."""
    flown: Plant[Any] = setup.plant  # kinematic or JSBSim; setup.initial_state is of the state type it made
    return simulate(flown, setup.path, setup.law, setup.initial_state, duration_s=setup.duration_s, dt_s=setup.dt_s,
                    record_every=setup.record_every, reach_band_m=setup.reach_band_m, record=record, seed=setup.seed,
                    navigation=setup.navigation)


# --- tracking scenarios ----------------------------------------------------------------------

CAMERA_VELOCITY_SMOOTHING_S = 1.0
"""With a camera, the patterns fly on the estimate's velocity smoothed over this time constant."""


def tracking_turn_radius(scenario: Scenario) -> float:
    """r of the tracking patterns: smc-dubins's `dubins_radius_m`, else r_min at the fastest
    airspeed flown (with an airspeed range its maximum: a turn the patterns ask for is then
    flyable at every airspeed they command)."""
    uav = scenario.uav
    fastest = uav.airspeed_mps if uav.max_airspeed_mps is None else uav.max_airspeed_mps
    return dubins_radius(scenario, float(min_turn_radius(fastest, math.radians(uav.bank_limit_deg))))


def tracking_law(scenario: Scenario, turn_radius_m: float, roll_time_constant_s: float) -> GuidanceLaw:
    """The [guidance] law of a tracking scenario; without one, the Dubins law at the patterns' r.
    The Dubins law without `dubins_radius_m` takes the patterns' r too: its surface and the
    patterns' turns are one radius (the law's path-following default, r_min/0.9, would fly turns
    wider than the weave's geometry assumes)."""
    guidance = scenario.guidance
    if guidance is not None:
        if guidance.law == "smc-dubins" and getattr(guidance, "dubins_radius_m", None) is None:
            guidance = guidance.model_copy(update={"dubins_radius_m": turn_radius_m})
        return build_law(guidance, roll_time_constant_s, scenario.uav)
    return make_law("smc-dubins", {"dubins_radius_m": turn_radius_m}, roll_time_constant_s=roll_time_constant_s)


def build_tracking(scenario: Scenario, roll_time_constant_s: float) -> TrackingProvider:
    """The [tracking] mode after the [target], seen through the [camera] if any, as a path provider."""
    uav, tracking, target = scenario.uav, scenario.tracking, scenario.target
    if tracking is None or target is None:
        raise ValueError("build_tracking needs a scenario with [target] and [tracking]")
    from fwguide.tracking.modes import TrackingController
    from fwguide.tracking.provider import TrackingProvider

    controller = TrackingController(tracking.mode, tracking.standoff_m, tracking_turn_radius(scenario), uav.airspeed_mps,
                                    tracking.allowed_error_fraction, 1 if tracking.direction == "cw" else -1,
                                    tracking.estimate_window_s, convoy_pattern=tracking.convoy_pattern,
                                    velocity_smoothing_s=(
                                        CAMERA_VELOCITY_SMOOTHING_S if scenario.camera is not None else 0.0),
                                    min_airspeed_mps=uav.min_airspeed_mps, max_airspeed_mps=uav.max_airspeed_mps,
                                    bank_limit_rad=math.radians(uav.bank_limit_deg))
    return TrackingProvider(controller, build_target(target), camera_in_the_loop(scenario), roll_time_constant_s)


def camera_in_the_loop(scenario: Scenario) -> CameraInTheLoop | None:
    """The [camera] pipeline a tracking scenario flies on, or None (the controller sees the truth)."""
    camera, target = scenario.camera, scenario.target
    if camera is None:
        return None
    assert target is not None  # a camera only in tracking scenarios (validated)
    from fwguide.sensing.camera_noise import CameraNoise
    from fwguide.tracking.camera_loop import CameraInTheLoop

    noise = CameraNoise(camera.position_sigma_m, camera.vertical_sigma_m, math.radians(camera.attitude_sigma_deg),
                        (0.0, 0.0, 0.0), math.radians(camera.gimbal_sigma_deg), (0.0, 0.0), camera.pixel_sigma_px)
    hidden = tuple((float(start), float(end)) for start, end in target.hidden_intervals_s)
    return CameraInTheLoop(camera.pinhole(), noise, camera.gimbal(), acceleration_psd=camera.acceleration_psd,
                           cue_sigma_m=target.cue_sigma_m, cue_speed_sigma_mps=target.cue_speed_sigma_mps,
                           hidden_intervals_s=hidden)
