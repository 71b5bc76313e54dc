"""The camera's geometry for one UAV as compiled kernels: pose, gimbal step, projection, flat-ground
fix and its first-order covariance, THESIS (3.1)–(3.3).

These are what the camera in the loop runs at every guidance step (`tracking.camera_loop`), in the
NumPy engine and in the compiled tracking loop alike; `Gimbal.step` and `PinholeCamera.project_camera`
run them over N. Conventions are `fwguide.rotations`' (a body-frame pan-tilt gimbal, no gimbal roll);
a rotation is 9 numbers, row by row. The general NumPy pipeline (every gimbal frame, DEM and
geodetic terrain, `Geolocator`, `fix_covariance`) is the reference these are tested against.
"""

from __future__ import annotations

import math

import numpy as np

from fwguide.compiled import clip, njit, wrap

Rotation = tuple[float, float, float, float, float, float, float, float, float]

BELOW_TOLERANCE = 1e-9
"""Straight below: the line of sight's horizontal part under this fraction of its length holds the pan."""
INPUT_STEPS = (0.01, 0.01, 0.01, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 0.01, 0.01, 0.01)
"""Central-difference steps of the fix's Jacobian, per input (INPUTS order): m, rad, px, m. The
general `camera_noise.fix_covariance` takes the same."""
INPUTS = 11
"""The inputs of a fix's covariance: position n, e, d; roll, pitch, yaw; pan, tilt; pixel u, v; terrain height."""


@njit
def product(a: Rotation, b: Rotation) -> Rotation:
    """a·b of two 3 × 3 matrices."""
    return (a[0] * b[0] + a[1] * b[3] + a[2] * b[6], a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
            a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
            a[3] * b[0] + a[4] * b[3] + a[5] * b[6], a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
            a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
            a[6] * b[0] + a[7] * b[3] + a[8] * b[6], a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
            a[6] * b[2] + a[7] * b[5] + a[8] * b[8])


@njit
def apply_at(r: Rotation, x: float, y: float, z: float) -> tuple[float, float, float]:
    """R·v."""
    return r[0] * x + r[1] * y + r[2] * z, r[3] * x + r[4] * y + r[5] * z, r[6] * x + r[7] * y + r[8] * z


@njit
def apply_transpose_at(r: Rotation, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Rᵀ·v."""
    return r[0] * x + r[3] * y + r[6] * z, r[1] * x + r[4] * y + r[7] * z, r[2] * x + r[5] * y + r[8] * z


@njit
def body_to_ned_at(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Rotation:
    """R_nb = Rz(ψ)·Ry(θ)·Rx(φ) (`rotations.body_to_ned`)."""
    cf, sf = math.cos(roll_rad), math.sin(roll_rad)
    ct, st = math.cos(pitch_rad), math.sin(pitch_rad)
    cp, sp = math.cos(yaw_rad), math.sin(yaw_rad)
    return (cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,
            sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,
            -st, ct * sf, ct * cf)


@njit
def camera_to_body_at(pan_rad: float, tilt_rad: float) -> Rotation:
    """R_bc = Rz(α)·Ry(β) (`rotations.camera_to_body`)."""
    ca, sa = math.cos(pan_rad), math.sin(pan_rad)
    cb, sb = math.cos(tilt_rad), math.sin(tilt_rad)
    return (ca * cb, -sa, ca * sb, sa * cb, ca, sa * sb, -sb, 0.0, cb)


@njit
def camera_to_ned_at(roll_rad: float, pitch_rad: float, yaw_rad: float, pan_rad: float, tilt_rad: float) -> Rotation:
    """R_nc = R_nb·R_bc; its transpose is T_NED^C of thesis (3.3) (`rotations.camera_to_ned`, body frame)."""
    return product(body_to_ned_at(roll_rad, pitch_rad, yaw_rad), camera_to_body_at(pan_rad, tilt_rad))


@njit
def project_camera_at(focal_px: float, principal_u: float, principal_v: float, width_px: float, height_px: float,
                      x: float, y: float, z: float) -> tuple[float, float, bool]:
    """(u, v, in_view) of a point in camera axes, thesis (3.1): u = c_u + f·y/x, v = c_v + f·z/x;
    NaN behind the camera (x ≤ 0); in view within 0 ≤ u ≤ W, 0 ≤ v ≤ H."""
    if not x > 0.0:
        return math.nan, math.nan, False
    u = principal_u + focal_px * y / x
    v = principal_v + focal_px * z / x
    return u, v, 0.0 <= u <= width_px and 0.0 <= v <= height_px


@njit
def project_at(camera: tuple[float, float, float, float, float], r_nc: Rotation, los_n: float, los_e: float,
               los_d: float) -> tuple[float, float, bool]:
    """(u, v, in_view) of the point at line of sight p_T − p_u (NED) from a camera at R_nc;
    `camera` = (f, c_u, c_v, W, H)."""
    x, y, z = apply_transpose_at(r_nc, los_n, los_e, los_d)
    return project_camera_at(camera[0], camera[1], camera[2], camera[3], camera[4], x, y, z)


@njit
def ideal_angles_at(roll_rad: float, pitch_rad: float, yaw_rad: float, los_n: float, los_e: float, los_d: float,
                    current_pan_rad: float) -> tuple[float, float]:
    """(pan, tilt) that put the line of sight on the optical axis (`Gimbal.ideal_angles`): α =
    atan2(r_y, r_x), β = atan2(−r_z, √(r_x² + r_y²)) of r_b = R_nbᵀ·los; the pan held straight below."""
    x, y, z = apply_transpose_at(body_to_ned_at(roll_rad, pitch_rad, yaw_rad), los_n, los_e, los_d)
    horizontal = math.hypot(x, y)
    scale = math.sqrt(x * x + y * y + z * z)
    below = horizontal <= BELOW_TOLERANCE * max(scale, 1e-300)
    return (current_pan_rad if below else math.atan2(y, x)), math.atan2(-z, horizontal)


@njit
def full_circle_pan_at(pan_min_rad: float, pan_max_rad: float) -> bool:
    """Whether the pan limits span the full circle (the pan then turns the short way round)."""
    return pan_max_rad - pan_min_rad >= 2.0 * math.pi - 1e-12


@njit
def gimbal_step_at(limits: tuple[float, float, float, float, float], roll_rad: float, pitch_rad: float,
                   yaw_rad: float, los_n: float, los_e: float, los_d: float, pan_rad: float, tilt_rad: float,
                   dt_s: float) -> tuple[float, float, bool]:
    """(pan, tilt, limited) after moving for dt_s towards the line of sight within `limits` =
    (pan min, pan max, tilt min, tilt max, rate limit) (`Gimbal.step`): the goal clipped into the
    angle limits (a full-circle pan turns the short way round), the move into ±rate·dt;
    `limited` whether a limit bound the command."""
    pan_min, pan_max, tilt_min, tilt_max, rate = limits
    full_circle = full_circle_pan_at(pan_min, pan_max)
    pan_goal, tilt_goal = ideal_angles_at(roll_rad, pitch_rad, yaw_rad, los_n, los_e, los_d, pan_rad)
    if full_circle:
        pan_delta = wrap(pan_goal - pan_rad)
        pan_reachable = pan_goal
    else:
        pan_reachable = clip(pan_goal, pan_min, pan_max)
        pan_delta = pan_reachable - pan_rad
    tilt_reachable = clip(tilt_goal, tilt_min, tilt_max)
    max_move = rate * dt_s
    pan_move = clip(pan_delta, -max_move, max_move)
    tilt_move = clip(tilt_reachable - tilt_rad, -max_move, max_move)
    new_pan = pan_rad + pan_move
    if full_circle:
        new_pan = wrap(new_pan)
    limited = (abs(wrap(pan_reachable - pan_goal)) > 1e-12 or tilt_reachable != tilt_goal
               or abs(pan_move) < abs(pan_delta) or abs(tilt_move) < abs(tilt_reachable - tilt_rad))
    return new_pan, tilt_rad + tilt_move, limited


@njit
def flat_fix_at(camera: tuple[float, float, float, float, float], north_m: float, east_m: float, down_m: float,
                r_nc: Rotation, pixel_u: float, pixel_v: float, ground_height_m: float,
                max_range_m: float) -> tuple[bool, float, float, float]:
    """(ok, n, e, d) of the pixel ray R_nc·(f, ε, η)/‖·‖ from the UAV at (n, e, d) on flat ground at
    `ground_height_m` (`geolocation.intersect_local` on FlatTerrain): no fix (points 0) for an
    undetected pixel (NaN), a ray at or above the horizon, ground above the UAV or beyond the range."""
    if not (math.isfinite(pixel_u) and math.isfinite(pixel_v)):
        return False, 0.0, 0.0, 0.0
    eps, eta = pixel_u - camera[1], pixel_v - camera[2]
    norm = math.sqrt(camera[0] * camera[0] + eps * eps + eta * eta)
    ray_n, ray_e, ray_d = apply_at(r_nc, camera[0] / norm, eps / norm, eta / norm)
    depth = -ground_height_m - down_m
    if not (ray_d > 0.0 and depth >= 0.0):
        return False, 0.0, 0.0, 0.0
    distance = depth / ray_d
    if not distance <= max_range_m:
        return False, 0.0, 0.0, 0.0
    return True, north_m + distance * ray_n, east_m + distance * ray_e, down_m + distance * ray_d


@njit
def perturbed_fix_at(camera: tuple[float, float, float, float, float], pose: tuple[float, float, float, float, float,
                     float, float, float, float, float], ground_height_m: float, max_range_m: float, source: int,
                     delta: float) -> tuple[bool, float, float, float]:
    """`flat_fix_at` with input `source` (INPUTS order) moved by `delta`; `pose` = (n, e, d, roll,
    pitch, yaw, pan, tilt, u, v)."""
    n, e, d, roll, pitch, yaw, pan, tilt, u, v = pose
    height = ground_height_m
    if source == 0:
        n += delta
    elif source == 1:
        e += delta
    elif source == 2:
        d += delta
    elif source == 3:
        roll += delta
    elif source == 4:
        pitch += delta
    elif source == 5:
        yaw += delta
    elif source == 6:
        pan += delta
    elif source == 7:
        tilt += delta
    elif source == 8:
        u += delta
    elif source == 9:
        v += delta
    else:
        height += delta
    return flat_fix_at(camera, n, e, d, camera_to_ned_at(roll, pitch, yaw, pan, tilt), u, v, height, max_range_m)


@njit
def flat_fix_covariance_at(camera: tuple[float, float, float, float, float], pose: tuple[float, float, float, float,
                           float, float, float, float, float, float], ground_height_m: float, max_range_m: float,
                           sigmas: tuple[float, float, float, float, float, float, float, float, float, float, float],
                           out: np.ndarray) -> None:
    """The fix's covariance Σ = J·diag(σ²)·Jᵀ (9 numbers, row by row, into `out`) from the random
    input errors `sigmas` (INPUTS order), J by central differences (`camera_noise.fix_covariance`
    on flat ground): an input whose perturbed fix fails on either side adds nothing."""
    for k in range(9):
        out[k] = 0.0
    for source in range(INPUTS):
        sigma = sigmas[source]
        if sigma == 0.0:
            continue
        step = INPUT_STEPS[source]
        ok_plus, n_plus, e_plus, d_plus = perturbed_fix_at(camera, pose, ground_height_m, max_range_m, source, step)
        ok_minus, n_minus, e_minus, d_minus = perturbed_fix_at(camera, pose, ground_height_m, max_range_m, source,
                                                               -step)
        if not (ok_plus and ok_minus):
            continue
        column = ((n_plus - n_minus) / (2.0 * step), (e_plus - e_minus) / (2.0 * step),
                  (d_plus - d_minus) / (2.0 * step))
        variance = sigma * sigma
        for i in range(3):
            for j in range(3):
                out[3 * i + j] += column[i] * variance * column[j]
