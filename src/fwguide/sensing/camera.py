"""Pinhole camera on a pan-tilt gimbal: world point → pixel and pixel → ray, THESIS (3.1)–(3.3).

Pixel coordinates are continuous with the image's top-left corner at (0, 0):
u = c_u + f·y_c/x_c, v = c_v + f·z_c/x_c, the thesis's (3.1) with ε = u − c_u, η = v − c_v.
A pixel is in view when the point is in front of the camera (x_c > 0) and 0 ≤ u ≤ W, 0 ≤ v ≤ H.
Frames and angle conventions: `fwguide.rotations`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import njit
from fwguide.rotations import GIMBAL_FRAMES, apply, apply_transpose, camera_to_ned
from fwguide.sensing.pointing import project_camera_at


@dataclass(frozen=True)
class PinholeCamera:
    """Focal length f in pixels, image W × H pixels, principal point (c_u, c_v) (default centre)."""

    focal_px: float
    width_px: int
    height_px: int
    principal_u_px: float | None = None
    principal_v_px: float | None = None

    def __post_init__(self) -> None:
        for name in ("focal_px", "width_px", "height_px"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r}: must be a finite number > 0")
        for name, limit in (("principal_u_px", self.width_px), ("principal_v_px", self.height_px)):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and 0.0 <= value <= limit):
                raise ValueError(f"{name} = {value!r}: must lie in the image, [0, {limit}]")

    @property
    def principal_u(self) -> float:
        return 0.5 * self.width_px if self.principal_u_px is None else float(self.principal_u_px)

    @property
    def principal_v(self) -> float:
        return 0.5 * self.height_px if self.principal_v_px is None else float(self.principal_v_px)

    @property
    def half_fov_horizontal_rad(self) -> float:
        return math.atan(max(self.principal_u, self.width_px - self.principal_u) / self.focal_px)

    @property
    def half_fov_vertical_rad(self) -> float:
        return math.atan(max(self.principal_v, self.height_px - self.principal_v) / self.focal_px)

    def project_camera(self, points_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, in_view) for (N, 3) points in camera axes; u = v = NaN behind the camera
        (`pointing.project_camera_at` over N)."""
        points = np.ascontiguousarray(np.asarray(points_camera, dtype=float).reshape(-1, 3))
        count = points.shape[0]
        u, v, in_view = np.empty(count), np.empty(count), np.empty(count, dtype=bool)
        _project_camera(self.focal_px, self.principal_u, self.principal_v, float(self.width_px),
                        float(self.height_px), points, u, v, in_view)
        return u, v, in_view

    def ray_camera(self, pixel_u: ArrayLike, pixel_v: ArrayLike) -> np.ndarray:
        """(N, 3) unit rays in camera axes through pixels (u, v): ∝ (f, u − c_u, v − c_v)."""
        eps = np.asarray(pixel_u, dtype=float) - self.principal_u
        eta = np.asarray(pixel_v, dtype=float) - self.principal_v
        rays = np.stack([np.full_like(eps, self.focal_px), eps, eta], axis=-1)
        return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


@njit
def _project_camera(focal_px: float, principal_u: float, principal_v: float, width_px: float, height_px: float,
                    points: np.ndarray, u: np.ndarray, v: np.ndarray, in_view: np.ndarray) -> None:
    for i in range(u.size):
        u[i], v[i], in_view[i] = project_camera_at(focal_px, principal_u, principal_v, width_px, height_px,
                                                   points[i, 0], points[i, 1], points[i, 2])


@dataclass(frozen=True)
class CameraAttitude:
    """UAV Euler angles and gimbal angles, arrays of shape (N,), radians. `gimbal_frame` says what
    the gimbal angles are relative to (`fwguide.rotations`): the body (pan, tilt), or a levelled
    frame with absolute yaw (`earth`: pan is the azimuth from north, tilt the elevation) or yaw
    from the vehicle's heading (`heading`); `gimbal_roll_rad` (None: 0) a three-axis gimbal's roll."""

    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    yaw_rad: np.ndarray
    pan_rad: np.ndarray
    tilt_rad: np.ndarray
    gimbal_roll_rad: np.ndarray | None = None
    gimbal_frame: str = "body"

    def __post_init__(self) -> None:
        if self.gimbal_frame not in GIMBAL_FRAMES:
            raise ValueError(f"gimbal_frame = {self.gimbal_frame!r}: must be one of {', '.join(GIMBAL_FRAMES)}")

    def camera_to_ned(self) -> np.ndarray:
        """(N, 3, 3) R_nc; T_NED^C of thesis (3.3) is its transpose."""
        return camera_to_ned(self.roll_rad, self.pitch_rad, self.yaw_rad, self.pan_rad, self.tilt_rad,
                             self.gimbal_roll_rad, self.gimbal_frame)

    def shifted(self, **offsets: np.ndarray | float) -> "CameraAttitude":
        """A copy with `offsets` (e.g. yaw_rad=δ) added to the named angles."""
        values = {name: getattr(self, name) for name in offsets}
        return replace(self, **{name: values[name] + delta for name, delta in offsets.items()})


def project(camera: PinholeCamera, attitude: CameraAttitude,
            line_of_sight_ned: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward model: (u, v, in_view) of points at `line_of_sight_ned` = p_T − p_u (N, 3), in the
    local NED at the UAV; thesis (3.1)–(3.3)."""
    points_camera = apply_transpose(attitude.camera_to_ned(), np.asarray(line_of_sight_ned, dtype=float))
    return camera.project_camera(points_camera)


def pixel_ray_ned(camera: PinholeCamera, attitude: CameraAttitude, pixel_u: ArrayLike,
                  pixel_v: ArrayLike) -> np.ndarray:
    """(N, 3) unit rays in the local NED at the UAV through pixels (u, v): R_nc·(f, ε, η)/‖·‖."""
    return apply(attitude.camera_to_ned(), camera.ray_camera(pixel_u, pixel_v))
