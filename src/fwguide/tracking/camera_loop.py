"""Camera in the loop: the tracking guidance flies on the geolocated, filtered target estimate.

Each guidance step, per UAV (vectorised over N): the gimbal steps towards the current estimate,
the camera sees the true target if it is in view (and not hidden: `hidden_intervals_s`), the
measurement is corrupted by `CameraNoise` (white per frame), geolocated on flat ground, and a
constant-velocity Kalman filter (batched over N, measurement covariance by first-order
propagation) updates the estimate. Attitude: roll = bank, pitch = 0, yaw = heading (the kinematic
plant's coordinated flight).

Before the first detection the filter holds the hand-off cue: the target's position and velocity
at t = 0 with errors drawn with σ `cue_sigma_m` and `cue_speed_sigma_mps` per axis, and those σ as
its covariance; it predicts from there, so the UAV flies to the cue and the first fix comes when
the target is in view. Search (docs/tracking.md, "Occlusion and search"): while the estimate's
horizontal uncertainty, `search_sigmas`·σ (σ of the covariance's major axis), is wider than the
camera's footprint radius (slant range × tan of the half field of view across the image's short
side), the gimbal sweeps an Archimedean spiral about the estimate, 1.5 footprint radii per turn,
out to that width and round again, the aim point moving 3 footprint radii per second (or as fast
as half the gimbal's rate allows).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fwguide.messages import Kinematics, UAVState
from fwguide.sensing.camera import CameraAttitude, PinholeCamera, project
from fwguide.sensing.camera_noise import CameraNoise, fix_covariance
from fwguide.sensing.estimation import MEASUREMENT_FLOOR_M2, cv_matrices
from fwguide.sensing.geolocation import CameraFrames, Geolocator
from fwguide.sensing.gimbal import Gimbal
from fwguide.sensing.terrain import FlatTerrain
from fwguide.messages import TargetState

SEARCH_PITCH_FOOTPRINTS = 1.5
"""Spiral pitch per turn, in footprint radii (a footprint is two radii wide, so turns overlap)."""
SEARCH_SPEED_FOOTPRINTS_PER_S = 3.0
"""How fast the search moves its aim point over the ground, in footprint radii per second."""


def merged_intervals(intervals: tuple[tuple[float, float], ...] | list[list[float]]) -> tuple[tuple[float, float], ...]:
    """Occlusion intervals sorted and merged where they overlap or touch: one occlusion each."""
    merged: list[list[float]] = []
    for start, end in sorted((float(a), float(b)) for a, b in intervals):
        if merged and start <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], end)
        else:
            merged.append([start, end])
    return tuple((a, b) for a, b in merged)


@dataclass(frozen=True)
class SensorState:
    pan_rad: np.ndarray
    tilt_rad: np.ndarray
    x: np.ndarray  # (N, 6): position (NED), velocity
    p: np.ndarray  # (N, 6, 6)
    started: np.ndarray  # (N,) bool: has had a fix
    r: np.ndarray | None = None  # (N, 3, 3) last propagated fix covariance
    r_age_s: float = float("inf")
    search_phase_rad: np.ndarray | None = None  # (N,) the spiral's angle; None: not searching yet
    time_s: float = 0.0  # when the filter's estimate holds


@dataclass(frozen=True)
class SensorReport:
    """What the camera did this step, arrays (N,): target in the image (and not hidden), a fix
    used by the filter, the gimbal searching; `hidden` (scalar) whether an occlusion is on."""

    visible: np.ndarray
    fixed: np.ndarray
    searching: np.ndarray
    hidden: bool


@dataclass(frozen=True)
class CameraInTheLoop:
    camera: PinholeCamera
    noise: CameraNoise
    gimbal: Gimbal = Gimbal()
    ground_height_m: float = 0.0
    acceleration_psd: float = 0.5
    cue_sigma_m: float = 50.0
    cue_speed_sigma_mps: float = 2.0
    hidden_intervals_s: tuple[tuple[float, float], ...] = field(default=())
    search_sigmas: float = 3.0
    covariance_every_s: float = 0.5
    """The fix covariance (22 geolocations) is re-propagated this often; the geometry changes
    slowly against it."""
    _hidden_starts: np.ndarray = field(init=False, repr=False, compare=False)
    _hidden_ends: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden_intervals_s", merged_intervals(self.hidden_intervals_s))
        starts = np.array([start for start, _ in self.hidden_intervals_s], dtype=float)
        ends = np.array([end for _, end in self.hidden_intervals_s], dtype=float)
        object.__setattr__(self, "_hidden_starts", starts)
        object.__setattr__(self, "_hidden_ends", ends)

    def hidden(self, time_s: float) -> bool:
        """Whether an occlusion is on at `time_s` (intervals [t0, t1), merged and sorted)."""
        k = int(np.searchsorted(self._hidden_starts, float(time_s), side="right")) - 1
        return k >= 0 and time_s < float(self._hidden_ends[k])

    def initial(self, count: int, truth: TargetState, rng: np.random.Generator) -> SensorState:
        """The filter at the hand-off cue: truth at t = 0 plus the cue's errors, their σ as covariance."""
        x = np.zeros((count, 6))
        x[:, 0] = np.broadcast_to(truth.north_m, (count,)) + self.cue_sigma_m * rng.standard_normal(count)
        x[:, 1] = np.broadcast_to(truth.east_m, (count,)) + self.cue_sigma_m * rng.standard_normal(count)
        x[:, 2] = -self.ground_height_m
        x[:, 3] = np.broadcast_to(truth.north_mps, (count,)) + self.cue_speed_sigma_mps * rng.standard_normal(count)
        x[:, 4] = np.broadcast_to(truth.east_mps, (count,)) + self.cue_speed_sigma_mps * rng.standard_normal(count)
        # Floors keep the first fixes informative when the cue is said to be exact.
        position_var, speed_var = max(self.cue_sigma_m, 1.0) ** 2, max(self.cue_speed_sigma_mps, 0.1) ** 2
        p = np.zeros((count, 6, 6))
        p[:] = np.diag([position_var, position_var, 1.0, speed_var, speed_var, 0.01])
        return SensorState(np.zeros(count), np.full(count, -np.pi / 4), x, p, np.zeros(count, dtype=bool))

    @staticmethod
    def estimate(state: SensorState) -> TargetState:
        """The filter's estimate of the target (position and velocity on the ground)."""
        count = state.started.size
        return TargetState(state.x[:, 0].copy(), state.x[:, 1].copy(), state.x[:, 3].copy(), state.x[:, 4].copy(),
                           np.zeros(count))

    def _search_aim(self, state: SensorState, uav_ned: np.ndarray, aim_ned: np.ndarray,
                    dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(aim point, spiral phase, searching) of the search pattern about the estimate."""
        count = state.started.size
        horizontal = state.p[:, :2, :2]
        sigma = np.sqrt(np.maximum(np.linalg.eigvalsh(horizontal)[:, -1], 0.0))
        slant = np.linalg.norm(aim_ned - uav_ned, axis=1)
        half_fov = math.atan(0.5 * min(self.camera.width_px, self.camera.height_px) / self.camera.focal_px)
        footprint = np.maximum(slant * math.tan(half_fov), 1.0)
        width = self.search_sigmas * sigma
        searching = width > footprint
        phase = state.search_phase_rad if state.search_phase_rad is not None else np.zeros(count)
        pitch = SEARCH_PITCH_FOOTPRINTS * footprint / (2.0 * np.pi)
        radius = pitch * phase
        speed = np.minimum(SEARCH_SPEED_FOOTPRINTS_PER_S * footprint, 0.5 * self.gimbal.rate_limit_rps * slant)
        phase = phase + speed * dt_s / np.maximum(radius, footprint)
        phase = np.where(pitch * phase > width, 0.0, phase)
        phase = np.where(searching, phase, 0.0)
        radius = pitch * phase
        offset = np.stack([radius * np.cos(phase), radius * np.sin(phase), np.zeros(count)], axis=-1)
        return np.where(searching[:, None], aim_ned + offset, aim_ned), phase, searching

    def step(self, state: SensorState, uav: UAVState, kinematics: Kinematics, truth: TargetState, time_s: float,
             dt_s: float, rng: np.random.Generator) -> tuple[TargetState, SensorState, SensorReport]:
        count = state.started.size
        roll, pitch, yaw = uav.bank_rad, np.zeros(count), uav.heading_rad
        uav_ned = np.stack([uav.north_m, uav.east_m, -uav.altitude_m], axis=-1)
        # Predict the filter to now, then aim at the predicted estimate (or search about it).
        ahead_s = max(time_s - state.time_s, 0.0)
        x, p = _predict(state.x, state.p, ahead_s, self.acceleration_psd) if ahead_s > 0.0 else (state.x, state.p)
        r_last, r_age = state.r, state.r_age_s + dt_s
        state = SensorState(state.pan_rad, state.tilt_rad, x, p, state.started, r_last, r_age, state.search_phase_rad,
                            time_s)
        estimate_ned = np.stack([x[:, 0], x[:, 1], np.full(count, -self.ground_height_m)], axis=-1)
        aim_ned, phase, searching = self._search_aim(state, uav_ned, estimate_ned, dt_s)
        pointing = self.gimbal.step(self.camera, roll, pitch, yaw, aim_ned - uav_ned, state.pan_rad, state.tilt_rad,
                                    dt_s)
        truth_ned = np.stack([np.broadcast_to(truth.north_m, (count,)), np.broadcast_to(truth.east_m, (count,)),
                              np.full(count, -self.ground_height_m)], axis=-1)
        attitude = CameraAttitude(roll, pitch, yaw, pointing.pan_rad, pointing.tilt_rad)
        u, v, visible = project(self.camera, attitude, truth_ned - uav_ned)
        hidden = self.hidden(time_s)
        visible = visible & (not hidden)
        u = np.where(visible, u, np.nan)
        v = np.where(visible, v, np.nan)
        frames = CameraFrames(np.full(count, time_s), uav_ned, attitude, u, v)
        noisy, terrain_error = self.noise.corrupt(frames, rng)
        geolocator = Geolocator(self.camera, FlatTerrain(self.ground_height_m + terrain_error))
        fixes = geolocator.locate(noisy)
        ok = fixes.ok & visible
        if np.any(ok):
            if r_last is None or r_age >= self.covariance_every_s:
                r_last = fix_covariance(Geolocator(self.camera, FlatTerrain(self.ground_height_m)), noisy, self.noise)
                r_last = r_last + MEASUREMENT_FLOOR_M2 * np.eye(3)
                r_age = 0.0
            x, p = _update(x, p, fixes.points, r_last, ok)
        state = SensorState(pointing.pan_rad, pointing.tilt_rad, x, p, state.started | ok, r_last, r_age, phase, time_s)
        return self.estimate(state), state, SensorReport(visible, ok, searching, hidden)


def _predict(x: np.ndarray, p: np.ndarray, dt: float, q: float) -> tuple[np.ndarray, np.ndarray]:
    f, process = cv_matrices(dt, q)
    return x @ f.T, f @ p @ f.T + process


def _update(x: np.ndarray, p: np.ndarray, z: np.ndarray, r: np.ndarray,
            mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched Kalman update of position measurements z (N, 3) with covariances r (N, 3, 3)."""
    if not np.any(mask):
        return x.copy(), p.copy()
    x, p = x.copy(), p.copy()
    i = np.flatnonzero(mask)
    pi, xi = p[i], x[i]
    s = pi[:, :3, :3] + r[i]
    gain = np.swapaxes(np.linalg.solve(s, pi[:, :3, :]), 1, 2)  # (M, 6, 3) = P Hᵀ S⁻¹
    innovation = z[i] - xi[:, :3]
    x[i] = xi + np.einsum("mij,mj->mi", gain, innovation)
    i_kh = np.broadcast_to(np.eye(6), pi.shape).copy()
    i_kh[:, :, :3] -= gain
    p[i] = i_kh @ pi @ np.swapaxes(i_kh, 1, 2) + gain @ r[i] @ np.swapaxes(gain, 1, 2)
    return x, p
