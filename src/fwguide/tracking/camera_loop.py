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

One step of one UAV is one compiled kernel, `camera_step_at`, of the sensing kernels
(`sensing.pointing`, `sensing.position_filter`); `CameraInTheLoop.step` runs it over N, and the
compiled tracking loop (`sim.tracking_loop`) calls it in its own step. The filter's state is a
(SENSOR_ROWS, N) block, `SensorState` its view. Each step draws 10·N + 1 standard normals from the
camera's stream (`step_normals`): per UAV 6 for position and attitude, then per UAV 2 for the
gimbal angles, 2 for the pixel, and one terrain-height error shared by the frame. Per UAV:
Gauss–Markov noise (`correlation_time_s` > 0) is correlated over that UAV's frames, and the fix
covariance is re-propagated every `covariance_every_s` of that UAV's own clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fwguide.compiled import column, njit
from fwguide.messages import Kinematics, TargetState, UAVState
from fwguide.sensing.camera import PinholeCamera
from fwguide.sensing.camera_noise import CameraNoise
from fwguide.sensing.estimation import MEASUREMENT_FLOOR_M2
from fwguide.sensing.geolocation import DEFAULT_MAX_RANGE_M
from fwguide.sensing.gimbal import Gimbal
from fwguide.sensing.pointing import INPUTS, camera_to_ned_at, flat_fix_at, flat_fix_covariance_at, gimbal_step_at, \
    project_at
from fwguide.sensing.position_filter import COVARIANCE, STATE, cv_predict_at, horizontal_sigma_at, position_update_at

SEARCH_PITCH_FOOTPRINTS = 1.5
"""Spiral pitch per turn, in footprint radii (a footprint is two radii wide, so turns overlap)."""
SEARCH_SPEED_FOOTPRINTS_PER_S = 3.0
"""How fast the search moves its aim point over the ground, in footprint radii per second."""
NOISE_CHANNELS = 6
"""Position n, e, d and attitude roll, pitch, yaw: the noise that may be Gauss–Markov."""

SENSOR_FIELDS = ("pan_rad", "tilt_rad", *(f"x{k}" for k in range(STATE)), *(f"p{k}" for k in range(COVARIANCE)),
                 "started", *(f"r{k}" for k in range(9)), "r_age_s", "search_phase_rad",
                 *(f"noise{k}" for k in range(NOISE_CHANNELS)), "noise_started", "time_s")
"""The rows of a sensor block: gimbal angles, the filter's x (p, v in NED) and P (row by row), had a
fix, the last fix covariance R and its age, the search spiral's angle, the Gauss–Markov noise and
whether it has begun, and when the estimate holds."""
PAN, TILT = 0, 1
X = 2
P = X + STATE
STARTED = P + COVARIANCE
R = STARTED + 1
R_AGE = R + 9
PHASE = R_AGE + 1
NOISE = PHASE + 1
NOISE_STARTED = NOISE + NOISE_CHANNELS
TIME = NOISE_STARTED + 1

CAMERA_PARAMETERS = ("focal_px", "principal_u", "principal_v", "width_px", "height_px", "pan_min_rad", "pan_max_rad",
                     "tilt_min_rad", "tilt_max_rad", "rate_limit_rps", "ground_height_m", "acceleration_psd",
                     "search_sigmas", "covariance_every_s", "max_range_m", "correlation_time_s",
                     *(f"sigma{k}" for k in range(INPUTS)), "roll_bias_rad", "pitch_bias_rad", "yaw_bias_rad",
                     "pan_bias_rad", "tilt_bias_rad")
"""A camera loop's parameters as one float64 array (`CameraInTheLoop.parameters`); sigma0–10 are
`CameraNoise.input_sigmas()`."""
(C_FOCAL, C_PRINCIPAL_U, C_PRINCIPAL_V, C_WIDTH, C_HEIGHT, C_PAN_MIN, C_PAN_MAX, C_TILT_MIN, C_TILT_MAX, C_RATE,
 C_GROUND, C_ACCELERATION_PSD, C_SEARCH_SIGMAS, C_COVARIANCE_EVERY, C_MAX_RANGE, C_CORRELATION) = range(16)
C_SIGMA = 16
C_BIAS = C_SIGMA + INPUTS


def step_normals(count: int) -> int:
    """How many standard normals one camera step of `count` UAVs draws."""
    return 10 * count + 1


def merged_intervals(intervals: tuple[tuple[float, float], ...] | list[list[float]]) -> tuple[tuple[float, float], ...]:
    """Occlusion intervals sorted and merged where they overlap or touch: one occlusion each."""
    merged: list[list[float]] = []
    for start, end in sorted((float(a), float(b)) for a, b in intervals):
        if merged and start <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], end)
        else:
            merged.append([start, end])
    return tuple((a, b) for a, b in merged)


@njit
def hidden_at(starts: np.ndarray, ends: np.ndarray, time_s: float) -> bool:
    """Whether an occlusion is on at `time_s` (merged, sorted intervals [t0, t1))."""
    k = np.searchsorted(starts, time_s, side="right") - 1
    return bool(k >= 0 and time_s < ends[k])


@njit
def search_aim_at(C: np.ndarray, estimate_n: float, estimate_e: float, p: np.ndarray, north_m: float, east_m: float,
                  down_m: float, phase_rad: float, dt_s: float) -> tuple[float, float, float, bool]:
    """(aim north, aim east, spiral angle, searching) of the search about the estimate (the module
    docstring's rule); the aim is on the ground, at the estimate when not searching."""
    sigma = horizontal_sigma_at(p)
    ground_d = -C[C_GROUND]
    d_n, d_e, d_d = estimate_n - north_m, estimate_e - east_m, ground_d - down_m
    slant = math.sqrt(d_n * d_n + d_e * d_e + d_d * d_d)
    half_fov = math.atan(0.5 * min(C[C_WIDTH], C[C_HEIGHT]) / C[C_FOCAL])
    footprint = max(slant * math.tan(half_fov), 1.0)
    width = C[C_SEARCH_SIGMAS] * sigma
    if not width > footprint:
        return estimate_n, estimate_e, 0.0, False
    pitch = SEARCH_PITCH_FOOTPRINTS * footprint / (2.0 * math.pi)
    speed = min(SEARCH_SPEED_FOOTPRINTS_PER_S * footprint, 0.5 * C[C_RATE] * slant)
    phase = phase_rad + speed * dt_s / max(pitch * phase_rad, footprint)
    if pitch * phase > width:
        phase = 0.0
    radius = pitch * phase
    return estimate_n + radius * math.cos(phase), estimate_e + radius * math.sin(phase), phase, True


@njit
def camera_step_at(C: np.ndarray, S: np.ndarray, i: int, normals: np.ndarray, north_m: float, east_m: float,
                   altitude_m: float, bank_rad: float, heading_rad: float, truth_north_m: float, truth_east_m: float,
                   time_s: float, dt_s: float, hidden: bool) -> tuple[float, float, float, float, bool, bool, bool]:
    """One camera step of UAV i (column i of the sensor block S, in place), from its pose (roll =
    bank, pitch 0, yaw = heading) and the true target: predict the filter to `time_s`, aim (or
    search), step the gimbal, see the target if in view and not `hidden`, corrupt the frame with
    this step's `normals` (`step_normals` of them), geolocate it on flat ground, update the filter.
    Returns (estimate n, e, v_n, v_e, visible, fixed, searching)."""
    count = (normals.size - 1) // 10
    camera = (C[C_FOCAL], C[C_PRINCIPAL_U], C[C_PRINCIPAL_V], C[C_WIDTH], C[C_HEIGHT])
    ground_height = C[C_GROUND]
    x, p = S[X:X + STATE, i], S[P:P + COVARIANCE, i]
    ahead = max(time_s - S[TIME, i], 0.0)
    if ahead > 0.0:
        cv_predict_at(x, p, ahead, C[C_ACCELERATION_PSD])
    S[R_AGE, i] = S[R_AGE, i] + dt_s
    S[TIME, i] = time_s
    down = -altitude_m
    aim_n, aim_e, phase, searching = search_aim_at(C, x[0], x[1], p, north_m, east_m, down, S[PHASE, i], dt_s)
    pan, tilt, _ = gimbal_step_at((C[C_PAN_MIN], C[C_PAN_MAX], C[C_TILT_MIN], C[C_TILT_MAX], C[C_RATE]), bank_rad, 0.0,
                                  heading_rad, aim_n - north_m, aim_e - east_m, -ground_height - down, S[PAN, i],
                                  S[TILT, i], dt_s)
    u, v, visible = project_at(camera, camera_to_ned_at(bank_rad, 0.0, heading_rad, pan, tilt),
                               truth_north_m - north_m, truth_east_m - east_m, -ground_height - down)
    visible = visible and not hidden
    if not visible:
        u, v = math.nan, math.nan
    # The frame's errors: position and attitude (white, or Gauss–Markov over this UAV's frames),
    # gimbal angles, pixel, and the frame's terrain height.
    decay = math.exp(-dt_s / C[C_CORRELATION]) if C[C_CORRELATION] > 0.0 else 0.0
    correlated = decay > 0.0 and S[NOISE_STARTED, i] != 0.0
    for channel in range(NOISE_CHANNELS):
        white = normals[NOISE_CHANNELS * i + channel] * C[C_SIGMA + channel]
        if correlated:
            white = decay * S[NOISE + channel, i] + math.sqrt(1.0 - decay * decay) * white
        S[NOISE + channel, i] = white
    S[NOISE_STARTED, i] = 1.0
    pose = (north_m + S[NOISE, i], east_m + S[NOISE + 1, i], down + S[NOISE + 2, i],
            bank_rad + (S[NOISE + 3, i] + C[C_BIAS]), 0.0 + (S[NOISE + 4, i] + C[C_BIAS + 1]),
            heading_rad + (S[NOISE + 5, i] + C[C_BIAS + 2]),
            pan + (normals[6 * count + 2 * i] * C[C_SIGMA + 6] + C[C_BIAS + 3]),
            tilt + (normals[6 * count + 2 * i + 1] * C[C_SIGMA + 7] + C[C_BIAS + 4]),
            u + normals[8 * count + 2 * i] * C[C_SIGMA + 8], v + normals[8 * count + 2 * i + 1] * C[C_SIGMA + 9])
    terrain_error = normals[10 * count] * C[C_SIGMA + 10]
    ok, fix_n, fix_e, fix_d = flat_fix_at(camera, pose[0], pose[1], pose[2],
                                          camera_to_ned_at(pose[3], pose[4], pose[5], pose[6], pose[7]), pose[8],
                                          pose[9], ground_height + terrain_error, C[C_MAX_RANGE])
    ok = ok and visible
    if ok:
        r = S[R:R + 9, i]
        if S[R_AGE, i] >= C[C_COVARIANCE_EVERY]:
            sigmas = (C[C_SIGMA], C[C_SIGMA + 1], C[C_SIGMA + 2], C[C_SIGMA + 3], C[C_SIGMA + 4], C[C_SIGMA + 5],
                      C[C_SIGMA + 6], C[C_SIGMA + 7], C[C_SIGMA + 8], C[C_SIGMA + 9], C[C_SIGMA + 10])
            flat_fix_covariance_at(camera, pose, ground_height, C[C_MAX_RANGE], sigmas, r)
            for axis in range(3):
                r[4 * axis] += MEASUREMENT_FLOOR_M2
            S[R_AGE, i] = 0.0
        ok = position_update_at(x, p, fix_n, fix_e, fix_d, r)  # False: S not positive definite, no fix used
        if ok:
            S[STARTED, i] = 1.0
    S[PAN, i], S[TILT, i], S[PHASE, i] = pan, tilt, phase
    return x[0], x[1], x[3], x[4], visible, ok, searching


@njit
def camera_steps(C: np.ndarray, S: np.ndarray, normals: np.ndarray, north_m: np.ndarray, east_m: np.ndarray,
                 altitude_m: np.ndarray, bank_rad: np.ndarray, heading_rad: np.ndarray, truth_north_m: np.ndarray,
                 truth_east_m: np.ndarray, time_s: float, dt_s: float, hidden: bool, estimate: np.ndarray,
                 report: np.ndarray) -> None:
    """`camera_step_at` of every UAV: estimate (4, N) n, e, v_n, v_e; report (3, N) visible, fixed, searching."""
    for i in range(S.shape[1]):
        (estimate[0, i], estimate[1, i], estimate[2, i], estimate[3, i], report[0, i], report[1, i],
         report[2, i]) = camera_step_at(C, S, i, normals, north_m[i], east_m[i], altitude_m[i], bank_rad[i],
                                        heading_rad[i], truth_north_m[i], truth_east_m[i], time_s, dt_s, hidden)


class SensorState:
    """The camera loop's state for N UAVs: a view of its (SENSOR_ROWS, N) block."""

    def __init__(self, block: np.ndarray) -> None:
        self.block = block

    @property
    def count(self) -> int:
        return int(self.block.shape[1])

    @property
    def pan_rad(self) -> np.ndarray:
        return self.block[PAN]

    @property
    def tilt_rad(self) -> np.ndarray:
        return self.block[TILT]

    @property
    def x(self) -> np.ndarray:
        """(N, 6) the filter's position (NED) and velocity."""
        return self.block[X:X + STATE].T

    @property
    def p(self) -> np.ndarray:
        """(N, 6, 6) the filter's covariance."""
        return self.block[P:P + COVARIANCE].T.reshape(self.count, STATE, STATE)

    @property
    def started(self) -> np.ndarray:
        """(N,) bool: has had a fix."""
        return self.block[STARTED] != 0.0

    @property
    def r(self) -> np.ndarray:
        """(N, 3, 3) the last propagated fix covariance (0 before the first)."""
        return self.block[R:R + 9].T.reshape(self.count, 3, 3)

    @property
    def search_phase_rad(self) -> np.ndarray:
        return self.block[PHASE]

    @property
    def time_s(self) -> float:
        """When the filter's estimate holds."""
        return float(self.block[TIME, 0]) if self.count else 0.0

    def moved(self, north_m: float = 0.0, east_m: float = 0.0) -> "SensorState":
        """A copy with the estimate's position moved (a wrong cue, in tests and studies)."""
        block = self.block.copy()
        block[X] += north_m
        block[X + 1] += east_m
        return SensorState(block)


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
    max_range_m: float = DEFAULT_MAX_RANGE_M
    """The longest line of sight geolocated (`Geolocator.max_range_m`)."""
    hidden_starts: np.ndarray = field(init=False, repr=False, compare=False)
    hidden_ends: np.ndarray = field(init=False, repr=False, compare=False)
    parameters: np.ndarray = field(init=False, repr=False, compare=False)
    """CAMERA_PARAMETERS, the kernels' view of this loop."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden_intervals_s", merged_intervals(self.hidden_intervals_s))
        starts = np.array([start for start, _ in self.hidden_intervals_s], dtype=float)
        ends = np.array([end for _, end in self.hidden_intervals_s], dtype=float)
        object.__setattr__(self, "hidden_starts", starts)
        object.__setattr__(self, "hidden_ends", ends)
        camera, gimbal, noise = self.camera, self.gimbal, self.noise
        values = [camera.focal_px, camera.principal_u, camera.principal_v, camera.width_px, camera.height_px,
                  *gimbal.limits, self.ground_height_m, self.acceleration_psd, self.search_sigmas,
                  self.covariance_every_s, self.max_range_m, noise.correlation_time_s, *noise.input_sigmas(),
                  *noise.attitude_bias_rad, *noise.gimbal_bias_rad]
        object.__setattr__(self, "parameters", np.array(values, dtype=float))
        assert self.parameters.size == len(CAMERA_PARAMETERS)

    def hidden(self, time_s: float) -> bool:
        """Whether an occlusion is on at `time_s` (intervals [t0, t1), merged and sorted)."""
        return bool(hidden_at(self.hidden_starts, self.hidden_ends, float(time_s)))

    def initial(self, count: int, truth: TargetState, rng: np.random.Generator) -> SensorState:
        """The filter at the hand-off cue: truth at t = 0 plus the cue's errors, their σ as covariance."""
        block = np.zeros((len(SENSOR_FIELDS), count))
        block[X] = np.broadcast_to(truth.north_m, (count,)) + self.cue_sigma_m * rng.standard_normal(count)
        block[X + 1] = np.broadcast_to(truth.east_m, (count,)) + self.cue_sigma_m * rng.standard_normal(count)
        block[X + 2] = -self.ground_height_m
        block[X + 3] = np.broadcast_to(truth.north_mps, (count,)) + self.cue_speed_sigma_mps * rng.standard_normal(count)
        block[X + 4] = np.broadcast_to(truth.east_mps, (count,)) + self.cue_speed_sigma_mps * rng.standard_normal(count)
        # Floors keep the first fixes informative when the cue is said to be exact.
        position_var, speed_var = max(self.cue_sigma_m, 1.0) ** 2, max(self.cue_speed_sigma_mps, 0.1) ** 2
        block[P:P + COVARIANCE] = np.diag([position_var, position_var, 1.0, speed_var, speed_var, 0.01]).reshape(-1, 1)
        block[TILT] = -np.pi / 4
        block[R_AGE] = np.inf  # no fix covariance yet: the first fix propagates one
        return SensorState(block)

    @staticmethod
    def estimate(state: SensorState) -> TargetState:
        """The filter's estimate of the target (position and velocity on the ground)."""
        block = state.block
        return TargetState(block[X].copy(), block[X + 1].copy(), block[X + 3].copy(), block[X + 4].copy(),
                           np.zeros(state.count))

    def step(self, state: SensorState, uav: UAVState, kinematics: Kinematics, truth: TargetState, time_s: float,
             dt_s: float, rng: np.random.Generator) -> tuple[TargetState, SensorState, SensorReport]:
        """One step of every UAV (`camera_step_at`), drawing its normals from `rng`."""
        count = state.count
        block = state.block.copy()
        normals = rng.standard_normal(step_normals(count))
        hidden = self.hidden(time_s)
        estimate, report = np.empty((4, count)), np.zeros((3, count), dtype=bool)
        camera_steps(self.parameters, block, normals, column(uav.north_m, count), column(uav.east_m, count),
                     column(uav.altitude_m, count), column(uav.bank_rad, count), column(uav.heading_rad, count),
                     column(truth.north_m, count), column(truth.east_m, count), float(time_s), float(dt_s), hidden,
                     estimate, report)
        seen = TargetState(estimate[0], estimate[1], estimate[2], estimate[3], np.zeros(count))
        return seen, SensorState(block), SensorReport(report[0], report[1], report[2], hidden)
