"""`fwguide score LOG.ulg`: a flown path held against its mission (docs/flight-logs.md).

The mission (a `.plan` or WPL file, or the legs of the log's `position_setpoint_triplet`) is
planned as `fwguide mission` plans it, for the log's mean airspeed and wind; the flown track
(`fwguide.flightlogs.track`) is projected on the route as a run's UAV is (the windowed projection
with memory), and the run's own accumulators (`sim.metrics`, `sim.route_record`) measure it: the
same figures and legs schema as a run's metrics.json and legs.csv. Times are seconds since the
first scored sample (`start_time_s` after the log's start).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fwguide.atomic import write_atomic, write_json_atomic
from fwguide.experiments.runs.legs import write_legs
from fwguide.experiments.runs.mission import DEFAULT_ALTITUDE_M, MissionCheck, check_mission_file, route_feature
from fwguide.experiments.runs.single import SingleRun
from fwguide.flightlogs.poses import largest_gap_s
from fwguide.flightlogs.track import (FlownTrack, flown_track, log_airspeed, log_home, log_wind,
                                      setpoint_waypoints)
from fwguide.flightlogs.ulog import FlightLog, LogError
from fwguide.frames import min_turn_radius
from fwguide.maps import GeoOrigin
from fwguide.missions.export import plan_document, write_plan
from fwguide.paths.route import RoutePath
from fwguide.paths.route_plan import RouteNode, RoutePoint
from fwguide.sim.metrics import MetricsAccumulator, ProgressAccumulator
from fwguide.sim.route_record import RouteRecord

SCORE_OUTPUTS = ("legs.csv", "score.json", "score.png", "track.geojson")
MIN_PLANNING_SPEED_MPS = 5.0
"""The slowest speed turns are planned for (a hovering multicopter's log: a 1 m turn radius needs 2.4 m/s at 30°)."""
MAX_PLANNING_SPEED_MPS = 150.0
MAX_ROUTE_DISTANCE_M = 1e6
"""A track farther than this from the mission's origin is refused (the local frame folds: the
mission reader's limit, `missions.route.MAX_DISTANCE_M`)."""
DEFAULT_BANK_LIMIT_DEG = 30.0
"""The bank limit a route's turns are planned for when neither --bank-limit-deg nor the log's
FW_R_LIM gives one."""


@dataclass(frozen=True)
class ScoredTrack:
    time_s: np.ndarray
    """Since the first scored sample."""
    north_m: np.ndarray
    east_m: np.ndarray
    cross_track_m: np.ndarray
    bank_rad: np.ndarray
    bank_cmd_rad: np.ndarray


@dataclass(frozen=True)
class Score:
    metrics: dict[str, Any]
    check: MissionCheck
    track: FlownTrack
    scored: ScoredTrack
    record: RouteRecord
    mission_file: Path


def score_track(track: FlownTrack, path: RoutePath, origin: GeoOrigin,
                reach_band_m: float) -> tuple[dict[str, float], RouteRecord, ScoredTrack]:
    """A run's metrics and route record of a flown track: each sample's errors from the route's
    moving projection, its memory carried to the next sample by ṡ·Δt as in the engine."""
    time_s = track.time_s - track.time_s[0]
    north, east = origin.local(track.geodetic[:, 0], track.geodetic[:, 1])
    steps = np.diff(time_s)
    dt_s = float(np.median(steps))
    count = time_s.size
    metrics = MetricsAccumulator(1, float(time_s[-1]), dt_s, reach_band_m)
    record = RouteRecord(path, 1, reach_band_m)
    progress = ProgressAccumulator(path.period_m)
    command = np.where(np.isfinite(track.bank_cmd_rad), track.bank_cmd_rad, 0.0)
    cross = np.empty(count)
    arc = path.nearest_arc(north[:1], east[:1])
    for k in range(count):
        errors, rate = path.frame_errors(north[k:k + 1], east[k:k + 1], track.ground_north_mps[k:k + 1],
                                         track.ground_east_mps[k:k + 1], arc)
        bank = track.bank_rad[k:k + 1]
        progress.update(errors.along_track_m)
        metrics.update(float(time_s[k]), errors.cross_track_m, bank, command[k:k + 1], last=k == count - 1)
        record.update(float(time_s[k]), errors, bank)
        cross[k] = errors.cross_track_m[0]
        arc = errors.along_track_m + (rate * steps[k] if k < count - 1 else 0.0)
    result = {name: float(values[0]) for name, values in metrics.result().items()}
    if not np.isfinite(track.bank_cmd_rad).all():
        result["bank_cmd_total_variation_deg"] = math.nan
    assert isinstance(progress.total, np.ndarray)
    result["path_progress_m"] = float(progress.total[0])
    result.update({name: float(values[0]) for name, values in record.metrics().items()})
    result["dt_s"] = dt_s
    result["duration_s"] = float(time_s[-1])
    return result, record, ScoredTrack(time_s, north, east, cross, track.bank_rad, track.bank_cmd_rad)


def planning_speed(log: FlightLog, track: FlownTrack) -> tuple[float, float | None]:
    """(speed the turns are planned for, the logged mean airspeed or None): the mean true airspeed,
    else the mean ground speed (at least MIN_PLANNING_SPEED_MPS)."""
    airspeed = log_airspeed(log, (float(track.time_s[0]), float(track.time_s[-1])))
    if airspeed is not None:
        return max(airspeed, MIN_PLANNING_SPEED_MPS), airspeed
    ground = float(np.mean(np.hypot(track.ground_north_mps, track.ground_east_mps)))
    return max(ground, MIN_PLANNING_SPEED_MPS), None


def bank_limit_of(log: FlightLog, bank_limit_deg: float | None) -> tuple[float, str]:
    """(bank limit °, where it came from): the option, the log's FW_R_LIM, or the default."""
    if bank_limit_deg is not None:
        return bank_limit_deg, "--bank-limit-deg"
    value = log.parameters.get("FW_R_LIM")
    if value is not None and math.isfinite(value) and 5.0 <= value <= 80.0:
        return float(value), "the log's FW_R_LIM"
    return DEFAULT_BANK_LIMIT_DEG, "the default"


def setpoint_plan(log: FlightLog, target: Path, altitude_m: float, cruise_mps: float) -> Path:
    """The log's setpoint legs as a .plan about its home (else the first setpoint); LogError with
    fewer than 2 waypoints."""
    points = setpoint_waypoints(log)
    if len(points) < 2:
        raise LogError(f"{log.source}: position_setpoint_triplet has fewer than 2 waypoints "
                       f"({len(points)} distinct); give the mission with --mission FILE")
    home = log_home(log) or points[0]
    origin = GeoOrigin(home[0], home[1], home[2])  # (AMSL as the height: ≤ 1.5 cm per km from an ellipsoidal one)
    north, east = origin.local([p[0] for p in points], [p[1] for p in points])
    nodes: list[RouteNode] = [RoutePoint(float(n), float(e)) for n, e in zip(north, east)]
    document = plan_document(nodes, origin, altitude_m, cruise_mps)
    return write_atomic(target, lambda tmp: write_plan(tmp, document))


def score_log(log: FlightLog, mission_file: Path | None, stage: Path, *, bank_limit_deg: float | None = None,
              turn_radius_m: float | None = None, reach_band_m: float = 1.0, roll_time_constant_s: float = 0.0,
              geoid_offset_m: float | None = None) -> Score:
    """Score a log against its mission; a mission from the log's setpoints is written to
    `stage`/setpoints.plan. ScenarioError or LogError (one line) for what cannot be scored."""
    track = flown_track(log, geoid_offset_m)
    speed, airspeed = planning_speed(log, track)
    wind_north, wind_east = log_wind(log, (float(track.time_s[0]), float(track.time_s[-1])))
    if speed > MAX_PLANNING_SPEED_MPS:
        raise LogError(f"{log.source}: a mean airspeed (or ground speed) of {speed:.1f} m/s; at most "
                       f"{MAX_PLANNING_SPEED_MPS:g} m/s is a UAV's (airspeed_validated.true_airspeed_m_s)")
    if math.hypot(wind_north or 0.0, wind_east or 0.0) >= speed:
        raise LogError(f"{log.source}: a mean wind of {math.hypot(wind_north or 0.0, wind_east or 0.0):.1f} m/s "
                       f"(wind_estimate) is not below the planning speed of {speed:.1f} m/s")
    bank, bank_source = bank_limit_of(log, bank_limit_deg)
    from_setpoints = mission_file is None
    if mission_file is None:
        mission_file = setpoint_plan(log, stage / "setpoints.plan", DEFAULT_ALTITUDE_M, speed)
    try:
        check = check_mission_file(mission_file, None, airspeed_mps=speed, bank_limit_deg=bank,
                                   wind_north_mps=wind_north or 0.0, wind_east_mps=wind_east or 0.0,
                                   roll_time_constant_s=roll_time_constant_s, turn_radius_m=turn_radius_m)
    except ValueError as exc:  # ScenarioError too; the staged setpoints.plan is no name for the user
        if not from_setpoints:
            raise
        raise LogError(str(exc).replace(str(mission_file), f"{log.source}'s setpoint legs")) from None
    assert check.origin is not None  # a mission file's home is its origin
    far = _farthest_m(track, check.origin)
    if far > MAX_ROUTE_DISTANCE_M:
        raise LogError(f"{log.source}: the flight is {far / 1000:.0f} km from the mission's home; at most "
                       f"{MAX_ROUTE_DISTANCE_M / 1000:.0f} km is scored (is it the mission flown?)")
    figures, record, scored = score_track(track, check.path, check.origin, reach_band_m)
    warnings = list(check.warnings)
    if track.largest_gap_s > largest_gap_s(track.time_s):
        warnings.append(f"{log.source}: its positions have a gap of {track.largest_gap_s:.3f} s, bridged by "
                        "interpolation (score.json's largest_sample_gap_s)")
    metrics: dict[str, Any] = {
        "law": "flown", "plant": "log", "frame": "projection", "path_type": "mission",
        "min_turn_radius_m": float(min_turn_radius(speed, math.radians(bank))), "reach_band_m": reach_band_m,
        **figures,
        "mission_completed": bool(figures["mission_completed"]),
        "turn_radius_m": check.path.route.turn_radius_m, "bank_limit_deg": bank, "bank_limit_source": bank_source,
        "planning_speed_mps": speed, "airspeed_mps": airspeed, "wind_north_mps": wind_north,
        "wind_east_mps": wind_east, "start_time_s": float(track.time_s[0]), "samples": len(track),
        "largest_sample_gap_s": track.largest_gap_s, "log": log.source,
        "mission": "setpoints.plan" if from_setpoints else str(mission_file), "warnings": warnings,
    }
    return Score(metrics, check, track, scored, record, mission_file)


def _farthest_m(track: FlownTrack, origin: GeoOrigin) -> float:
    """The largest geodesic distance of the track (at most 10 000 of its samples) from the origin."""
    from pymap3d.vincenty import vdist

    points = track.geodetic[:: max(1, len(track) // 10_000)]
    distance, _ = vdist(origin.lat_deg, origin.lon_deg, points[:, 0], points[:, 1])
    return float(np.max(np.asarray(distance, dtype=float)))


def simulate_mission(score: Score, law: str, out_dir: Path) -> SingleRun:
    """Fly the scored mission in fwguide from the log's first scored sample (its position and
    course), at the log's mean airspeed and wind, with `law`; the run's outputs in `out_dir`."""
    from fwguide.experiments.runs.single import run_to
    from fwguide.scenario import scenario_from_mapping

    mapping = {table: dict(values) for table, values in score.check.mapping.items()}
    scored = score.scored
    course = math.degrees(math.atan2(score.track.ground_east_mps[0], score.track.ground_north_mps[0]))
    mapping["uav"].update(north_m=float(scored.north_m[0]), east_m=float(scored.east_m[0]), heading_deg=course)
    mapping["guidance"] = {"law": law}
    mapping["simulation"]["duration_s"] = max(float(scored.time_s[-1]), 1.0)
    mapping["metrics"] = {"reach_band_m": float(score.metrics["reach_band_m"])}
    scenario = scenario_from_mapping(mapping, f"--simulate {law}")
    run, _ = run_to(scenario, out_dir)
    return run


def write_score(out_dir: Path, score: Score, simulated: SingleRun | None = None) -> list[Path]:
    """legs.csv, score.json (with a simulated run's metrics under "simulated"), score.png and
    track.geojson in `out_dir`, each atomically."""
    metrics = dict(score.metrics)
    if simulated is not None:
        metrics["simulated"] = simulated.metrics
    written = [write_legs(out_dir / "legs.csv", score.check.path.pieces, score.record.flown(0)),
               write_json_atomic(out_dir / "score.json", metrics),
               write_atomic(out_dir / "score.png", lambda tmp: _plot(tmp, score, simulated)),
               write_atomic(out_dir / "track.geojson", lambda tmp: _write_geojson(tmp, score))]
    return written


def _write_geojson(target: Path, score: Score) -> None:
    import json

    track = score.track
    stride = max(1, len(track) // 100_000)
    flown = [[float(lon), float(lat), float(h)] for lat, lon, h in track.geodetic[::stride]]
    origin = score.check.origin
    assert origin is not None
    features = [{"type": "Feature", "properties": {"name": "flown", "kind": "uav"},
                 "geometry": {"type": "LineString", "coordinates": flown}},
                route_feature(score.check.path, origin, float(np.median(track.geodetic[:, 2])))]
    target.write_text(json.dumps({"type": "FeatureCollection", "features": features}, allow_nan=False) + "\n",
                      encoding="utf-8")


def _plot(target: Path, score: Score, run: SingleRun | None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scored = score.scored
    curve = score.check.path.curve
    fig = plt.figure(figsize=(11, 6.5), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.1, 1.0])
    axes = fig.add_subplot(grid[:, 0])
    axes.plot(curve.east, curve.north, "k--", lw=1, label="route")
    axes.plot(scored.east_m, scored.north_m, "C0", lw=1.4, label="flown (log)")
    simulated = _simulated_trace(run)
    if simulated is not None:
        axes.plot(simulated["east_m"], simulated["north_m"], "C3", lw=1.0, label="simulated")
    axes.set_xlabel("east [m]")
    axes.set_ylabel("north [m]")
    axes.set_aspect("equal", adjustable="datalim")
    axes.legend(loc="best", fontsize=8)
    axes.grid(alpha=0.3)
    metrics = score.metrics
    cross_max = metrics["max_abs_cross_track_m"]
    axes.set_title(f"max |cross-track| after capture {cross_max:.2f} m" if math.isfinite(cross_max)
                   else "the route was never captured", fontsize=10)
    cross = fig.add_subplot(grid[0, 1])
    cross.plot(scored.time_s, scored.cross_track_m, "C0", label="flown")
    if simulated is not None:
        cross.plot(simulated["time_s"], simulated["cross_track_m"], "C3", lw=1, label="simulated")
    cross.set_ylabel("cross-track [m]")
    cross.grid(alpha=0.3)
    cross.legend(loc="best", fontsize=8)
    bank = fig.add_subplot(grid[1, 1], sharex=cross)
    bank.plot(scored.time_s, np.degrees(scored.bank_rad), "C0", lw=1, label="bank (flown)")
    if np.isfinite(scored.bank_cmd_rad).any():
        bank.plot(scored.time_s, np.degrees(scored.bank_cmd_rad), "C1", lw=0.8, label="command (flown)")
    if simulated is not None:
        bank.plot(simulated["time_s"], np.degrees(simulated["bank_rad"]), "C3", lw=0.8, label="bank (simulated)")
    bank.set_xlabel("time [s]")
    bank.set_ylabel("bank [deg]")
    bank.grid(alpha=0.3)
    bank.legend(loc="best", fontsize=8)
    fig.savefig(target, format="png", dpi=110)
    plt.close(fig)


def _simulated_trace(run: SingleRun | None) -> dict[str, np.ndarray] | None:
    if run is None or run.result.trace is None:
        return None
    trace = run.result.trace
    names = ("north_m", "east_m", "cross_track_m", "bank_rad")
    return {"time_s": trace.time_s, **{name: trace.column(name, run.uav) for name in names}}
