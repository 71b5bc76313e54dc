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

from fwguide.frames import wrap_angle
from fwguide.rotations import apply_transpose, body_to_ned
from fwguide.sensing.camera import CameraAttitude, PinholeCamera, project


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
        return self.pan_max_rad - self.pan_min_rad >= 2.0 * math.pi - 1e-12

    def ideal_angles(self, roll_rad: ArrayLike, pitch_rad: ArrayLike, yaw_rad: ArrayLike, line_of_sight_ned: ArrayLike,
                     current_pan_rad: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(pan, tilt) that put p_T on the optical axis, unlimited; pan held when straight below."""
        body = apply_transpose(body_to_ned(roll_rad, pitch_rad, yaw_rad), np.asarray(line_of_sight_ned, dtype=float))
        horizontal = np.hypot(body[:, 0], body[:, 1])
        scale = np.linalg.norm(body, axis=1)
        below = horizontal <= 1e-9 * np.maximum(scale, 1e-300)
        pan = np.where(below, current_pan_rad, np.arctan2(body[:, 1], body[:, 0]))
        tilt = np.arctan2(-body[:, 2], horizontal)
        return pan, tilt

    def step(self, camera: PinholeCamera, roll_rad: ArrayLike, pitch_rad: ArrayLike, yaw_rad: ArrayLike,
             line_of_sight_ned: np.ndarray, pan_rad: ArrayLike, tilt_rad: ArrayLike, dt_s: float) -> GimbalPointing:
        """Move from (pan, tilt) towards the target within the limits during dt_s."""
        pan_rad = np.asarray(pan_rad, dtype=float)
        tilt_rad = np.asarray(tilt_rad, dtype=float)
        pan_goal, tilt_goal = self.ideal_angles(roll_rad, pitch_rad, yaw_rad, line_of_sight_ned, pan_rad)
        if self.full_circle_pan:
            pan_delta = wrap_angle(pan_goal - pan_rad)
            pan_reachable = pan_goal
        else:
            pan_reachable = np.clip(pan_goal, self.pan_min_rad, self.pan_max_rad)
            pan_delta = pan_reachable - pan_rad
        tilt_reachable = np.clip(tilt_goal, self.tilt_min_rad, self.tilt_max_rad)
        max_move = self.rate_limit_rps * dt_s
        pan_move = np.clip(pan_delta, -max_move, max_move)
        tilt_move = np.clip(tilt_reachable - tilt_rad, -max_move, max_move)
        new_pan = pan_rad + pan_move
        if self.full_circle_pan:
            new_pan = wrap_angle(new_pan)
        new_tilt = tilt_rad + tilt_move
        limited = (
            (np.abs(wrap_angle(pan_reachable - pan_goal)) > 1e-12)
            | (tilt_reachable != tilt_goal)
            | (np.abs(pan_move) < np.abs(pan_delta))
            | (np.abs(tilt_move) < np.abs(tilt_reachable - tilt_rad))
        )
        roll, pitch, yaw, pan, tilt = np.broadcast_arrays(roll_rad, pitch_rad, yaw_rad, new_pan, new_tilt)
        attitude = CameraAttitude(roll, pitch, yaw, pan, tilt)
        _, _, in_view = project(camera, attitude, line_of_sight_ned)
        axis = attitude.camera_to_ned()[:, :, 0]
        los = np.asarray(line_of_sight_ned, dtype=float)
        error = np.arctan2(np.linalg.norm(np.cross(axis, los), axis=1), np.einsum("ni,ni->n", axis, los))
        return GimbalPointing(new_pan, new_tilt, limited, error, in_view)
