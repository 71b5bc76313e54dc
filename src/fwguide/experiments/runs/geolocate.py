"""`fwguide geolocate`: a telemetry CSV of camera frames → target coordinates and velocities.

Input columns (header row, any order, extra columns ignored): time_s, lat_deg, lon_deg, alt_m
(UAV, WGS-84 ellipsoidal height), roll_deg, pitch_deg, yaw_deg, pan_deg, tilt_deg, pixel_u,
pixel_v (both empty where the target was not detected). Output, one row per input row: time_s,
status (measured | predicted | no-detection | no-intersection), target_lat_deg, target_lon_deg,
target_alt_m, target_north_mps, target_east_mps, sigma_north_m, sigma_east_m.

Filtering runs in the NED tangent plane at the first fix; velocities and sigmas are in it.

`gimbal_frame` says what pan_deg and tilt_deg are relative to (`fwguide.rotations`): `body` (the
pan-tilt angles of the thesis), `earth` (a gimbal levelled to the horizon: pan the absolute
azimuth from north, tilt the elevation; the attitude ArduPilot's MNT and PX4's gimbal status log)
or `heading` (levelled, pan from the vehicle's heading).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fwguide.atomic import write_atomic
from fwguide.sensing.camera import CameraAttitude, PinholeCamera
from fwguide.sensing.camera_noise import CameraNoise, fix_covariance
from fwguide.sensing.estimation import MEASURED, PREDICTED, TargetFilter, finite_difference
from fwguide.sensing.geolocation import CameraFrames, FixStatus, Geolocator

INPUT_COLUMNS = ("time_s", "lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "yaw_deg",
                 "pan_deg", "tilt_deg", "pixel_u", "pixel_v")
OUTPUT_COLUMNS = ("time_s", "status", "target_lat_deg", "target_lon_deg", "target_alt_m",
                  "target_north_mps", "target_east_mps", "sigma_north_m", "sigma_east_m")
FILTERS = ("none", "fd", "kalman")
ANGLE_RANGES = {"lat_deg": (-90.0, 90.0), "lon_deg": (-180.0, 360.0), "roll_deg": (-180.0, 180.0),
                "pitch_deg": (-90.0, 90.0), "tilt_deg": (-180.0, 180.0), "yaw_deg": (-720.0, 720.0),
                "pan_deg": (-720.0, 720.0), "time_s": (-1e10, 1e10), "alt_m": (-1e4, 1e6)}
"""Allowed values per column (time: ±317 years, so filter time steps stay finite; altitude from
below the Dead Sea to 1000 km)."""


class TelemetryError(ValueError):
    """Bad telemetry: the message names the line, the column, the value and what is allowed."""


LINE = "line"
"""`read_columns`' key for each row's line number in the file."""


def read_columns(path: str | Path, columns: tuple[str, ...], camera: PinholeCamera, what: str) -> dict[str, np.ndarray]:
    """The named columns of a CSV (header row, any order, extra columns ignored), validated per
    cell (`_cell`), pixels both given or both empty, time strictly increasing; and LINE, each
    row's line number."""
    from fwguide.files import MAX_CSV_BYTES, InputFileError, check_regular_file

    path = Path(path)
    try:
        check_regular_file(path, MAX_CSV_BYTES, what)
        handle = path.open(newline="", encoding="utf-8-sig")
    except InputFileError as exc:
        raise TelemetryError(str(exc)) from None
    except OSError as exc:
        raise TelemetryError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        with handle:
            return _parse_columns(path, csv.DictReader(handle), columns, camera)
    except UnicodeDecodeError as exc:
        raise TelemetryError(f"{path}: not UTF-8 text (byte {exc.start} of a block)") from None
    except csv.Error as exc:
        raise TelemetryError(f"{path}: not a readable CSV: {exc}") from None


def _parse_columns(path: Path, reader: csv.DictReader, columns: tuple[str, ...],
                   camera: PinholeCamera) -> dict[str, np.ndarray]:
    header = [name.strip() for name in (reader.fieldnames or [])]
    missing = [name for name in columns if name not in header]
    if missing:
        raise TelemetryError(f"{path}: missing column {missing[0]!r}; required: {', '.join(columns)}")
    twice = [name for name in columns if header.count(name) > 1]
    if twice:
        raise TelemetryError(f"{path}: column {twice[0]!r} appears {header.count(twice[0])} times in the header; "
                             "give it once")
    reader.fieldnames = header
    values: dict[str, list[float]] = {name: [] for name in columns}
    lines: list[int] = []
    for row in reader:
        line = reader.line_num
        lines.append(line)
        try:
            for name in columns:
                values[name].append(_cell(row.get(name), line, name, camera))
        except TelemetryError as exc:
            raise TelemetryError(f"{path}: {exc}") from None
        if math.isnan(values["pixel_u"][-1]) != math.isnan(values["pixel_v"][-1]):
            raise TelemetryError(f"{path}: line {line}: pixel_u and pixel_v must both be given or both be empty")
    data = {name: np.asarray(column, dtype=float) for name, column in values.items()}
    if data["time_s"].size == 0:
        raise TelemetryError(f"{path}: no data rows")
    steps = np.diff(data["time_s"])
    if steps.size and (steps <= 0).any():
        bad = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise TelemetryError(f"{path}: line {lines[bad]}, column 'time_s': {float(data['time_s'][bad])!r} is not "
                             f"after {float(data['time_s'][bad - 1])!r}; time must be strictly increasing")
    data[LINE] = np.asarray(lines)
    return data


def read_telemetry(path: str | Path, camera: PinholeCamera, gimbal_frame: str = "body") -> CameraFrames:
    """Parse and validate a telemetry CSV into geodetic CameraFrames (angles in radians)."""
    data = read_columns(path, INPUT_COLUMNS, camera, "telemetry CSV")
    rad = np.radians
    attitude = CameraAttitude(rad(data["roll_deg"]), rad(data["pitch_deg"]), rad(data["yaw_deg"]),
                              rad(data["pan_deg"]), rad(data["tilt_deg"]), gimbal_frame=gimbal_frame)
    position = np.stack([data["lat_deg"], data["lon_deg"], data["alt_m"]], axis=-1)
    return CameraFrames(data["time_s"], position, attitude, data["pixel_u"], data["pixel_v"], geodetic=True)


def _cell(text: str | None, line: int, name: str, camera: PinholeCamera) -> float:
    text = "" if text is None else text.strip()
    if text == "":
        if name in ("pixel_u", "pixel_v"):
            return math.nan
        raise TelemetryError(f"line {line}, column {name!r}: empty; a number is required")
    try:
        if "_" in text:  # Python's float() reads "1_2" as 12; a CSV number has no separators
            raise ValueError(text)
        value = float(text)
    except ValueError:
        raise TelemetryError(f"line {line}, column {name!r}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise TelemetryError(f"line {line}, column {name!r}: {text!r}; must be finite")
    low, high = ANGLE_RANGES.get(name, (-math.inf, math.inf))
    if name == "pixel_u":
        low, high = 0.0, float(camera.width_px)
    elif name == "pixel_v":
        low, high = 0.0, float(camera.height_px)
    if not low <= value <= high:
        raise TelemetryError(f"line {line}, column {name!r}: {value:g} is outside [{low:g}, {high:g}]")
    return value


@dataclass(frozen=True)
class GeolocationRun:
    frames: CameraFrames
    status: list[str]
    target_geodetic: np.ndarray  # (N, 3) lat_deg, lon_deg, h_m; NaN where unknown
    velocity_ned: np.ndarray  # (N, 3), NaN where unknown
    sigma_ne: np.ndarray  # (N, 2), NaN where unknown


def geolocate_frames(frames: CameraFrames, geolocator: Geolocator, noise: CameraNoise,
                     filter_name: str = "kalman", target_filter: TargetFilter | None = None) -> GeolocationRun:
    """Fixes, then `none` (fixes as they are), `fd` (thesis 3.20) or `kalman` per frame."""
    import pymap3d

    if filter_name not in FILTERS:
        raise ValueError(f"filter = {filter_name!r}: must be one of {', '.join(FILTERS)}")
    count = len(frames)
    fixes = geolocator.locate(frames)
    has_fix = fixes.ok
    status = np.where(fixes.status == FixStatus.NO_DETECTION, "no-detection",
                      np.where(has_fix, "measured", "no-intersection")).astype(object)
    target = np.full((count, 3), np.nan)
    velocity = np.full((count, 3), np.nan)
    sigma = np.full((count, 2), np.nan)
    if not has_fix.any():
        return GeolocationRun(frames, list(status), target, velocity, sigma)
    origin = fixes.points[np.flatnonzero(has_fix)[0]]

    def to_ned(points: np.ndarray) -> np.ndarray:
        return np.stack(pymap3d.geodetic2ned(points[:, 0], points[:, 1], points[:, 2], *origin), axis=-1)

    local = to_ned(fixes.points)
    covariance = fix_covariance(geolocator, frames, noise, to_frame=to_ned)
    if filter_name == "kalman":
        track = (target_filter or TargetFilter()).run(frames.time_s, local, has_fix, covariance)
        known = (track.status == MEASURED) | (track.status == PREDICTED)
        status[track.status == PREDICTED] = "predicted"
    else:
        track = finite_difference(frames.time_s, local, has_fix, covariance)
        known = has_fix
        if filter_name == "none":
            track = type(track)(track.position, np.full((count, 3), np.nan), track.position_covariance, track.status)
    index = np.flatnonzero(known)
    target[index] = np.stack(pymap3d.ned2geodetic(*track.position[index].T, *origin), axis=-1)
    velocity[index] = track.velocity[index]
    diagonal = np.diagonal(track.position_covariance, axis1=1, axis2=2)
    sigma[index] = np.sqrt(np.maximum(diagonal[index, :2], 0.0))
    return GeolocationRun(frames, list(status), target, velocity, sigma)


def write_geolocation_csv(out: str | Path, run: GeolocationRun) -> Path:
    def number(value: float, digits: int) -> str:
        return "" if not math.isfinite(value) else f"{value:.{digits}f}"

    def writer(tmp: Path) -> None:
        with tmp.open("w", newline="", encoding="utf-8") as handle:
            sink = csv.writer(handle)
            sink.writerow(OUTPUT_COLUMNS)
            for k in range(len(run.frames)):
                lat, lon, alt = run.target_geodetic[k]
                sink.writerow([repr(float(run.frames.time_s[k])), run.status[k], number(lat, 10), number(lon, 10),
                               number(alt, 6), number(run.velocity_ned[k, 0], 4), number(run.velocity_ned[k, 1], 4),
                               number(run.sigma_ne[k, 0], 4), number(run.sigma_ne[k, 1], 4)])

    return write_atomic(out, writer)


def geolocation_geojson(run: GeolocationRun) -> dict:
    """RFC 7946 FeatureCollection: a Point per frame with a position ([lon, lat, h]; time, status,
    σ north/east and velocity as properties), and the estimate's track as one LineString."""
    def finite_or_none(value: float) -> float | None:
        return float(value) if math.isfinite(value) else None

    features, track = [], []
    for k in range(len(run.frames)):
        lat, lon, alt = (float(v) for v in run.target_geodetic[k])
        if not (math.isfinite(lat) and math.isfinite(lon) and math.isfinite(alt)):
            continue
        track.append([lon, lat, alt])
        features.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat, alt]},
                         "properties": {"time_s": float(run.frames.time_s[k]), "status": run.status[k],
                                        "sigma_north_m": finite_or_none(run.sigma_ne[k, 0]),
                                        "sigma_east_m": finite_or_none(run.sigma_ne[k, 1]),
                                        "target_north_mps": finite_or_none(run.velocity_ned[k, 0]),
                                        "target_east_mps": finite_or_none(run.velocity_ned[k, 1])}})
    if len(track) >= 2:
        features.append({"type": "Feature", "geometry": {"type": "LineString", "coordinates": track},
                         "properties": {"name": "estimate track"}})
    return {"type": "FeatureCollection", "features": features}


def write_geolocation_geojson(out: str | Path, run: GeolocationRun) -> Path:
    import json

    text = json.dumps(geolocation_geojson(run), allow_nan=False) + "\n"

    def writer(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    return write_atomic(out, writer)
