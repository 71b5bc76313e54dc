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

from fwguide.experiments.runs.geolocate import LINE, TelemetryError, read_columns
from fwguide.flightlogs.poses import (camera_attitude, gap_at, interpolate_positions, largest_gap_s, read_attitude,
                                      read_gimbal, read_positions)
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
    note: str | None = None
    """A caution about the gimbal's frame, for the user (`GimbalTrack.note`)."""


def read_detections(path: str | Path, camera: PinholeCamera) -> dict[str, np.ndarray]:
    return read_columns(path, DETECTION_COLUMNS, camera, "detections CSV")


def log_frames(log: FlightLog, detections: dict[str, np.ndarray], detections_path: str | Path,
               geoid_offset_m: float | None = None, mount_pan_rad: float | None = None,
               mount_tilt_rad: float | None = None, gimbal_frame: str | None = None) -> LogFrames:
    """CameraFrames (geodetic) at the detections' times. A fixed mount, when given, is used
    whether or not the log has a gimbal; without one the log's gimbal is required, in the frame
    its flags give unless `gimbal_frame` (earth, heading, body) says otherwise."""
    positions = read_positions(log, geoid_offset_m)
    vehicle = read_attitude(log)
    use_mount = mount_pan_rad is not None and mount_tilt_rad is not None
    gimbal = None if use_mount else read_gimbal(log, vehicle, gimbal_frame)
    if gimbal is None and not use_mount:
        raise LogError(f"{log.source}: no topic 'gimbal_device_attitude_status' in the log (needed for the camera's "
                       "attitude); give the fixed mount with --mount-pan-deg and --mount-tilt-deg")
    time_s = detections["time_s"]
    lines = detections.get(LINE, np.arange(time_s.size) + 2)
    samples = {positions.source: positions.time_s, vehicle.source: vehicle.time_s}
    if gimbal is not None:
        samples[gimbal.attitude.source] = gimbal.attitude.time_s
    _check_detection_times(time_s, lines, samples, log.source, detections_path)
    position = interpolate_positions(positions, time_s)
    attitude = camera_attitude(vehicle, time_s, gimbal, mount_pan_rad, mount_tilt_rad)
    frames = CameraFrames(time_s, position, attitude, detections["pixel_u"], detections["pixel_v"], geodetic=True)
    where = "fixed mount" if gimbal is None else f"gimbal_device_attitude_status ({gimbal.frame} frame)"
    return LogFrames(frames, where, positions.source, None if gimbal is None else gimbal.note)


def _check_detection_times(time_s: np.ndarray, lines: np.ndarray, samples: dict[str, np.ndarray], source: str,
                           detections_path: str | Path) -> None:
    """TelemetryError for the first detection outside a topic's logged span or in a gap longer
    than `largest_gap_s` (never extrapolated, nor bridged across a dropout)."""
    problems: list[tuple[int, str]] = []
    for name, sample_time_s in samples.items():
        low, high = float(sample_time_s[0]), float(sample_time_s[-1])
        outside = np.flatnonzero((time_s < low) | (time_s > high))
        if outside.size:
            problems.append((int(outside[0]), f"outside the logged span of {name} in {source}, [{low!r}, {high!r}] s"))
            continue
        gaps = gap_at(time_s, sample_time_s)
        allowed = largest_gap_s(sample_time_s)
        wide = np.flatnonzero(gaps > allowed)
        if wide.size:
            problems.append((int(wide[0]), f"in a {float(gaps[wide[0]]):.3f} s gap of {name} in {source} (at most "
                                          f"{allowed:.3f} s is interpolated)"))
    if problems:
        index, why = min(problems)
        raise TelemetryError(f"{detections_path}: line {int(lines[index])}, column 'time_s': {float(time_s[index])!r} s "
                             f"is {why}")


def synthesise_detections(log: FlightLog, camera: PinholeCamera, target_geodetic: np.ndarray, time_s: np.ndarray,
                          geoid_offset_m: float | None = None, mount_pan_rad: float | None = None,
                          mount_tilt_rad: float | None = None) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The detections a camera with the log's poses would make of a ground point (lat_deg,
    lon_deg, h_m) at `time_s`: ({time_s, pixel_u, pixel_v}, in_view), pixels NaN where the point
    is out of view (a check of a camera set-up, and the round trip's input)."""
    import pymap3d

    from fwguide.sensing.camera import project

    placeholder = {"time_s": time_s, "pixel_u": np.zeros(time_s.shape), "pixel_v": np.zeros(time_s.shape)}
    frames = log_frames(log, placeholder, "the detections", geoid_offset_m, mount_pan_rad, mount_tilt_rad).frames
    target = np.broadcast_to(np.asarray(target_geodetic, dtype=float), frames.position.shape)
    line_of_sight = np.stack(pymap3d.geodetic2ned(target[:, 0], target[:, 1], target[:, 2], frames.position[:, 0],
                                                  frames.position[:, 1], frames.position[:, 2]), axis=-1)
    u, v, in_view = project(camera, frames.attitude, line_of_sight)
    return {"time_s": time_s, "pixel_u": np.where(in_view, u, np.nan), "pixel_v": np.where(in_view, v, np.nan)}, in_view
