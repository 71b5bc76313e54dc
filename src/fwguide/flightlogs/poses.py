"""A log's UAV and gimbal attitude at given times (docs/flight-logs.md has the table).

- Position: `vehicle_global_position` (lat, lon, `alt_ellipsoid`; a log with AMSL heights only,
  `alt`, needs the geoid height N: h = H + N), or else `vehicle_local_position` with its global
  reference (`xy_global` and `z_global` set; ref_lat, ref_lon, AMSL ref_alt, so N is needed too):
  (x, y) through PX4's own map projection (`px4_reproject`), the height ref_alt − z + N.
- Attitude: `vehicle_attitude` q, the rotation from the FRD body to NED (w, x, y, z).
- Gimbal: `gimbal_device_attitude_status` q, the camera's rotation from a frame levelled to the
  horizon; its yaw is absolute (earth frame) or from the vehicle's heading, per the flags: MAVLink's
  YAW_IN_VEHICLE_FRAME (32) or YAW_IN_EARTH_FRAME (64), else (older gimbals) YAW_LOCK (16) means the
  earth frame and its absence the heading frame. A log whose gimbal switched frames is taken in the
  earth frame throughout (its heading-frame samples turned by the vehicle's yaw at their time).
- Time alignment: each topic is interpolated to the wanted times between its two neighbouring
  samples, linearly for positions (latitude, longitude, height) and by spherical linear
  interpolation (slerp) for attitudes. A time outside a topic's logged span is an error, never an
  extrapolation.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fwguide.flightlogs.ulog import FlightLog, LogError, Topic
from fwguide.sensing.camera import CameraAttitude

YAW_LOCK, YAW_IN_VEHICLE_FRAME, YAW_IN_EARTH_FRAME = 16, 32, 64
POSITION_TOPIC = "vehicle_global_position"
LOCAL_TOPIC = "vehicle_local_position"
ATTITUDE_TOPIC = "vehicle_attitude"
GIMBAL_TOPIC = "gimbal_device_attitude_status"
QUATERNION = ("q[0]", "q[1]", "q[2]", "q[3]")


@dataclass(frozen=True)
class PositionTrack:
    """Geodetic positions (lat_deg, lon_deg, ellipsoidal h_m) (N, 3) at time_s (N,)."""

    time_s: np.ndarray
    geodetic: np.ndarray
    source: str
    """The topic they came from."""


@dataclass(frozen=True)
class AttitudeTrack:
    """Unit quaternions (w, x, y, z) (N, 4) at time_s (N,)."""

    time_s: np.ndarray
    quaternion: np.ndarray
    source: str


@dataclass(frozen=True)
class GimbalTrack:
    attitude: AttitudeTrack
    frame: str
    """earth | heading (the levelled frame its yaw is in) | body (relative to the airframe)."""
    note: str | None = None
    """Why the frame may be wrong (a frame read from YAW_LOCK alone), for the user."""


def _finite_rows(topic: Topic, names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    values = np.stack([np.asarray(topic.get(n), dtype=float) for n in names], axis=-1)
    keep = np.all(np.isfinite(values), axis=1)
    return topic.time_s[keep], values[keep]


def _distinct_times(time_s: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One sample per time (the last logged), so interpolation brackets are never empty."""
    last = np.append(np.diff(time_s) > 0, True)
    return time_s[last], values[last]


def read_positions(log: FlightLog, geoid_offset_m: float | None = None) -> PositionTrack:
    """The UAV's geodetic track (module docstring)."""
    if log.has(POSITION_TOPIC):
        topic = log.topic(POSITION_TOPIC, "the UAV's position", ("lat", "lon"))
        ellipsoidal = topic.has("alt_ellipsoid") and np.isfinite(np.asarray(topic.get("alt_ellipsoid"), float)).any()
        if ellipsoidal:
            time_s, values = _finite_rows(topic, ("lat", "lon", "alt_ellipsoid"))
        else:
            if not topic.has("alt"):
                raise LogError(f"{log.source}: topic {POSITION_TOPIC!r} has neither 'alt_ellipsoid' nor 'alt'")
            if geoid_offset_m is None:
                why = "no finite 'alt_ellipsoid'" if topic.has("alt_ellipsoid") else "no 'alt_ellipsoid'"
                raise LogError(f"{log.source}: {POSITION_TOPIC} has AMSL heights only ('alt', {why}); "
                               "give --geoid-offset-m, the geoid's height above the WGS-84 ellipsoid there")
            time_s, values = _finite_rows(topic, ("lat", "lon", "alt"))
            values[:, 2] += geoid_offset_m
        valid = _plausible(values[:, 0], values[:, 1], values[:, 2])
        time_s, values = time_s[valid], values[valid]
        if time_s.size == 0:
            raise LogError(f"{log.source}: no global position: {POSITION_TOPIC} has no valid fix")
        time_s, values = _distinct_times(time_s, values)
        return PositionTrack(time_s, values, POSITION_TOPIC)
    return _local_positions(log, geoid_offset_m)


MAX_LOCAL_M = 1e6
"""The largest local coordinate read (PX4's local frame is for a flight's area, not a continent)."""
MAX_HEIGHT_M = 1e5


def _plausible(lat_deg: np.ndarray, lon_deg: np.ndarray, height_m: np.ndarray) -> np.ndarray:
    """Positions that can be a fix: latitude within ±90°, longitude ±360°, not 0, 0 (PX4's "no
    fix"), height within ±1e5 m."""
    return ((np.abs(lat_deg) <= 90.0) & (np.abs(lon_deg) <= 360.0) & ~((lat_deg == 0.0) & (lon_deg == 0.0))
            & (np.abs(height_m) <= MAX_HEIGHT_M))


def _local_positions(log: FlightLog, geoid_offset_m: float | None) -> PositionTrack:
    no_global = f"{log.source}: no global position: {POSITION_TOPIC} is not logged"
    if not log.has(LOCAL_TOPIC):
        raise LogError(f"{no_global}, nor {LOCAL_TOPIC}")
    topic = log.topic(LOCAL_TOPIC, "the UAV's position", ("x", "y", "z", "ref_lat", "ref_lon", "ref_alt"))
    flags = [np.asarray(topic.get(n)).astype(bool) if topic.has(n) else np.zeros(len(topic), bool)
             for n in ("xy_global", "z_global")]
    referenced = flags[0] & flags[1]
    if not referenced.any():
        raise LogError(f"{no_global} and {LOCAL_TOPIC} has no global reference (xy_global, z_global unset)")
    if geoid_offset_m is None:
        raise LogError(f"{log.source}: {LOCAL_TOPIC}'s reference height is AMSL (ref_alt); give --geoid-offset-m, "
                       "the geoid's height above the WGS-84 ellipsoid there")
    names = ("x", "y", "z", "ref_lat", "ref_lon", "ref_alt")
    values = np.stack([np.asarray(topic.get(n), dtype=float) for n in names], axis=-1)
    keep = referenced & np.all(np.isfinite(values), axis=1)
    keep &= _plausible(values[:, 3], values[:, 4], values[:, 5]) & np.all(np.abs(values[:, :3]) <= MAX_LOCAL_M, axis=1)
    if not keep.any():
        raise LogError(f"{no_global} and {LOCAL_TOPIC} has no finite sample with its global reference set")
    time_s, v = topic.time_s[keep], values[keep]
    lat, lon = px4_reproject(v[:, 0], v[:, 1], v[:, 3], v[:, 4])
    height = v[:, 5] - v[:, 2] + geoid_offset_m
    time_s, geodetic = _distinct_times(time_s, np.stack([lat, lon, height], axis=-1))
    return PositionTrack(time_s, geodetic, LOCAL_TOPIC)


PX4_EARTH_RADIUS_M = 6371000.0
"""The sphere of PX4's map projection (lib/geo: CONSTANTS_RADIUS_OF_EARTH)."""


def px4_reproject(north_m: ArrayLike, east_m: ArrayLike, ref_lat_deg: ArrayLike,
                  ref_lon_deg: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(lat_deg, lon_deg) of local (x, y) about a reference: PX4's own map projection, the
    azimuthal equidistant projection on a sphere of PX4_EARTH_RADIUS_M (its `MapProjection::
    reproject`; the ellipsoid's tangent plane differs from it by 3 m at 1 km east at 47°)."""
    x = np.asarray(north_m, dtype=float) / PX4_EARTH_RADIUS_M
    y = np.asarray(east_m, dtype=float) / PX4_EARTH_RADIUS_M
    lat0, lon0 = np.radians(ref_lat_deg), np.radians(ref_lon_deg)
    c = np.hypot(x, y)
    safe_c = np.where(c > 0.0, c, 1.0)
    sin_c, cos_c = np.sin(c), np.cos(c)
    lat = np.arcsin(np.clip(cos_c * np.sin(lat0) + x * sin_c * np.cos(lat0) / safe_c, -1.0, 1.0))
    lon = lon0 + np.arctan2(y * sin_c, c * np.cos(lat0) * cos_c - x * np.sin(lat0) * sin_c)
    lat = np.where(c > 0.0, lat, lat0)
    lon = np.where(c > 0.0, lon, lon0)
    return np.degrees(lat), wrap_longitude(np.degrees(lon))


def wrap_longitude(lon_deg: np.ndarray) -> np.ndarray:
    """Longitudes into [−180, 180) where they are outside it (others untouched, not even rounded)."""
    lon_deg = np.asarray(lon_deg, dtype=float)
    return np.where((lon_deg < -180.0) | (lon_deg >= 180.0), (lon_deg + 180.0) % 360.0 - 180.0, lon_deg)


def px4_project(lat_deg: ArrayLike, lon_deg: ArrayLike, ref_lat_deg: ArrayLike,
                ref_lon_deg: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(x north, y east) metres of geodetic points about a reference: the inverse of
    `px4_reproject` (PX4's `MapProjection::project`)."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    lat0, lon0 = np.radians(ref_lat_deg), np.radians(ref_lon_deg)
    cos_d_lon = np.cos(lon - lon0)
    c = np.arccos(np.clip(np.sin(lat0) * np.sin(lat) + np.cos(lat0) * np.cos(lat) * cos_d_lon, -1.0, 1.0))
    k = np.where(c > 0.0, c / np.where(c > 0.0, np.sin(c), 1.0), 1.0)
    x = k * (np.cos(lat0) * np.sin(lat) - np.sin(lat0) * np.cos(lat) * cos_d_lon) * PX4_EARTH_RADIUS_M
    y = k * np.cos(lat) * np.sin(lon - lon0) * PX4_EARTH_RADIUS_M
    return x, y


def _quaternions(log: FlightLog, name: str, needed_for: str) -> tuple[Topic, np.ndarray, np.ndarray]:
    """(topic, which samples are kept, their unit quaternions): finite and not all zero ("not set")."""
    topic = log.topic(name, needed_for, QUATERNION)
    q = np.stack([np.asarray(topic.get(n), dtype=float) for n in QUATERNION], axis=-1)
    norm = np.linalg.norm(q, axis=1)
    good = np.all(np.isfinite(q), axis=1) & (norm > 0.5)
    if not good.any():
        raise LogError(f"{log.source}: topic {name!r} has no valid quaternion (needed for {needed_for})")
    return topic, good, q[good] / norm[good, None]


def read_attitude(log: FlightLog) -> AttitudeTrack:
    topic, good, q = _quaternions(log, ATTITUDE_TOPIC, "the UAV's attitude")
    time_s, q = _distinct_times(topic.time_s[good], q)
    return AttitudeTrack(time_s, q, ATTITUDE_TOPIC)


def gimbal_frame_of(flags: np.ndarray) -> np.ndarray:
    """earth (True) or heading (False) per sample, from GIMBAL_DEVICE_FLAGS (module docstring)."""
    flags = np.asarray(flags, dtype=np.int64)
    explicit_earth = (flags & YAW_IN_EARTH_FRAME) != 0
    explicit_vehicle = (flags & YAW_IN_VEHICLE_FRAME) != 0
    legacy_earth = (flags & YAW_LOCK) != 0
    return np.where(explicit_earth, True, np.where(explicit_vehicle, False, legacy_earth))


LEGACY_NOTE = ("{source}: gimbal_device_attitude_status sets neither YAW_IN_VEHICLE_FRAME nor YAW_IN_EARTH_FRAME; "
               "its yaw is taken as {frame}-frame from YAW_LOCK (MAVLink's rule for older gimbals). Some PX4 servo "
               "gimbals log angles relative to the airframe: give --gimbal-frame body if so")


def read_gimbal(log: FlightLog, vehicle: AttitudeTrack | None = None, frame: str | None = None) -> GimbalTrack | None:
    """The gimbal's attitude, or None when the log has no gimbal topic. `frame` (earth, heading
    or body) overrides the frame its flags give."""
    if not log.has(GIMBAL_TOPIC):
        return None
    topic, good, q = _quaternions(log, GIMBAL_TOPIC, "the gimbal's attitude")
    time_s = topic.time_s[good]
    if frame is not None:
        time_s, q = _distinct_times(time_s, q)
        return GimbalTrack(AttitudeTrack(time_s, q, GIMBAL_TOPIC), frame)
    flags = np.asarray(topic.get("device_flags"), dtype=np.int64) if topic.has("device_flags") else np.zeros(len(topic), np.int64)
    flags = flags[good]
    earth = gimbal_frame_of(flags)
    legacy = ((flags & (YAW_IN_EARTH_FRAME | YAW_IN_VEHICLE_FRAME)) == 0).any()
    if earth.all() or not earth.any():
        found = "earth" if earth.all() else "heading"
    else:
        if vehicle is None:
            vehicle = read_attitude(log)
        # heading-frame samples the vehicle's attitude does not cover cannot be turned: dropped
        covered = earth | ((time_s >= vehicle.time_s[0]) & (time_s <= vehicle.time_s[-1]))
        time_s, q, earth = time_s[covered], q[covered], earth[covered]
        heading = ~earth
        yaw = euler_zyx(interpolate_quaternions(vehicle, time_s[heading]))[0]
        q = q.copy()
        q[heading] = quaternion_multiply(quaternion_from_euler(yaw, 0.0, 0.0), q[heading])
        found = "earth"
    time_s, q = _distinct_times(time_s, q)
    note = LEGACY_NOTE.format(source=log.source, frame=found) if legacy else None
    return GimbalTrack(AttitudeTrack(time_s, q, GIMBAL_TOPIC), found, note)


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a·b of (N, 4) quaternions (w, x, y, z): the rotation b, then a."""
    from scipy.spatial.transform import Rotation

    product = Rotation.from_quat(a[:, [1, 2, 3, 0]]) * Rotation.from_quat(b[:, [1, 2, 3, 0]])
    return product.as_quat()[:, [3, 0, 1, 2]]


def euler_zyx(quaternion: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(yaw, pitch, roll) of (N, 4) quaternions (w, x, y, z): R = Rz(yaw)·Ry(pitch)·Rx(roll).

    pitch = atan2(−R₂₀, √(R₀₀² + R₁₀²)) and yaw = atan2(R₁₀, R₀₀); the roll is then what is left,
    Rx(roll) = (Rz(yaw)·Ry(pitch))ᵀ·R. Near pitch ±90° the yaw is ill-conditioned, but the roll
    taken this way absorbs its error (there a yaw about the vertical is a roll about the body's x),
    so the angles give R back to rounding at any pitch, the lock included (scipy's `as_euler`
    snaps to the lock within ~1e-6° of it: 3.5e-8 rad)."""
    from scipy.spatial.transform import Rotation

    from fwguide.rotations import rot_y, rot_z

    r = Rotation.from_quat(quaternion[:, [1, 2, 3, 0]]).as_matrix()
    pitch = np.arctan2(-r[:, 2, 0], np.hypot(r[:, 0, 0], r[:, 1, 0]))
    yaw = np.arctan2(r[:, 1, 0], r[:, 0, 0])
    rest = np.swapaxes(rot_z(yaw) @ rot_y(pitch), -1, -2) @ r
    roll = np.arctan2(rest[:, 2, 1], rest[:, 2, 2])
    return yaw, pitch, roll


def quaternion_from_euler(yaw_rad: ArrayLike, pitch_rad: ArrayLike, roll_rad: ArrayLike) -> np.ndarray:
    """(N, 4) quaternions (w, x, y, z) of R = Rz(yaw)·Ry(pitch)·Rx(roll)."""
    from scipy.spatial.transform import Rotation

    angles = np.stack(np.broadcast_arrays(yaw_rad, pitch_rad, roll_rad), axis=-1).astype(float)
    return Rotation.from_euler("ZYX", angles).as_quat()[:, [3, 0, 1, 2]]


def check_span(time_s: np.ndarray, span_time_s: np.ndarray, what: str) -> None:
    """LogError naming the first wanted time outside [first, last] of `span_time_s`."""
    low, high = float(span_time_s[0]), float(span_time_s[-1])
    outside = (time_s < low) | (time_s > high)
    if outside.any():
        bad = float(time_s[np.flatnonzero(outside)[0]])
        raise LogError(f"time {bad!r} s is outside the logged span of {what}, [{low!r}, {high!r}] s")


MAX_GAP_S = 1.0
MAX_GAP_SAMPLES = 10.0


def largest_gap_s(sample_time_s: np.ndarray) -> float:
    """The longest interval interpolated across: 1 s, or 10 of the topic's median intervals."""
    if sample_time_s.size < 2:
        return 0.0
    return max(MAX_GAP_S, MAX_GAP_SAMPLES * float(np.median(np.diff(sample_time_s))))


def gap_at(time_s: np.ndarray, sample_time_s: np.ndarray) -> np.ndarray:
    """(N,) the interval between the samples bracketing each time within their span (0 at a sample)."""
    count = sample_time_s.size
    if count < 2:
        return np.zeros(time_s.shape)
    right = np.clip(np.searchsorted(sample_time_s, time_s), 0, count - 1)
    left = np.clip(right - 1, 0, count - 1)
    return np.where(sample_time_s[right] == time_s, 0.0, sample_time_s[right] - sample_time_s[left])


def interpolate_positions(track: PositionTrack, time_s: np.ndarray) -> np.ndarray:
    """(N, 3) lat_deg, lon_deg, h_m at time_s, linear between neighbouring samples (longitude
    unwrapped across ±180°)."""
    check_span(time_s, track.time_s, track.source)
    if track.time_s.size == 1:
        return np.repeat(track.geodetic, time_s.size, axis=0)
    lon = np.unwrap(track.geodetic[:, 1], period=360.0)
    out = np.stack([np.interp(time_s, track.time_s, values) for values in (track.geodetic[:, 0], lon,
                                                                          track.geodetic[:, 2])], axis=-1)
    out[:, 1] = wrap_longitude(out[:, 1])
    return out


def interpolate_quaternions(track: AttitudeTrack, time_s: np.ndarray, what: str | None = None) -> np.ndarray:
    """(N, 4) quaternions at time_s: slerp between neighbouring samples."""
    from scipy.spatial.transform import Rotation, Slerp

    check_span(time_s, track.time_s, what or track.source)
    if track.time_s.size == 1:
        return np.repeat(track.quaternion, time_s.size, axis=0)
    slerp = Slerp(track.time_s, Rotation.from_quat(track.quaternion[:, [1, 2, 3, 0]]))
    q = slerp(time_s).as_quat()[:, [3, 0, 1, 2]]
    # at a sample, the sample itself (slerp's own arithmetic would round it)
    index = np.searchsorted(track.time_s, time_s)
    exact = (index < track.time_s.size) & (track.time_s[np.minimum(index, track.time_s.size - 1)] == time_s)
    q[exact] = track.quaternion[index[exact]]
    return q


def camera_attitude(vehicle: AttitudeTrack, time_s: np.ndarray, gimbal: GimbalTrack | None = None,
                    mount_pan_rad: float | None = None, mount_tilt_rad: float | None = None) -> CameraAttitude:
    """The camera's attitude at time_s: the log's gimbal, or a mount fixed to the body at
    (mount_pan, mount_tilt)."""
    yaw, pitch, roll = euler_zyx(interpolate_quaternions(vehicle, time_s))
    if gimbal is None:
        if mount_pan_rad is None or mount_tilt_rad is None:
            raise LogError(f"the log has no {GIMBAL_TOPIC}: give the fixed mount (--mount-pan-deg, --mount-tilt-deg)")
        pan = np.full(time_s.shape, mount_pan_rad)
        tilt = np.full(time_s.shape, mount_tilt_rad)
        return CameraAttitude(roll, pitch, yaw, pan, tilt)
    g_yaw, g_pitch, g_roll = euler_zyx(interpolate_quaternions(gimbal.attitude, time_s))
    return CameraAttitude(roll, pitch, yaw, g_yaw, g_pitch, g_roll, gimbal.frame)


def mean_or_none(values: np.ndarray) -> float | None:
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    return float(finite.mean()) if finite.size else None

