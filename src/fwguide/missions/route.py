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
from fwguide.scenario_ranges import MAX_LEG_M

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


MAX_DISTANCE_M = MAX_LEG_M
"""How far a mission's positions may lie from the origin: the local frame is the origin's tangent
plane, which folds over far beyond (and `GeoOrigin.from_local` holds 1e-9 m to here)."""
MAX_LOITER_RADIUS_M = 1e5


def mission_home(mission: MissionFile) -> tuple[tuple[float, float, float], str | None]:
    """Home (lat, lon, altitude) and a warning when it is not the planned one: a file without a
    home, or with a home of 0, 0 (an autopilot's "not set"), takes its first position as home."""
    if mission.home is not None and not (mission.home[0] == 0.0 and mission.home[1] == 0.0):
        lat, lon = _check_coordinates(mission.home[0], mission.home[1], f"{mission.source}: planned home")
        return (lat, lon, mission.home[2]), None
    for item in mission.items:
        if item.command in NAV_COMMANDS and _has_position(item):
            lat, lon = _check_coordinates(item.param(5), item.param(6), f"{mission.source}: {item.label}")
            why = "has no planned home" if mission.home is None else "has its home at 0, 0 (not set)"
            return (lat, lon, mission.home[2] if mission.home else 0.0), \
                f"{Path(mission.source).name}: {why}; its first position ({item.label}) is taken as home"
    raise MissionFileError(f"{mission.source}: has no planned home and no item with a position")


def mission_origin(mission: MissionFile, origin: GeoOrigin | None) -> GeoOrigin:
    """The scenario's origin, or else home (`mission_home`)."""
    if origin is not None:
        return origin
    (lat, lon, height), _ = mission_home(mission)
    return GeoOrigin(lat, lon, height)


def _distance_m(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Great-circle distance (haversine, mean earth radius): the check of MAX_DISTANCE_M."""
    lat1, lon1, lat2, lon2 = (math.radians(v) for v in (*a, *b))
    h = math.sin((lat2 - lat1) / 2) ** 2 + math.cos(lat1) * math.cos(lat2) * math.sin((lon2 - lon1) / 2) ** 2
    return 2.0 * 6_371_008.8 * math.asin(min(1.0, math.sqrt(h)))


def _check_coordinates(lat: float | None, lon: float | None, where: str) -> tuple[float, float]:
    if lat is None or lon is None:
        raise MissionFileError(f"{where}: has no coordinates (latitude and longitude)")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise MissionFileError(f"{where}: latitude {lat!r}, longitude {lon!r} are outside [-90, 90] x [-180, 180]")
    return lat, lon


def _local(lat: float, lon: float, origin: GeoOrigin, where: str) -> tuple[float, float]:
    distance = _distance_m((origin.lat_deg, origin.lon_deg), (lat, lon))
    if distance > MAX_DISTANCE_M:
        raise MissionFileError(f"{where}: {distance / 1000:.0f} km from the origin ({origin.lat_deg:.6f}, "
                               f"{origin.lon_deg:.6f}); at most {MAX_DISTANCE_M / 1000:.0f} km allowed (the local "
                               "frame is the origin's tangent plane)")
    north, east = origin.local(lat, lon)
    return float(north), float(east)


def _position(item: MissionItem, origin: GeoOrigin, source: str) -> tuple[float, float]:
    lat, lon = _check_coordinates(item.param(5), item.param(6), f"{source}: {item.label}")
    return _local(lat, lon, origin, f"{source}: {item.label}")


def _has_position(item: MissionItem) -> bool:
    lat, lon = item.param(5), item.param(6)
    return lat is not None and lon is not None and not (lat == 0.0 and lon == 0.0)


def _loiter(item: MissionItem, position: tuple[float, float], turn_radius_m: float, airspeed_mps: float,
            warnings: list[str], source: str) -> RouteOrbit:
    signed = item.param(3) or 0.0
    radius = abs(signed) if signed != 0.0 else turn_radius_m
    if radius > MAX_LOITER_RADIUS_M:
        raise MissionFileError(f"{source}: {item.label}: loiter radius {radius:.4g} m; at most "
                               f"{MAX_LOITER_RADIUS_M:g} m allowed")
    amount = item.param(1) or 0.0
    if item.command != LOITER_UNLIM and amount < 0.0:
        what = "turns" if item.command == LOITER_TURNS else "time"
        raise MissionFileError(f"{source}: {item.label}: loiter {what} {amount:g}; allowed: ≥ 0")
    if radius < turn_radius_m:
        warnings.append(f"{item.label}: loiter radius {radius:g} m is tighter than the turn radius "
                        f"{turn_radius_m:.4g} m; flown at the turn radius")
        radius = turn_radius_m
    if item.command == LOITER_UNLIM:
        turns = 1.0
    elif item.command == LOITER_TURNS:
        turns = amount
    else:
        turns = amount * airspeed_mps / (2.0 * math.pi * radius)
    if turns > 1000.0:
        raise MissionFileError(f"{source}: {item.label}: {turns:.4g} loiter turns; at most 1000 allowed")
    return RouteOrbit(position[0], position[1], radius, 1 if signed >= 0.0 else -1, turns)


def mission_route(mission: MissionFile, origin: GeoOrigin | None, turn_radius_m: float, airspeed_mps: float,
                  airspeed_range_mps: tuple[float, float] | None) -> MissionRoute:
    """The route of a mission's items (module docstring); MissionFileError names the item that
    cannot be flown."""
    source = mission.source
    frame = mission_origin(mission, origin)
    (home_lat, home_lon, _), home_warning = mission_home(mission)
    home = _local(home_lat, home_lon, frame, f"{source}: home")
    items = mission.items
    by_sequence: dict[int, int] = {}
    duplicates = []
    for index, item in enumerate(items):
        if item.sequence in by_sequence:
            duplicates.append(item.sequence)
        by_sequence.setdefault(item.sequence, index)
    nodes: list[RouteNode] = []
    speeds: list[tuple[int, float]] = []
    warnings: list[str] = [] if home_warning is None else [home_warning]
    if duplicates:
        warnings.append(f"{Path(source).name}: items numbered {', '.join(map(str, sorted(set(duplicates))[:10]))} more "
                        "than once; DO_JUMP goes to the first")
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
                    add(RoutePoint(*home))
                continue
            if command == RTL:
                add(RoutePoint(*home))
                if index < len(items):
                    warnings.append(f"{item.label}: the mission ends at home; the {len(items) - index} items after it "
                                    "are not flown")
                break
            if item.param(5) is None or item.param(6) is None:
                _check_coordinates(item.param(5), item.param(6), f"{source}: {item.label}")  # raises
            if not _has_position(item):
                # 0, 0 is MAVLink's "where the vehicle is": a loiter there, a waypoint not at all
                if command == NAV_WAYPOINT:
                    warnings.append(f"{item.label}: no position (0, 0: the current position); not flown")
                    continue
                last = nodes[-1] if nodes else RoutePoint(*home)
                position = (last.north_m, last.east_m)
            else:
                position = _position(item, frame, source)
            if altitude is None and item.param(7) is not None:
                altitude = float(item.param(7) or 0.0) - (mission.home[2] if item.frame == 0 and mission.home else 0.0)
            if command == NAV_WAYPOINT:
                add(RoutePoint(*position))
            else:
                add(_loiter(item, position, turn_radius_m, airspeed_mps, warnings, source))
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
    return MissionRoute(tuple(nodes), tuple(speeds), _once(warnings), frame, altitude)


def _once(warnings: list[str]) -> tuple[str, ...]:
    """Each warning once, in order, with how often it came (a DO_JUMP repeats its items')."""
    counts: dict[str, int] = {}
    for warning in warnings:
        counts[warning] = counts.get(warning, 0) + 1
    return tuple(w if n == 1 else f"{w} (×{n})" for w, n in counts.items())
