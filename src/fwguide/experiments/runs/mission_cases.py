"""The missions of the missions issue's floors, as tests/experiments/test_mission_runs.py and
benchmarks/missions.py fly them: a lawnmower survey, turns of 150° between 100 m legs, each
written as a .plan about a fixed home and flown by `[path] type = "mission"` with smc-dubins."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from fwguide.maps import GeoOrigin
from fwguide.missions.export import plan_document
from fwguide.paths.route_plan import RoutePoint
from fwguide.scenario import Scenario, scenario_from_mapping

HOME = GeoOrigin(47.397742, 8.545594, 488.0)


def lawnmower(spacing_m: float, lanes: int = 6, length_m: float = 400.0) -> list[tuple[float, float]]:
    """Lane ends (north, east) of a survey flown north, then south, ..., lanes `spacing_m` apart."""
    points: list[tuple[float, float]] = []
    for k in range(lanes):
        ends = [(0.0, spacing_m * k), (length_m, spacing_m * k)]
        points += ends if k % 2 == 0 else ends[::-1]
    return points


def zigzag(turn_deg: float = 150.0, legs: int = 6, length_m: float = 100.0) -> list[tuple[float, float]]:
    """Legs of `length_m` turning `turn_deg` right, then left, ... from the origin northwards."""
    points, course = [(0.0, 0.0)], 0.0
    for k in range(legs):
        north, east = points[-1]
        points.append((north + length_m * math.cos(course), east + length_m * math.sin(course)))
        course += math.radians(turn_deg) * (1 if k % 2 == 0 else -1)
    return points


def mission_scenario(folder: Path, points: list[tuple[float, float]], *, airspeed_mps: float = 20.0,
                     wind: tuple[float, float] = (0.0, 0.0), start: tuple[float, float] | None = None,
                     heading_deg: float | None = None, turn_radius_m: float | None = None,
                     duration_s: float | None = None, record_every: int = 25) -> Scenario:
    """`points` written as FOLDER/m.plan and the scenario that flies it: 30°, τ_φ 0.3 s, dt 0.02 s,
    from the first waypoint heading along the first leg (or from `start`, `heading_deg`); by
    default for 3 × the waypoints' path over the slowest ground speed + 200 s."""
    plan = folder / "m.plan"
    plan.write_text(json.dumps(plan_document([RoutePoint(*p) for p in points], HOME, 60.0, airspeed_mps)),
                    encoding="utf-8")
    first = math.degrees(math.atan2(points[1][1] - points[0][1], points[1][0] - points[0][0]))
    north, east = start if start is not None else points[0]
    path: dict[str, Any] = {"type": "mission", "file": str(plan)}
    if turn_radius_m is not None:
        path["turn_radius_m"] = turn_radius_m
    length = sum(math.dist(a, b) for a, b in zip(points, points[1:]))
    ground = max(airspeed_mps - math.hypot(*wind), 1.0)
    return scenario_from_mapping({
        "simulation": {"duration_s": duration_s or round(3.0 * length / ground + 200.0), "dt_s": 0.02,
                       "record_every": record_every},
        "uav": {"airspeed_mps": airspeed_mps, "bank_limit_deg": 30.0, "roll_time_constant_s": 0.3, "north_m": north,
                "east_m": east, "heading_deg": first if heading_deg is None else heading_deg},
        "wind": {"north_mps": wind[0], "east_mps": wind[1]},
        "path": path,
        "guidance": {"law": "smc-dubins"}})
