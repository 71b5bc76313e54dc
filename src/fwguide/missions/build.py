"""`[path] type = "mission"`: a mission file read, turned into a route and planned as a RoutePath
(with the mission's airspeed changes as its schedule and its skipped items as warnings)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from fwguide.missions.files import read_mission
from fwguide.missions.route import MissionRoute, mission_route
from fwguide.paths.route import RoutePath
from fwguide.paths.route_plan import Route, plan_route

if TYPE_CHECKING:
    from fwguide.scenario_paths import PathContext


def speed_schedule(route: Route, speed_changes: tuple[tuple[int, float], ...],
                   cruise_mps: float) -> tuple[tuple[float, float], ...]:
    """(arc m, airspeed m/s) pairs: the cruise from the start, then each change from where the
    route leaves the waypoint it follows (the start of the first piece of a later node)."""
    if not speed_changes:
        return ()
    start = float(route.curve.arc_m[0])
    schedule = [(start, cruise_mps)]
    for node, speed in speed_changes:
        later = [p.start_arc_m for p in route.pieces if p.node is not None and p.node > node]
        schedule.append((start if node < 0 else (later[0] if later else float(route.curve.arc_m[-1])), speed))
    return tuple(schedule)


def read_mission_route(file: str, context: PathContext) -> MissionRoute:
    return mission_route(read_mission(file), context.origin, context.turn_radius_m, context.airspeed_mps,
                         context.airspeed_range_mps)


def mission_path(file: str, turn_radius_m: float | None, loop: bool, context: PathContext) -> RoutePath:
    """The RoutePath of a mission file (ValueError, one line, naming the file and item). Without
    `turn_radius_m`, the default turn radius at the fastest airspeed the mission flies (its
    speed changes included)."""
    from dataclasses import replace

    radius = context.turn_radius_m if turn_radius_m is None else turn_radius_m
    mission = read_mission_route(file, replace(context, turn_radius_m=radius))
    fastest = max([context.airspeed_mps] + [speed for _, speed in mission.speed_changes])
    if turn_radius_m is None and fastest > context.airspeed_mps:
        radius = context.turn_radius_at(fastest)
        mission = read_mission_route(file, replace(context, turn_radius_m=radius))
    try:
        route = plan_route(list(mission.nodes), radius, loop)
    except ValueError as exc:
        raise ValueError(f"{file}: {exc}") from None
    return RoutePath(route, speed_schedule(route, mission.speed_changes, context.airspeed_mps), mission.warnings)
