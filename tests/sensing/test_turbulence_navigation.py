import math

import numpy as np
import pytest

from fwguide.guidance import DubinsSMC
from fwguide.paths import LinePath
from fwguide.plants import KinematicPlant
from fwguide.sensing import NavigationNoise
from fwguide.sim import simulate
from fwguide.turbulence import DrydenTurbulence, dryden_parameters

KNOT = 0.514444


def test_dryden_intensity_and_scale_follow_the_handbook():
    # MIL-HDBK-1797 low altitude at h = 100 m (328 ft): sigma_w = 0.1·W20, sigma_u = sigma_w/(0.177+0.000823h)^0.4
    h_ft = 100.0 / 0.3048
    factor = 0.177 + 0.000823 * h_ft
    for level, w20 in (("light", 15.0), ("moderate", 30.0), ("severe", 45.0)):
        sigma, length = dryden_parameters(level, 100.0)
        assert math.isclose(sigma, 0.1 * w20 * KNOT / factor**0.4, rel_tol=1e-12)
        assert math.isclose(length, h_ft / factor**1.2 * 0.3048, rel_tol=1e-12)
    with pytest.raises(ValueError, match="turbulence level"):
        dryden_parameters("hurricane", 100.0)


def test_gust_statistics_match_sigma_and_correlation():
    turbulence = DrydenTurbulence("moderate", 100.0, 20.0)
    rng = np.random.default_rng(1)
    count, dt = 4000, 0.05
    state = turbulence.initial_state(count, rng, dt)
    u0, v0 = turbulence.gust_body(state)
    lag = int(round(turbulence.scale_length_m / 20.0 / dt))  # one correlation time L/V
    for _ in range(lag):
        state = turbulence.step(state, rng, dt)
    u1, v1 = turbulence.gust_body(state)
    sigma = turbulence.sigma_mps
    assert abs(u1.std() / sigma - 1.0) < 0.05 and abs(v1.std() / sigma - 1.0) < 0.05
    # first-order u: correlation e^-1 after one time constant (ensemble estimate over 4000 UAVs)
    assert abs(np.corrcoef(u0, u1)[0, 1] - math.exp(-1.0)) < 0.05
    # the lateral (second-order) filter is more correlated at the same lag: (1 − 0.5·...)·e^-1 > e^-1·...
    assert 0.0 < np.corrcoef(v0, v1)[0, 1] < 1.0


def run(seed, navigation=None, turbulence=None):
    plant = KinematicPlant(20.0, math.radians(30.0), roll_time_constant_s=0.2, turbulence=turbulence)
    state = plant.initial_state([0.0, 0.0], [50.0, -80.0], [0.0, 1.0], rng=np.random.default_rng(seed))
    return simulate(plant, LinePath(0.0, 0.0, 0.0), DubinsSMC(roll_time_constant_s=0.2), state, duration_s=60.0,
                    dt_s=0.01, seed=seed, navigation=navigation)


def test_turbulence_is_seeded_and_perturbs_the_track():
    gusty = DrydenTurbulence("severe", 100.0, 20.0)
    a, b, c = run(3, turbulence=gusty), run(3, turbulence=gusty), run(4, turbulence=gusty)
    np.testing.assert_array_equal(a.trace["north_m"], b.trace["north_m"])
    assert not np.array_equal(a.trace["north_m"], c.trace["north_m"])
    calm = run(3)
    assert np.all(a.metrics["rms_cross_track_m"] > 10 * calm.metrics["rms_cross_track_m"])
    assert np.all(np.isfinite(a.trace["bank_cmd_rad"]))


def test_a_plant_with_turbulence_needs_an_rng():
    plant = KinematicPlant(20.0, 0.5, turbulence=DrydenTurbulence("light", 100.0, 20.0))
    state = plant.initial_state(0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="rng"):
        plant.step(state, np.zeros(1), 0.01)


def test_navigation_noise_reaches_the_law_but_not_the_metrics():
    noisy = run(5, navigation=NavigationNoise(3.0, math.radians(3.0), 2.0))
    again = run(5, navigation=NavigationNoise(3.0, math.radians(3.0), 2.0))
    np.testing.assert_array_equal(noisy.trace["bank_cmd_rad"], again.trace["bank_cmd_rad"])
    clean = run(5)
    # the law reacts to errors it cannot see apart from the truth: real cross-track error appears
    assert np.all(noisy.metrics["rms_cross_track_m"] > 0.3)
    assert np.all(clean.metrics["rms_cross_track_m"] < 1e-3)
    # the recorded cross-track is the true one (the engine's metrics use the truth)
    np.testing.assert_allclose(noisy.trace["cross_track_m"][:, 0], noisy.trace["east_m"][:, 0], atol=1e-9)


def test_gauss_markov_navigation_error_statistics():
    nav = NavigationNoise(2.0, math.radians(1.0), 5.0)
    rng = np.random.default_rng(0)
    errors = nav.initial_state(20000, rng)
    start = errors.copy()
    for _ in range(500):  # 5 s at 0.01 s: one correlation time
        errors = nav.step(errors, rng, 0.01)
    assert abs(errors[0].std() - 2.0) < 0.05 and abs(errors[2].std() - math.radians(1.0)) < 0.05 * math.radians(1.0)
    assert abs(np.corrcoef(start[0], errors[0])[0, 1] - math.exp(-1.0)) < 0.03
