"""The compiled core's ground: numba's `njit` as every kernel of the package uses it, and the
scalar helpers the kernels share (angle wrapping, a sign, and sin and cos, atan and atan2
without a call into libm).

Each law, path, plant step and metric is written once, as scalar `njit` functions of one UAV;
the NumPy-facing API (`law.command`, `path.errors`, `plant.step`, `MetricsAccumulator.update`)
runs those same functions over its (N,) arrays, and the engine's compiled loop composes them into
one step (`sim.loop`). Compilation is lazy (on first call, per argument types) and cached on disk
by numba (`cache=True`): a fresh checkout compiles once, later processes load the machine code.

`fastmath` stays off: the kernels must give the NumPy API's numbers exactly, and IEEE semantics
(NaN, signed zero) are part of the singular-geometry rules. `error_model="numpy"`: a division by
zero gives inf/NaN as NumPy does instead of raising, and spares the check on every division.
"""

from __future__ import annotations

import math
import multiprocessing
import multiprocessing.context
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar, cast

import llvmlite.binding
import numba
from numba.core import event as numba_event
import numpy as np

if TYPE_CHECKING:
    from fwguide.messages import Kinematics, PathErrors

_F = TypeVar("_F", bound=Callable[..., Any])

WHOLE_STEP_INLINE_THRESHOLD = 5000
"""LLVM's inlining threshold while numba compiles one of the compiled loops registered with
`inline_whole_step` (`sim.loop.flight`'s). numba's O3 keeps LLVM's 250, at which a law's kernel,
the plant step and the metrics stayed separate functions inside the loop, each called through a
pointer with every array's nine fields as arguments; at 5000 the whole step is one function, with
the same numbers (inlining does not reorder floating point without fastmath).
`benchmarks/inlining.py` measures both in one run."""
DEFAULT_INLINE_THRESHOLD = 250
"""LLVM's threshold at numba's O3, put back when the loop's compile ends: every other function
(the package's other kernels, and a user's numba code in the same process) compiles as numba
would compile it. Raised for all of them, functions with many calls of large callees took many
times longer to compile (a review's measurement), the tracking loop among them."""
_WHOLE_STEP: set[int] = set()


def inline_whole_step(dispatcher: _F) -> _F:
    """Compile `dispatcher` (a numba function) at WHOLE_STEP_INLINE_THRESHOLD."""
    _WHOLE_STEP.add(id(dispatcher))
    return dispatcher


class _WholeStepInlining(numba_event.Listener):
    """Sets LLVM's `-inline-threshold` (a process-wide option, read when numba builds a module's
    pass pipeline) for the span of a registered function's compile, callees compiled inside it
    included. numba compiles under one lock, so spans never interleave."""

    def __init__(self) -> None:
        self.depth = 0

    def on_start(self, event: Any) -> None:
        if id(event.data.get("dispatcher")) in _WHOLE_STEP:
            self.depth += 1
            if self.depth == 1:
                llvmlite.binding.set_option("fwguide", f"-inline-threshold={WHOLE_STEP_INLINE_THRESHOLD}")

    def on_end(self, event: Any) -> None:
        if id(event.data.get("dispatcher")) in _WHOLE_STEP:
            self.depth -= 1
            if self.depth == 0:
                llvmlite.binding.set_option("fwguide", f"-inline-threshold={DEFAULT_INLINE_THRESHOLD}")


numba_event.register("numba:compile", _WholeStepInlining())

TWO_PI = 2.0 * math.pi


def writable_directory(path: Path) -> bool:
    """Whether `path` is (or can be made) a directory this process can write in."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return path.is_dir() and os.access(path, os.W_OK | os.X_OK)


def fallback_cache_dir(package_dir: Path, user_cache_dir: Path, configured: str) -> Path | None:
    """Where numba must cache the kernels when it has nowhere of its own: None if the cache
    directory is configured (NUMBA_CACHE_DIR) or numba can write beside the sources or in the
    user's cache directory; else a per-user folder in the system's temporary directory. Without
    it numba refuses to compile a cached function ("cannot cache function"), e.g. for a user
    without a writable home on a read-only installation."""
    if configured or writable_directory(package_dir / "__pycache__") or writable_directory(user_cache_dir):
        return None
    return Path(tempfile.gettempdir()) / f"fwguide-numba-cache-{os.getuid() if hasattr(os, 'getuid') else 0}"


def _user_cache_dir() -> Path:
    from numba.misc.appdirs import AppDirs

    return Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)


_FALLBACK = fallback_cache_dir(Path(__file__).parent, _user_cache_dir(), str(getattr(numba.config, "CACHE_DIR", "")))
if _FALLBACK is not None:
    setattr(numba.config, "CACHE_DIR", str(_FALLBACK))


def worker_context() -> multiprocessing.context.BaseContext:
    """The multiprocessing context for worker processes: spawn (a fresh interpreter), not fork. A
    forked child of a process that has run a parallel kernel is terminated by GNU OpenMP as soon as
    it runs one itself ("fork() called from a process already using GNU OpenMP"), which stopped
    `fwguide reproduce`, and a sweep started from a Python session that had flown a batch. Not a
    fork server either: its workers are the server's children, so a sweep's workers could not
    die with the sweep (PR_SET_PDEATHSIG names the parent), and the server waits for them."""
    return multiprocessing.get_context("spawn")


def njit(function: _F) -> _F:
    """`numba.njit` with the package's options: cached on disk, no fastmath, NumPy's error model."""
    return cast(_F, numba.njit(cache=True, fastmath=False, nogil=True, error_model="numpy")(function))


def njit_inline(function: _F) -> _F:
    """`njit` inlined into its callers by numba (its IR, before typing): a dispatch on an id the
    caller holds as a constant (`sim.loop.flight`) keeps only the branch taken, so only that
    branch's kernels are compiled."""
    return cast(_F, numba.njit(cache=True, fastmath=False, nogil=True, error_model="numpy", inline="always")(function))


def njit_parallel(function: _F) -> _F:
    """`njit` for a loop over UAVs that runs on every core (`numba.prange`)."""
    return cast(_F, numba.njit(cache=True, fastmath=False, nogil=True, error_model="numpy", parallel=True)(function))


def njit_whole_step(function: _F) -> _F:
    """`njit_parallel` compiled as one function, callees inlined (`inline_whole_step`)."""
    return inline_whole_step(njit_parallel(function))


@njit
def unsigned(index: int) -> int:
    """`index` (≥ 0) as numba's uint64: an array indexed by it skips the test numba adds to a signed
    index (a negative one counts from the end), which LLVM cannot drop inside the compiled loop.
    An int to the type checker: the kernels take it as their `i`."""
    return np.uint64(index)  # type: ignore[return-value]


@njit
def sign(x: float) -> float:
    """sgn x, with sgn 0 = 0 and 0 for NaN (np.sign gives NaN; no kernel feeds one)."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit
def maximum(a: float, b: float) -> float:
    """np.maximum of two floats: NaN if either is (Python's max would drop a NaN second argument)."""
    return a if (a != a or a >= b) else b


@njit
def minimum(a: float, b: float) -> float:
    """np.minimum of two floats: NaN if either is (Python's min would drop a NaN second argument)."""
    return a if (a != a or a <= b) else b


@njit
def clip(x: float, low: float, high: float) -> float:
    """min(max(x, low), high), as np.clip for low ≤ high."""
    return min(max(x, low), high)


@njit
def wrap(x: float) -> float:
    """x wrapped to (−π, π] (π and −π both to π), as `frames.wrap_angle`; NaN for ±inf and NaN."""
    if -math.pi < x <= math.pi:  # most calls: an early return is the faster in a scalar loop
        return x
    return wrap_by_selects(x)


@njit
def wrap_by_selects(x: float) -> float:
    """`wrap`, every case by selects: no branch, so a loop over UAVs that calls it can vectorise
    (the plant's step; where a loop stays scalar `wrap`'s early return is the faster)."""
    # np.ceil: a float (math.ceil's int overflows beyond |x| ≈ 5.8e19).
    w = x - TWO_PI * np.ceil((x - math.pi) * (1.0 / TWO_PI))
    # Rounding of the quotient can leave a value a hair outside (−π, π] for large |x|: fold back;
    # beyond |x| ≈ 1e31 that fold can still miss by a turn either way.
    folded = w - TWO_PI * np.ceil((w - math.pi) * (1.0 / TWO_PI))
    folded = folded + TWO_PI if folded <= -math.pi else (folded - TWO_PI if folded > math.pi else folded)
    w = folded if (w <= -math.pi or w > math.pi) else w
    w = w if abs(x) < math.inf else math.nan  # ±inf and NaN: NaN
    return x if -math.pi < x <= math.pi else w


# atan and atan2 without a call into libm: glibc's are opaque calls, each with its own tests of
# the argument, that the compiled loop cannot interleave with anything, and under perf they were
# the largest share of the vector field's loop. Each here is Cephes's rational approximation
# after a range reduction (S. L. Moshier's atan.c, as SciPy's scipy.special carries it), plain
# arithmetic LLVM inlines: `benchmarks/inlining.py` times both. Within 1 ulp of glibc's
# (tests/test_compiled.py), so a run's numbers move in their last bits, no more; ±0, ±inf and NaN
# give what `math` gives. tan stays libm's: written the same way it was slower than glibc's.

HALF_PI = 0.5 * math.pi
QUARTER_PI = 0.25 * math.pi
PI_LOW = 1.2246467991473532e-16
"""π − fl(π): what the double nearest π leaves out, added back in atan2's left half-plane."""

TAN_3PI_8 = 2.41421356237309504880
"""tan(3π/8): above it atan reduces x to −1/x, between 0.66 and it to (x − 1)/(x + 1)."""
ATAN_MORE_BITS = 6.123233995736765886130e-17
"""π/2 − fl(π/2), restored after a reduction by π/2 (half of it after one by π/4)."""
ATAN_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
          -1.228866684490136173410e2, -6.485021904942025371773e1)
ATAN_Q = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
          4.853903996359136964868e2, 1.945506571482613964425e2)


@njit
def atan(x: float) -> float:
    """arctan x in [−π/2, π/2]: atan(±0) = ±0, atan(±inf) = ±π/2, NaN for NaN."""
    a = abs(x)
    if a > TAN_3PI_8:
        base, t, more = HALF_PI, -1.0 / a, ATAN_MORE_BITS
    elif a > 0.66:
        base, t, more = QUARTER_PI, (a - 1.0) / (a + 1.0), 0.5 * ATAN_MORE_BITS
    else:
        base, t, more = 0.0, a, 0.0
    z = t * t
    p = (((ATAN_P[0] * z + ATAN_P[1]) * z + ATAN_P[2]) * z + ATAN_P[3]) * z + ATAN_P[4]
    q = ((((z + ATAN_Q[0]) * z + ATAN_Q[1]) * z + ATAN_Q[2]) * z + ATAN_Q[3]) * z + ATAN_Q[4]
    result = base + ((t * (z * p / q) + t) + more)
    if a != a:
        return x
    return math.copysign(result, x)


@njit
def atan2(y: float, x: float) -> float:
    """The angle of (x, y) in [−π, π], as C99's atan2 (and `math.atan2`) define it: the zeros'
    signs pick the half-plane, infinities their limits, NaN for NaN. Every case by selects, no
    branch and no call: a loop over UAVs that calls it stays one vectorisable body."""
    angle = atan(y / x)  # ±0, ±π/2, or NaN for 0/0 and inf/inf (chosen below)
    behind = math.copysign(1.0, x) < 0.0  # x < 0, or −0
    half_turn = math.copysign(math.pi, y)
    turned = (angle + math.copysign(PI_LOW, y)) + half_turn if behind else angle
    both_zero = x == 0.0 and y == 0.0
    both_infinite = abs(x) == math.inf and abs(y) == math.inf
    corner = math.copysign(0.75 * math.pi if behind else QUARTER_PI, y)
    result = half_turn if behind else math.copysign(0.0, y)
    result = corner if both_infinite else (result if both_zero else turned)
    return math.copysign(HALF_PI, y) if (x == 0.0 and abs(y) > 0.0) else result


# sin and cos the same way (Cephes's sin.c: a Cody–Waite reduction by π/2 in three parts, a
# polynomial on [−π/4, π/4]), the quadrant by selects: no call, so a loop that uses them can
# vectorise. Within 2 ulps of glibc's for |x| ≤ REDUCTION_LIMIT (tests/test_compiled.py), which
# every caller's argument is in practice (a wrapped heading, NPFG's angles); beyond it the
# reduction's error is that of the argument's own last bit (≲ ulp(x)), and every finite x gives a
# finite, bounded value; NaN for ±inf and NaN. Where a loop cannot vectorise anyway, glibc's sin,
# cos, tan, asin and acos were as fast or faster in its scalar chain (NPFG's sin by this one:
# 188 → 203 ns per UAV-step while its loop was scalar; l1's, while its pass was scalar, 103 → 120
# ns), so they stay there (the sliding-mode laws' surfaces). A vectorised loop runs every branch for every UAV and calls libm four times
# per vector: there this one is used (the geometric laws' look-ahead point: plos 98 → 77 ns;
# NPFG's feasibilities, once its loop vectorised: 114 → 101 ns). A call anywhere in a loop keeps
# it scalar: with this sin and cos, `asin` below and its choices by selects, L1's pass vectorises
# (single-thread on a line 1.2–1.3e7 → 2.4–2.5e7 UAV-steps/s, `benchmarks/engine.py`'s rates), and
# the plant's step does with them in place of libm's tan, sin and cos past its series' bound.

REDUCTION_LIMIT = 1048576.0
"""2^20: up to it q·(first part of π/2) is exact (24 bits of it, 20 of q), q the nearest multiple of π/2."""
REDUCED_BOUND = 0.8
"""|z| after the reduction is at most π/4 and a rounding; a larger z (|x| ≥ 2^52, whose ulp
exceeds the period) is held here so that the polynomials stay bounded."""
TWO_OVER_PI = 2.0 / math.pi
SIN_PIO2 = (2.0 * 7.85398125648498535156e-1, 2.0 * 3.77489470793079817668e-8, 2.0 * 2.69515142907905952645e-15)
"""π/2 in three parts (sin.c's π/4 parts doubled): the first times q exact up to REDUCTION_LIMIT."""
SIN_C = (1.58962301576546568060e-10, -2.50507477628578072866e-8, 2.75573136213857245213e-6,
         -1.98412698295895385996e-4, 8.33333333332211858878e-3, -1.66666666666666307295e-1)
COS_C = (-1.13585365213876817300e-11, 2.08757008419747316778e-9, -2.75573141792967388112e-7,
         2.48015872888517045348e-5, -1.38888888888730564116e-3, 4.16666666666665929218e-2)


@njit
def quadrant_of(a: float) -> tuple[float, float]:
    """(z, q mod 4) with a = q·π/2 + z, |z| ≲ π/4, for a ≥ 0 (NaN z for inf and NaN)."""
    q = np.floor(a * TWO_OVER_PI + 0.5)  # np.floor: a float (numba's math.floor gives an int)
    z = ((a - q * SIN_PIO2[0]) - q * SIN_PIO2[1]) - q * SIN_PIO2[2]
    z = math.copysign(REDUCED_BOUND, z) if abs(z) > REDUCED_BOUND else z
    return z, q - 4.0 * np.floor(0.25 * q)


@njit
def sin_cos(x: float) -> tuple[float, float]:
    """(sin x, cos x), one reduction for both; sin(±0) = ±0."""
    z, quadrant = quadrant_of(abs(x))
    zz = z * z
    s = z + z * (zz * (((((SIN_C[0] * zz + SIN_C[1]) * zz + SIN_C[2]) * zz + SIN_C[3]) * zz + SIN_C[4]) * zz
                       + SIN_C[5]))
    c = (1.0 - 0.5 * zz) + zz * zz * (((((COS_C[0] * zz + COS_C[1]) * zz + COS_C[2]) * zz + COS_C[3]) * zz
                                        + COS_C[4]) * zz + COS_C[5])
    odd = quadrant == 1.0 or quadrant == 3.0
    sin_a, cos_a = (c if odd else s), (s if odd else c)
    sin_a = -sin_a if quadrant >= 2.0 else sin_a
    cos_a = -cos_a if (quadrant == 1.0 or quadrant == 2.0) else cos_a
    return math.copysign(1.0, x) * sin_a, cos_a


@njit
def asin(x: float) -> float:
    """arcsin x for |x| ≤ 1, as atan2(x, √((1 − x)(1 + x))) (near ±1 the small factor is exact,
    Sterbenz's lemma, so the root keeps its relative accuracy): no call into libm; within 2 ulps
    of glibc's (tests/test_compiled.py); asin(±0) = ±0, NaN beyond ±1 and for NaN."""
    return atan2(x, math.sqrt((1.0 - x) * (1.0 + x)))


@njit
def _atan2_all(y: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    for i in range(out.size):
        out[i] = atan2(y[i], x[i])


def atan2_of(y: Any, x: Any) -> Any:
    """`atan2` over the broadcast of two arrays (a float for two scalars): the function the
    compiled loops record, so a value the NumPy loop records is theirs to the bit (np.arctan2 is
    not libm's on every CPU: NumPy's AVX-512 build differs from glibc in the last bit)."""
    y_array, x_array = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(x, dtype=float))
    out = np.empty(y_array.size)
    # Copies (a broadcast view is read-only, and numba's typing of one warns).
    _atan2_all(np.array(y_array, order="C").ravel(), np.array(x_array, order="C").ravel(), out)
    return out.reshape(y_array.shape) if y_array.ndim else float(out[0])


@njit
def angle_of(y: float, x: float) -> float:
    """atan2(y, x) in (−π, π]: −π (atan2 of (−0, x < 0)) is π, the package's one convention."""
    a = atan2(y, x)
    return math.pi if a == -math.pi else a


# The blocks a kernel reads: a message's fields as the rows of one (rows, N) float64 array, so
# one compiled signature serves scalar and per-UAV values alike (a scalar fills its row).
ERROR_ROWS = ("cross_track_m", "cross_track_rate_mps", "along_path_speed_mps", "course_error_rad", "path_course_rad",
              "curvature_1pm", "path_course_rate_rps", "along_track_m", "along_track_error_m", "moving_path_rate_rps")
(CROSS_TRACK, CROSS_TRACK_RATE, ALONG_PATH_SPEED, COURSE_ERROR, PATH_COURSE, CURVATURE, PATH_COURSE_RATE,
 ALONG_TRACK, ALONG_TRACK_ERROR, MOVING_PATH_RATE) = range(len(ERROR_ROWS))
KINEMATIC_ROWS = ("ground_north_mps", "ground_east_mps", "heading_rad", "cos_heading", "sin_heading", "bank_rad",
                  "airspeed_mps", "bank_limit_rad", "gravity_mps2", "wind_north_mps", "wind_east_mps", "still_air",
                  "tan_bank_limit", "tan_bank")
(GROUND_NORTH, GROUND_EAST, HEADING, COS_HEADING, SIN_HEADING, BANK, AIRSPEED, BANK_LIMIT, GRAVITY, WIND_NORTH,
 WIND_EAST, STILL_AIR, TAN_BANK_LIMIT, TAN_BANK) = range(len(KINEMATIC_ROWS))
"""`still_air` (1.0 or 0.0) is `Kinematics.still_air`: no wind given at all, so the ground velocity
the laws use is the air velocity (v_g² = v_a²) — not the same as a UAV whose wind entry is 0, whose
ground velocity may still carry gusts or navigation errors."""


def column(values: Any, count: int, dtype: type = float) -> np.ndarray:
    """`values` (a scalar or (N,)) as the contiguous (N,) array a kernel loop takes."""
    return np.ascontiguousarray(np.broadcast_to(np.asarray(values, dtype=dtype), (count,)))


def block_of(message: object, rows: tuple[str, ...], count: int | None = None) -> np.ndarray:
    """The (len(rows), N) float64 block of a message's fields (N: the first array's length, or `count`)."""
    values = [getattr(message, name) for name in rows]
    if count is None:
        count = next((int(np.shape(v)[-1]) for v in values if np.ndim(v) >= 1), 1)
    block = np.empty((len(rows), count))
    for row, value in enumerate(values):
        block[row] = value
    return block


def errors_block(errors: PathErrors, count: int | None = None) -> np.ndarray:
    """PathErrors as an ERROR_ROWS block."""
    return block_of(errors, ERROR_ROWS, count)


def kinematics_block(kinematics: Kinematics, count: int | None = None) -> np.ndarray:
    """Kinematics as a KINEMATIC_ROWS block."""
    return block_of(kinematics, KINEMATIC_ROWS, count)


def elementwise(kernel: Callable[..., Any], *values: Any) -> Any:
    """A scalar kernel over the broadcast of `values`, one call per element: for the functions of
    arrays that sit off the hot path (tests, a run's set-up) beside the kernels the compiled steps
    call. A float (or tuple of floats) for scalar inputs, else arrays of the broadcast shape."""
    arrays = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in values))
    shape = arrays[0].shape
    results = [kernel(*row) for row in zip(*(a.ravel().tolist() for a in arrays))]
    if not results:  # nothing to map: the kernel's arity from one call on NaN
        probe = kernel(*([math.nan] * len(values)))
        if isinstance(probe, tuple):
            return tuple(np.empty(shape, dtype=np.asarray(value).dtype) for value in probe)
        return np.empty(shape, dtype=np.asarray(probe).dtype)
    if not shape:
        return results[0]
    if isinstance(results[0], tuple):
        return tuple(np.array(column).reshape(shape) for column in zip(*results))
    return np.array(results).reshape(shape)
