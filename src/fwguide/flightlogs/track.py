"""A flown track from a PX4 log, for scoring against a route (docs/flight-logs.md): the position
samples of `fwguide.flightlogs.poses.read_positions` within the span where the velocity
(`vehicle_local_position` vx, vy) and attitude (`vehicle_attitude`) are logged too, each of those
interpolated to the positions' times; the bank command from `vehicle_attitude_setpoint` (roll_body,
or the roll of q_d) where logged. Also the mission legs in `position_setpoint_triplet` and the
log's wind (`wind_estimate`, or `wind` in PX4 ≥ 1.15) and airspeed (`airspeed_validated`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fwguide.flightlogs.poses import (AttitudeTrack, PositionTrack, euler_zyx, interpolate_quaternions, mean_or_none,
                                      read_attitude, read_positions)
from fwguide.flightlogs.ulog import FlightLog, LogError

LOCAL_TOPIC = "vehicle_local_position"
SETPOINT_TOPIC = "vehicle_attitude_setpoint"
TRIPLET_TOPIC = "position_setpoint_triplet"
POSITION_SETPOINT_TYPES = (0, 2, 3, 4)
"""position_setpoint types that are places to fly to: POSITION, LOITER, TAKEOFF, LAND."""
SAME_WAYPOINT_M = 1.0
"""Consecutive setpoints closer than this are one waypoint (a takeoff, loiter and land at one spot)."""


@dataclass(frozen=True)
class FlownTrack:
    """The samples scored, arrays (N,): time since the log's start, geodetic position
    (lat_deg, lon_deg, h_m) (N, 3), ground velocity north/east, bank, and the bank command (NaN
    where not logged)."""

    time_s: np.ndarray
    geodetic: np.ndarray
    ground_north_mps: np.ndarray
    ground_east_mps: np.ndarray
    bank_rad: np.ndarray
    bank_cmd_rad: np.ndarray

    def __len__(self) -> int:
        return int(self.time_s.size)


def _interp(time_s: np.ndarray, times: np.ndarray, values: np.ndarray) -> np.ndarray:
    return np.interp(time_s, times, values) if times.size > 1 else np.full(time_s.shape, float(values[0]))


def flown_track(log: FlightLog, geoid_offset_m: float | None = None) -> FlownTrack:
    """The track scored (module docstring); LogError when fewer than 2 samples have all of it."""
    positions: PositionTrack = read_positions(log, 0.0 if geoid_offset_m is None else geoid_offset_m)
    attitude: AttitudeTrack = read_attitude(log)
    local = log.topic(LOCAL_TOPIC, "the ground velocity", ("vx", "vy"))
    velocity = np.stack([np.asarray(local.get("vx"), float), np.asarray(local.get("vy"), float)], axis=-1)
    finite = np.all(np.isfinite(velocity), axis=1)
    if local.has("v_xy_valid"):
        finite &= np.asarray(local.get("v_xy_valid")).astype(bool)
    if not finite.any():
        raise LogError(f"{log.source}: {LOCAL_TOPIC} has no valid horizontal velocity (vx, vy)")
    v_time, velocity = local.time_s[finite], velocity[finite]
    low = max(positions.time_s[0], attitude.time_s[0], v_time[0])
    high = min(positions.time_s[-1], attitude.time_s[-1], v_time[-1])
    keep = (positions.time_s >= low) & (positions.time_s <= high)
    time_s = positions.time_s[keep]
    if time_s.size < 2:
        raise LogError(f"{log.source}: fewer than 2 position samples where velocity and attitude are logged too")
    roll = euler_zyx(interpolate_quaternions(attitude, time_s))[2]
    command = np.full(time_s.shape, np.nan)
    if log.has(SETPOINT_TOPIC):
        setpoint = log.topics[SETPOINT_TOPIC]
        if setpoint.has("roll_body"):
            values = np.asarray(setpoint.get("roll_body"), float)
        elif all(setpoint.has(f"q_d[{k}]") for k in range(4)):
            q = np.stack([np.asarray(setpoint.get(f"q_d[{k}]"), float) for k in range(4)], axis=-1)
            good = np.all(np.isfinite(q), axis=1) & (np.linalg.norm(q, axis=1) > 0.5)
            values = np.full(q.shape[0], np.nan)
            if good.any():
                values[good] = euler_zyx(q[good] / np.linalg.norm(q[good], axis=1, keepdims=True))[2]
        else:
            values = np.full(len(setpoint), np.nan)
        ok = np.isfinite(values)
        if ok.any():
            inside = (time_s >= setpoint.time_s[ok][0]) & (time_s <= setpoint.time_s[ok][-1])
            command[inside] = _interp(time_s[inside], setpoint.time_s[ok], values[ok])
    return FlownTrack(time_s, positions.geodetic[keep], _interp(time_s, v_time, velocity[:, 0]),
                      _interp(time_s, v_time, velocity[:, 1]), roll, command)


def setpoint_waypoints(log: FlightLog) -> list[tuple[float, float, float]]:
    """The distinct `current` setpoints the vehicle was sent to, in order: (lat_deg, lon_deg, alt_m AMSL)."""
    triplet = log.topic(TRIPLET_TOPIC, "the mission's legs (or give --mission)",
                        ("current.lat", "current.lon", "current.valid"))
    lat = np.asarray(triplet.get("current.lat"), float)
    lon = np.asarray(triplet.get("current.lon"), float)
    alt = np.asarray(triplet.get("current.alt"), float) if triplet.has("current.alt") else np.zeros(lat.size)
    valid = np.asarray(triplet.get("current.valid")).astype(bool) & np.isfinite(lat) & np.isfinite(lon)
    valid &= (np.abs(lat) <= 90.0) & (np.abs(lon) <= 360.0) & ~((lat == 0.0) & (lon == 0.0))
    if triplet.has("current.type"):
        valid &= np.isin(np.asarray(triplet.get("current.type")), POSITION_SETPOINT_TYPES)
    points: list[tuple[float, float, float]] = []
    for k in np.flatnonzero(valid):
        here = (float(lat[k]), float(lon[k]), float(alt[k]) if math.isfinite(alt[k]) else 0.0)
        if points and _distance_m(points[-1], here) < SAME_WAYPOINT_M:
            continue
        points.append(here)
    return points


def _distance_m(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    import pymap3d

    north, east, _ = pymap3d.geodetic2ned(b[0], b[1], 0.0, a[0], a[1], 0.0)
    return float(math.hypot(north, east))


def log_home(log: FlightLog) -> tuple[float, float, float] | None:
    """The log's home (lat_deg, lon_deg, alt_m AMSL): its last valid `home_position`, if any."""
    if not log.has("home_position"):
        return None
    home = log.topics["home_position"]
    if not (home.has("lat") and home.has("lon")):
        return None
    lat, lon = np.asarray(home.get("lat"), float), np.asarray(home.get("lon"), float)
    ok = np.isfinite(lat) & np.isfinite(lon) & (np.abs(lat) <= 90.0) & ~((lat == 0.0) & (lon == 0.0))
    if home.has("valid_hpos"):
        ok &= np.asarray(home.get("valid_hpos")).astype(bool)
    if not ok.any():
        return None
    k = int(np.flatnonzero(ok)[-1])
    alt = float(home.get("alt")[k]) if home.has("alt") and math.isfinite(float(home.get("alt")[k])) else 0.0
    return float(lat[k]), float(lon[k]), alt


def log_wind(log: FlightLog) -> tuple[float | None, float | None]:
    """The mean estimated wind (towards north, towards east) m/s, or (None, None)."""
    for name in ("wind_estimate", "wind"):
        if log.has(name):
            topic = log.topics[name]
            if topic.has("windspeed_north") and topic.has("windspeed_east"):
                return mean_or_none(topic.get("windspeed_north")), mean_or_none(topic.get("windspeed_east"))
    return None, None


def log_airspeed(log: FlightLog) -> float | None:
    """The mean true airspeed (m/s, samples > 0) of `airspeed_validated`, or None."""
    if not log.has("airspeed_validated") or not log.topics["airspeed_validated"].has("true_airspeed_m_s"):
        return None
    speed = np.asarray(log.topics["airspeed_validated"].get("true_airspeed_m_s"), float)
    return mean_or_none(speed[np.isfinite(speed) & (speed > 0.0)])
