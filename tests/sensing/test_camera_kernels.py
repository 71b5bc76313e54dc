"""The camera loop's kernels (sensing.pointing, sensing.position_filter) against the general NumPy
pipeline they specialise (rotations, projection, Geolocator on FlatTerrain,
fix_covariance, the Kalman filter of estimation.cv_matrices with NumPy's solve) and the gimbal's
rule; random poses, the singular ones (straight below, above the horizon, no detection) included."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwguide.rotations import camera_to_ned
from fwguide.sensing.camera import CameraAttitude, PinholeCamera, project
from fwguide.sensing.camera_noise import CameraNoise, fix_covariance
from fwguide.sensing.estimation import cv_matrices
from fwguide.sensing.geolocation import CameraFrames, Geolocator
from fwguide.sensing.pointing import camera_to_ned_at, flat_fix_at, flat_fix_covariance_at, gimbal_step_at, project_at
from fwguide.sensing.position_filter import cv_predict_at, horizontal_sigma_at, position_update_at
from fwguide.sensing.terrain import FlatTerrain

CAMERA = PinholeCamera(900.0, 1280, 720, principal_u_px=600.0)
CAMERA_TUPLE = (CAMERA.focal_px, CAMERA.principal_u, CAMERA.principal_v, float(CAMERA.width_px),
                float(CAMERA.height_px))
angle = st.floats(-math.pi, math.pi)


@settings(max_examples=200, deadline=None)
@given(angle, st.floats(-0.5, 0.5), angle, angle, st.floats(-math.pi / 2, 0.3))
def test_the_pose_kernel_is_the_rotation_of_the_numpy_pipeline(roll, pitch, yaw, pan, tilt):
    expected = camera_to_ned(roll, pitch, yaw, pan, tilt)
    np.testing.assert_allclose(np.reshape(camera_to_ned_at(roll, pitch, yaw, pan, tilt), (3, 3)), expected,
                               rtol=0.0, atol=1e-15)


def _poses(seed: int, count: int):
    rng = np.random.default_rng(seed)
    angles = np.stack([rng.uniform(-0.6, 0.6, count), rng.uniform(-0.3, 0.3, count), rng.uniform(-3.1, 3.1, count),
                       rng.uniform(-3.1, 3.1, count), rng.uniform(-1.6, 0.2, count)], axis=-1)
    uav = np.stack([rng.uniform(-500, 500, count), rng.uniform(-500, 500, count), rng.uniform(-300, 20, count)], -1)
    pixels = np.stack([rng.uniform(-50, 1330, count), rng.uniform(-50, 770, count)], axis=-1)
    pixels[::7] = np.nan  # no detection
    return angles, uav, pixels


def test_projection_matches_the_numpy_pipeline_in_and_out_of_view():
    angles, uav, _ = _poses(1, 400)
    rng = np.random.default_rng(2)
    los = np.stack([rng.uniform(-600, 600, 400), rng.uniform(-600, 600, 400), rng.uniform(-100, 400, 400)], -1)
    u, v, seen = project(CAMERA, CameraAttitude(*angles.T), los)
    for i in range(400):
        ku, kv, kseen = project_at(CAMERA_TUPLE, camera_to_ned_at(*angles[i]), *los[i])
        assert kseen == seen[i]
        np.testing.assert_allclose([ku, kv], [u[i], v[i]], rtol=1e-12, atol=1e-9)
    assert 0 < seen.sum() < 400


def test_the_gimbal_step_centres_the_target_or_moves_at_its_limits():
    # Gimbal.step runs gimbal_step_at; here the rule itself: an unbounded step puts the target on
    # the optical axis (the principal point), a bounded one moves at most rate·dt and says so.
    angles, _, _ = _poses(3, 300)
    rng = np.random.default_rng(4)
    los = np.stack([rng.uniform(-600, 600, 300), rng.uniform(-600, 600, 300), rng.uniform(-100, 400, 300)], -1)
    los[:5, :2], angles[:5, :2] = 0.0, 0.0  # level, straight below: the pan holds
    pan, tilt = rng.uniform(-1.7, 1.7, 300), rng.uniform(-1.4, 0.0, 300)
    free = (-math.pi, math.pi, -math.pi, math.pi, 1e6)
    slow = (-math.pi, math.pi, -math.pi / 2, math.radians(10.0), math.radians(30.0))
    for i in range(300):
        roll, pitch, yaw = angles[i, :3]
        k_pan, k_tilt, limited = gimbal_step_at(free, roll, pitch, yaw, *los[i], pan[i], tilt[i], 0.05)
        u, v, seen = project_at(CAMERA_TUPLE, camera_to_ned_at(roll, pitch, yaw, k_pan, k_tilt), *los[i])
        assert seen and not limited
        np.testing.assert_allclose([u, v], [CAMERA.principal_u, CAMERA.principal_v], atol=1e-6)
        if i < 5:
            assert k_pan == pan[i]
        s_pan, s_tilt, s_limited = gimbal_step_at(slow, roll, pitch, yaw, *los[i], pan[i], tilt[i], 0.05)
        moved = max(abs(math.remainder(s_pan - pan[i], 2 * math.pi)), abs(s_tilt - tilt[i]))
        assert moved <= math.radians(30.0) * 0.05 + 1e-15
        assert s_limited == (abs(math.remainder(s_pan - k_pan, 2 * math.pi)) > 1e-9 or abs(s_tilt - k_tilt) > 1e-9)


def test_the_flat_fix_is_the_geolocators_on_flat_ground():
    angles, uav, pixels = _poses(5, 500)
    frames = CameraFrames(np.zeros(500), uav, CameraAttitude(*angles.T), pixels[:, 0], pixels[:, 1])
    fixes = Geolocator(CAMERA, FlatTerrain(12.0), max_range_m=900.0).locate(frames)
    for i in range(500):
        ok, n, e, d = flat_fix_at(CAMERA_TUPLE, *uav[i], camera_to_ned_at(*angles[i]), pixels[i, 0], pixels[i, 1],
                                  12.0, 900.0)
        assert ok == fixes.ok[i]
        if ok:  # (the geolocator intersects an undetected pixel's ray too, then says NO_DETECTION)
            np.testing.assert_allclose([n, e, d], fixes.points[i], rtol=1e-12, atol=1e-8)
    assert 50 < fixes.ok.sum() < 450  # above the horizon, ground above the UAV, beyond the range: no fix


def test_the_fix_covariance_is_fix_covariance_on_flat_ground():
    angles, uav, pixels = _poses(6, 200)
    noise = CameraNoise(2.0, 3.0, 0.01, (0.0, 0.0, 0.0), 0.005, (0.0, 0.0), 2.0, terrain_sigma_m=1.5)
    frames = CameraFrames(np.zeros(200), uav, CameraAttitude(*angles.T), pixels[:, 0], pixels[:, 1])
    expected = fix_covariance(Geolocator(CAMERA, FlatTerrain(0.0)), frames, noise)
    sigmas = tuple(float(s) for s in noise.input_sigmas())
    out = np.empty(9)
    for i in range(200):
        flat_fix_covariance_at(CAMERA_TUPLE, (*uav[i], *angles[i], pixels[i, 0], pixels[i, 1]), 0.0, 1e4, sigmas,
                               out)
        np.testing.assert_allclose(out.reshape(3, 3), expected[i], rtol=1e-9, atol=1e-9)


def _numpy_update(x, p, z, r):
    s = p[:3, :3] + r
    gain = np.linalg.solve(s, p[:3, :]).T
    x = x + gain @ (z - x[:3])
    i_kh = np.eye(6)
    i_kh[:, :3] -= gain
    return x, i_kh @ p @ i_kh.T + gain @ r @ gain.T


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.01, 2.0), st.floats(0.0, 3.0))
def test_the_filter_kernels_are_the_cv_kalman_filter(seed, dt, q):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(6, 6))
    p = a @ a.T + 0.1 * np.eye(6)
    x = rng.normal(scale=50.0, size=6)
    f, process = cv_matrices(dt, q)
    x_k, p_k = x.copy(), p.ravel().copy()
    cv_predict_at(x_k, p_k, dt, q)
    np.testing.assert_allclose(x_k, f @ x, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(p_k.reshape(6, 6), f @ p @ f.T + process, rtol=1e-11, atol=1e-10)
    b = rng.normal(size=(3, 3))
    r = b @ b.T + 1e-4 * np.eye(3)
    z = rng.normal(scale=50.0, size=3)
    x_expected, p_expected = _numpy_update(x_k, p_k.reshape(6, 6), z, r)
    assert position_update_at(x_k, p_k, z[0], z[1], z[2], r.ravel().copy())
    np.testing.assert_allclose(x_k, x_expected, rtol=1e-9, atol=1e-8)
    np.testing.assert_allclose(p_k.reshape(6, 6), p_expected, rtol=1e-8, atol=1e-8)
    horizontal = p_k.reshape(6, 6)[:2, :2]
    assert horizontal_sigma_at(p_k) == pytest.approx(math.sqrt(np.linalg.eigvalsh(horizontal)[-1]), rel=1e-12)


def test_an_update_that_is_not_positive_definite_changes_nothing():
    x, p = np.arange(6.0), np.zeros(36)
    r = np.zeros(9)  # S = 0
    assert not position_update_at(x, p, 1.0, 2.0, 3.0, r)
    np.testing.assert_array_equal(x, np.arange(6.0))
    assert np.all(p == 0.0) and horizontal_sigma_at(p) == 0.0
