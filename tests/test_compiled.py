"""The compiled core's ground (fwguide.compiled): where the kernels are cached, and the shared
scalar helpers agree with their NumPy counterparts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwguide import compiled
from fwguide.frames import sin_cos, sinc_half, wrap_angle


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
    half = angle * 1e-3
    assert compiled.sinc_half(half) == pytest.approx(float(sinc_half(np.array([half]))[0]), rel=1e-13)
    assert compiled.angle_of(-0.0, -1.0) == math.pi


def test_a_kernel_is_inlined_into_the_loop_that_calls_it():
    """At LLVM's default threshold a law's kernel stayed a separate function, called through a
    pointer with every array's fields as arguments (≈ 65 ns of the vector field's ≈ 100 ns per
    UAV-step); `compiled.INLINE_THRESHOLD` makes the caller one function."""
    import numba

    from fwguide.guidance.vector_field import vector_field_command

    @numba.njit(error_model="numpy")
    def caller(parameters, memory, errors, kinematics, out):
        for i in range(out.size):
            out[i] = vector_field_command(parameters, memory, errors, kinematics, i, 0.01)[0]

    block = np.zeros((4, 3))
    caller(block, block, np.zeros((10, 3)), np.zeros((13, 3)), np.zeros(3))
    ir = caller.inspect_llvm(caller.signatures[0])
    calls = [line for line in ir.splitlines() if " call " in line and "vector_field_command" in line]
    assert calls == []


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


def test_tan_is_within_two_ulps_of_libm_on_bank_angles_and_libm_beyond():
    rng = np.random.default_rng(6)
    x = np.concatenate([rng.uniform(-math.pi / 2, math.pi / 2, 8000), math.pi / 2 - 10 ** rng.uniform(-16, -1, 2000),
                        10 ** rng.uniform(-300, 0, 1000)])
    ulps = _ulps(_each(compiled.tan, x), _each(math.tan, x))
    assert ulps.max() <= 2.0
    assert ulps[np.abs(x) <= math.pi / 4].max() <= 1.0
    beyond = np.array([1.6, -3.0, 10.0, 1e6, -1e300])
    assert np.array_equal(_each(compiled.tan, beyond), _each(math.tan, beyond))
    for a in (0.0, -0.0):
        assert compiled.tan(a) == 0.0 and math.copysign(1, compiled.tan(a)) == math.copysign(1, a)
    assert all(math.isnan(compiled.tan(a)) for a in (math.inf, -math.inf, math.nan))
    sin, cos = compiled.sin_cos(2.0)
    assert sin == pytest.approx(math.sin(2.0), abs=1e-15) and cos == pytest.approx(math.cos(2.0), abs=1e-15)
