"""Geolocation error analysis on the reference scenario (issue 5, THESIS §7, C6–C7).

UAV on a coordinated orbit (bank from v²/(gR)) around the target, `height_m` above it, gimbal
pointed at the target with a slow deterministic pointing error (so the target sits off-centre and
the thesis's expanded-camera-frame step is exercised), camera telemetry at `rate_hz`. Noise from
`CameraNoise`, Monte Carlo over seeds. Figures: single-frame CEP/CE90 (horizontal), filtered CEP
after one orbit (final estimate of each run), the same with a yaw bias, and for a moving target
(UAV on a scripted orbit around it) the filtered velocity error RMS after `settle_s`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fwguide.frames import GRAVITY_MPS2
from fwguide.sensing.calibration import estimate_pointing_bias
from fwguide.sensing.camera import CameraAttitude, PinholeCamera, project
from fwguide.sensing.camera_noise import CameraNoise, fix_covariance
from fwguide.sensing.estimation import TargetFilter, TargetTrack, finite_difference
from fwguide.sensing.geolocation import CameraFrames, Geolocator, thesis_geolocate_flat
from fwguide.sensing.gimbal import Gimbal
from fwguide.sensing.terrain import FlatTerrain

REFERENCE_CAMERA = PinholeCamera(1000.0, 1280, 720)
REFERENCE_NOISE = CameraNoise(position_sigma_m=2.0, vertical_sigma_m=3.0, attitude_sigma_rad=math.radians(1.0),
                              gimbal_sigma_rad=math.radians(0.5), pixel_sigma_px=2.0)
POINTING_WOBBLE_RAD = (math.radians(3.0), math.radians(2.0))


@dataclass(frozen=True)
class OrbitScenario:
    radius_m: float = 150.0
    height_m: float = 100.0
    speed_mps: float = 20.0
    rate_hz: float = 20.0
    duration_s: float | None = None  # default: one orbit
    target_north_mps: float = 0.0
    target_east_mps: float = 0.0
    ground_height_m: float = 0.0

    @property
    def orbit_period_s(self) -> float:
        return 2.0 * math.pi * self.radius_m / self.speed_mps


def orbit_frames(scenario: OrbitScenario, camera: PinholeCamera = REFERENCE_CAMERA,
                 phase_rad: float = 0.0) -> tuple[CameraFrames, np.ndarray]:
    """(exact local-NED CameraFrames, true target positions (N, 3)). The UAV circles clockwise at
    `speed_mps` relative to the target (scripted: the ground track is that circle carried along
    with the target); attitude is level-coordinated: yaw along the ground velocity, roll from
    the ground-path curvature, pitch 0."""
    duration = scenario.orbit_period_s if scenario.duration_s is None else scenario.duration_s
    times = np.arange(0.0, duration, 1.0 / scenario.rate_hz)
    rate = scenario.speed_mps / scenario.radius_m
    angle = phase_rad + rate * times
    target = np.stack([scenario.target_north_mps * times, scenario.target_east_mps * times,
                       np.full_like(times, -scenario.ground_height_m)], axis=-1)
    uav = target + np.stack([scenario.radius_m * np.cos(angle), scenario.radius_m * np.sin(angle),
                             np.full_like(times, -scenario.height_m)], axis=-1)
    vel_n = scenario.target_north_mps - scenario.speed_mps * np.sin(angle)
    vel_e = scenario.target_east_mps + scenario.speed_mps * np.cos(angle)
    acc_n = -scenario.speed_mps * rate * np.cos(angle)
    acc_e = -scenario.speed_mps * rate * np.sin(angle)
    ground_speed = np.hypot(vel_n, vel_e)
    yaw = np.arctan2(vel_e, vel_n)
    course_rate = (vel_n * acc_e - vel_e * acc_n) / ground_speed**2
    roll = np.arctan(ground_speed * course_rate / GRAVITY_MPS2)
    pitch = np.zeros_like(times)
    pan, tilt = Gimbal().ideal_angles(roll, pitch, yaw, target - uav, np.zeros_like(times))
    pan = pan + POINTING_WOBBLE_RAD[0] * np.sin(0.5 * times)
    tilt = tilt + POINTING_WOBBLE_RAD[1] * np.cos(0.3 * times)
    attitude = CameraAttitude(roll, pitch, yaw, pan, tilt)
    u, v, in_view = project(camera, attitude, target - uav)
    if not in_view.all():
        raise ValueError("orbit_frames: the target leaves the image; widen the camera or reduce the wobble")
    return CameraFrames(times, uav, attitude, u, v), target


def to_geodetic(frames: CameraFrames, target_ned: np.ndarray, camera: PinholeCamera,
                origin: tuple[float, float, float] = (47.3, 8.5, 400.0)) -> tuple[CameraFrames, np.ndarray]:
    """Exact geodetic telemetry for the same geometry: the NED frame becomes the tangent plane at
    `origin`; the target is put on the ellipsoidal height it had at the origin (the tangent plane
    rises above the ellipsoid by ≈ d²/2R away from it); each frame's gimbal angles and pixel are
    recomputed in the local NED at its UAV."""
    import pymap3d

    uav = np.stack(pymap3d.ned2geodetic(*frames.position.T, *origin), axis=-1)
    target = np.stack(pymap3d.ned2geodetic(*target_ned.T, *origin), axis=-1)
    target[:, 2] = origin[2] - target_ned[:, 2]
    los = np.stack(pymap3d.geodetic2ned(*target.T, *uav.T), axis=-1)
    a = frames.attitude
    pan, tilt = Gimbal().ideal_angles(a.roll_rad, a.pitch_rad, a.yaw_rad, los, np.zeros(len(frames)))
    times = frames.time_s
    attitude = replace(a, pan_rad=pan + POINTING_WOBBLE_RAD[0] * np.sin(0.5 * times),
                       tilt_rad=tilt + POINTING_WOBBLE_RAD[1] * np.cos(0.3 * times))
    u, v, _ = project(camera, attitude, los)
    return CameraFrames(times, uav, attitude, u, v, geodetic=True), target


def horizontal_error(points: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.hypot(points[..., 0] - truth[..., 0], points[..., 1] - truth[..., 1])


def exactness(camera: PinholeCamera = REFERENCE_CAMERA) -> dict:
    """Largest errors with exact data: thesis construction, general ray, geodetic through pymap3d."""
    import pymap3d

    from fwguide.experiments.runs.geolocate import geolocate_frames

    frames, target = orbit_frames(OrbitScenario(), camera)
    thesis = thesis_geolocate_flat(camera, frames.attitude, frames.position, frames.pixel_u, frames.pixel_v, 0.0)
    ray = Geolocator(camera, FlatTerrain(0.0)).locate(frames)
    geo_frames, geo_target = to_geodetic(frames, target, camera)
    run = geolocate_frames(geo_frames, Geolocator(camera, FlatTerrain(400.0)), REFERENCE_NOISE, "none")
    ned = np.stack(pymap3d.geodetic2ned(*run.target_geodetic.T, *geo_target.T), axis=-1)
    return {
        "thesis_max_error_m": float(np.abs(thesis.points - target).max()),
        "ray_max_error_m": float(np.abs(ray.points - target).max()),
        "thesis_vs_ray_max_m": float(np.abs(thesis.points - ray.points).max()),
        "geodetic_max_error_m": float(np.linalg.norm(ned, axis=1).max()),
    }


def cep(errors: np.ndarray) -> tuple[float, float]:
    """(CEP, CE90): median and 90th percentile of horizontal error."""
    return float(np.percentile(errors, 50)), float(np.percentile(errors, 90))


def _filtered_final(runs: Sequence[tuple[CameraFrames, np.ndarray, float]], geolocator: Geolocator,
                    noise: CameraNoise, target_filter: TargetFilter) -> list[TargetTrack]:
    finals = []
    for frames, _truth, terrain_error in runs:
        fixes = Geolocator(geolocator.camera, FlatTerrain(terrain_error)).locate(frames)
        covariance = fix_covariance(geolocator, frames, noise)
        track = target_filter.run(frames.time_s, fixes.points, fixes.ok, covariance)
        finals.append(track)
    return finals


def stationary_analysis(runs_count: int = 100, seed: int = 1, yaw_bias_deg: float = 1.0,
                        correlation_time_s: float = 20.0) -> dict:
    """Monte Carlo over `runs_count` seeded runs of one orbit each (random start phase): the
    reference noise, with a yaw bias, and with GPS/attitude errors correlated over
    `correlation_time_s` (as real navigation errors are; white noise averages out far faster)."""
    camera, noise = REFERENCE_CAMERA, REFERENCE_NOISE
    geolocator = Geolocator(camera, FlatTerrain(0.0))
    rng = np.random.default_rng(seed)
    out: dict[str, Any] = {}
    cases = (("no_bias", noise), ("yaw_bias", replace(noise, attitude_bias_rad=(0.0, 0.0, math.radians(yaw_bias_deg)))),
             ("correlated", replace(noise, correlation_time_s=correlation_time_s)))
    for label, biased in cases:
        runs = []
        for _ in range(runs_count):
            frames, truth = orbit_frames(OrbitScenario(), camera, phase_rad=rng.uniform(0, 2 * math.pi))
            noisy, terrain_error = biased.corrupt(frames, rng)
            runs.append((noisy, truth, terrain_error))
        single = np.concatenate([horizontal_error(geolocator.locate(f).points, t) for f, t, _ in runs])
        out[f"{label}_single_cep_m"], out[f"{label}_single_ce90_m"] = cep(single)
        for name, target_filter in (("kalman", TargetFilter(acceleration_psd=0.5)),
                                    ("kalman_stationary", STATIONARY_FILTER)):
            tracks = _filtered_final(runs, geolocator, noise, target_filter)
            final = np.array([horizontal_error(tr.position[-1], t[-1]) for tr, (_, t, _) in zip(tracks, runs)])
            out[f"{label}_{name}_cep_m"], out[f"{label}_{name}_ce90_m"] = cep(final)
        calibrated = []
        for frames, truth, _ in runs:
            calibration = estimate_pointing_bias(geolocator, frames, noise.pixel_sigma_px)
            calibrated.append(horizontal_error(calibration.target_ned, truth[-1]))
            out.setdefault(f"{label}_estimated_yaw_bias_deg", []).append(math.degrees(calibration.yaw_bias_rad))
        out[f"{label}_calibrated_cep_m"], out[f"{label}_calibrated_ce90_m"] = cep(np.array(calibrated))
        biases = np.array(out.pop(f"{label}_estimated_yaw_bias_deg"))
        out[f"{label}_estimated_yaw_bias_mean_deg"] = float(biases.mean())
        out[f"{label}_estimated_yaw_bias_sd_deg"] = float(biases.std())
    out["runs"] = runs_count
    out["frames_per_run"] = len(orbit_frames(OrbitScenario(), camera)[0])
    return out


STATIONARY_FILTER = TargetFilter(model="cv", acceleration_psd=0.0, initial_speed_sigma_mps=0.0)
"""Velocity known to be zero: the covariance-weighted mean of all fixes."""

MOVING_FILTERS = {
    "cv q=0.01": TargetFilter(model="cv", acceleration_psd=0.01),
    "cv q=0.1": TargetFilter(model="cv", acceleration_psd=0.1),
    "cv q=0.5": TargetFilter(model="cv", acceleration_psd=0.5),
    "ca q_j=0.01": TargetFilter(model="ca", jerk_psd=0.01),
    "imm q=0.01/3 (CLI default)": TargetFilter(model="imm", acceleration_psd=0.01),
}


def moving_analysis(runs_count: int = 50, seed: int = 2, target_speed_mps: float = 10.0,
                    duration_s: float = 60.0, settle_s: float = 20.0) -> dict:
    """Target at `target_speed_mps` heading north-east, UAV on a scripted 250 m orbit around it."""
    camera, noise = REFERENCE_CAMERA, REFERENCE_NOISE
    geolocator = Geolocator(camera, FlatTerrain(0.0))
    speed = target_speed_mps / math.sqrt(2.0)
    scenario = OrbitScenario(radius_m=250.0, duration_s=duration_s, target_north_mps=speed, target_east_mps=speed)
    rng = np.random.default_rng(seed)
    truth_velocity = np.array([speed, speed])
    squared: dict[str, list[np.ndarray]] = {name: [] for name in MOVING_FILTERS}
    squared["finite differences (3.20)"] = []
    for _ in range(runs_count):
        frames, _ = orbit_frames(scenario, camera, phase_rad=rng.uniform(0, 2 * math.pi))
        noisy, terrain_error = noise.corrupt(frames, rng)
        fixes = Geolocator(camera, FlatTerrain(terrain_error)).locate(noisy)
        covariance = fix_covariance(geolocator, noisy, noise)
        late = frames.time_s >= settle_s
        for name, target_filter in MOVING_FILTERS.items():
            track = target_filter.run(noisy.time_s, fixes.points, fixes.ok, covariance)
            squared[name].append(np.sum((track.velocity[late, :2] - truth_velocity) ** 2, axis=1))
        fd = finite_difference(noisy.time_s, fixes.points, fixes.ok)
        squared["finite differences (3.20)"].append(np.sum((fd.velocity[late, :2] - truth_velocity) ** 2, axis=1))
    rms = {name: float(np.sqrt(np.mean(np.concatenate(values)))) for name, values in squared.items()}
    exact_frames, _ = orbit_frames(scenario, camera)
    exact_fixes = geolocator.locate(exact_frames)
    fd_exact = finite_difference(exact_frames.time_s, exact_fixes.points, exact_fixes.ok)
    exact_error = float(np.nanmax(np.abs(fd_exact.velocity[1:, :2] - truth_velocity)))
    return {"velocity_rms_mps": rms, "fd_exact_max_error_mps": exact_error, "runs": runs_count,
            "settle_s": settle_s, "target_speed_mps": target_speed_mps}


def error_budget(runs_count: int = 20, seed: int = 3) -> dict:
    """Single-frame CEP on the reference orbit with one error source at a time."""
    camera = REFERENCE_CAMERA
    sources = {
        "GPS 2 m horizontal, 3 m vertical": CameraNoise(position_sigma_m=2.0, vertical_sigma_m=3.0),
        "attitude 1° per axis": CameraNoise(attitude_sigma_rad=math.radians(1.0)),
        "gimbal 0.5°": CameraNoise(gimbal_sigma_rad=math.radians(0.5)),
        "pixel 2 px": CameraNoise(pixel_sigma_px=2.0),
        "terrain height 5 m": CameraNoise(terrain_sigma_m=5.0),
        "yaw bias 1° (no noise)": CameraNoise(attitude_bias_rad=(0.0, 0.0, math.radians(1.0))),
        "all of the reference noise": REFERENCE_NOISE,
    }
    rng = np.random.default_rng(seed)
    out = {}
    for name, noise in sources.items():
        errors = []
        for _ in range(runs_count):
            frames, truth = orbit_frames(OrbitScenario(), camera, phase_rad=rng.uniform(0, 2 * math.pi))
            noisy, terrain_error = noise.corrupt(frames, rng)
            fixes = Geolocator(camera, FlatTerrain(terrain_error)).locate(noisy)
            errors.append(horizontal_error(fixes.points, truth))
        out[name] = cep(np.concatenate(errors))
    return out
