"""Direction-cosine matrices for the UAV body and the pan-tilt camera, vectorised over N.

Conventions (THESIS §7 with the project's choices made exact; docs/geolocation.md):
- Attitude: Euler ZYX, yaw ψ from true north, pitch θ, roll φ, relative to the local NED at the
  UAV. R_nb = Rz(ψ)·Ry(θ)·Rx(φ) maps body vectors to NED (the thesis's T_NED^B is its transpose).
- Gimbal: pan α about body z (positive towards the right wing), then tilt β about the panned y
  axis (positive up). R_bc = Rz(α)·Ry(β) maps camera vectors to body.
- Camera axes: x optical axis, y image right, z image down. α = 0, β = −90° looks straight down
  with the image top towards the nose.
- Gimbal frames (the attitudes ArduPilot and PX4 log): `body`, the pan-tilt angles above; `earth`,
  a gimbal levelled to the horizon with absolute yaw, R_nc = Rz(α)·Ry(β)·Rx(γ) (α the azimuth from
  north, β the elevation, γ the gimbal's roll); `heading`, levelled with its yaw relative to the
  vehicle's heading, R_nc = Rz(ψ + α)·Ry(β)·Rx(γ). A body-frame gimbal's roll γ is Rx(γ) after the
  tilt (0 for a two-axis gimbal).

Every function takes angles of shape (N,) (or scalars) and returns (N, 3, 3) matrices.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def _stack(rows: list[list[np.ndarray]]) -> np.ndarray:
    """(N, 3, 3) from a 3×3 nested list of broadcastable arrays."""
    shape = np.broadcast(*[entry for row in rows for entry in row]).shape
    out = np.empty(shape + (3, 3))
    for i, row in enumerate(rows):
        for j, entry in enumerate(row):
            out[..., i, j] = entry
    return out


def rot_x(angle_rad: ArrayLike) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return _stack([[one, zero, zero], [zero, c, -s], [zero, s, c]])


def rot_y(angle_rad: ArrayLike) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return _stack([[c, zero, s], [zero, one, zero], [-s, zero, c]])


def rot_z(angle_rad: ArrayLike) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return _stack([[c, -s, zero], [s, c, zero], [zero, zero, one]])


def body_to_ned(roll_rad: ArrayLike, pitch_rad: ArrayLike, yaw_rad: ArrayLike) -> np.ndarray:
    """R_nb = Rz(ψ)·Ry(θ)·Rx(φ); the thesis's T_NED^B of (3.3) is R_nbᵀ."""
    return rot_z(yaw_rad) @ rot_y(pitch_rad) @ rot_x(roll_rad)


def camera_to_body(pan_rad: ArrayLike, tilt_rad: ArrayLike) -> np.ndarray:
    """R_bc = Rz(α)·Ry(β); the thesis's T_B^C of (3.3) is R_bcᵀ."""
    return rot_z(pan_rad) @ rot_y(tilt_rad)


GIMBAL_FRAMES = ("body", "earth", "heading")


def camera_to_ned(roll_rad: ArrayLike, pitch_rad: ArrayLike, yaw_rad: ArrayLike, pan_rad: ArrayLike,
                  tilt_rad: ArrayLike, gimbal_roll_rad: ArrayLike | None = None, gimbal_frame: str = "body") -> np.ndarray:
    """R_nc = R_nb·R_bc (body frame); its transpose is T_NED^C = T_B^C·T_NED^B, thesis (3.3). In the
    levelled frames (`earth`, `heading`) the vehicle's roll and pitch do not enter."""
    gimbal = camera_to_body(pan_rad, tilt_rad)
    if gimbal_roll_rad is not None:
        gimbal = gimbal @ rot_x(gimbal_roll_rad)
    if gimbal_frame == "body":
        return body_to_ned(roll_rad, pitch_rad, yaw_rad) @ gimbal
    if gimbal_frame == "earth":
        shape = np.broadcast(*(np.asarray(a) for a in (roll_rad, pitch_rad, yaw_rad, pan_rad, tilt_rad))).shape
        return np.broadcast_to(gimbal, shape + (3, 3)).copy()
    if gimbal_frame == "heading":
        return rot_z(yaw_rad) @ gimbal
    raise ValueError(f"gimbal_frame = {gimbal_frame!r}: must be one of {', '.join(GIMBAL_FRAMES)}")


def apply(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """R·v for (N, 3, 3) matrices and (N, 3) vectors."""
    return np.einsum("nij,nj->ni", matrices, vectors)


def apply_transpose(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Rᵀ·v for (N, 3, 3) matrices and (N, 3) vectors."""
    return np.einsum("nji,nj->ni", matrices, vectors)
