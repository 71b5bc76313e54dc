"""Scenario tables of a tracking scenario: [target], [tracking], [camera] (pydantic v2, strict).

A tracking scenario has [target] and [tracking] in place of [path]; [guidance] is optional (any law;
default the Dubins law; `dubins_radius_m` of smc-dubins sets the patterns' r). See docs/tracking.md.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Literal, Union

from pydantic import Field, model_validator

from fwguide import targets
from fwguide.scenario_ranges import MAX_SPEED_MPS, Point, Position, Radius, Speed, Table, check_legs

if TYPE_CHECKING:
    from fwguide.sensing.camera import PinholeCamera
    from fwguide.sensing.gimbal import Gimbal
    from fwguide.scenario import Scenario


MAX_HIDDEN_INTERVALS = 10_000


class _TargetBase(Table):
    north_m: Position = Field(0.0, description="start position north, m")
    east_m: Position = Field(0.0, description="start position east, m")
    cue_sigma_m: float = Field(50.0, ge=0.0, le=1e4, description="with [camera]: σ per axis of the hand-off cue's "
                               "position (the target as the UAV is told before its first detection), m")
    cue_speed_sigma_mps: float = Field(2.0, ge=0.0, le=MAX_SPEED_MPS, description="with [camera]: σ per axis of the "
                                       "cue's velocity, m/s")
    hidden_intervals_s: list[Annotated[list[float], Field(min_length=2, max_length=2)]] = Field(
        [], max_length=MAX_HIDDEN_INTERVALS, description="[[t0, t1], ...] the camera cannot see the target (occlusion), s")

    @model_validator(mode="after")
    def _intervals(self) -> "_TargetBase":
        for start, end in self.hidden_intervals_s:
            if not 0.0 <= start < end:
                raise ValueError(f"hidden_intervals_s: [{start!r}, {end!r}]; each interval is [t0, t1] with "
                                 "0 ≤ t0 < t1, seconds")
        return self


class _Manoeuvring(_TargetBase):
    turn_rate_max_dps: float = Field(targets.CAR_TURN_RATE_MAX_DPS, gt=0.0, le=90.0,
                                     description="largest turn rate, deg/s, (0, 90]")
    acceleration_max_mps2: float = Field(targets.CAR_ACCELERATION_MAX_MPS2, gt=0.0, le=20.0,
                                         description="largest acceleration along and across the road, m/s², (0, 20]")

    @property
    def limits(self) -> targets.MotionLimits:
        return targets.MotionLimits(math.radians(self.turn_rate_max_dps), self.acceleration_max_mps2)


class ConstantVelocityConfig(_TargetBase):
    motion: Literal["constant-velocity"]
    speed_mps: Speed = Field(description="ground speed, m/s")
    course_deg: float = Field(0.0, description="course, degrees clockwise from north")


class RouteConfig(_Manoeuvring):
    motion: Literal["route"]
    waypoints_m: list[Point] = Field(min_length=1, max_length=10_000, description="[[north, east], ...] driven in order")
    leg_speeds_mps: list[Annotated[float, Field(gt=0.0, le=MAX_SPEED_MPS)]] = Field(
        min_length=1, description="one speed, or one per leg")

    @model_validator(mode="after")
    def _legs(self) -> "RouteConfig":
        legs = len(self.waypoints_m)
        if len(self.leg_speeds_mps) not in (1, legs):
            raise ValueError(f"leg_speeds_mps: {len(self.leg_speeds_mps)} values for {legs} legs "
                             f"(start → {legs} waypoints); give one, or one per leg")
        check_legs([[self.north_m, self.east_m], *self.waypoints_m], False, "waypoints_m")
        return self


class StopAndGoConfig(_Manoeuvring):
    motion: Literal["stop-and-go"]
    speed_mps: float = Field(gt=0.0, le=MAX_SPEED_MPS, description="speed while moving, m/s")
    course_deg: float = Field(0.0, description="course, degrees clockwise from north")
    go_s: float = Field(ge=0.1, le=1e6, description="time moving per cycle (speeding up and braking included), s, "
                        "[0.1, 1e6]")
    stop_s: float = Field(ge=0.1, le=1e6, description="time stopped per cycle, s, [0.1, 1e6]")


class RandomConfig(_Manoeuvring):
    motion: Literal["random"]
    course_deg: float = Field(0.0, description="initial course, degrees")
    speed_min_mps: Speed = Field(description="slowest speed, m/s")
    speed_max_mps: float = Field(gt=0.0, le=MAX_SPEED_MPS, description="fastest speed, m/s")
    mean_leg_s: float = Field(20.0, gt=0.0, description="mean straight-leg duration, s")
    seed: int = Field(0, ge=0, description="seed of the manoeuvres")


TargetConfig = Annotated[Union[ConstantVelocityConfig, RouteConfig, StopAndGoConfig, RandomConfig],
                         Field(discriminator="motion")]
TARGET_MODELS: dict[str, type[_TargetBase]] = {"constant-velocity": ConstantVelocityConfig, "route": RouteConfig, "stop-and-go": StopAndGoConfig,
                 "random": RandomConfig}


class TrackingConfig(Table):
    mode: Literal["auto", "loiter", "convoy"] = Field("auto", description="auto chooses; loiter/convoy: operator's choice")
    standoff_m: Radius = Field(description="desired UAV–target distance R_d, m")
    allowed_error_fraction: float = Field(0.2, gt=0.0, le=1.0, description="allowed distance error, share of R_d")
    direction: Literal["cw", "ccw"] = Field("cw", description="loiter circulation")
    estimate_window_s: float = Field(10.0, ge=1.0, le=3600.0, description="auto: speed-estimation window, s, [1, 3600]")
    convoy_pattern: Literal["regulated", "thesis"] = Field(
        "regulated", description="convoy: the gap-regulated weave (where it fits) or the thesis's adaptive weave")


class CameraConfig(Table):
    focal_px: float = Field(ge=1.0, le=1e7, description="focal length, pixels, [1, 1e7]")
    width_px: int = Field(gt=0, description="image width, pixels")
    height_px: int = Field(gt=0, description="image height, pixels")
    position_sigma_m: float = Field(2.0, ge=0.0, description="GPS horizontal σ, m")
    vertical_sigma_m: float = Field(3.0, ge=0.0, description="GPS vertical σ, m")
    attitude_sigma_deg: float = Field(1.0, ge=0.0, description="attitude σ per axis, degrees")
    gimbal_sigma_deg: float = Field(0.5, ge=0.0, description="gimbal angle σ, degrees")
    pixel_sigma_px: float = Field(2.0, ge=0.0, description="detection σ, pixels")
    gimbal_rate_limit_dps: float = Field(120.0, gt=0.0, le=3600.0, description="gimbal rate limit, deg/s")
    gimbal_pan_limit_deg: float = Field(180.0, gt=0.0, le=180.0, description="pan within ±this of the nose, deg "
                                        "(180: continuous, the default)")
    gimbal_tilt_min_deg: float = Field(-90.0, ge=-180.0, lt=90.0, description="lowest tilt, deg (−90: straight down)")
    gimbal_tilt_max_deg: float = Field(10.0, gt=-90.0, le=90.0, description="highest tilt, deg (0: the horizon)")

    acceleration_psd: float = Field(0.5, ge=0.0, description="filter: target acceleration PSD, m²/s³")

    @model_validator(mode="after")
    def _tilt_range(self) -> "CameraConfig":
        if not self.gimbal_tilt_min_deg < self.gimbal_tilt_max_deg:
            raise ValueError(f"gimbal_tilt_min_deg = {self.gimbal_tilt_min_deg!r} must be below gimbal_tilt_max_deg "
                             f"= {self.gimbal_tilt_max_deg!r}")
        return self

    def pinhole(self) -> PinholeCamera:
        from fwguide.sensing.camera import PinholeCamera

        return PinholeCamera(self.focal_px, self.width_px, self.height_px)

    def gimbal(self) -> Gimbal:
        from fwguide.sensing.gimbal import Gimbal

        rad = math.radians
        return Gimbal(-rad(self.gimbal_pan_limit_deg), rad(self.gimbal_pan_limit_deg), rad(self.gimbal_tilt_min_deg),
                      rad(self.gimbal_tilt_max_deg), rad(self.gimbal_rate_limit_dps))


def build_target(config: TargetConfig) -> targets.TargetTrack:
    rad = math.radians
    if config.motion == "constant-velocity":
        return targets.constant_velocity(config.north_m, config.east_m, config.speed_mps, rad(config.course_deg))
    if config.motion == "route":
        return targets.route(config.north_m, config.east_m, config.waypoints_m, config.leg_speeds_mps, config.limits)
    if config.motion == "stop-and-go":
        return targets.stop_and_go(config.north_m, config.east_m, config.speed_mps, rad(config.course_deg),
                                   config.go_s, config.stop_s, limits=config.limits)
    return targets.random_manoeuvres(config.north_m, config.east_m, rad(config.course_deg), config.seed,
                                     config.speed_min_mps, config.speed_max_mps, rad(config.turn_rate_max_dps),
                                     config.mean_leg_s, acceleration_max_mps2=config.acceleration_max_mps2)


def target_speed_bounds(config: TargetConfig) -> tuple[float, float]:
    """(slowest, fastest) ground speed the target will have."""
    if config.motion == "constant-velocity":
        return config.speed_mps, config.speed_mps
    if config.motion == "route":
        return 0.0, max(config.leg_speeds_mps)
    if config.motion == "stop-and-go":
        return 0.0, config.speed_mps
    return config.speed_min_mps, config.speed_max_mps


def tracking_warnings(scenario: Scenario, r_min: float) -> list[str]:
    """An operator's mode choice that the target's speed makes infeasible, with the expected
    error; and, with a [camera], every gimbal limit that keeps the pattern's target out of view."""
    from fwguide.tracking.choice import CONVOY, NONE, choose_mode, expected_error
    from fwguide.tracking.view import view_warnings

    tracking = scenario.tracking
    assert tracking is not None and scenario.target is not None  # a tracking scenario has both (Scenario)
    radius = dubins_radius(scenario, r_min)
    _, fastest = target_speed_bounds(scenario.target)
    ratio, over = fastest / scenario.uav.airspeed_mps, tracking.standoff_m / radius
    warnings: list[str] = []
    uav = scenario.uav
    if tracking.mode == "loiter" and uav.min_airspeed_mps is not None and uav.max_airspeed_mps is not None:
        from fwguide.tracking.speed_range import loiter_feasible_with_range

        # The speed range's condition (tracking.speed_range): R ≥ (v* + |u|)²/(g·tan φ_max).
        if not loiter_feasible_with_range(fastest, tracking.standoff_m, math.radians(uav.bank_limit_deg),
                                          uav.min_airspeed_mps, uav.max_airspeed_mps):
            warnings.append(f"[tracking] mode = 'loiter' at the target's top speed {fastest:g} m/s: loiter infeasible "
                            f"with the airspeed range [{uav.min_airspeed_mps:g}, {uav.max_airspeed_mps:g}] m/s "
                            f"(R_d = {tracking.standoff_m:g} m < (v* + v_t)²/(g·tan φ_max))")
    elif tracking.mode != "auto":
        feasible, message = expected_error(tracking.mode, ratio, over)
        if not feasible:
            warnings.append(f"[tracking] mode = {tracking.mode!r} at the target's top speed {fastest:g} m/s: {message}")
    camera = scenario.camera
    unused = sorted({"cue_sigma_m", "cue_speed_sigma_mps"} & scenario.target.model_fields_set)
    if camera is None and unused:
        warnings.append(f"[target] {', '.join(unused)} apply with a [camera]; without one the UAV flies on the true "
                        "target and the cue is not used")
    if camera is not None:
        if tracking.mode == "auto":
            chosen, _ = choose_mode(ratio, over, tracking.allowed_error_fraction)
            convoy = chosen in (CONVOY, NONE)
        else:
            convoy = tracking.mode == "convoy"
        warnings += view_warnings(camera.pinhole(), camera.gimbal(), scenario.uav.altitude_m, tracking.standoff_m,
                                  tracking.allowed_error_fraction, math.radians(scenario.uav.bank_limit_deg),
                                  1 if tracking.direction == "cw" else -1, convoy)
    return warnings


def dubins_radius(scenario: Scenario, r_min: float) -> float:
    """r of the tracking geometry: [guidance] dubins_radius_m, else r_min."""
    guidance = scenario.guidance
    value = getattr(guidance, "dubins_radius_m", None) if guidance is not None else None
    return float(value) if value is not None else float(r_min)
