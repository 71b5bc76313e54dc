"""A mission's items as a route to fly (docs/missions.md has the table):

- NAV_WAYPOINT (16): a waypoint.
- NAV_LOITER_UNLIM (17): an orbit held for one turn; the mission ends there (it never leaves).
- NAV_LOITER_TURNS (18): an orbit of param1 turns; NAV_LOITER_TIME (19): param1 seconds, flown as
  param1·v_a/(2π·R) turns at the cruise airspeed. Radius |param3| (0: the turn radius), clockwise
  for param3 ≥ 0, counter-clockwise below; a radius tighter than the turn radius is flown at it.
- NAV_RETURN_TO_LAUNCH (20): a waypoint at home; the mission ends there.
- NAV_TAKEOFF (22): the start. Its position (when it has one) is the route's first waypoint.
- DO_JUMP (177): back to the item whose sequence number is param1, param2 more times (each jump's
  count holds for the whole mission, as in ArduPilot); a repeat of −1 (for ever) counts one pass:
  the mission ends at the jump.
- DO_CHANGE_SPEED (178): param2 m/s (param1 0 airspeed or 1 ground speed, both flown as the
  airspeed command) from the waypoint reached before it, where [uav] has an airspeed range;
  otherwise skipped with a warning.
- Every other item is skipped and listed in one warning.

Horizontal positions only: the route is flown at [uav] altitude_m (the kinematic plant holds its
altitude); latitude and longitude become local metres about the origin (`GeoOrigin.local`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from fwguide.maps import GeoOrigin
from fwguide.missions.files import MAX_ITEMS, MissionFile, MissionFileError, MissionItem
from fwguide.paths.route_plan import RouteNode, RouteOrbit, RoutePoint

NAV_WAYPOINT, LOITER_UNLIM, LOITER_TURNS, LOITER_TIME, RTL, TAKEOFF = 16, 17, 18, 19, 20, 22
DO_JUMP, DO_CHANGE_SPEED = 177, 178
NAV_COMMANDS = (NAV_WAYPOINT, LOITER_UNLIM, LOITER_TURNS, LOITER_TIME, RTL, TAKEOFF)


@dataclass(frozen=True)
class MissionRoute:
    nodes: tuple[RouteNode, ...]
    speed_changes: tuple[tuple[int, float], ...]
    """(node, airspeed m/s): the airspeed from node `node` on (−1: from the start)."""
    warnings: tuple[str, ...]
    origin: GeoOrigin
    altitude_m: float | None
    """The first waypoint's altitude above home, if the file gives it."""


def mission_origin(mission: MissionFile, origin: GeoOrigin | None) -> GeoOrigin:
    """The scenario's origin, or else the planned home."""
    if origin is not None:
        return origin
    if mission.home is None:
        raise MissionFileError(f"{mission.source}: has no planned home and the scenario sets no origin; set [simulation] "
                               "origin_lat_deg and origin_lon_deg")
    lat, lon, height = mission.home
    _check_coordinates(lat, lon, f"{mission.source}: planned home")
    return GeoOrigin(lat, lon, height)


def _check_coordinates(lat: float | None, lon: float | None, where: str) -> tuple[float, float]:
    if lat is None or lon is None:
        raise MissionFileError(f"{where}: has no coordinates (latitude and longitude)")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise MissionFileError(f"{where}: latitude {lat!r}, longitude {lon!r} are outside [-90, 90] x [-180, 180]")
    return lat, lon


def _position(item: MissionItem, origin: GeoOrigin, source: str) -> tuple[float, float]:
    lat, lon = _check_coordinates(item.param(5), item.param(6), f"{source}: {item.label}")
    north, east = origin.local(lat, lon)
    return float(north), float(east)


def _has_position(item: MissionItem) -> bool:
    lat, lon = item.param(5), item.param(6)
    return lat is not None and lon is not None and not (lat == 0.0 and lon == 0.0)


def _loiter(item: MissionItem, position: tuple[float, float], turn_radius_m: float, airspeed_mps: float,
            warnings: list[str]) -> RouteOrbit:
    signed = item.param(3) or 0.0
    radius = abs(signed) if signed != 0.0 else turn_radius_m
    if radius < turn_radius_m:
        warnings.append(f"{item.label}: loiter radius {radius:g} m is tighter than the turn radius "
                        f"{turn_radius_m:.4g} m; flown at the turn radius")
        radius = turn_radius_m
    if item.command == LOITER_UNLIM:
        turns = 1.0
    elif item.command == LOITER_TURNS:
        turns = max(item.param(1) or 0.0, 0.0)
    else:
        turns = max(item.param(1) or 0.0, 0.0) * airspeed_mps / (2.0 * math.pi * radius)
    if turns > 1000.0:
        raise MissionFileError(f"{item.label}: {turns:.4g} loiter turns; at most 1000 allowed")
    return RouteOrbit(position[0], position[1], radius, 1 if signed >= 0.0 else -1, turns)


def mission_route(mission: MissionFile, origin: GeoOrigin | None, turn_radius_m: float, airspeed_mps: float,
                  airspeed_range_mps: tuple[float, float] | None) -> MissionRoute:
    """The route of a mission's items (module docstring); MissionFileError names the item that
    cannot be flown."""
    source = mission.source
    frame = mission_origin(mission, origin)
    items = mission.items
    by_sequence: dict[int, int] = {}
    for index, item in enumerate(items):
        by_sequence.setdefault(item.sequence, index)
    nodes: list[RouteNode] = []
    speeds: list[tuple[int, float]] = []
    warnings: list[str] = []
    skipped: list[str] = list(mission.skipped)
    jumps_left: dict[int, int] = {}
    altitude = None
    index = 0

    def add(node: RouteNode) -> None:
        # Consecutive waypoints at one place are one (a takeoff at the first waypoint).
        last = nodes[-1] if nodes else None
        if isinstance(node, RoutePoint) and isinstance(last, RoutePoint) and \
                math.hypot(node.north_m - last.north_m, node.east_m - last.east_m) < 1e-6:
            return
        nodes.append(node)

    steps = 0
    while index < len(items):
        steps += 1
        if steps > 10 * MAX_ITEMS:
            raise MissionFileError(f"{source}: the DO_JUMPs expand to more than {10 * MAX_ITEMS} items")
        item = items[index]
        index += 1
        command = item.command
        if command in NAV_COMMANDS:
            if len(nodes) >= MAX_ITEMS:
                raise MissionFileError(f"{source}: the DO_JUMPs expand to more than {MAX_ITEMS} waypoints")
            if command == TAKEOFF:
                if nodes:
                    warnings.append(f"{item.label}: a takeoff after the start is flown as a waypoint")
                if _has_position(item):
                    add(RoutePoint(*_position(item, frame, source)))
                elif not nodes:
                    home = (0.0, 0.0) if mission.home is None else tuple(float(v) for v in frame.local(*mission.home[:2]))
                    add(RoutePoint(*home))
                continue
            if command == RTL:
                home = (0.0, 0.0) if mission.home is None else tuple(float(v) for v in frame.local(*mission.home[:2]))
                add(RoutePoint(*home))
                if index < len(items):
                    warnings.append(f"{item.label}: the mission ends at home; the {len(items) - index} items after it "
                                    "are not flown")
                break
            position = _position(item, frame, source)
            if altitude is None and item.param(7) is not None:
                altitude = float(item.param(7) or 0.0) - (mission.home[2] if item.frame == 0 and mission.home else 0.0)
            if command == NAV_WAYPOINT:
                add(RoutePoint(*position))
            else:
                add(_loiter(item, position, turn_radius_m, airspeed_mps, warnings))
                if command == LOITER_UNLIM:
                    if index < len(items):
                        warnings.append(f"{item.label}: the mission loiters there for ever (flown: one turn); the "
                                        f"{len(items) - index} items after it are not flown")
                    break
        elif command == DO_JUMP:
            target = item.param(1)
            repeat = item.param(2)
            if target is None or not float(target).is_integer() or int(target) not in by_sequence:
                raise MissionFileError(f"{source}: {item.label}: jump target {target!r} is not an item of the mission")
            if repeat is None or not float(repeat).is_integer() or repeat < -1:
                raise MissionFileError(f"{source}: {item.label}: repeat {repeat!r}; allowed -1 (for ever) or a count ≥ 0")
            if repeat == -1:
                warnings.append(f"{item.label}: repeats for ever; one pass is flown and the mission ends at the jump")
                break
            # each jump keeps its count for the whole mission, as the autopilots do (ArduPilot's
            # AP_Mission): an inner loop met again on an outer pass is not repeated again
            left = jumps_left.setdefault(index - 1, int(repeat))
            if left > 0:
                jumps_left[index - 1] = left - 1
                index = by_sequence[int(target)]
        elif command == DO_CHANGE_SPEED:
            speed = item.param(2)
            kind = item.param(1) or 0.0
            if speed is None or speed <= 0.0 or kind not in (0.0, 1.0):
                warnings.append(f"{item.label}: no airspeed to set (speed type {kind:g}, speed {speed}); skipped")
            elif airspeed_range_mps is None:
                warnings.append(f"{item.label}: {speed:g} m/s skipped: [uav] has no airspeed range "
                                "(min_airspeed_mps, max_airspeed_mps)")
            else:
                low, high = airspeed_range_mps
                flown = min(max(speed, low), high)
                if flown != speed:
                    warnings.append(f"{item.label}: {speed:g} m/s is outside the airspeed range [{low:g}, {high:g}] m/s; "
                                    f"flown at {flown:g}")
                speeds.append((len(nodes) - 1, flown))
        else:
            skipped.append(f"{item.sequence} ({item.name})")
    if skipped:
        # the file's name, not its path: a run's warnings do not depend on where it was checked out
        warnings.append(f"{Path(source).name}: skipped {len(skipped)} item{'s' if len(skipped) > 1 else ''} fwguide "
                        "does not fly: "
                        + ", ".join(skipped[:20]) + (" …" if len(skipped) > 20 else ""))
    if len(nodes) < 2 and not (nodes and isinstance(nodes[0], RouteOrbit)):
        raise MissionFileError(f"{source}: fewer than 2 waypoints to fly")
    return MissionRoute(tuple(nodes), tuple(speeds), tuple(warnings), frame, altitude)
