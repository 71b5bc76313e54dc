"""Pan-tilt gimbal pointing at a world point, with angle and rate limits (Beard & McLain §13.2).

The line of sight in body axes r_b = R_nbᵀ·(p_T − p_u) gives the ideal angles
α = atan2(r_y, r_x), β = atan2(−r_z, √(r_x² + r_y²)) (the conventions of `fwguide.rotations`:
tilt positive up, so a target below has β < 0). Straight below (r_x = r_y = 0) the pan is
undefined and is held at its current value. The commanded angles are clipped into the angle
limits and reached at most at the rate limit; a full-circle pan (limits spanning 2π) turns the
short way round. `in_view` says whether the camera still sees the target after the step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import column, njit
from fwguide.sensing.camera import CameraAttitude, PinholeCamera, project
from fwguide.sensing.pointing import full_circle_pan_at, gimbal_step_at, ideal_angles_at


@dataclass(frozen=True)
class GimbalPointing:
    """Angles after one gimbal step, arrays (N,): pan, tilt, whether a limit bound the command,
    the pointing error (angle between the optical axis and the line of sight) and in_view."""

    pan_rad: np.ndarray
    tilt_rad: np.ndarray
    limited: np.ndarray
    pointing_error_rad: np.ndarray
    in_view: np.ndarray


@dataclass(frozen=True)
class Gimbal:
    pan_min_rad: float = -math.pi
    pan_max_rad: float = math.pi
    tilt_min_rad: float = -math.pi / 2
    tilt_max_rad: float = math.radians(10.0)
    rate_limit_rps: float = math.radians(120.0)

    def __post_init__(self) -> None:
        if not self.pan_min_rad < self.pan_max_rad:
            raise ValueError(f"pan limits [{self.pan_min_rad}, {self.pan_max_rad}]: min must be below max")
        if not self.tilt_min_rad < self.tilt_max_rad:
            raise ValueError(f"tilt limits [{self.tilt_min_rad}, {self.tilt_max_rad}]: min must be below max")
        if not self.rate_limit_rps > 0:
            raise ValueError(f"rate_limit_rps = {self.rate_limit_rps!r}: must be > 0")

    @property
    def full_circle_pan(self) -> bool:
        return bool(full_circle_pan_at(self.pan_min_rad, self.pan_max_rad))

    @property
    def limits(self) -> tuple[float, float, float, float, float]:
        """(pan min, pan max, tilt min, tilt max, rate limit), as `pointing.gimbal_step_at` takes them."""
        return self.pan_min_rad, self.pan_max_rad, self.tilt_min_rad, self.tilt_max_rad, self.rate_limit_rps

    def ideal_angles(self, roll_rad: ArrayLike, pitch_rad: ArrayLike, yaw_rad: ArrayLike, line_of_sight_ned: ArrayLike,
                     current_pan_rad: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(pan, tilt) that put p_T on the optical axis, unlimited; pan held when straight below
        (`pointing.ideal_angles_at` over N)."""
        los = np.asarray(line_of_sight_ned, dtype=float).reshape(-1, 3)
        count = los.shape[0]
        pan, tilt = np.empty(count), np.empty(count)
        _ideal_angles(column(roll_rad, count), column(pitch_rad, count), column(yaw_rad, count),
                      np.ascontiguousarray(los), column(current_pan_rad, count), pan, tilt)
        return pan, tilt

    def step(self, camera: PinholeCamera, roll_rad: ArrayLike, pitch_rad: ArrayLike, yaw_rad: ArrayLike,
             line_of_sight_ned: np.ndarray, pan_rad: ArrayLike, tilt_rad: ArrayLike, dt_s: float) -> GimbalPointing:
        """Move from (pan, tilt) towards the target within the limits during dt_s (`pointing.gimbal_step_at` over N)."""
        los = np.ascontiguousarray(np.asarray(line_of_sight_ned, dtype=float).reshape(-1, 3))
        count = los.shape[0]
        roll, pitch, yaw = column(roll_rad, count), column(pitch_rad, count), column(yaw_rad, count)
        new_pan, new_tilt, limited = np.empty(count), np.empty(count), np.empty(count, dtype=bool)
        _gimbal_steps(self.limits, roll, pitch, yaw, los, column(pan_rad, count), column(tilt_rad, count),
                      float(dt_s), new_pan, new_tilt, limited)
        attitude = CameraAttitude(roll, pitch, yaw, new_pan, new_tilt)
        _, _, in_view = project(camera, attitude, los)
        axis = attitude.camera_to_ned()[:, :, 0]
        error = np.arctan2(np.linalg.norm(np.cross(axis, los), axis=1), np.einsum("ni,ni->n", axis, los))
        return GimbalPointing(new_pan, new_tilt, limited, error, in_view)


@njit
def _ideal_angles(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray, los: np.ndarray, current_pan: np.ndarray,
                  pan: np.ndarray, tilt: np.ndarray) -> None:
    for i in range(pan.size):
        pan[i], tilt[i] = ideal_angles_at(roll[i], pitch[i], yaw[i], los[i, 0], los[i, 1], los[i, 2], current_pan[i])


@njit
def _gimbal_steps(limits: tuple[float, float, float, float, float], roll: np.ndarray, pitch: np.ndarray,
                  yaw: np.ndarray, los: np.ndarray, pan: np.ndarray, tilt: np.ndarray, dt_s: float,
                  new_pan: np.ndarray, new_tilt: np.ndarray, limited: np.ndarray) -> None:
    for i in range(pan.size):
        new_pan[i], new_tilt[i], limited[i] = gimbal_step_at(limits, roll[i], pitch[i], yaw[i], los[i, 0], los[i, 1],
                                                             los[i, 2], pan[i], tilt[i], dt_s)
