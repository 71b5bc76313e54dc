"""A fwguide flight written as a PX4 log (ULog): what `fwguide score` and `fwguide geolocate LOG`
read, for testing them on fixed-wing flights with a gimbal and for replaying a simulation in PX4's
tools (Flight Review, PlotJuggler).

Each recorded sample of the run's trace becomes one sample of each topic (a trace recorded every
step logs every step). The local frame is put on the map as the missions put their waypoints
(`GeoOrigin.from_local`: the ground point below the UAV, its height the origin's plus the
altitude); `fwguide score` reads it back with `GeoOrigin.local` to ~1e-9 m. Topics:
vehicle_global_position (lat, lon, alt = alt_ellipsoid), vehicle_local_position (x, y in PX4's map
projection about the origin, z, vx, vy, heading; the origin as its global reference), vehicle_attitude (q of yaw = heading, pitch 0, roll
= bank), vehicle_attitude_setpoint (roll_body = the bank command, and q_d), airspeed_validated,
wind_estimate, position_setpoint_triplet (one sample per route node) and, with an aim point,
gimbal_device_attitude_status: a two-axis gimbal on the airframe pointed at the aim point,
logged levelled in the earth frame (flags YAW_LOCK | YAW_IN_EARTH_FRAME) or the heading frame
(YAW_IN_VEHICLE_FRAME).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fwguide.flightlogs.poses import (YAW_IN_EARTH_FRAME, YAW_IN_VEHICLE_FRAME, YAW_LOCK, px4_project,
                                      quaternion_from_euler, quaternion_multiply)
from fwguide.flightlogs.write import write_ulog
from fwguide.maps import GeoOrigin
from fwguide.paths.route_plan import RouteNode
from fwguide.rotations import camera_to_ned
from fwguide.sim.engine import SimulationResult

START_US = 1_766_000_000_000_000
"""The logs' start (a fixed boot-to-epoch offset, so that a log is reproducible byte for byte)."""


def _quaternion_fields(prefix: str, q: np.ndarray) -> dict[str, np.ndarray]:
    return {f"{prefix}[{k}]": q[:, k] for k in range(4)}


def _matrix_quaternion(matrices: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(matrices).as_quat()[:, [3, 0, 1, 2]]


def flight_topics(result: SimulationResult, origin: GeoOrigin, uav: int = 0, wind_mps: tuple[float, float] = (0.0, 0.0),
                  nodes: tuple[RouteNode, ...] = (), aim_ned: np.ndarray | None = None,
                  gimbal_frame: str = "earth") -> dict[str, tuple[np.ndarray, dict[str, np.ndarray]]]:
    """The topics of one UAV's recorded trace (module docstring). `aim_ned`: the point (north,
    east, down) in the local frame the gimbal points at."""
    trace = result.trace
    if trace is None:
        raise ValueError("the run has no recorded trace (fly it with record=True)")
    time_s = trace.time_s

    def column(name: str) -> np.ndarray:
        return trace.column(name, uav)

    north, east, altitude = column("north_m"), column("east_m"), column("altitude_m")
    heading, bank, command = column("heading_rad"), column("bank_rad"), column("bank_cmd_rad")
    course, ground_speed = column("course_rad"), column("ground_speed_mps")
    lat, lon = origin.from_local(north, east)
    height = origin.height_m + altitude
    # PX4's local frame is its own map projection about the reference, not the tangent plane
    local_x, local_y = px4_project(lat, lon, origin.lat_deg, origin.lon_deg)
    attitude = quaternion_from_euler(heading, 0.0, bank)
    topics: dict[str, tuple[np.ndarray, dict[str, np.ndarray]]] = {
        "vehicle_global_position": (time_s, {"lat": lat, "lon": lon, "alt": height, "alt_ellipsoid": height}),
        "vehicle_local_position": (time_s, {
            "x": local_x, "y": local_y, "z": -altitude, "vx": ground_speed * np.cos(course),
            "vy": ground_speed * np.sin(course), "heading": heading, "ref_lat": np.full(time_s.shape, origin.lat_deg),
            "ref_lon": np.full(time_s.shape, origin.lon_deg), "ref_alt": np.full(time_s.shape, origin.height_m),
            "xy_valid": np.ones(time_s.shape), "v_xy_valid": np.ones(time_s.shape),
            "xy_global": np.ones(time_s.shape), "z_global": np.ones(time_s.shape)}),
        "vehicle_attitude": (time_s, _quaternion_fields("q", attitude)),
        "vehicle_attitude_setpoint": (time_s, {"roll_body": command, "yaw_body": heading,
                                               **_quaternion_fields("q_d", quaternion_from_euler(heading, 0.0, command))}),
        "airspeed_validated": (time_s, {"true_airspeed_m_s": column("airspeed_mps")}),
        "wind_estimate": (time_s, {"windspeed_north": np.full(time_s.shape, wind_mps[0]),
                                   "windspeed_east": np.full(time_s.shape, wind_mps[1])}),
        "home_position": (time_s[:1], {"lat": np.array([origin.lat_deg]), "lon": np.array([origin.lon_deg]),
                                       "alt": np.array([origin.height_m]), "valid_hpos": np.ones(1)}),
    }
    if nodes:
        node_lat, node_lon = origin.from_local([n.north_m for n in nodes], [n.east_m for n in nodes])
        # one setpoint per node, spread over the flight (their times do not matter to the legs)
        times = np.linspace(time_s[0], time_s[-1], len(nodes))
        topics["position_setpoint_triplet"] = (times, {"current.lat": node_lat, "current.lon": node_lon,
                                                       "current.alt": np.full(len(nodes), float(height[0])),
                                                       "current.valid": np.ones(len(nodes)),
                                                       "current.type": np.zeros(len(nodes))})
    if aim_ned is not None:
        topics["gimbal_device_attitude_status"] = (time_s, _gimbal_fields(north, east, altitude, heading, bank,
                                                                          np.asarray(aim_ned, float), gimbal_frame))
    return topics


def _gimbal_fields(north: np.ndarray, east: np.ndarray, altitude: np.ndarray, heading: np.ndarray, bank: np.ndarray,
                   aim_ned: np.ndarray, frame: str) -> dict[str, np.ndarray]:
    """A pan-tilt gimbal on the airframe pointed at `aim_ned`, logged levelled in `frame`."""
    from fwguide.sensing.gimbal import Gimbal

    line_of_sight = np.stack([aim_ned[0] - north, aim_ned[1] - east, aim_ned[2] + altitude], axis=-1)
    pan, tilt = Gimbal().ideal_angles(bank, 0.0, heading, line_of_sight, np.zeros(north.shape))
    levelled = _matrix_quaternion(camera_to_ned(bank, 0.0, heading, pan, tilt))
    if frame == "earth":
        flags = YAW_LOCK | YAW_IN_EARTH_FRAME
    elif frame == "heading":
        levelled = quaternion_multiply(quaternion_from_euler(-heading, 0.0, 0.0), levelled)
        flags = YAW_IN_VEHICLE_FRAME
    else:
        raise ValueError(f"gimbal_frame = {frame!r}: must be earth or heading")
    return {"device_flags": np.full(north.shape, flags), **_quaternion_fields("q", levelled)}


def write_flight_log(target: str | Path, result: SimulationResult, origin: GeoOrigin, uav: int = 0,
                     wind_mps: tuple[float, float] = (0.0, 0.0), nodes: tuple[RouteNode, ...] = (),
                     aim_ned: np.ndarray | None = None, gimbal_frame: str = "earth") -> Path:
    """`flight_topics` as a ULog file, atomically."""
    return write_ulog(target, START_US, flight_topics(result, origin, uav, wind_mps, nodes, aim_ned, gimbal_frame))
