"""The camera loop's constant-velocity Kalman filter for one UAV as compiled kernels.

State x = (p, v) in NED (6), covariance P (6 × 6, 36 numbers row by row), both 1-D views of a
column of the sensor block (`tracking.camera_loop`). The model is `estimation.cv_matrices`': white
acceleration of PSD q per axis, F = [[I, dt·I], [0, I]], Q = q·[[dt³/3, dt²/2], [dt²/2, dt]] ⊗ I.
The update takes a position fix z with covariance R (9 numbers) and keeps P symmetric positive
definite by Joseph's form, P⁺ = (I − KH)·P·(I − KH)ᵀ + K·R·Kᵀ, K = P·Hᵀ·S⁻¹, S = H·P·Hᵀ + R.
"""

from __future__ import annotations

import math

import numpy as np

from fwguide.compiled import njit

STATE, COVARIANCE = 6, 36


@njit
def cv_predict_at(x: np.ndarray, p: np.ndarray, dt_s: float, acceleration_psd: float) -> None:
    """x ← F·x, P ← F·P·Fᵀ + Q over dt_s, in place."""
    for i in range(3):
        x[i] = x[i] + dt_s * x[i + 3]
    for i in range(3):  # F·P: rows 0–2 gain dt × rows 3–5 (which stay)
        for j in range(6):
            p[6 * i + j] = p[6 * i + j] + dt_s * p[6 * (i + 3) + j]
    for i in range(6):  # (F·P)·Fᵀ: columns 0–2 gain dt × columns 3–5 (which stay)
        for j in range(3):
            p[6 * i + j] = p[6 * i + j] + dt_s * p[6 * i + j + 3]
    q_pp = acceleration_psd * dt_s ** 3 / 3.0
    q_pv = acceleration_psd * dt_s ** 2 / 2.0
    q_vv = acceleration_psd * dt_s
    for axis in range(3):
        p[6 * axis + axis] += q_pp
        p[6 * axis + axis + 3] += q_pv
        p[6 * (axis + 3) + axis] += q_pv
        p[6 * (axis + 3) + axis + 3] += q_vv


@njit
def position_update_at(x: np.ndarray, p: np.ndarray, z_n: float, z_e: float, z_d: float, r: np.ndarray) -> bool:
    """Kalman update with the position fix z and its covariance R, in place; False (nothing
    changed) if S is not numerically positive definite."""
    s00, s10, s11 = p[0] + r[0], p[6] + r[3], p[7] + r[4]
    s20, s21, s22 = p[12] + r[6], p[13] + r[7], p[14] + r[8]
    # S = L·Lᵀ (Cholesky; S is symmetric positive definite).
    if not s00 > 0.0:
        return False
    l00 = math.sqrt(s00)
    l10, l20 = s10 / l00, s20 / l00
    d11 = s11 - l10 * l10
    if not d11 > 0.0:
        return False
    l11 = math.sqrt(d11)
    l21 = (s21 - l20 * l10) / l11
    d22 = s22 - l20 * l20 - l21 * l21
    if not d22 > 0.0:
        return False
    l22 = math.sqrt(d22)
    gain = np.empty((6, 3))
    for row in range(6):  # K[row] = S⁻¹·(P·Hᵀ)[row] (S symmetric)
        b0, b1, b2 = p[6 * row], p[6 * row + 1], p[6 * row + 2]
        y0 = b0 / l00
        y1 = (b1 - l10 * y0) / l11
        y2 = (b2 - l20 * y0 - l21 * y1) / l22
        k2 = y2 / l22
        k1 = (y1 - l21 * k2) / l11
        gain[row, 0], gain[row, 1], gain[row, 2] = (y0 - l10 * k1 - l20 * k2) / l00, k1, k2
    innovation = (z_n - x[0], z_e - x[1], z_d - x[2])
    for row in range(6):
        x[row] = x[row] + gain[row, 0] * innovation[0] + gain[row, 1] * innovation[1] + gain[row, 2] * innovation[2]
    a = np.zeros((6, 6))  # I − K·H
    for row in range(6):
        a[row, row] = 1.0
        for col in range(3):
            a[row, col] -= gain[row, col]
    ap = np.zeros((6, 6))
    for row in range(6):
        for col in range(6):
            total = 0.0
            for k in range(6):
                total += a[row, k] * p[6 * k + col]
            ap[row, col] = total
    kr = np.zeros((6, 3))
    for row in range(6):
        for col in range(3):
            kr[row, col] = gain[row, 0] * r[col] + gain[row, 1] * r[3 + col] + gain[row, 2] * r[6 + col]
    for row in range(6):
        for col in range(6):
            total = 0.0
            for k in range(6):
                total += ap[row, k] * a[col, k]
            p[6 * row + col] = total + kr[row, 0] * gain[col, 0] + kr[row, 1] * gain[col, 1] + kr[row, 2] * gain[col, 2]
    return True


@njit
def horizontal_sigma_at(p: np.ndarray) -> float:
    """σ of the horizontal position's major axis: √λ_max of P's north-east block (its lower triangle,
    as `np.linalg.eigvalsh` reads it), 0 for a non-positive one."""
    a, b, c = p[0], p[6], p[7]
    largest = 0.5 * (a + c) + math.hypot(0.5 * (a - c), b)
    return math.sqrt(max(largest, 0.0))
