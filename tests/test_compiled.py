"""The compiled core's ground (fwguide.compiled): where the kernels are cached, and the shared
scalar helpers agree with their NumPy counterparts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fwguide import compiled
from fwguide.frames import sin_cos, wrap_angle


def test_a_cache_folder_is_found_when_numba_has_none(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    nowhere = blocker / "inside"
    # numba can write beside the sources, or in the user's cache, or was told where: nothing to do
    assert compiled.fallback_cache_dir(tmp_path / "package", nowhere, "") is None
    assert compiled.fallback_cache_dir(nowhere, tmp_path / "user", "") is None
    assert compiled.fallback_cache_dir(nowhere, nowhere, "/configured") is None
    # neither: a per-user folder in the temporary directory (numba would refuse to compile)
    fallback = compiled.fallback_cache_dir(nowhere, nowhere, "")
    assert fallback is not None and compiled.writable_directory(fallback)


@pytest.mark.parametrize("angle", [0.0, 1e-9, -1e-9, 0.3, -2.9, math.pi, -math.pi, 3.5, -7.0, 1e6, -1e6])
def test_scalar_helpers_agree_with_the_numpy_ones(angle):
    assert compiled.wrap(angle) == pytest.approx(float(wrap_angle(angle)), abs=1e-12)
    assert -math.pi < compiled.wrap(angle) <= math.pi
    assert compiled.sin_cos(angle) == pytest.approx(tuple(float(v) for v in sin_cos(np.array(angle))), abs=1e-12)
    assert compiled.angle_of(-0.0, -1.0) == math.pi


def test_a_whole_step_loop_inlines_its_kernels_and_other_numba_code_keeps_numbas_default():
    """At LLVM's default threshold a law's kernel stays a separate function, called through a
    pointer with every array's fields as arguments; a loop registered with `inline_whole_step`
    (the compiled path loop) is one function. The option is process-wide, so it is raised only
    while such a loop compiles: a function compiled after it, or beside it, keeps numba's default."""
    import numba

    from fwguide.guidance.vector_field import vector_field_command

    def make():
        def caller(parameters, memory, errors, kinematics, out):
            for i in range(out.size):
                out[i] = vector_field_command(parameters, memory, errors, kinematics, i, 0.01)[0]
        return numba.njit(error_model="numpy")(caller)

    def calls(dispatcher) -> int:
        block = np.zeros((4, 3))
        dispatcher(block, block, np.zeros((len(compiled.ERROR_ROWS), 3)), np.zeros((len(compiled.KINEMATIC_ROWS), 3)),
                   np.zeros(3))
        ir = dispatcher.inspect_llvm(dispatcher.signatures[0])
        return sum(1 for line in ir.splitlines() if " call " in line and "vector_field_command" in line)

    before, whole, after = make(), compiled.inline_whole_step(make()), make()
    assert calls(before) > 0
    assert calls(whole) == 0
    assert calls(after) > 0


def _ulps(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    return np.abs(got - want) / np.spacing(np.maximum(np.abs(want), np.finfo(float).tiny))


def _each(function, *arguments: np.ndarray) -> np.ndarray:
    return np.array([function(*values) for values in zip(*arguments)])


SPECIAL = [0.0, -0.0, math.inf, -math.inf, math.nan, 1.0, -1.0, 5e-324, -1e-310, 1e308, -1e308, 0.66, 2.414213562373095,
           math.pi / 4, math.pi / 2, -math.pi / 2, math.pi]


def test_atan_and_atan2_are_within_an_ulp_of_libm_and_keep_its_special_values():
    rng = np.random.default_rng(5)
    x = np.concatenate([rng.uniform(-20.0, 20.0, 6000), np.sign(rng.uniform(-1, 1, 3000)) * 10 ** rng.uniform(-300, 300, 3000)])
    assert _ulps(_each(compiled.atan, x), _each(math.atan, x)).max() <= 1.0
    y, x = rng.normal(size=(2, 8000)) * 10 ** rng.uniform(-6, 6, (2, 8000))
    assert _ulps(_each(compiled.atan2, y, x), _each(math.atan2, y, x)).max() <= 1.0
    for a in SPECIAL:
        got, want = compiled.atan(a), math.atan(a)
        assert math.isnan(got) == math.isnan(want), a
        if not math.isnan(want):
            assert _ulps(np.array(got), np.array(want)) <= 1.0 and math.copysign(1, got) == math.copysign(1, want), a
            assert got == want or a not in (0.0, math.inf, -math.inf, 5e-324, -1e-310)  # the limits exactly
        for b in SPECIAL:
            got, want = compiled.atan2(a, b), math.atan2(a, b)
            assert math.isnan(got) == math.isnan(want), (a, b)
            if not math.isnan(want):
                assert _ulps(np.array(got), np.array(want)) <= 1.0 and math.copysign(1, got) == math.copysign(1, want), (a, b)
    # the package's course convention on top: −π (atan2 of −0 behind) is π
    assert compiled.angle_of(-0.0, -1.0) == math.pi and compiled.angle_of(-1e-300, -1.0) == math.pi
    assert compiled.angle_of(-1.0, -1.0) == pytest.approx(-0.75 * math.pi, rel=1e-15)


def test_sin_cos_is_within_two_ulps_of_libm_up_to_the_reduction_limit():
    rng = np.random.default_rng(7)
    x = np.concatenate([rng.uniform(-7.0, 7.0, 6000), rng.uniform(-1e-3, 1e-3, 1000),
                        np.sign(rng.uniform(-1, 1, 3000)) * 10 ** rng.uniform(-300, 6, 3000),
                        np.arange(-40, 41) * (math.pi / 4), np.arange(-40, 41) * (math.pi / 2), [1048575.9]])
    sin_cos = _each(compiled.sin_cos, x)
    for got, want in ((sin_cos[:, 0], np.sin(x)), (sin_cos[:, 1], np.cos(x))):
        # Two ulps, and near a zero what the reduced argument's error makes of it: π/2 in three
        # parts leaves ~1e-31 relative of x.
        allowed = 2.0 * np.spacing(np.abs(want)) + 1e-30 * np.abs(x)
        assert np.all(np.abs(got - want) <= allowed)
        assert np.mean(np.abs(got - want) <= np.spacing(np.abs(want))) > 0.99  # nearly all within one
    for a in (0.0, -0.0):
        assert math.copysign(1, compiled.sin_cos(a)[0]) == math.copysign(1, a) and compiled.sin_cos(a)[1] == 1.0
    for a in (math.inf, -math.inf, math.nan):
        assert all(math.isnan(v) for v in compiled.sin_cos(a)), a
    # beyond the limit the argument's own last bit is the error; finite and bounded for every finite x
    big = np.concatenate([10 ** rng.uniform(6.1, 15, 500), [2.0**52 + 1.0, 1e300, -1e300, 1.7976931348623157e308]])
    sin_cos = _each(compiled.sin_cos, big)
    assert np.all(np.isfinite(sin_cos)) and np.all(np.abs(sin_cos) <= 1.0)
    moderate = np.abs(big) < 1e12
    assert np.all(np.abs(sin_cos[moderate, 0] - np.sin(big[moderate])) <= np.spacing(big[moderate]))



def test_atan2_of_is_the_compiled_atan2_over_arrays_and_a_float_for_scalars():
    rng = np.random.default_rng(5)
    y, x = rng.normal(size=500) * 10.0 ** rng.integers(-3, 4, 500), rng.normal(size=500)
    y[:4], x[:4] = [0.0, -0.0, math.inf, math.nan], [-0.0, -1.0, -1.0, 1.0]
    expected = [compiled.atan2(a, b) for a, b in zip(y, x)]
    np.testing.assert_array_equal(compiled.atan2_of(y, x), expected)  # bit for bit, NaN where NaN
    assert math.copysign(1.0, compiled.atan2_of(y, x)[0]) == 1.0 and compiled.atan2_of(y, x)[1] == -math.pi
    np.testing.assert_array_equal(compiled.atan2_of(y[:, None], x[None, :3]),
                                  [[compiled.atan2(a, b) for b in x[:3]] for a in y])
    scalar = compiled.atan2_of(1.0, 2.0)
    assert type(scalar) is float and scalar == compiled.atan2(1.0, 2.0)
    assert compiled.atan2_of(np.array([]), 1.0).shape == (0,)
    assert compiled.atan2_of(np.ones(1), 1.0).shape == (1,)


WRAP_EDGES = [0.0, -0.0, math.pi, -math.pi, math.nextafter(math.pi, 4.0), math.nextafter(-math.pi, -4.0), 3.0 * math.pi,
              -3.0 * math.pi, 1e-300, 7.0, -7.0, 1e6, -1e16, 5.8e19, -6e19, -2.6377653600520784e32, 1e32, 1e300,
              -1.7e308, math.inf, -math.inf, math.nan]


@pytest.mark.parametrize("angle", WRAP_EDGES)
def test_wrap_by_selects_is_wrap_to_the_bit(angle):
    """The plant's branch-free wrap gives `wrap`'s value, sign of zero and NaN included."""
    expected, got = compiled.wrap(angle), compiled.wrap_by_selects(angle)
    if math.isnan(expected):
        assert math.isnan(got)
    else:
        assert got == expected and math.copysign(1.0, got) == math.copysign(1.0, expected)
        assert -math.pi < got <= math.pi


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_wrap_by_selects_is_wrap_for_every_float(angle):
    expected, got = compiled.wrap(angle), compiled.wrap_by_selects(angle)
    assert (math.isnan(expected) and math.isnan(got)) or (
        got == expected and math.copysign(1.0, got) == math.copysign(1.0, expected))


def test_asin_is_within_two_ulps_of_libm_and_keeps_its_special_values():
    xs = np.concatenate([np.linspace(-1.0, 1.0, 20001), np.random.default_rng(3).uniform(-1.0, 1.0, 20000),
                         1.0 - np.logspace(-16, -1, 200), -(1.0 - np.logspace(-16, -1, 200)), np.logspace(-300, -1, 200)])
    for x in xs:
        expected, got = math.asin(x), compiled.asin(float(x))
        assert abs(got - expected) <= 2.0 * math.ulp(expected), (x, got, expected)
    assert compiled.asin(1.0) == math.pi / 2 and compiled.asin(-1.0) == -math.pi / 2
    assert math.copysign(1.0, compiled.asin(-0.0)) == -1.0 and compiled.asin(0.0) == 0.0
    assert all(math.isnan(compiled.asin(x)) for x in (1.0 + 1e-15, -1.5, math.inf, math.nan))
