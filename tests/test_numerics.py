"""The compiled numerics give SciPy's and NumPy's numbers bit for bit (fwguide.numerics)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from fwguide import numerics
from fwguide.compiled import njit


@njit
def _cubic(x: float, a: float, b: float, c: float) -> float:
    return (x - a) * (x - b) * (x + c)


@njit
def _cubic_root(a: float, b: float, c: float, low: float, high: float, xtol: float) -> float:
    state, status = numerics.brent_begin(low, high, _cubic(low, a, b, c), _cubic(high, a, b, c), xtol,
                                         numerics.BRENT_RTOL)
    while status == numerics.BRENT_CONTINUE:
        x = numerics.brent_point(state)
        state, status = numerics.brent_next(state, _cubic(x, a, b, c), xtol, numerics.BRENT_RTOL)
    return numerics.brent_root(state, status)


finite = st.floats(-6.0, 6.0, allow_nan=False)


@settings(max_examples=400, deadline=None)
@given(finite, finite, finite, finite, finite, st.sampled_from([2e-12, 1e-14, 1e-6]))
def test_brent_gives_scipys_root_or_nan_where_scipy_raises(a, b, c, x0, x1, xtol):
    low, high = min(x0, x1), max(x0, x1)
    try:
        expected = brentq(lambda x: (x - a) * (x - b) * (x + c), low, high, xtol=xtol)
    except (ValueError, RuntimeError):  # no sign change, or not converged
        expected = math.nan
    got = _cubic_root(a, b, c, low, high, xtol)
    assert got == expected or (math.isnan(got) and math.isnan(expected))


def test_brent_returns_an_end_that_is_a_root_and_nan_without_a_bracket():
    assert _cubic_root(1.0, 2.0, 0.0, 1.0, 5.0, 2e-12) == 1.0 == brentq(lambda x: _cubic(x, 1.0, 2.0, 0.0), 1.0, 5.0)
    assert _cubic_root(1.0, 2.0, 0.0, 0.5, 2.0, 2e-12) == 2.0
    assert math.isnan(_cubic_root(1.0, 2.0, 0.0, 3.0, 5.0, 2e-12))


def test_interp_is_numpys_inside_outside_on_knots_and_for_nan():
    rng = np.random.default_rng(4)
    xp = np.cumsum(rng.uniform(0.01, 1.0, 500))
    fp = rng.normal(size=500)
    x = np.concatenate([rng.uniform(xp[0] - 3.0, xp[-1] + 3.0, 20000), xp, [np.nan, -np.inf, np.inf]])
    expected = np.interp(x, xp, fp)
    got = np.array([numerics.interp(v, xp, fp) for v in x])
    np.testing.assert_array_equal(got, expected)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(0.0, 5.0), min_size=1, max_size=60), st.integers(-3, 70),
       st.floats(-10.0, 200.0) | st.sampled_from([math.nan, math.inf, -math.inf]))
def test_interval_from_a_hint_is_the_search_of_the_whole_table(steps, hint, x):
    table = np.cumsum(np.array(steps))[np.newaxis, :]  # one non-decreasing row, ties included
    assert numerics.row_interval_near(x, table, 0, hint) == numerics.row_interval(x, table, 0)
    for knot in table[0]:
        assert numerics.row_interval_near(float(knot), table, 0, hint) == numerics.row_interval(float(knot), table, 0)


def test_interp_with_a_tables_slopes_is_interp():
    rng = np.random.default_rng(6)
    xp = np.cumsum(rng.uniform(0.01, 1.0, 300))
    fp = rng.normal(size=300)
    table = np.stack([xp, fp])
    slopes = np.array([numerics.row_slope(table, 0, table, 1, j) for j in range(xp.size)])
    for x in np.concatenate([rng.uniform(xp[0] - 1.0, xp[-1] + 1.0, 3000), xp, [np.nan]]):
        j = numerics.row_interval(x, table, 0)
        got = numerics.row_interp(x, table, 0, table, 1, j, slopes[min(max(j, 0), xp.size - 1)])
        assert got == np.interp(x, xp, fp) or (math.isnan(got) and math.isnan(x))


@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 127, 128, 129, 255, 256, 1000, 4000, 4097, 10001])
def test_array_sum_is_numpys_pairwise_sum(n):
    rng = np.random.default_rng(n)
    values = rng.normal(size=n) * 10.0 ** rng.uniform(-8, 8, size=n)
    assert numerics.array_sum(values) == np.sum(values)
    zeros = np.full(n, -0.0)  # NumPy adds onto +0.0
    assert math.copysign(1.0, numerics.array_sum(zeros)) == math.copysign(1.0, float(np.sum(zeros)))
