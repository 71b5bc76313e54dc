"""A route as a QGroundControl `.plan`: waypoints as NAV_WAYPOINT, orbits as NAV_LOITER_TURNS,
airspeed changes as DO_CHANGE_SPEED, positions at full double precision (a round trip through
`files.read_mission` and `route.mission_route` gives the local positions back to ~1e-9 m)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from fwguide.maps import GeoOrigin
from fwguide.missions.route import DO_CHANGE_SPEED, LOITER_TURNS, NAV_WAYPOINT
from fwguide.paths.route_plan import RouteNode, RouteOrbit

FRAME_RELATIVE_ALT = 3  # MAV_FRAME_GLOBAL_RELATIVE_ALT
FIRMWARE_PX4, VEHICLE_FIXED_WING = 12, 1


def _item(sequence: int, command: int, params: list[float | None], altitude_m: float) -> dict[str, Any]:
    return {"AMSLAltAboveTerrain": None, "Altitude": altitude_m, "AltitudeMode": 1, "autoContinue": True,
            "command": command, "doJumpId": sequence, "frame": FRAME_RELATIVE_ALT, "params": params,
            "type": "SimpleItem"}


def plan_document(nodes: tuple[RouteNode, ...] | list[RouteNode], origin: GeoOrigin, altitude_m: float,
                  cruise_mps: float, speed_changes: tuple[tuple[int, float], ...] = ()) -> dict[str, Any]:
    """The .plan JSON object of a route about `origin` (also its planned home)."""
    lat, lon = origin.from_local([n.north_m for n in nodes], [n.east_m for n in nodes])
    changes: dict[int, list[float]] = {}
    for after, speed in speed_changes:
        changes.setdefault(after, []).append(speed)
    items: list[dict[str, Any]] = []

    def speed_items(node: int) -> None:
        for speed in changes.get(node, []):
            items.append(_item(len(items) + 1, DO_CHANGE_SPEED, [0.0, speed, -1.0, 0.0, 0.0, 0.0, 0.0], 0.0))

    speed_items(-1)
    for k, node in enumerate(nodes):
        position = [float(lat[k]), float(lon[k]), altitude_m]
        if isinstance(node, RouteOrbit):
            params: list[float | None] = [node.turns, 0.0, node.direction * node.radius_m, 0.0, *position]
            items.append(_item(len(items) + 1, LOITER_TURNS, params, altitude_m))
        else:
            items.append(_item(len(items) + 1, NAV_WAYPOINT, [0.0, 0.0, 0.0, None, *position], altitude_m))
        speed_items(k)
    return {
        "fileType": "Plan", "version": 1, "groundStation": "fwguide",
        "mission": {"version": 2, "firmwareType": FIRMWARE_PX4, "vehicleType": VEHICLE_FIXED_WING,
                    "cruiseSpeed": cruise_mps, "hoverSpeed": cruise_mps, "globalPlanAltitudeMode": 1,
                    "plannedHomePosition": [origin.lat_deg, origin.lon_deg, origin.height_m], "items": items},
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


def write_plan(target: Path, document: dict[str, Any]) -> None:
    target.write_text(json.dumps(document, indent=4, allow_nan=False) + "\n", encoding="utf-8")
