"""Scalar numerics for the compiled kernels: Brent's root finder, np.interp and NumPy's sum, each
giving the numbers of the SciPy/NumPy call it stands for, bit for bit.

numba cannot call SciPy, and a kernel that takes another kernel as an argument cannot be cached
on disk (numba: "uses dynamic globals"), so the root finder is written in reverse communication:
the caller evaluates its own residual wherever the solver asks,

    state, status = brent_begin(low, high, f(low), f(high), xtol, rtol)
    while status == BRENT_CONTINUE:
        x = brent_point(state)
        state, status = brent_next(state, f(x), xtol, rtol)
    root = brent_root(state, status)

and one definition of the method serves every residual. The method is SciPy's `brentq`
(scipy/optimize/Zeros/brentq.c, Charles Harris's version of Brent 1973) step for step, with its
defaults xtol = 2e-12, rtol = 4·eps, 100 iterations: the same iterates and the same root
(tests/test_numerics.py compares them on random brackets).
"""

from __future__ import annotations

import math

import numpy as np

from fwguide.compiled import njit

BRENT_XTOL = 2e-12
BRENT_RTOL = 4.0 * float(np.finfo(float).eps)
BRENT_MAX_ITERATIONS = 100
BRENT_CONTINUE, BRENT_CONVERGED, BRENT_SIGN_ERROR, BRENT_NOT_CONVERGED = 0, 1, 2, 3
"""brent_next's status: evaluate brent_point next; the root is brent_root; f(low) and f(high)
have one sign (no bracket); 100 iterations without convergence (SciPy raises on both)."""

# The state: (x_pre, x_cur, x_blk, f_pre, f_cur, f_blk, s_pre, s_cur, iterations) as brentq.c names them.
BrentState = tuple[float, float, float, float, float, float, float, float, float]


@njit
def _signbit(x: float) -> bool:
    return math.copysign(1.0, x) < 0.0


@njit
def brent_begin(low: float, high: float, f_low: float, f_high: float, xtol: float = BRENT_XTOL,
                rtol: float = BRENT_RTOL) -> tuple[BrentState, int]:
    """The solver's state for the bracket [low, high] and its residuals there, and its status (a
    root at an end is converged at once; brent_root gives it)."""
    if f_low == 0.0:
        return (high, low, 0.0, f_high, f_low, 0.0, 0.0, 0.0, 0.0), BRENT_CONVERGED
    if f_high == 0.0:
        return (low, high, 0.0, f_low, f_high, 0.0, 0.0, 0.0, 0.0), BRENT_CONVERGED
    if _signbit(f_low) == _signbit(f_high):
        return (low, high, 0.0, f_low, f_high, 0.0, 0.0, 0.0, 0.0), BRENT_SIGN_ERROR
    return _iterate((low, high, 0.0, f_low, f_high, 0.0, 0.0, 0.0, 0.0), xtol, rtol)


@njit
def _iterate(state: BrentState, xtol: float, rtol: float) -> tuple[BrentState, int]:
    """One pass of brentq.c's loop up to its next evaluation: the new x_cur to evaluate (status
    CONTINUE), or convergence on x_cur."""
    x_pre, x_cur, x_blk, f_pre, f_cur, f_blk, s_pre, s_cur, iterations = state
    if iterations >= BRENT_MAX_ITERATIONS:
        return state, BRENT_NOT_CONVERGED
    iterations += 1.0
    if f_pre != 0.0 and f_cur != 0.0 and _signbit(f_pre) != _signbit(f_cur):
        x_blk = x_pre
        f_blk = f_pre
        s_pre = s_cur = x_cur - x_pre
    if abs(f_blk) < abs(f_cur):
        x_pre = x_cur
        x_cur = x_blk
        x_blk = x_pre
        f_pre = f_cur
        f_cur = f_blk
        f_blk = f_pre
    delta = (xtol + rtol * abs(x_cur)) / 2.0
    s_bis = (x_blk - x_cur) / 2.0
    if f_cur == 0.0 or abs(s_bis) < delta:
        return (x_pre, x_cur, x_blk, f_pre, f_cur, f_blk, s_pre, s_cur, iterations), BRENT_CONVERGED
    if abs(s_pre) > delta and abs(f_cur) < abs(f_pre):
        if x_pre == x_blk:
            s_try = -f_cur * (x_cur - x_pre) / (f_cur - f_pre)  # interpolate
        else:
            d_pre = (f_pre - f_cur) / (x_pre - x_cur)  # extrapolate
            d_blk = (f_blk - f_cur) / (x_blk - x_cur)
            s_try = -f_cur * (f_blk * d_blk - f_pre * d_pre) / (d_blk * d_pre * (f_blk - f_pre))
        if 2.0 * abs(s_try) < min(abs(s_pre), 3.0 * abs(s_bis) - delta):
            s_pre = s_cur  # good short step
            s_cur = s_try
        else:
            s_pre = s_bis
            s_cur = s_bis
    else:
        s_pre = s_bis
        s_cur = s_bis
    x_pre = x_cur
    f_pre = f_cur
    if abs(s_cur) > delta:
        x_cur += s_cur
    else:
        x_cur += delta if s_bis > 0.0 else -delta
    return (x_pre, x_cur, x_blk, f_pre, f_cur, f_blk, s_pre, s_cur, iterations), BRENT_CONTINUE


@njit
def brent_point(state: BrentState) -> float:
    """Where the solver wants the residual next."""
    return state[1]


@njit
def brent_next(state: BrentState, f_point: float, xtol: float, rtol: float) -> tuple[BrentState, int]:
    """The state after the residual at brent_point, and the status."""
    x_pre, x_cur, x_blk, f_pre, _, f_blk, s_pre, s_cur, iterations = state
    return _iterate((x_pre, x_cur, x_blk, f_pre, f_point, f_blk, s_pre, s_cur, iterations), xtol, rtol)


@njit
def brent_root(state: BrentState, status: int) -> float:
    """The root once converged; NaN without a bracket or convergence."""
    return state[1] if status == BRENT_CONVERGED else math.nan


# np.interp on the rows of a table: xp is row `x_row` of a 2-D table and fp another of its rows,
# indexed in place, not taken as 1-D arrays (`table[0]`: a new array object per row and call);
# `interp`, the 1-D form, makes one view per call.


@njit
def _bisect(x: float, table: np.ndarray, x_row: int, low: int, high: int) -> int:
    """j with xp[j] ≤ x < xp[j + 1], xp = table[x_row], from a bracket xp[low] ≤ x < xp[high]."""
    while high - low > 1:
        middle = (low + high) // 2
        if table[x_row, middle] <= x:
            low = middle
        else:
            high = middle
    return low


@njit
def row_interval(x: float, table: np.ndarray, x_row: int) -> int:
    """np.interp's interval for x in the increasing row xp = table[x_row]: −1 left of xp[0] (or
    NaN), n right of its end, n − 1 on its last knot, else j with xp[j] ≤ x < xp[j + 1]. One
    search serves every row interpolated on the same xp."""
    n = table.shape[1]
    if x != x or x < table[x_row, 0]:
        return -1
    if x > table[x_row, n - 1]:
        return n
    if x == table[x_row, n - 1]:
        return n - 1
    return _bisect(x, table, x_row, 0, n - 1)


@njit
def row_interval_near(x: float, table: np.ndarray, x_row: int, hint: int) -> int:
    """`row_interval`, looked for outwards from interval `hint` (where a point that moves a few
    samples per call was last): steps of 1, 2, 4, … to bracket x, then bisection within the last
    step. The same answer, since inside the table an x lies in one interval only, in about
    2·log₂(distance) tests instead of the whole table's log₂ n (a frame's point on a 20 001-sample
    lemniscate moves two samples a step at dt 0.01 s)."""
    last = table.shape[1] - 1
    if not (0 <= hint < last and table[x_row, 0] <= x < table[x_row, last]):
        return row_interval(x, table, x_row)  # no hint, NaN, or an end of the table
    low, step = hint, 1
    if table[x_row, hint] <= x:
        while low + step < last and table[x_row, low + step] <= x:
            low += step
            step *= 2
        high = min(low + step, last)
    else:
        high = hint
        while high - step > 0 and table[x_row, high - step] > x:
            high -= step
            step *= 2
        low = max(high - step, 0)
    return _bisect(x, table, x_row, low, high)


@njit
def row_slope(xs: np.ndarray, x_row: int, fs: np.ndarray, f_row: int, j: int) -> float:
    """np.interp's slope (fp[j+1] − fp[j])/(xp[j+1] − xp[j]) of interval j, xp = xs[x_row] and
    fp = fs[f_row] (one table or two); 0 where there is none (j < 0 or j ≥ n − 1), which
    `row_interp` never uses."""
    if 0 <= j < xs.shape[1] - 1:
        return (fs[f_row, j + 1] - fs[f_row, j]) / (xs[x_row, j + 1] - xs[x_row, j])
    return 0.0


@njit
def interp_in_interval(x: float, j: int, n: int, x_low: float, x_high: float, f_low: float, f_high: float,
                       f_first: float, f_last: float, slope: float) -> float:
    """np.interp(x, xp, fp) given x's interval j (`row_interval`) in xp of n knots, the interval's
    ends (x_low, f_low) = (xp[k], fp[k]) and (x_high, f_high) = (xp[k + 1], fp[k + 1]) at
    k = clip(j, 0, n − 2), fp's end values and the interval's `row_slope`: the end values outside,
    the slope form inside, the exact sample on a knot. Floats only, no array: a compiled loop that
    calls it per row counts no references to the table (atomic adds shared by every thread)."""
    if j < 0:
        return x if x != x else f_first
    if j >= n - 1:
        return f_last
    if x_low == x:
        return f_low
    value = slope * (x - x_low) + f_low
    if value != value:
        value = slope * (x - x_high) + f_high
        if value != value and f_low == f_high:
            value = f_low
    return value


@njit
def row_interp(x: float, xs: np.ndarray, x_row: int, fs: np.ndarray, f_row: int, j: int, slope: float) -> float:
    """np.interp(x, xp, fp), xp = xs[x_row] and fp = fs[f_row], given x's interval j
    (`row_interval`) and its `row_slope` (`interp_in_interval` on the interval's knots). A table
    that keeps the slopes (`paths.curve.SampledCurve.kernel_table`) spares the division."""
    n = xs.shape[1]
    k = min(max(j, 0), max(n - 2, 0))
    high = min(k + 1, n - 1)
    return interp_in_interval(x, j, n, xs[x_row, k], xs[x_row, high], fs[f_row, k], fs[f_row, high], fs[f_row, 0],
                              fs[f_row, n - 1], slope)


@njit
def interp(x: float, xp: np.ndarray, fp: np.ndarray) -> float:
    """np.interp(x, xp, fp) for one x and increasing xp, as NumPy computes it."""
    xs, fs = xp[np.newaxis, :], fp[np.newaxis, :]
    j = row_interval(x, xs, 0)
    return row_interp(x, xs, 0, fs, 0, j, row_slope(xs, 0, fs, 0, j))


@njit
def _block_sum(values: np.ndarray, start: int, n: int) -> float:
    """NumPy's pairwise_sum for n ≤ 128: eight running sums, then the rest in order."""
    if n < 8:
        total = 0.0
        for i in range(start, start + n):
            total += values[i]
        return total
    r0, r1, r2, r3 = values[start], values[start + 1], values[start + 2], values[start + 3]
    r4, r5, r6, r7 = values[start + 4], values[start + 5], values[start + 6], values[start + 7]
    i = 8
    while i < n - (n % 8):
        k = start + i
        r0 += values[k]
        r1 += values[k + 1]
        r2 += values[k + 2]
        r3 += values[k + 3]
        r4 += values[k + 4]
        r5 += values[k + 5]
        r6 += values[k + 6]
        r7 += values[k + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        total += values[start + i]
        i += 1
    return total


@njit
def array_sum(values: np.ndarray) -> float:
    """np.sum of a contiguous float64 vector, as NumPy adds it: pairwise (halves, split at a
    multiple of eight, down to blocks of at most 128). NumPy recurses; a recursive kernel cannot
    be cached by numba, so the recursion runs on an explicit stack."""
    n = values.shape[0]
    if n <= 128:
        return _block_sum(values, 0, n) + 0.0  # NumPy adds onto 0.0: a sum of −0.0 is +0.0
    depth = 64
    starts = np.empty(depth, dtype=np.int64)
    counts = np.empty(depth, dtype=np.int64)
    stage = np.zeros(depth, dtype=np.int64)  # 0: left half next, 1: right half next, 2: both done
    left = np.empty(depth)
    starts[0], counts[0], stage[0] = 0, n, 0
    top = 1
    value = 0.0
    while top > 0:
        k = top - 1
        count = counts[k]
        if count <= 128 or stage[k] == 2:
            value = _block_sum(values, starts[k], count) if count <= 128 else left[k] + value
            top -= 1
            if top > 0:
                parent = top - 1
                if stage[parent] == 1:
                    left[parent] = value
                # stage 2 parents take `value` as their right half when they are next on top
            continue
        half = count // 2
        half -= half % 8
        if stage[k] == 0:
            stage[k] = 1
            starts[top], counts[top], stage[top] = starts[k], half, 0
        else:
            stage[k] = 2
            starts[top], counts[top], stage[top] = starts[k] + half, count - half, 0
        top += 1
    return value + 0.0
