import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from fwguide.frames import min_turn_radius, sin_cos, sinc_half, wrap_angle

angles = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@given(angles)
def test_wrap_is_in_half_open_interval_and_congruent(angle):
    wrapped = wrap_angle(angle)
    assert -math.pi < wrapped <= math.pi
    # same angle modulo 2π (tolerance scales with |angle| through rounding of the input)
    assert abs(math.sin(wrapped) - math.sin(angle)) < 1e-9 * max(1.0, abs(angle))
    assert abs(math.cos(wrapped) - math.cos(angle)) < 1e-9 * max(1.0, abs(angle))


@given(st.lists(angles, min_size=1, max_size=50))
def test_wrap_arrays(values):
    wrapped = wrap_angle(np.array(values))
    assert np.all(wrapped > -math.pi) and np.all(wrapped <= math.pi)


def test_wrap_edges():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi) == math.pi
    assert wrap_angle(0.0) == 0.0
    assert abs(wrap_angle(2 * math.pi + 0.1) - 0.1) < 1e-12
    assert np.all(wrap_angle(np.array([-math.pi, math.pi, -3 * math.pi])) == math.pi)


def test_sin_cos_matches_numpy_everywhere():
    x = np.linspace(-4 * math.pi, 4 * math.pi, 200001)
    s, c = sin_cos(x)
    assert np.max(np.abs(s - np.sin(x))) < 1e-14
    assert np.max(np.abs(c - np.cos(x))) < 1e-14
    s, c = sin_cos(np.array([math.pi, -math.pi]))
    assert np.all(np.isfinite(s)) and np.allclose(c, -1.0)


def test_sinc_half_all_branches():
    for span in (0.009, 0.29, 3.0):
        h = np.linspace(-span, span, 10001)
        exact = np.sinc(h / math.pi)
        assert np.max(np.abs(sinc_half(h) - exact)) < 1e-12
    assert sinc_half(np.zeros(3)).tolist() == [1.0, 1.0, 1.0]


def test_min_turn_radius_formula():
    assert math.isclose(min_turn_radius(20.0, math.radians(30.0)), 400.0 / (9.80665 * math.tan(math.radians(30.0))))
