import math

import numpy as np
import pytest

from fwguide.paths.dubins import reach_in_band, time_optimal_capture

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
