"""Curved paths, THESIS §6: any smooth planar curve sampled by arc length, with its tangent
course and curvature, and the built-in shapes of the `curve` path type.

A `SampledCurve` holds dense tables s → (north, east, course χ_p, curvature κ) (κ positive for a
right, clockwise, turn); `at(s)` interpolates them (wrapping s on a closed curve, extending an open
one by straight lines beyond its ends). `errors(...)` is the projection frame: the nearest point
of the curve — ambiguous where the curve comes close to itself (a lemniscate's crossing, an
orbit's centre), which is what the Serret–Frenet frame (paths/error_frames.py) avoids.

Shapes are given analytically in a parameter θ with first and second derivatives, so curvature
κ = (n′e″ − e′n″)/|r′|³ is exact at the samples.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import ALONG_TRACK_ERROR, CROSS_TRACK, CURVATURE, ERROR_ROWS, maximum, njit, sin_cos
from fwguide.messages import PathErrors
from fwguide.numerics import interp_in_interval, row_interval_near, row_slope
from fwguide.paths.base import errors_from_block, errors_in_frame, errors_in_frame_at, uav_columns

SAMPLE_SPACING_M = 0.5
EXTENSION_M = 5000.0


@dataclass(frozen=True, eq=False)
class SampledCurve:
    """A curve by arc length. `closed` curves wrap (their last sample repeats the first, one
    period on); open ones extend straight beyond their ends."""

    arc_m: np.ndarray
    north: np.ndarray
    east: np.ndarray
    course: np.ndarray  # unwrapped
    curvature: np.ndarray
    closed: bool
    name: str = "curve"
    _table: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.arc_m.size < 3 or not np.all(np.diff(self.arc_m) > 0):
            raise ValueError("a curve needs at least 3 samples with increasing arc length")
        # the projection table (open curves carry their straight extensions)
        arc, north, east, course, curvature = self.arc_m, self.north, self.east, self.course, self.curvature
        if not self.closed:
            steps = np.arange(1, int(EXTENSION_M / SAMPLE_SPACING_M) + 1) * SAMPLE_SPACING_M
            t0, t1 = course[0], course[-1]
            before = (arc[0] - steps[::-1], north[0] - steps[::-1] * math.cos(t0), east[0] - steps[::-1] * math.sin(t0))
            after = (arc[-1] + steps, north[-1] + steps * math.cos(t1), east[-1] + steps * math.sin(t1))
            arc = np.concatenate([before[0], arc, after[0]])
            north = np.concatenate([before[1], north, after[1]])
            east = np.concatenate([before[2], east, after[2]])
            course = np.concatenate([np.full(steps.size, t0), course, np.full(steps.size, t1)])
            curvature = np.concatenate([np.zeros(steps.size), curvature, np.zeros(steps.size)])
        object.__setattr__(self, "_table", (arc, north, east, course, curvature))

    @property
    def length_m(self) -> float:
        return float(self.arc_m[-1] - self.arc_m[0])

    @property
    def period_m(self) -> float | None:
        """Arc length after which along-track positions repeat (closed curves), else None."""
        return self.length_m if self.closed else None

    @property
    def min_radius_m(self) -> float:
        peak = float(np.max(np.abs(self.curvature)))
        return math.inf if peak == 0.0 else 1.0 / peak

    def tightest(self) -> tuple[float, float, float, float]:
        """(radius, north, east, arc length) where |κ| is largest."""
        i = int(np.argmax(np.abs(self.curvature)))
        return self.min_radius_m, float(self.north[i]), float(self.east[i]), float(self.arc_m[i] - self.arc_m[0])

    def wrap_arc(self, arc_m: ArrayLike) -> np.ndarray:
        if self.closed:
            return self.arc_m[0] + np.mod(np.asarray(arc_m) - self.arc_m[0], self.length_m)
        return np.asarray(arc_m, dtype=float)

    @functools.cached_property
    def kernel_table(self) -> np.ndarray:
        """The projection table as rows (arc, north, east, course, curvature, window radius, and
        the interpolation slopes of north, east, course and curvature) × M, for `curve_at` and
        `nearest_arc_windowed` (the window radius: at the first sample of each window of
        NEAREST_WINDOW samples, the farthest of them from the window's centre; 0 elsewhere)."""
        table = np.zeros((SLOPES + 4, self._table[0].size))
        table[:len(self._table)] = np.stack(self._table)
        _window_radii(table)
        _slopes(table)
        return table

    @functools.cached_property
    def kernel_parameters(self) -> np.ndarray:
        """(closed, first arc, length) of `curve_at`."""
        return np.array([1.0 if self.closed else 0.0, float(self.arc_m[0]), self.length_m])

    def at(self, arc_m: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(north, east, course, curvature) at arc lengths s (N,) (`curve_at` of each)."""
        s = np.asarray(arc_m, dtype=float)
        flat = np.ascontiguousarray(np.atleast_1d(s).ravel())
        out = np.empty((4, flat.size))
        _curve_points(self.kernel_table, self.kernel_parameters, flat, out)
        return out[0].reshape(s.shape), out[1].reshape(s.shape), out[2].reshape(s.shape), out[3].reshape(s.shape)

    def nearest_arc(self, north_m: ArrayLike, east_m: ArrayLike) -> np.ndarray:
        """Arc length of the nearest table sample to each position (the global projection;
        `nearest_arc_at` of each, the first sample on a tie), found by `nearest_arc_windowed`:
        the scan's answer from a fraction of its distances (a Serret–Frenet frame starts 10 000
        UAVs on a 20 001-sample lemniscate from here; the projection frame looks every step)."""
        north, east = np.broadcast_arrays(np.atleast_1d(np.asarray(north_m, dtype=float)),
                                          np.atleast_1d(np.asarray(east_m, dtype=float)))
        out = np.empty(north.size)
        _nearest_arcs(self.kernel_table, np.ascontiguousarray(north.ravel()), np.ascontiguousarray(east.ravel()),
                      out)
        return out.reshape(north.shape)

    def errors_at(self, arc_m: ArrayLike, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
                  ground_east_mps: np.ndarray) -> PathErrors:
        return errors_in_frame(arc_m, self.at(arc_m), north_m, east_m, ground_north_mps, ground_east_mps)

    def errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
               ground_east_mps: np.ndarray) -> PathErrors:
        """The projection frame: errors at the nearest point, refined on the osculating circle
        (Δs = x/(1 − κ·y), exact for an arc) (`curve_errors_at` per UAV)."""
        shape, columns = uav_columns(north_m, east_m, ground_north_mps, ground_east_mps)
        block = np.empty((len(ERROR_ROWS), columns.shape[1]))
        reference = np.empty((2, columns.shape[1]))
        _curve_errors(self.kernel_table, self.kernel_parameters, columns, block, reference)
        errors = errors_from_block(block, shape, moving_path_rate_rps=0.0)
        return replace(errors, reference_north_m=reference[0].reshape(shape),
                       reference_east_m=reference[1].reshape(shape))

    def sample(self, north_m: ArrayLike | None = None, east_m: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
        return self.north, self.east


@njit
def curve_at_near(table: np.ndarray, parameters: np.ndarray, arc_m: float,
                  hint: int) -> tuple[float, float, float, float, int]:
    """(north, east, course, curvature, interval) of a SampledCurve (`kernel_table`,
    `kernel_parameters`) at arc length s: wrapped on a closed curve, interpolated in the table
    (np.interp's numbers; its interval looked for first at `hint`, `numerics.row_interval_near`),
    continued straight beyond an open curve's extended ends."""
    closed, first, length = parameters[0] != 0.0, parameters[1], parameters[2]
    s = first + wrapped_offset(arc_m - first, length) if closed else arc_m
    last = table.shape[1] - 1
    inside = s if closed else min(max(s, table[0, 0]), table[0, last])
    j = row_interval_near(inside, table, 0, hint)  # one search for the four rows
    # The interval's knots (clipped into the table; `interp_in_interval` reads them only inside),
    # read here and passed as floats: no call that takes the table per row.
    k = min(max(j, 0), last - 1)
    count, x_low, x_high = last + 1, table[0, k], table[0, k + 1]
    n = interp_in_interval(inside, j, count, x_low, x_high, table[1, k], table[1, k + 1], table[1, 0], table[1, last],
                           table[SLOPES, k])
    e = interp_in_interval(inside, j, count, x_low, x_high, table[2, k], table[2, k + 1], table[2, 0], table[2, last],
                           table[SLOPES + 1, k])
    chi = interp_in_interval(inside, j, count, x_low, x_high, table[3, k], table[3, k + 1], table[3, 0],
                             table[3, last], table[SLOPES + 2, k])
    kappa = interp_in_interval(inside, j, count, x_low, x_high, table[4, k], table[4, k + 1], table[4, 0],
                               table[4, last], table[SLOPES + 3, k])
    if not closed:
        over, under = max(s - table[0, last], 0.0), max(table[0, 0] - s, 0.0)
        sin_last, cos_last = sin_cos(table[3, last])
        sin_first, cos_first = sin_cos(table[3, 0])
        n = n + over * cos_last - under * cos_first
        e = e + over * sin_last - under * sin_first
    return n, e, chi, kappa, j


@njit
def curve_at(table: np.ndarray, parameters: np.ndarray, arc_m: float) -> tuple[float, float, float, float]:
    """(north, east, course, curvature) at arc length s (`curve_at_near` with no hint)."""
    n, e, chi, kappa, _ = curve_at_near(table, parameters, arc_m, -2)
    return n, e, chi, kappa


@njit
def _curve_points(table: np.ndarray, parameters: np.ndarray, arc_m: np.ndarray, out: np.ndarray) -> None:
    for j in range(arc_m.size):
        out[0, j], out[1, j], out[2, j], out[3, j] = curve_at(table, parameters, arc_m[j])


@njit
def nearest_arc_at(table: np.ndarray, north_m: float, east_m: float) -> float:
    """The arc length of the table sample nearest to (north, east): a scan of every sample."""
    best, best_d2 = table[0, 0], math.inf
    for j in range(table.shape[1]):
        dn, de = table[1, j] - north_m, table[2, j] - east_m
        d2 = dn * dn + de * de
        if d2 < best_d2:
            best, best_d2 = table[0, j], d2
    return best


NEAREST_WINDOW = 128
"""Table samples per window of `nearest_arc_windowed` (about √M for the tables the shapes make;
`benchmarks/nearest_arc.py` timed 32 to 512 on the lemniscate, 128 and 256 the fastest)."""


WINDOW_RADIUS = 5
"""The kernel table's row of window radii (`SampledCurve.kernel_table`)."""
SLOPES = 6
"""The kernel table's first row of interpolation slopes (north, east, course, curvature)."""


@njit
def _slopes(table: np.ndarray) -> None:
    """Fill the table's SLOPES rows: `numerics.row_slope` of rows 1–4 at every interval."""
    for row in range(4):
        for j in range(table.shape[1]):
            table[SLOPES + row, j] = row_slope(table, 0, table, 1 + row, j)


@njit
def wrapped_offset(offset_m: float, length_m: float) -> float:
    """offset mod length in [0, length) by a floor, not Python's % (a call into libm's fmod)."""
    wrapped = offset_m - length_m * np.floor(offset_m / length_m)
    wrapped = wrapped + length_m if wrapped < 0.0 else wrapped  # the quotient's rounding, either way
    return wrapped if wrapped < length_m else 0.0


@njit
def _window(w: int, count: int) -> tuple[int, int, int]:
    """(first sample, one past the last, centre sample) of window w of a table of `count` samples."""
    lo, hi = w * NEAREST_WINDOW, min(w * NEAREST_WINDOW + NEAREST_WINDOW, count)
    return lo, hi, (lo + hi) // 2


@njit
def _window_radii(table: np.ndarray) -> None:
    """Fill the table's WINDOW_RADIUS row: at each window's first sample, its farthest sample's
    distance from its centre sample."""
    count = table.shape[1]
    for w in range((count + NEAREST_WINDOW - 1) // NEAREST_WINDOW):
        lo, hi, centre = _window(w, count)
        farthest = 0.0
        for j in range(lo, hi):
            farthest = max(farthest, math.hypot(table[1, j] - table[1, centre], table[2, j] - table[2, centre]))
        table[WINDOW_RADIUS, lo] = farthest


@njit
def _distance2(table: np.ndarray, j: int, north_m: float, east_m: float) -> float:
    """The scan's d² from (north, east) to sample j (`nearest_arc_at`'s arithmetic)."""
    dn, de = table[1, j] - north_m, table[2, j] - east_m
    return dn * dn + de * de


@njit
def _scan_window(table: np.ndarray, w: int, north_m: float, east_m: float, best: int,
                 best_d2: float) -> tuple[int, float]:
    """(best, best d²) after window w's samples: nearer wins, and on a tie the scan's first."""
    lo, hi, _ = _window(w, table.shape[1])
    for j in range(lo, hi):
        d2 = _distance2(table, j, north_m, east_m)
        if d2 < best_d2 or (d2 == best_d2 < math.inf and j < best):
            best, best_d2 = j, d2
    return best, best_d2


@njit
def nearest_arc_windowed(table: np.ndarray, north_m: float, east_m: float) -> float:
    """`nearest_arc_at`'s answer, the same to the bit, from a fraction of its distances. The table
    is cut into windows of NEAREST_WINDOW samples; by the triangle inequality no sample of a
    window is nearer than its centre's distance d less the window's radius r (`kernel_table`).
    The window of the nearest centre is scanned first; its nearest sample's distance m bounds the
    pick, so only the windows with d − r ≤ m (by a margin over rounding) are scanned after it,
    with the scan's own d² and its first sample on a tie; the rest lie strictly farther than the
    scan's pick."""
    count = table.shape[1]
    if not (math.isfinite(north_m) and math.isfinite(east_m)):
        return table[0, 0]  # the scan's d² is NaN or inf throughout: its first sample
    windows = (count + NEAREST_WINDOW - 1) // NEAREST_WINDOW
    nearest_d2, nearest = math.inf, 0
    for w in range(windows):
        d2 = _distance2(table, _window(w, count)[2], north_m, east_m)
        if d2 < nearest_d2:
            nearest_d2, nearest = d2, w
    # The nearest centre's window first: its best sample bounds the rest tighter than the centre.
    best, best_d2 = _scan_window(table, nearest, north_m, east_m, count, math.inf)
    reach = math.sqrt(best_d2) * (1.0 + 1e-9) + 1e-9
    for w in range(windows):
        lo, _, centre = _window(w, count)
        if w != nearest and _distance2(table, centre, north_m, east_m) <= (reach + table[WINDOW_RADIUS, lo]) ** 2:
            best, best_d2 = _scan_window(table, w, north_m, east_m, best, best_d2)  # d − r ≤ m, squared
    return table[0, best] if best < count else table[0, 0]


@njit
def _nearest_arcs(table: np.ndarray, north_m: np.ndarray, east_m: np.ndarray, out: np.ndarray) -> None:
    for i in range(out.size):
        out[i] = nearest_arc_windowed(table, north_m[i], east_m[i])


@njit
def curve_errors_at(table: np.ndarray, parameters: np.ndarray, north_m: float, east_m: float,
                    ground_north_mps: float, ground_east_mps: float, errors: np.ndarray,
                    i: int) -> tuple[float, float]:
    """Column i of an ERROR_ROWS block: the projection frame's errors (`SampledCurve.errors`),
    and its reference point (north, east)."""
    arc = nearest_arc_windowed(table, north_m, east_m)
    n, e, chi, kappa = curve_at(table, parameters, arc)
    errors_in_frame_at(arc, n, e, chi, kappa, north_m, east_m, ground_north_mps, ground_east_mps, math.nan, errors, i)
    step = errors[ALONG_TRACK_ERROR, i] / maximum(1.0 - errors[CURVATURE, i] * errors[CROSS_TRACK, i], 0.1)
    refined = arc + min(max(step, -2.0 * SAMPLE_SPACING_M), 2.0 * SAMPLE_SPACING_M)
    n, e, chi, kappa = curve_at(table, parameters, refined)
    errors_in_frame_at(refined, n, e, chi, kappa, north_m, east_m, ground_north_mps, ground_east_mps, math.nan, errors,
                       i)
    return n, e


@njit
def _curve_errors(table: np.ndarray, parameters: np.ndarray, columns: np.ndarray, errors: np.ndarray,
                  reference: np.ndarray) -> None:
    for i in range(columns.shape[1]):
        reference[0, i], reference[1, i] = curve_errors_at(table, parameters, columns[0, i], columns[1, i],
                                                           columns[2, i], columns[3, i], errors, i)


def sampled(theta: np.ndarray, n: np.ndarray, e: np.ndarray, dn: np.ndarray, de: np.ndarray, ddn: np.ndarray,
            dde: np.ndarray, closed: bool, name: str) -> SampledCurve:
    """A SampledCurve from a dense parametrisation r(θ) with its derivatives."""
    speed = np.hypot(dn, de)
    if np.any(speed <= 0.0):
        raise ValueError(f"{name}: the parametrisation stops (|r′(θ)| = 0)")
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(theta))])
    course = np.unwrap(np.arctan2(de, dn))
    curvature = (dn * dde - de * ddn) / speed**3
    # A closed curve keeps its end sample (= the start, course advanced by 2π per turn), so the
    # table spans exactly one period and interpolation needs no special case at the seam.
    return SampledCurve(arc, n, e, course, curvature, closed, name)
