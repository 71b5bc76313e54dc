import math

import numpy as np
import pytest

from fwguide.paths.dubins import OptimalCapture, Segment, reach_in_band, time_optimal_capture

R, V = 70.0, 20.0


def end_state(capture):
    t, y, chi = capture.sample(1e-4)
    return y[-1], math.remainder(chi[-1], 2 * math.pi)


@pytest.mark.parametrize("y0,chi0_deg", [(10, 0), (500, 0), (0, 180), (-80, 45), (30, 150), (140, -170), (1, 1)])
def test_capture_ends_on_the_line_aligned(y0, chi0_deg):
    capture = time_optimal_capture(y0, math.radians(chi0_deg), V, R)
    y_end, chi_end = end_state(capture)
    assert abs(y_end) < 1e-6 and abs(chi_end) < 1e-6


def test_known_optimal_times():
    # far away, parallel: quarter turn, perpendicular straight, quarter turn
    far = time_optimal_capture(500.0, 0.0, V, R)
    assert math.isclose(far.time_s, (math.pi * R + (500.0 - 2 * R)) / V, rel_tol=1e-9)
    # on the line, reversed: a full circle's worth of turning is the least that brings it back
    assert math.isclose(time_optimal_capture(0.0, math.pi, V, R).time_s, 2 * math.pi * R / V, rel_tol=1e-6)
    # small parallel offset: two opposite arcs of angle a with 2R(1 − cos a) = y
    a = math.acos(1 - 10.0 / (2 * R))
    assert math.isclose(time_optimal_capture(10.0, 0.0, V, R).time_s, 2 * a * R / V, rel_tol=1e-6)


def test_mirror_symmetry_and_brute_force_bound():
    rng = np.random.default_rng(3)
    for _ in range(3):
        y0, chi0 = rng.uniform(-200, 200), rng.uniform(-math.pi, math.pi)
        a = time_optimal_capture(y0, chi0, V, R).time_s
        b = time_optimal_capture(-y0, -chi0, V, R).time_s
        assert math.isclose(a, b, rel_tol=1e-6)
        # no bang-bang path with two switches on a coarse grid beats it
        best = math.inf
        for d in (1, -1):
            for a1 in np.linspace(0, 2 * math.pi, 91):
                for a2 in np.linspace(0, 2 * math.pi, 91):
                    chi1 = chi0 + d * a1
                    y1 = y0 + d * R * (math.cos(chi0) - math.cos(chi1))
                    chi2 = chi1 - d * a2
                    y2 = y1 - d * R * (math.cos(chi1) - math.cos(chi2))
                    a3 = (d * (0 - chi2)) % (2 * math.pi)
                    y3 = y2 + d * R * (math.cos(chi2) - math.cos(chi2 + d * a3))
                    if abs(y3) < 1.0:
                        best = min(best, (a1 + a2 + a3) * R / V)
        assert a <= best + 1e-6


def test_reach_in_band_and_bank_variation():
    capture = time_optimal_capture(10.0, 0.0, V, R)
    reach, overshoot = reach_in_band(capture, 1.0)
    assert 0 < reach < capture.time_s and overshoot == 0.0
    assert math.isclose(capture.bank_total_variation(math.radians(30)), math.radians(120), rel_tol=1e-9)


def _reach_by_full_scan(capture, band_m, dt_s=1e-3):
    """reach_in_band's definition over every sample of the path."""
    t, y, _ = capture.sample(dt_s, band_m)
    outside = np.nonzero(np.abs(y) > band_m * (1.0 + 1e-12))[0]
    reach = 0.0 if outside.size == 0 else float(t[min(outside[-1] + 1, t.size - 1)])
    nonzero = np.nonzero(y)[0]
    side = np.sign(y[nonzero[0]]) if nonzero.size else 0.0
    past = y * side < 0.0
    return reach, float(np.max(np.abs(y[past]))) if past.any() else 0.0


def test_reach_in_band_by_bisection_equals_the_full_scan_of_the_samples():
    """reach_in_band bisects the monotone pieces of each arc instead of scanning ~10⁴ samples:
    the same numbers, bit for bit, from starts on, near and far from the line, any heading."""
    rng = np.random.default_rng(11)
    starts = [(0.0, math.pi), (0.0, 1.0), (1.0, 0.0), (0.5, 0.0), (0.0, -0.3), (3.0, 3.0), (2 * R, 0.0), (1e4, 0.2)]
    starts += [(rng.uniform(-600, 600), rng.uniform(-math.pi, math.pi)) for _ in range(150)]
    starts += [(rng.uniform(-3, 3), rng.uniform(-math.pi, math.pi)) for _ in range(60)]
    for y0, chi0 in starts:
        for band, speed, radius in ((1.0, V, R), (5.0, V, R), (0.2, 30.0, 40.0)):
            capture = time_optimal_capture(y0, chi0, speed, radius)
            assert reach_in_band(capture, band) == _reach_by_full_scan(capture, band), (y0, chi0, band)


def test_mod_two_pi_is_pythons_modulo_bit_for_bit():
    from fwguide.paths.dubins import mod_two_pi

    rng = np.random.default_rng(2)
    two_pi = 2 * math.pi
    values = list(rng.uniform(-5 * two_pi, 5 * two_pi, 20000)) + [0.0, -0.0, two_pi, -two_pi, 2 * two_pi, -2 * two_pi,
                                                                   math.nextafter(two_pi, 0), -1e-300, 1e-300,
                                                                   math.nextafter(-two_pi, 0), 3 * two_pi, 1e6]
    for x in values:
        assert math.copysign(1.0, mod_two_pi(x)) == math.copysign(1.0, x % two_pi) and mod_two_pi(x) == x % two_pi, x


@pytest.mark.parametrize("speed,radius,dt", [(1e-300, 1e10, 1e-3), (0.0, 70.0, 1e-3), (float("nan"), 70.0, 1e-3),
                                             (20.0, 70.0, float("nan")), (20.0, 70.0, 0.0), (20.0, 70.0, math.inf)])
def test_a_capture_that_cannot_be_sampled_is_refused_not_flown_for_ever(speed, radius, dt):
    """A duration that overflows (r/v ~ 1e308) would keep the band-entry scan going for ever; a
    zero or NaN speed or step has no samples: each is a ValueError naming the value."""
    capture = OptimalCapture((Segment(1, 1.0), Segment(-1, 0.5)), radius, speed, 100.0, 0.3)
    with pytest.raises(ValueError, match="speed_mps|dt_s|too long"):
        reach_in_band(capture, 1.0, dt)
    with pytest.raises(ValueError, match="speed_mps|dt_s|too long"):
        capture.sample(dt, 1.0)
