"""`fwguide geolocate`: camera telemetry (a CSV, or a PX4 log and its detections) → target
coordinates; `register(app)` adds it to the CLI (cli.py calls it: this module does not import cli)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, cast

import typer

from fwguide.cli_io import check_output_file, check_ranges, console, fail, output_file, warn

if TYPE_CHECKING:
    from fwguide.sensing.camera import PinholeCamera
    from fwguide.sensing.geolocation import CameraFrames

GIMBAL_FRAMES = ("body", "earth", "heading")


def geolocate(
    telemetry: Path = typer.Argument(..., metavar="TELEMETRY", help="Telemetry CSV (columns: see below), or a PX4 "
                                     "flight log (.ulg) with --detections.", show_default=False),
    out: str = typer.Option(..., "--out", "-o", help="Output CSV (written atomically; never an input); the GeoJSON "
                            "of the fixes goes beside it (same stem, .geojson).", show_default=False),
    focal_px: float = typer.Option(..., "--focal-px", help="Focal length in pixels.", show_default=False),
    width: int = typer.Option(..., "--width", help="Image width in pixels.", show_default=False),
    height: int = typer.Option(..., "--height", help="Image height in pixels.", show_default=False),
    principal_u: float | None = typer.Option(None, "--principal-u", help="Principal point u [px] (default width/2)."),
    principal_v: float | None = typer.Option(None, "--principal-v", help="Principal point v [px] (default height/2)."),
    terrain_height_m: float | None = typer.Option(None, "--terrain-height-m", help="Flat ground at this WGS-84 ellipsoidal height [m]."),
    dem: Path | None = typer.Option(None, "--dem", help="GeoTIFF DEM of ellipsoidal heights (any CRS)."),
    filter_name: str = typer.Option("kalman", "--filter", help="none | fd (finite differences, thesis 3.20) | kalman."),
    model: str = typer.Option("imm", "--model", help="Kalman model: cv | ca | imm (quiet + manoeuvring CV)."),
    acceleration_psd: float = typer.Option(0.01, "--acceleration-psd", help="Target acceleration PSD q [m²/s³] of the CV model (imm: of its quiet model)."),
    manoeuvre_psd: float = typer.Option(3.0, "--manoeuvre-psd", help="imm: acceleration PSD of the manoeuvring model [m²/s³]."),
    position_sigma_m: float = typer.Option(2.0, "--position-sigma-m", help="GPS horizontal σ per axis [m]."),
    vertical_sigma_m: float = typer.Option(3.0, "--vertical-sigma-m", help="GPS vertical σ [m]."),
    attitude_sigma_deg: float = typer.Option(1.0, "--attitude-sigma-deg", help="Attitude σ per Euler angle [°]."),
    gimbal_sigma_deg: float = typer.Option(0.5, "--gimbal-sigma-deg", help="Gimbal angle σ [°]."),
    pixel_sigma_px: float = typer.Option(2.0, "--pixel-sigma-px", help="Detection σ per pixel coordinate [px]."),
    terrain_sigma_m: float = typer.Option(1.0, "--terrain-sigma-m", help="Terrain height σ [m]."),
    max_range_m: float = typer.Option(10_000.0, "--max-range-m", help="Longest ray searched for the ground [m]."),
    gimbal_frame: str | None = typer.Option(None, "--gimbal-frame", help="What the gimbal's angles are relative to: "
                                            "body (on the airframe) | earth (levelled, yaw = azimuth from north) | "
                                            "heading (levelled, yaw from the vehicle's heading). Default: body for a "
                                            "CSV; for a log, what its gimbal's flags say.", show_default=False),
    detections: Path | None = typer.Option(None, "--detections", help="Log: the detections CSV (time_s since the "
                                           "log's start, pixel_u, pixel_v).", show_default=False),
    mount_pan_deg: float | None = typer.Option(None, "--mount-pan-deg", help="Log: a camera fixed to the airframe at "
                                               "this pan [°] (used instead of the log's gimbal).", show_default=False),
    mount_tilt_deg: float | None = typer.Option(None, "--mount-tilt-deg", help="Log: the fixed camera's tilt [°] "
                                                "(−90 looks straight down).", show_default=False),
    geoid_offset_m: float | None = typer.Option(None, "--geoid-offset-m", help="Log: the geoid's height above the "
                                                "WGS-84 ellipsoid [m], for a log with AMSL heights only.",
                                                show_default=False),
) -> None:
    """Turn camera telemetry into target coordinates (and velocities with fd or kalman).

    TELEMETRY columns (any order, extra columns ignored): time_s, lat_deg, lon_deg, alt_m
    (ellipsoidal), roll_deg, pitch_deg, yaw_deg, pan_deg, tilt_deg, pixel_u, pixel_v (empty
    where the target was not detected); --gimbal-frame says what pan and tilt are relative to.
    Or a PX4 log (.ulg): the UAV's pose from vehicle_global_position and vehicle_attitude, the
    camera from gimbal_device_attitude_status or a fixed mount, at the times of --detections
    (docs/flight-logs.md). Exactly one of --terrain-height-m and --dem. The σ
    options describe the sensors to the filter (measurement covariance by first-order
    propagation). Bad input exits 2 naming the line and column; nothing is written then.
    """

    from fwguide.experiments.runs.geolocate import (FILTERS, geolocate_frames, write_geolocation_csv,
                                                    write_geolocation_geojson)
    from fwguide.sensing.camera import PinholeCamera
    from fwguide.sensing.camera_noise import CameraNoise
    from fwguide.sensing.estimation import TargetFilter
    from fwguide.sensing.geolocation import Geolocator
    from fwguide.sensing.terrain import FlatTerrain, GeoTiffTerrain

    if (terrain_height_m is None) == (dem is None):
        fail("give exactly one of --terrain-height-m and --dem")
    if filter_name not in FILTERS:
        fail(f"--filter: {filter_name!r}; allowed: {', '.join(FILTERS)}")
    options = {"--focal-px": focal_px, "--width": width, "--height": height, "--max-range-m": max_range_m}
    for flag, value in options.items():
        if not (math.isfinite(value) and value > 0):
            fail(f"{flag}: {value!r}; must be a finite number > 0")
    from fwguide.sensing.geolocation import MAX_RANGE_M

    if not 1.0 <= focal_px <= 1e7:
        fail(f"--focal-px: {focal_px!r}; allowed: [1, 1e7] pixels")
    if str(out).endswith(("/", "/.")):
        fail(f"--out {out}: names a folder; give a file name, e.g. {str(out).rstrip('/.') or '.'}/fixes.csv")
    if max_range_m > MAX_RANGE_M:
        fail(f"--max-range-m: {max_range_m!r}; allowed: (0, {MAX_RANGE_M:g}]")
    for flag, value in {"--width": width, "--height": height}.items():
        if value > 100_000:
            fail(f"{flag}: {value!r}; allowed: 1 to 100000 pixels")
    sigmas = {"--position-sigma-m": position_sigma_m, "--vertical-sigma-m": vertical_sigma_m,
              "--attitude-sigma-deg": attitude_sigma_deg, "--gimbal-sigma-deg": gimbal_sigma_deg,
              "--pixel-sigma-px": pixel_sigma_px, "--terrain-sigma-m": terrain_sigma_m,
              "--acceleration-psd": acceleration_psd, "--manoeuvre-psd": manoeuvre_psd}
    largest = {"--attitude-sigma-deg": 90.0, "--gimbal-sigma-deg": 90.0}
    for flag, value in sigmas.items():
        high = largest.get(flag, 1e4)
        if not (math.isfinite(value) and 0 <= value <= high):
            fail(f"{flag}: {value!r}; allowed: [0, {high:g}]")
    if terrain_height_m is not None and not (math.isfinite(terrain_height_m) and -1e4 <= terrain_height_m <= 1e6):
        fail(f"--terrain-height-m: {terrain_height_m!r}; allowed: [-10000, 1e+06] m (the telemetry's altitudes)")
    try:
        camera = PinholeCamera(focal_px, width, height, principal_u, principal_v)
        target_filter = TargetFilter(model=model, acceleration_psd=acceleration_psd,
                                     manoeuvre_acceleration_psd=manoeuvre_psd)
    except ValueError as exc:
        fail(str(exc).replace("model = ", "--model: "))
    try:
        # Exactly one of the two is given (checked above).
        terrain = FlatTerrain(cast(float, terrain_height_m)) if dem is None else GeoTiffTerrain.open(dem)
    except ValueError as exc:
        fail(f"--dem: {exc}")
    # OUT.csv and OUT.geojson (the stem of --out): both checked first (before a long log is read), both
    # written, or neither.
    geo_out = str(Path(out).with_suffix(".geojson")) if Path(out).name not in ("", ".", "..") else out
    if Path(out).suffix == ".geojson":
        fail(f"--out {out}: ends in .geojson; give the CSV's name (the GeoJSON goes beside it)")
    inputs = [telemetry, dem, detections]
    check_output_file(out, inputs)
    check_output_file(geo_out, inputs)
    frames = _frames(telemetry, camera, gimbal_frame, detections, mount_pan_deg, mount_tilt_deg, geoid_offset_m)
    noise = CameraNoise(position_sigma_m, vertical_sigma_m, math.radians(attitude_sigma_deg), (0.0, 0.0, 0.0),
                        math.radians(gimbal_sigma_deg), (0.0, 0.0), pixel_sigma_px, terrain_sigma_m)
    with output_file(out, inputs) as tmp, output_file(geo_out, inputs) as geo_tmp:
        run = geolocate_frames(frames, Geolocator(camera, terrain, max_range_m), noise, filter_name, target_filter)
        write_geolocation_csv(tmp, run)
        write_geolocation_geojson(geo_tmp, run)
    counts = {name: run.status.count(name) for name in ("measured", "predicted", "no-detection", "no-intersection")}
    console.print(f"{len(run.status)} frames: " + ", ".join(f"{v} {k}" for k, v in counts.items()))
    console.print(f"results: {out}, {geo_out}")


def _frames(telemetry: Path, camera: PinholeCamera, gimbal_frame: str | None, detections: Path | None,
            mount_pan_deg: float | None, mount_tilt_deg: float | None, geoid_offset_m: float | None) -> CameraFrames:
    """The camera frames of a telemetry CSV or of a log at its detections (exit 2 on bad input)."""
    from fwguide.experiments.runs.geolocate import TelemetryError, read_telemetry
    from fwguide.flightlogs.ulog import LogError, is_ulog

    if gimbal_frame is not None and gimbal_frame not in GIMBAL_FRAMES:
        fail(f"--gimbal-frame: {gimbal_frame!r}; allowed: {', '.join(GIMBAL_FRAMES)}")
    log_only = {"--detections": detections, "--mount-pan-deg": mount_pan_deg, "--mount-tilt-deg": mount_tilt_deg,
                "--geoid-offset-m": geoid_offset_m}
    if not (telemetry.suffix.lower() == ".ulg" or is_ulog(telemetry)):
        given = [flag for flag, value in log_only.items() if value is not None]
        if given:
            fail(f"{given[0]}: applies to a flight log (.ulg); {telemetry} is a telemetry CSV")
        try:
            return read_telemetry(telemetry, camera, gimbal_frame or "body")
        except TelemetryError as exc:
            fail(str(exc))
    if detections is None:
        fail(f"{telemetry} is a flight log: give --detections DET.csv (time_s, pixel_u, pixel_v)")
    if (mount_pan_deg is None) != (mount_tilt_deg is None):
        fail("give both --mount-pan-deg and --mount-tilt-deg, or neither")
    if mount_pan_deg is not None and gimbal_frame is not None:
        fail("--gimbal-frame: a fixed mount (--mount-pan-deg, --mount-tilt-deg) is on the airframe; give one or the other")
    check_ranges((("--mount-pan-deg", mount_pan_deg, -360.0, 360.0),
                  ("--mount-tilt-deg", mount_tilt_deg, -180.0, 180.0),
                  ("--geoid-offset-m", geoid_offset_m, -200.0, 200.0)))
    from fwguide.experiments.runs.log_geolocate import log_frames, read_detections
    from fwguide.flightlogs.ulog import read_log

    try:
        log = read_log(telemetry)
        found = log_frames(log, read_detections(detections, camera), detections, geoid_offset_m,
                           None if mount_pan_deg is None else math.radians(mount_pan_deg),
                           None if mount_tilt_deg is None else math.radians(mount_tilt_deg), gimbal_frame)
    except (LogError, TelemetryError) as exc:
        fail(str(exc))
    if log.damaged:
        warn(f"{telemetry}: damaged in places; pyulog skipped what it could not read")
    if found.note is not None:
        warn(found.note)
    console.print(f"log: position from {found.position_source}, camera from {found.gimbal}")
    return found.frames


def register(app: typer.Typer) -> None:
    app.command()(geolocate)
