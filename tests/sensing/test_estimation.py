"""Target state estimation, error propagation, bias calibration; claims C6 and C7."""

import math
from dataclasses import replace

import numpy as np
import pytest

from fwguide.experiments.thesis.geolocation_error import (REFERENCE_CAMERA, REFERENCE_NOISE, STATIONARY_FILTER,
                                                   OrbitScenario, exactness, horizontal_error, moving_analysis,
                                                   orbit_frames, stationary_analysis)
from fwguide.sensing.calibration import estimate_pointing_bias
from fwguide.sensing.camera_noise import CameraNoise, fix_covariance
from fwguide.sensing.estimation import MEASURED, NO_ESTIMATE, PREDICTED, TargetFilter, finite_difference
from fwguide.sensing.geolocation import Geolocator
from fwguide.sensing.terrain import FlatTerrain

GEOLOCATOR = Geolocator(REFERENCE_CAMERA, FlatTerrain(0.0))


def test_c6_geolocation_recovers_the_target_exactly():
    """C6: with exact data the thesis construction, the general ray and the geodetic pipeline
    recover the target (floors: 1e-6 m in NED, 1e-3 m through lat/lon)."""
    figures = exactness()
    assert figures["thesis_max_error_m"] <= 1e-6
    assert figures["ray_max_error_m"] <= 1e-6
    assert figures["thesis_vs_ray_max_m"] <= 1e-6
    assert figures["geodetic_max_error_m"] <= 1e-3


def test_c7_finite_differences_give_the_speed_from_exact_fixes_but_not_noisy_ones():
    """C7: (3.20) recovers a constant target velocity exactly; with the reference noise at 20 Hz
    it is useless (σ_v ≈ √2·σ_p/Δt), which is why the software filters."""
    figures = moving_analysis(runs_count=3)
    assert figures["fd_exact_max_error_mps"] <= 1e-6
    rms = figures["velocity_rms_mps"]
    assert rms["finite differences (3.20)"] > 20.0
    assert rms["imm q=0.01/3 (CLI default)"] <= 0.5  # issue floor: ≤ 0.5 m/s after 20 s


def test_finite_difference_skips_frames_without_a_fix():
    times = np.array([0.0, 0.1, 0.2, 0.3])
    fixes = np.array([[0.0, 0, 0], [9e9, 9e9, 9e9], [2.0, 4.0, 0.0], [3.0, 6.0, 0.0]])
    track = finite_difference(times, fixes, np.array([True, False, True, True]))
    assert np.isnan(track.velocity[0]).all() and np.isnan(track.velocity[1]).all()
    np.testing.assert_allclose(track.velocity[2], [10.0, 20.0, 0.0])
    np.testing.assert_allclose(track.velocity[3], [10.0, 20.0, 0.0])
    assert list(track.status) == [MEASURED, NO_ESTIMATE, MEASURED, MEASURED]


def test_stationary_filter_is_the_weighted_least_squares_mean():
    rng = np.random.default_rng(3)
    count = 40
    truth = np.array([10.0, -5.0, 2.0])
    covariances = np.empty((count, 3, 3))
    for k in range(count):
        a = rng.normal(size=(3, 3))
        covariances[k] = a @ a.T + 0.5 * np.eye(3)
    fixes = truth + np.einsum("nij,nj->ni", np.linalg.cholesky(covariances), rng.normal(size=(count, 3)))
    track = STATIONARY_FILTER.run(np.arange(count) * 0.1, fixes, np.ones(count, bool), covariances)
    floor = 1e-4 * np.eye(3)
    information = np.linalg.inv(covariances + floor)
    expected = np.linalg.solve(information.sum(axis=0), np.einsum("nij,nj->i", information, fixes))
    np.testing.assert_allclose(track.position[-1], expected, atol=1e-8)
    np.testing.assert_allclose(track.position_covariance[-1], np.linalg.inv(information.sum(axis=0)), atol=1e-10)


@pytest.mark.parametrize("model", ["cv", "ca", "imm"])
def test_kalman_tracks_a_constant_velocity_target_and_predicts_through_gaps(model):
    rng = np.random.default_rng(11)
    times = np.arange(0.0, 60.0, 0.1)
    velocity = np.array([6.0, -8.0, 0.0])
    truth = np.array([100.0, 50.0, 0.0]) + times[:, None] * velocity
    sigma = 4.0
    has_fix = np.ones(times.size, bool)
    has_fix[300:340] = False  # 4 s without detections
    has_fix[:5] = False
    fixes = truth + rng.normal(scale=sigma, size=truth.shape)
    covariances = np.broadcast_to(sigma**2 * np.eye(3), (times.size, 3, 3))
    track = TargetFilter(model=model, acceleration_psd=0.01, jerk_psd=1e-4).run(times, fixes, has_fix, covariances)
    assert list(track.status[:5]) == [NO_ESTIMATE] * 5 and (track.status[300:340] == PREDICTED).all()
    late = times > 20.0
    velocity_rms = np.sqrt(np.mean(np.sum((track.velocity[late] - velocity) ** 2, axis=1)))
    position_rms = np.sqrt(np.mean(np.sum((track.position[late] - truth[late]) ** 2, axis=1)))
    assert velocity_rms < 0.6 and position_rms < 0.5 * sigma * math.sqrt(3)
    assert np.isfinite(track.position[5:]).all()


def test_imm_follows_a_manoeuvre_faster_than_the_quiet_cv_model():
    times = np.arange(0.0, 60.0, 0.1)
    rng = np.random.default_rng(5)
    speed = np.where(times < 30.0, 10.0, 0.0)  # a stop
    truth = np.stack([np.cumsum(speed) * 0.1, np.zeros_like(times), np.zeros_like(times)], axis=-1)
    fixes = truth + rng.normal(scale=3.0, size=truth.shape)
    cov = np.broadcast_to(9.0 * np.eye(3), (times.size, 3, 3))
    ok = np.ones(times.size, bool)
    after = (times > 31.0) & (times < 36.0)
    errors = {}
    for model in ("cv", "imm"):
        track = TargetFilter(model=model, acceleration_psd=0.01).run(times, fixes, ok, cov)
        errors[model] = np.sqrt(np.mean(track.velocity[after, 0] ** 2))
    assert errors["imm"] < 0.5 * errors["cv"]


def test_propagated_covariance_matches_monte_carlo():
    frames, _ = orbit_frames(OrbitScenario(duration_s=2.0))
    noise = replace(REFERENCE_NOISE, terrain_sigma_m=2.0)
    predicted = fix_covariance(GEOLOCATOR, frames, noise)[10]
    rng = np.random.default_rng(9)
    samples = []
    single = type(frames)(frames.time_s[10:11], frames.position[10:11],
                          type(frames.attitude)(*(getattr(frames.attitude, n)[10:11] for n in
                                                  ("roll_rad", "pitch_rad", "yaw_rad", "pan_rad", "tilt_rad"))),
                          frames.pixel_u[10:11], frames.pixel_v[10:11])
    repeated = type(single)(np.zeros(4000), np.repeat(single.position, 4000, 0),
                            type(single.attitude)(*(np.repeat(getattr(single.attitude, n), 4000) for n in
                                                    ("roll_rad", "pitch_rad", "yaw_rad", "pan_rad", "tilt_rad"))),
                            np.repeat(single.pixel_u, 4000), np.repeat(single.pixel_v, 4000))
    noisy, _ = noise.corrupt(repeated, rng)
    heights = rng.normal(scale=2.0, size=4000)
    samples = Geolocator(REFERENCE_CAMERA, FlatTerrain(0.0)).locate(noisy, height_offset_m=heights).points
    empirical = np.cov(samples[:, :2].T)
    np.testing.assert_allclose(np.sqrt(np.diag(empirical)), np.sqrt(np.diag(predicted[:2, :2])), rtol=0.1)


def test_orbit_bias_calibration_recovers_a_yaw_bias():
    frames, truth = orbit_frames(OrbitScenario())
    noise = replace(REFERENCE_NOISE, attitude_bias_rad=(0.0, 0.0, math.radians(1.0)), gimbal_bias_rad=(0.0, math.radians(0.5)))
    noisy, _ = noise.corrupt(frames, np.random.default_rng(21))
    calibration = estimate_pointing_bias(GEOLOCATOR, noisy, noise.pixel_sigma_px)
    assert math.degrees(calibration.yaw_bias_rad) == pytest.approx(1.0, abs=0.2)
    assert math.degrees(calibration.tilt_bias_rad) == pytest.approx(0.5, abs=0.2)
    assert horizontal_error(calibration.target_ned, truth[0]) < 1.0
    uncorrected = horizontal_error(GEOLOCATOR.locate(noisy).points, truth).mean()
    corrected = horizontal_error(GEOLOCATOR.locate(calibration.corrected(noisy)).points, truth).mean()
    assert corrected < uncorrected


def test_reference_error_floors_hold_on_a_small_monte_carlo():
    """Issue floors on the reference orbit: filtered CEP ≤ 0.5 × single-frame CEP, with and
    without a 1° yaw bias (which the orbit averages out)."""
    figures = stationary_analysis(runs_count=6)
    for label in ("no_bias", "yaw_bias"):
        assert figures[f"{label}_kalman_stationary_cep_m"] <= 0.5 * figures[f"{label}_single_cep_m"]
        assert figures[f"{label}_calibrated_cep_m"] <= 0.5 * figures[f"{label}_single_cep_m"]
    # Correlated errors (T = 20 s, ~2 independent draws per orbit) average out far less.
    assert figures["correlated_kalman_stationary_cep_m"] > 3.0 * figures["no_bias_kalman_stationary_cep_m"]


def test_noise_is_seeded_and_rejects_negative_sigmas():
    frames, _ = orbit_frames(OrbitScenario(duration_s=1.0))
    a, ta = REFERENCE_NOISE.corrupt(frames, np.random.default_rng(1))
    b, tb = REFERENCE_NOISE.corrupt(frames, np.random.default_rng(1))
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.attitude.yaw_rad, b.attitude.yaw_rad)
    assert ta == tb
    with pytest.raises(ValueError, match="pixel_sigma_px"):
        CameraNoise(pixel_sigma_px=-1.0)
    correlated = replace(REFERENCE_NOISE, correlation_time_s=5.0)
    c, _ = correlated.corrupt(orbit_frames(OrbitScenario(duration_s=20.0))[0], np.random.default_rng(2))
    error = c.position[:, 0] - orbit_frames(OrbitScenario(duration_s=20.0))[0].position[:, 0]
    lag1 = np.corrcoef(error[:-1], error[1:])[0, 1]
    assert lag1 > 0.9  # exp(−0.05/5) ≈ 0.99
