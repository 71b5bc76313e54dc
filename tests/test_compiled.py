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
