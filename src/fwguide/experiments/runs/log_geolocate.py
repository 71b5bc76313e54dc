"""`fwguide geolocate LOG.ulg --detections DET.csv`: camera frames from a PX4 log's poses and the
detections' pixels (docs/flight-logs.md).

DET.csv columns (header row, any order, extra columns ignored): time_s (seconds since the log's
start, strictly increasing), pixel_u, pixel_v (both empty where the target was not seen). The
UAV's position, attitude and the gimbal's attitude are interpolated to each detection's time
(`fwguide.flightlogs.poses`); a detection outside the span any of them was logged is an error
naming its line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fwguide.experiments.runs.geolocate import TelemetryError, read_columns
from fwguide.flightlogs.poses import (camera_attitude, interpolate_positions, read_attitude, read_gimbal,
                                      read_positions)
from fwguide.flightlogs.ulog import FlightLog, LogError
from fwguide.sensing.camera import PinholeCamera
from fwguide.sensing.geolocation import CameraFrames

DETECTION_COLUMNS = ("time_s", "pixel_u", "pixel_v")


@dataclass(frozen=True)
class LogFrames:
    frames: CameraFrames
    gimbal: str
    """Where the camera's attitude came from: "gimbal_device_attitude_status (earth frame)", "fixed mount"."""
    position_source: str


def read_detections(path: str | Path, camera: PinholeCamera) -> dict[str, np.ndarray]:
    return read_columns(path, DETECTION_COLUMNS, camera, "detections CSV")


def log_frames(log: FlightLog, detections: dict[str, np.ndarray], detections_path: str | Path,
               geoid_offset_m: float | None = None, mount_pan_rad: float | None = None,
               mount_tilt_rad: float | None = None) -> LogFrames:
    """CameraFrames (geodetic) at the detections' times. A fixed mount, when given, is used
    whether or not the log has a gimbal; without one the log's gimbal is required."""
    positions = read_positions(log, geoid_offset_m)
    vehicle = read_attitude(log)
    use_mount = mount_pan_rad is not None and mount_tilt_rad is not None
    gimbal = None if use_mount else read_gimbal(log, vehicle)
    if gimbal is None and not use_mount:
        raise LogError(f"{log.source}: no topic 'gimbal_device_attitude_status' in the log (needed for the camera's "
                       "attitude); give the fixed mount with --mount-pan-deg and --mount-tilt-deg")
    time_s = detections["time_s"]
    try:
        position = interpolate_positions(positions, time_s)
        attitude = camera_attitude(vehicle, time_s, gimbal, mount_pan_rad, mount_tilt_rad)
    except LogError as exc:
        line = _first_outside_line(time_s, positions.time_s, vehicle.time_s,
                                   None if gimbal is None else gimbal.attitude.time_s)
        raise TelemetryError(f"{detections_path}: line {line}, column 'time_s': {exc}") from None
    frames = CameraFrames(time_s, position, attitude, detections["pixel_u"], detections["pixel_v"], geodetic=True)
    where = "fixed mount" if gimbal is None else f"gimbal_device_attitude_status ({gimbal.frame} frame)"
    return LogFrames(frames, where, positions.source)


def _first_outside_line(time_s: np.ndarray, *spans: np.ndarray | None) -> int:
    outside = np.zeros(time_s.shape, dtype=bool)
    for span in spans:
        if span is not None:
            outside |= (time_s < span[0]) | (time_s > span[-1])
    return int(np.flatnonzero(outside)[0]) + 2 if outside.any() else 2
