"""`fwguide run` on a tracking scenario ([target] + [tracking]): fly, report, write."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from fwguide.atomic import write_atomic, write_json_atomic
from fwguide.build import FlightSetup, build_setup, feasibility_warnings, fly_setup
from fwguide.scenario import Scenario
from fwguide.figures import draw
from fwguide.sim.tracking import SIGHT_METRICS, TrackingResult
from fwguide.tracking.choice import CONVOY, MODE_NAMES, NONE, choose_mode
from fwguide.tracking.modes import ControllerState

if TYPE_CHECKING:
    from fwguide.maps import GeoOrigin


@dataclass(frozen=True)
class TrackingRun:
    metrics: dict
    result: TrackingResult
    standoff_m: float
    allowed_error_fraction: float


def fly_tracking(scenario: Scenario) -> TrackingRun:
    if not scenario.is_tracking:
        raise ValueError("fly_tracking needs a scenario with [target] and [tracking]")
    tracking = scenario.tracking
    assert tracking is not None  # a tracking scenario has it (validated)
    setup = build_setup(scenario)
    result = TrackingResult.of(fly_setup(setup))
    metrics = tracking_metrics(scenario, setup, result.metrics, result.controller_state, warnings=setup.warnings)
    return TrackingRun(metrics, result, tracking.standoff_m, tracking.allowed_error_fraction)


def tracking_metrics(scenario: Scenario, setup: FlightSetup, flown: dict[str, np.ndarray], control: object,
                     uav: int = 0, warnings: Sequence[str] | None = None) -> dict[str, Any]:
    """The metrics.json object of UAV `uav` of a tracking run (`flown`: the engine's metrics,
    `control`: the controller's final state); `setup` may be a batch (`sweep`), `scenario` is
    that UAV's own. `warnings`: the scenario's feasibility warnings where the caller has them
    (a single run's setup does), else they are worked out here."""
    uav_config, tracking, target = scenario.uav, scenario.tracking, scenario.target
    assert tracking is not None and target is not None and setup.tracking is not None  # a tracking run
    assert isinstance(control, ControllerState)
    radius = setup.tracking.controller.turn_radius_m
    mode = MODE_NAMES[int(control.mode[uav])]
    warnings = list(feasibility_warnings(scenario) if warnings is None else warnings)
    estimate = float(control.speed_estimate_mps[uav])
    if tracking.mode == "auto":
        chosen, reason = choose_mode(estimate / uav_config.airspeed_mps, tracking.standoff_m / radius,
                                     tracking.allowed_error_fraction)
        if uav_config.max_airspeed_mps is not None:  # with a range the choice is the controller's own
            chosen = NONE if mode == "none" else CONVOY
        if chosen == NONE:  # auto then convoys at the larger error, or chases a faster target
            warnings.append(reason)
    m = flown
    return {
        "law": setup.law.name,
        "plant": scenario.plant.type if scenario.plant.type == "kinematic" else f"jsbsim/{scenario.plant.aircraft}",
        "target_motion": target.motion,
        "mode": mode,
        "mode_switches": int(m["mode_switches"][uav]),
        "standoff_m": tracking.standoff_m,
        "turn_radius_m": radius,
        "estimated_target_speed_mps": estimate if tracking.mode == "auto" else None,
        "duration_s": scenario.simulation.duration_s,
        "dt_s": setup.dt_s,
        **{k: float(m[k][uav]) for k in ("mean_distance_m", "mean_distance_error_fraction",
                                         "max_distance_deviation_fraction", "distance_rms_error_m")},
        **{k: float(m[k][uav]) for k in SIGHT_METRICS},
        **{k: float(m[k][uav]) for k in CAPTURE_KEYS},
        "recaptures": int(m["recaptures"][uav]),
        "warnings": warnings,
    }


CAPTURE_KEYS = ("capture_time_s", "capture_time_bound_s", "pattern_period_s", "capture_band_fraction",
                "capture_undershoot_fraction", "lost_time_fraction", "mean_distance_error_fraction_after_capture",
                "max_distance_deviation_fraction_after_capture")
"""Capture metrics (docs/tracking.md, "Capture"); NaN where there is no capture (null in metrics.json)."""


def write_tracking_run(out_dir: Path, run: TrackingRun, title: str, origin: GeoOrigin | None = None,
                       altitude_m: float = 100.0) -> list[Path]:
    """metrics.json, trajectory.parquet, trajectory.png; with a GeoOrigin also the UAV's
    latitude_deg, longitude_deg, height_ellipsoid_m columns and trajectory.geojson/.kml (the
    UAV at `altitude_m`, the target and the estimate on the ground at the origin's height)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    result = run.result
    columns: dict[str, Any] = {"time_s": result.time_s}  # the table's columns: arrays, and the mode names (a list)
    for name in ("north_m", "east_m", "target_north_m", "target_east_m", "estimate_north_m", "estimate_east_m",
                 "distance_m", "bank_rad", "airspeed_mps"):
        columns[name if name != "bank_rad" else "bank_deg"] = (np.degrees(result.column(name)) if name == "bank_rad"
                                                               else result.column(name))
    columns["mode"] = [MODE_NAMES[int(c)] for c in result.column("mode")]
    if run.metrics.get("target_in_view_fraction") is not None and np.isfinite(run.metrics["target_in_view_fraction"]):
        # With a camera: whether the target was in the image, and whether the gimbal was searching.
        columns["target_visible"] = result.column("target_visible") > 0.5
        columns["searching"] = result.column("searching") > 0.5
    up = np.full(np.shape(columns["north_m"]), float(altitude_m))
    if origin is not None:
        columns["latitude_deg"], columns["longitude_deg"], columns["height_ellipsoid_m"] = origin.geodetic(
            columns["north_m"], columns["east_m"], up)
    table = pa.table(columns)
    written = [
        write_json_atomic(out_dir / "metrics.json", run.metrics),
        write_atomic(out_dir / "trajectory.parquet", lambda tmp: pq.write_table(table, tmp)),
        write_atomic(out_dir / "trajectory.png", lambda tmp: _plot(run, title, tmp)),
    ]
    if origin is not None:
        from fwguide.maps import Track, write_maps

        ground = np.zeros_like(up)
        tracks = [Track("UAV", "uav", columns["north_m"], columns["east_m"], up),
                  Track("target", "target", columns["target_north_m"], columns["target_east_m"], ground),
                  Track("estimate", "estimate", columns["estimate_north_m"], columns["estimate_east_m"], ground)]
        written += write_maps(out_dir, origin, tracks, title)
    return written


def _plot(run: TrackingRun, title: str, target: Path) -> None:
    """The run's figure (`figures.tracking_figure`, drawn by the command's figure helper if it
    started one)."""
    result = run.result
    right, ahead = target_frame_track(result)
    estimate_shown = not np.allclose(result.column("estimate_north_m"), result.column("target_north_m"))
    draw("tracking", {"title": title, "time_s": result.time_s, "north_m": result.column("north_m"),
                      "east_m": result.column("east_m"), "target_north_m": result.column("target_north_m"),
                      "target_east_m": result.column("target_east_m"),
                      "estimate_north_m": result.column("estimate_north_m") if estimate_shown else None,
                      "estimate_east_m": result.column("estimate_east_m") if estimate_shown else None,
                      "right_m": right, "ahead_m": ahead, "standoff_m": float(run.standoff_m),
                      "allowed_error_fraction": float(run.allowed_error_fraction),
                      "distance_m": result.column("distance_m"), "bank_deg": np.degrees(result.column("bank_rad")),
                      "airspeed_mps": result.column("airspeed_mps")}, target)


def target_frame_track(result: TrackingResult, uav: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(right, ahead) of the UAV relative to the target, in the frame of the target's course
    (from its recorded positions; held while it stands still)."""
    target_n, target_e = result.column("target_north_m", uav), result.column("target_east_m", uav)
    step_n, step_e = np.gradient(target_n), np.gradient(target_e)
    moving = np.hypot(step_n, step_e) > 1e-9
    course = np.arctan2(step_e, step_n)
    if moving.any():
        index = np.where(moving, np.arange(course.size), 0)
        np.maximum.accumulate(index, out=index)
        course = np.where(moving[index], course[index], course[np.argmax(moving)])
    else:
        course = np.zeros_like(course)
    d_n, d_e = result.column("north_m", uav) - target_n, result.column("east_m", uav) - target_e
    return -d_n * np.sin(course) + d_e * np.cos(course), d_n * np.cos(course) + d_e * np.sin(course)
