"""A flown track from a PX4 log, for scoring against a route (docs/flight-logs.md): over the span
where the position (`fwguide.flightlogs.poses.read_positions`), the velocity (`vehicle_local_position`
vx, vy) and the attitude (`vehicle_attitude`) are all logged, on a uniform grid at the positions'
median interval (a run's metrics assume one step; a uniformly sampled log's grid is its own
samples), each interpolated to it; the bank command from `vehicle_attitude_setpoint` (roll_body,
else the roll of q_d) within its own span. Also the mission legs in `position_setpoint_triplet` and
the log's mean wind (`wind_estimate`, or `wind`) and airspeed (`airspeed_validated`) over a span.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fwguide.flightlogs.poses import (AttitudeTrack, PositionTrack, euler_zyx, interpolate_positions,
                                      interpolate_quaternions, mean_or_none, read_attitude, read_positions)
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
    """The samples scored, arrays (N,) on a uniform grid: time since the log's start, geodetic
    position (lat_deg, lon_deg, h_m) (N, 3), ground velocity north/east, bank, and the bank
    command (NaN where not logged); and the longest interval between position samples that the
    grid bridged."""

    time_s: np.ndarray
    geodetic: np.ndarray
    ground_north_mps: np.ndarray
    ground_east_mps: np.ndarray
    bank_rad: np.ndarray
    bank_cmd_rad: np.ndarray
    largest_gap_s: float = 0.0

    def __len__(self) -> int:
        return int(self.time_s.size)


def _interp(time_s: np.ndarray, times: np.ndarray, values: np.ndarray) -> np.ndarray:
    return np.interp(time_s, times, values) if times.size > 1 else np.full(time_s.shape, float(values[0]))


def _bank_command(log: FlightLog) -> tuple[np.ndarray, np.ndarray] | None:
    """(times, roll commands) of `vehicle_attitude_setpoint`: roll_body where finite, else the
    roll of q_d; None without either."""
    if not log.has(SETPOINT_TOPIC):
        return None
    setpoint = log.topics[SETPOINT_TOPIC]
    values = np.asarray(setpoint.get("roll_body"), float) if setpoint.has("roll_body") else np.full(len(setpoint), np.nan)
    if all(setpoint.has(f"q_d[{k}]") for k in range(4)):
        q = np.stack([np.asarray(setpoint.get(f"q_d[{k}]"), float) for k in range(4)], axis=-1)
        good = ~np.isfinite(values) & np.all(np.isfinite(q), axis=1) & (np.linalg.norm(q, axis=1) > 0.5)
        if good.any():
            values[good] = euler_zyx(q[good] / np.linalg.norm(q[good], axis=1, keepdims=True))[2]
    ok = np.isfinite(values)
    return (setpoint.time_s[ok], values[ok]) if ok.any() else None


def flown_track(log: FlightLog, geoid_offset_m: float | None = None) -> FlownTrack:
    """The track scored (module docstring); LogError when fewer than 2 samples have all of it."""
    positions: PositionTrack = read_positions(log, 0.0 if geoid_offset_m is None else geoid_offset_m)
    attitude: AttitudeTrack = read_attitude(log)
    local = log.topic(LOCAL_TOPIC, "the ground velocity", ("vx", "vy"))
    velocity = np.stack([np.asarray(local.get("vx"), float), np.asarray(local.get("vy"), float)], axis=-1)
    finite = np.all(np.isfinite(velocity), axis=1) & (np.hypot(velocity[:, 0], velocity[:, 1]) <= MAX_GROUND_SPEED_MPS)
    if local.has("v_xy_valid"):
        finite &= np.asarray(local.get("v_xy_valid")).astype(bool)
    if not finite.any():
        raise LogError(f"{log.source}: {LOCAL_TOPIC} has no valid horizontal velocity (vx, vy)")
    v_time, velocity = local.time_s[finite], velocity[finite]
    low = max(positions.time_s[0], attitude.time_s[0], v_time[0])
    high = min(positions.time_s[-1], attitude.time_s[-1], v_time[-1])
    inside = positions.time_s[(positions.time_s >= low) & (positions.time_s <= high)]
    if inside.size < 2:
        raise LogError(f"{log.source}: fewer than 2 position samples where velocity and attitude are logged too")
    step = float(np.median(np.diff(inside)))
    count = int(round((inside[-1] - inside[0]) / step)) + 1
    if count > MAX_GRID_PER_SAMPLE * inside.size:
        gaps = np.diff(inside)
        at = int(np.argmax(gaps))
        raise LogError(f"{log.source}: its {inside.size} position samples cover {100 * inside.size / count:.1f} % of "
                       f"[{inside[0]!r}, {inside[-1]!r}] s at their median interval of {step!r} s (a gap of "
                       f"{gaps[at]:.3f} s after {inside[at]!r} s: a stray timestamp?); not scored")
    if count > MAX_SAMPLES:
        raise LogError(f"{log.source}: {count} samples at the positions' median interval of {step!r} s; at most "
                       f"{MAX_SAMPLES} are scored")
    time_s = np.linspace(inside[0], inside[-1], count)
    roll = euler_zyx(interpolate_quaternions(attitude, time_s))[2]
    command = np.full(time_s.shape, np.nan)
    logged = _bank_command(log)
    if logged is not None:
        within = (time_s >= logged[0][0]) & (time_s <= logged[0][-1])
        command[within] = _interp(time_s[within], *logged)
    return FlownTrack(time_s, interpolate_positions(positions, time_s), _interp(time_s, v_time, velocity[:, 0]),
                      _interp(time_s, v_time, velocity[:, 1]), roll, command, float(np.max(np.diff(inside))))


MAX_GROUND_SPEED_MPS = 300.0
"""Faster velocity samples are not a UAV's: dropped as invalid."""
MAX_GRID_PER_SAMPLE = 10
"""A log whose samples cover less than a tenth of its span (at their median interval) is refused."""
MAX_SAMPLES = 1_000_000
"""The most samples scored (14 h at 20 Hz; about 150 µs each, so ≈ 2.5 min)."""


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
    alt = float(home.get("alt")[k]) if home.has("alt") else 0.0
    alt = alt if math.isfinite(alt) and abs(alt) <= 1e4 else 0.0  # only the origin's height: metres do not matter
    return float(lat[k]), float(lon[k]), alt


def _within(topic_time_s: np.ndarray, span: tuple[float, float] | None) -> np.ndarray:
    return np.ones(topic_time_s.shape, bool) if span is None else (topic_time_s >= span[0]) & (topic_time_s <= span[1])


def log_wind(log: FlightLog, span: tuple[float, float] | None = None) -> tuple[float | None, float | None]:
    """The mean estimated wind (towards north, towards east) m/s within `span` (s), or (None, None)."""
    for name in ("wind_estimate", "wind"):
        if log.has(name):
            topic = log.topics[name]
            if topic.has("windspeed_north") and topic.has("windspeed_east"):
                keep = _within(topic.time_s, span)
                return (mean_or_none(np.asarray(topic.get("windspeed_north"), float)[keep]),
                        mean_or_none(np.asarray(topic.get("windspeed_east"), float)[keep]))
    return None, None


def log_airspeed(log: FlightLog, span: tuple[float, float] | None = None) -> float | None:
    """The mean true airspeed (m/s, samples > 0) of `airspeed_validated` within `span`, or None."""
    if not log.has("airspeed_validated") or not log.topics["airspeed_validated"].has("true_airspeed_m_s"):
        return None
    topic = log.topics["airspeed_validated"]
    speed = np.asarray(topic.get("true_airspeed_m_s"), float)[_within(topic.time_s, span)]
    return mean_or_none(speed[np.isfinite(speed) & (speed > 0.0)])
