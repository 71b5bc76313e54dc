"""`fwguide mission`: check a ground-station mission before flight — its planned route (legs,
fillets, Dubins turns, loiters and their extra distance) as legs.csv, mission.geojson and
mission.png, and mission.toml, a scenario `fwguide run` flies; and `.plan` export of any waypoint
or mission scenario."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fwguide.atomic import write_atomic
from fwguide.build import feasibility_warnings
from fwguide.maps import GeoOrigin
from fwguide.missions.build import read_mission_route
from fwguide.missions.export import plan_document, write_plan
from fwguide.missions.route import MissionRoute
from fwguide.paths.route import RoutePath
from fwguide.paths.route_plan import RouteNode, RouteOrbit, RoutePoint
from fwguide.scenario import Scenario, ScenarioError, path_context, path_of, scenario_from_mapping, scenario_origin

MISSION_OUTPUTS = ("legs.csv", "mission.geojson", "mission.png", "mission.toml")
DEFAULT_ALTITUDE_M = 100.0
MAX_ALTITUDE_M = 30000.0
MISSION_DT_S = 0.02
PLOT_POINTS = 200_000
NO_ORIGIN = "--export-plan: the scenario has no geographic origin; set [simulation] origin_lat_deg and origin_lon_deg"


@dataclass(frozen=True)
class MissionCheck:
    scenario: Scenario
    """mission.toml's scenario (or the scenario given)."""
    path: RoutePath
    origin: GeoOrigin | None
    nodes: tuple[RouteNode, ...]
    speed_changes: tuple[tuple[int, float], ...]
    mapping: dict[str, Any]
    """mission.toml's tables (empty for a scenario: it is its own)."""
    warnings: tuple[str, ...] = ()
    """What `fwguide run` would warn of (the route's skipped items, wind ≥ airspeed, ...)."""

    def summary(self) -> dict[str, float | int]:
        pieces = self.path.pieces
        turns = [p for p in pieces if p.kind == "turn"]
        return {"pieces": len(pieces), "route_length_m": self.path.length_m, "turn_radius_m": self.path.route.turn_radius_m,
                "fillets": sum(1 for p in turns if p.planned_turn == "fillet"),
                "dubins_turns": sum(1 for p in turns if p.planned_turn != "fillet"),
                "loiters": sum(1 for p in pieces if p.kind == "loiter"),
                "extra_length_m": self.path.route.extra_length_m}


def _first_course_deg(path: RoutePath) -> float:
    course = float(path.curve.course[0])
    return math.degrees(math.remainder(course, 2.0 * math.pi))


def _mission_mapping(file: Path, out_dir: Path | None, airspeed_mps: float, bank_limit_deg: float, wind_north_mps: float,
                     wind_east_mps: float, roll_time_constant_s: float, turn_radius_m: float | None,
                     origin: GeoOrigin | None, altitude_m: float, duration_s: float,
                     heading_deg: float) -> dict[str, Any]:
    """mission.toml's tables; the mission file named relative to `out_dir` (absolute without one).
    Without `origin`, the mission's home is the origin."""
    where = str(file.resolve())
    try:
        where.encode("utf-8")
    except UnicodeEncodeError:
        raise ScenarioError(f"{file}: its path is not UTF-8 text, which mission.toml cannot name; rename it") from None
    if out_dir is not None:
        try:
            where = os.path.relpath(file.resolve(), out_dir.resolve())
        except ValueError:  # another drive (Windows): keep it absolute
            pass
    path: dict[str, Any] = {"type": "mission", "file": where}
    if turn_radius_m is not None:
        path["turn_radius_m"] = turn_radius_m
    simulation: dict[str, Any] = {"duration_s": duration_s, "dt_s": MISSION_DT_S, "record_every": 5}
    if origin is not None:
        simulation.update(origin_lat_deg=origin.lat_deg, origin_lon_deg=origin.lon_deg, origin_height_m=origin.height_m)
    return {
        "simulation": simulation,
        "uav": {"airspeed_mps": airspeed_mps, "bank_limit_deg": bank_limit_deg,
                "roll_time_constant_s": roll_time_constant_s, "north_m": 0.0, "east_m": 0.0,
                "heading_deg": heading_deg, "altitude_m": altitude_m},
        "wind": {"north_mps": wind_north_mps, "east_mps": wind_east_mps},
        "path": path,
        "guidance": {"law": "smc-dubins"},
    }


def check_mission_file(file: Path, out_dir: Path | None, *, airspeed_mps: float, bank_limit_deg: float,
                       wind_north_mps: float = 0.0, wind_east_mps: float = 0.0, roll_time_constant_s: float = 0.0,
                       turn_radius_m: float | None = None) -> MissionCheck:
    """The plan of a mission file for a UAV, and the scenario that flies it from home (the UAV
    at home, heading along the first leg). ScenarioError (one line) for what cannot be flown."""
    # first the route (its length and first course set the scenario's duration and heading)
    provisional = _mission_mapping(file, None, airspeed_mps, bank_limit_deg, wind_north_mps, wind_east_mps,
                                   roll_time_constant_s, turn_radius_m, None, DEFAULT_ALTITUDE_M, 60.0, 0.0)
    scenario = scenario_from_mapping(provisional, "mission")
    path = path_of(scenario)
    assert isinstance(path, RoutePath)  # a mission path
    mission = _route(scenario, path)
    origin = mission.origin
    speed = max(airspeed_mps - math.hypot(wind_north_mps, wind_east_mps), 1.0)
    duration = min(86400.0, round(1.2 * (path.length_m + math.hypot(*_start(path))) / speed + 60.0))
    # the first waypoint's height above home, where it is one a fixed wing flies at
    altitude = mission.altitude_m if mission.altitude_m is not None and 0.0 < mission.altitude_m <= MAX_ALTITUDE_M \
        else DEFAULT_ALTITUDE_M
    mapping = _mission_mapping(file, out_dir, airspeed_mps, bank_limit_deg, wind_north_mps, wind_east_mps,
                               roll_time_constant_s, turn_radius_m, origin, float(altitude), float(duration),
                               _first_course_deg(path))
    final = scenario_from_mapping(mapping, "mission.toml", out_dir)
    # the same route as `path`: the same file, radius and UAV, the origin made explicit at home
    return MissionCheck(final, path, origin, mission.nodes, mission.speed_changes, mapping,
                        tuple(feasibility_warnings(final, path)))


def _start(path: RoutePath) -> tuple[float, float]:
    return float(path.curve.north[0]), float(path.curve.east[0])


def _route(scenario: Scenario, path: RoutePath) -> MissionRoute:
    """The mission's items as route nodes, with the turn radius `path` was planned with."""
    from dataclasses import replace

    assert scenario.path is not None and scenario.path.type == "mission"
    return read_mission_route(scenario.path.file, replace(path_context(scenario), turn_radius_m=path.route.turn_radius_m))


def check_scenario(scenario: Scenario) -> MissionCheck:
    """The plan of a waypoints or mission scenario (its own UAV and wind)."""
    if scenario.path is None or scenario.path.type not in ("waypoints", "mission"):
        kind = "a tracking scenario" if scenario.path is None else f"[path] type = {scenario.path.type!r}"
        raise ScenarioError(f"{kind}: fwguide mission takes a mission file or a waypoints or mission scenario")
    path = path_of(scenario)
    assert isinstance(path, RoutePath)
    if scenario.path.type == "mission":
        mission = _route(scenario, path)
        nodes, changes = mission.nodes, mission.speed_changes
    else:
        nodes, changes = tuple(RoutePoint(float(n), float(e)) for n, e in scenario.path.points_m), ()
    return MissionCheck(scenario, path, scenario_origin(scenario), nodes, changes, {},
                        tuple(feasibility_warnings(scenario, path)))


def export_plan(target: Path, check: MissionCheck) -> Path:
    """OUT.plan of the checked route, atomically; ScenarioError without an origin."""
    if check.origin is None:
        raise ScenarioError(NO_ORIGIN)
    uav = check.scenario.uav
    document = plan_document(check.nodes, check.origin, uav.altitude_m, uav.airspeed_mps, check.speed_changes)
    return write_atomic(target, lambda tmp: write_plan(tmp, document))


def write_mission(out_dir: Path, check: MissionCheck) -> list[Path]:
    """legs.csv, mission.geojson, mission.png and mission.toml in `out_dir`, each atomically."""
    from fwguide.experiments.runs.legs import write_legs

    out_dir.mkdir(parents=True, exist_ok=True)
    written = [write_legs(out_dir / "legs.csv", check.path.pieces)]
    if check.origin is not None:
        written.append(write_atomic(out_dir / "mission.geojson", lambda tmp: _write_geojson(tmp, check)))
    written.append(write_atomic(out_dir / "mission.png", lambda tmp: _plot(tmp, check)))
    if check.mapping:
        written.append(write_atomic(out_dir / "mission.toml", lambda tmp: tmp.write_text(_toml(check.mapping),
                                                                                         encoding="utf-8")))
    return written


def toml_string(value: str) -> str:
    """A TOML basic string: backslash, quote and control characters escaped (a file name may hold
    any of them)."""
    out = []
    for char in value:
        if char in ('"', "\\"):
            out.append("\\" + char)
        elif ord(char) < 0x20 or ord(char) == 0x7F:
            out.append(f"\\u{ord(char):04X}")
        else:
            out.append(char)
    return '"' + "".join(out) + '"'


def _toml(mapping: dict[str, Any]) -> str:
    lines = ["# Written by `fwguide mission`: the mission flown from home by smc-dubins (`fwguide run` this file)."]
    for table, values in mapping.items():
        lines.append(f"\n[{table}]")
        for key, value in values.items():
            if isinstance(value, str):
                text = toml_string(value)
            elif isinstance(value, float):
                text = repr(value)
            else:
                text = str(value).lower() if isinstance(value, bool) else str(value)
            lines.append(f"{key} = {text}")
    return "\n".join(lines) + "\n"


def route_feature(path: RoutePath, origin: GeoOrigin, height_m: float) -> dict[str, Any]:
    """The route as a GeoJSON LineString Feature (every 10th sample and the last) at `height_m`."""
    curve = path.curve
    keep = np.unique(np.concatenate([np.arange(0, curve.arc_m.size, 10), [curve.arc_m.size - 1]]))
    lat, lon = origin.from_local(curve.north[keep], curve.east[keep])
    return {"type": "Feature", "properties": {"name": "route", "kind": "route"},
            "geometry": {"type": "LineString", "coordinates": [[float(b), float(a), height_m] for a, b in zip(lat, lon)]}}


def _write_geojson(target: Path, check: MissionCheck) -> None:
    import json

    assert check.origin is not None
    height = check.origin.height_m + check.scenario.uav.altitude_m
    features: list[dict[str, Any]] = [route_feature(check.path, check.origin, height)]
    node_lat, node_lon = check.origin.from_local([n.north_m for n in check.nodes], [n.east_m for n in check.nodes])
    for k, node in enumerate(check.nodes):
        properties: dict[str, Any] = {"name": f"{k + 1}", "kind": "loiter" if isinstance(node, RouteOrbit) else "waypoint"}
        if isinstance(node, RouteOrbit):
            properties.update(radius_m=node.radius_m, direction="cw" if node.direction > 0 else "ccw", turns=node.turns)
        features.append({"type": "Feature", "properties": properties,
                         "geometry": {"type": "Point", "coordinates": [float(node_lon[k]), float(node_lat[k]), height]}})
    features.append({"type": "Feature", "properties": {"name": "home", "kind": "home"},
                     "geometry": {"type": "Point", "coordinates": [check.origin.lon_deg, check.origin.lat_deg,
                                                                   check.origin.height_m]}})
    target.write_text(json.dumps({"type": "FeatureCollection", "features": features}, allow_nan=False) + "\n",
                      encoding="utf-8")


def _plot(target: Path, check: MissionCheck) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curve = check.path.curve
    fig, axes = plt.subplots(figsize=(8, 7.5), constrained_layout=True)
    styles = {"leg": "0.3", "fillet": "C0", "Dubins turn": "C3", "loiter": "C2"}
    # one line per kind (pieces joined by NaN gaps), at most PLOT_POINTS samples: a 100 000-leg
    # mission plots in a second
    stride = max(1, curve.arc_m.size // PLOT_POINTS)
    lines: dict[str, list[np.ndarray]] = {label: [] for label in styles}
    for piece in check.path.pieces:
        label = piece.kind if piece.kind != "turn" else ("fillet" if piece.planned_turn == "fillet" else "Dubins turn")
        low, high = np.searchsorted(curve.arc_m, [piece.start_arc_m, piece.end_arc_m])
        index = np.unique(np.append(np.arange(low, min(high + 1, curve.arc_m.size), stride),
                                    min(high, curve.arc_m.size - 1)))
        lines[label].append(np.stack([curve.east[index], curve.north[index]]))
        lines[label].append(np.full((2, 1), np.nan))
    for label, parts in lines.items():
        if parts:
            east, north = np.concatenate(parts, axis=1)
            axes.plot(east, north, color=styles[label], lw=1.6, label=label)
    axes.plot([n.east_m for n in check.nodes], [n.north_m for n in check.nodes], "k.", ms=6, label="mission items")
    uav = check.scenario.uav
    axes.plot(uav.east_m, uav.north_m, "ks", ms=7, label="start (home)")
    summary = check.summary()
    axes.set_title(f"route {summary['route_length_m'] / 1000:.2f} km, turn radius {summary['turn_radius_m']:.0f} m: "
                   f"{summary['fillets']} fillets, {summary['dubins_turns']} Dubins turns "
                   f"(+{summary['extra_length_m']:.0f} m)", fontsize=10)
    axes.set_xlabel("east [m]")
    axes.set_ylabel("north [m]")
    axes.set_aspect("equal", adjustable="datalim")
    axes.grid(alpha=0.3)
    axes.legend(loc="best", fontsize=8)
    fig.savefig(target, format="png", dpi=110)
    plt.close(fig)
