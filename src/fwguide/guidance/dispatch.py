"""One compiled entry for every law: `law_command(kernel_id, ...)` calls the kernel a law names
(`GuidanceLaw.kernel`), for one UAV; `law_commands` runs it over N UAVs, each with its own kernel
(a `LawSet` flies several laws side by side), parameter rows and memory rows.

The blocks: parameters (PARAMETER_ROWS, N), memory (MEMORY_ROWS, N), errors and kinematics as
`compiled.errors_block`/`kinematics_block`. Every law's kernel has the same signature
(p, memory, errors, kinematics, i, dt_s) -> (bank command, airspeed command or NaN) and writes its
memory rows of UAV i in place.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from fwguide.compiled import errors_block, kinematics_block, njit, njit_inline
from fwguide.guidance.base import MEMORY_ROWS, PARAMETER_ROWS  # noqa: F401  (the blocks' shapes, re-exported)
from fwguide.guidance.geometric import carrot_command, nonlinear_guidance_command, pursuit_line_of_sight_command
from fwguide.guidance.l1 import l1_command
from fwguide.guidance.lqr import lqr_command
from fwguide.guidance.npfg import npfg_command
from fwguide.guidance.smc import sliding_mode_command
from fwguide.guidance.vector_field import vector_field_command

if TYPE_CHECKING:
    from fwguide.guidance.base import GuidanceLaw
    from fwguide.messages import Kinematics, PathErrors

KERNELS = ("sliding_mode", "vector_field", "carrot", "nlgl", "plos", "lqr", "l1", "npfg")
"""The kernels' names; a law's `kernel` is one of them and its id is the index."""


def kernel_id(law: GuidanceLaw) -> int:
    """The id `law_command` knows the law's kernel by."""
    try:
        return KERNELS.index(law.kernel)
    except ValueError:
        raise TypeError(f"{type(law).__name__} names no compiled kernel ({law.kernel!r}); "
                        f"allowed: {', '.join(KERNELS)}") from None


def _law_command(kernel: int, p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, i: int,
                 dt_s: float) -> tuple[float, float]:
    """(bank command, airspeed command or NaN) of UAV i by the kernel of id `kernel` (KERNELS)."""
    if kernel == 0:
        return sliding_mode_command(p, memory, errors, kinematics, i, dt_s)
    if kernel == 1:
        return vector_field_command(p, memory, errors, kinematics, i, dt_s)
    if kernel == 2:
        return carrot_command(p, memory, errors, kinematics, i, dt_s)
    if kernel == 3:
        return nonlinear_guidance_command(p, memory, errors, kinematics, i, dt_s)
    if kernel == 4:
        return pursuit_line_of_sight_command(p, memory, errors, kinematics, i, dt_s)
    if kernel == 5:
        return lqr_command(p, memory, errors, kinematics, i, dt_s)
    if kernel == 6:
        return l1_command(p, memory, errors, kinematics, i, dt_s)
    return npfg_command(p, memory, errors, kinematics, i, dt_s)


law_command = njit(_law_command)
law_command_inline = njit_inline(_law_command)
"""`law_command` inlined into its caller, for a caller that holds the kernel id as a constant
(`sim.loop.flight`): only that law's branch is compiled. Where the id varies (the tracking loop, a
LawSet) the function is called: inlined there, it held one tracking UAV to 6.4e5 steps/s against
9.3e5 (`benchmarks/tracking_engine.py`, 2026-12-24)."""


@njit
def law_commands(kernels: np.ndarray, p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray,
                 dt_s: float, bank_out: np.ndarray, airspeed_out: np.ndarray) -> None:
    """`law_command` of every UAV, UAV i by kernel `kernels[i]`, into `bank_out` and `airspeed_out`."""
    for i in range(kernels.size):
        bank_out[i], airspeed_out[i] = law_command(kernels[i], p, memory, errors, kinematics, i, dt_s)


def run_kernels(kernels: np.ndarray, parameters: np.ndarray, memory: np.ndarray, errors: PathErrors,
                kinematics: Kinematics, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(bank (N,), airspeed command (N,), NaN where none) of N UAVs; `memory` (a block) moves on in place."""
    count = kernels.size
    bank, airspeed = np.empty(count), np.empty(count)
    law_commands(kernels, parameters, memory, errors_block(errors, count), kinematics_block(kinematics, count),
                 float(dt_s), bank, airspeed)
    return bank, airspeed
