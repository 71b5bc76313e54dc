"""A route flown by projection with memory: the nearest point of the route near where the UAV
was, not the nearest of the whole route.

A mission's route comes close to itself — a Dubins bulb returns to its waypoint, a loiter passes
its entry point every turn, survey lanes lie closer than a turn radius, a return-to-home retraces
the outbound legs — and the global projection (`SampledCurve.errors`) would jump between the
passes (a course error of 180° on a retraced leg). `RoutePath` keeps each UAV's arc length s as
memory (the engine's moving-frame memory) and projects within a window of ±`window_m` about it:
the window is the route's smallest turn radius (a bulb is at least 2π·r long, a loiter turn
2π·R), so the projection cannot jump to another pass, while a UAV far off the route still
reaches its nearest point at `window_m` per step. Errors are the projection's (`errors_in_frame`
without a moving point); the memory moves on at the projection's rate ṡ = v_g·cos χ_e/(1 − κ·y)
and is re-projected every step.

A `RoutePath` is also the path of a Serret–Frenet frame (`at`, `nearest_arc`, `period_m`). Its
`pieces` locate the route's legs, turns and loiters for the legs record (`sim.route_record`).

The windowed search, the errors and the airspeed schedule of one UAV are kernels
(`window_nearest_at`, `route_errors_at`, `scheduled_airspeed_at`) of the curve's table and
`kernel_parameters`; the NumPy methods run them over N, and the compiled loop flies them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import ERROR_ROWS, column, maximum, njit
from fwguide.compiled import ALONG_PATH_SPEED, ALONG_TRACK_ERROR, CROSS_TRACK, CURVATURE
from fwguide.messages import PathErrors, UAVState
from fwguide.paths.base import errors_from_block, errors_in_frame_at, uav_columns
from fwguide.paths.curve import SAMPLE_SPACING_M, SampledCurve, curve_at
from fwguide.paths.route_plan import Route, RoutePiece

MAX_WINDOW_SAMPLES = 4000
MAX_START_SEARCH_STEPS = 100_000
ROUTE_PARAMETERS = ("closed", "first_arc_m", "length_m", "window_samples", "spacing_m")
"""`RoutePath.kernel_parameters`: the curve's (closed, first arc, length) as `curve_at` takes them,
the window's half width in samples and the table's largest sample spacing."""


@njit
def window_nearest_at(table: np.ndarray, parameters: np.ndarray, north_m: float, east_m: float,
                      arc_m: float) -> float:
    """The arc length of the nearest table sample within the window about `arc_m` (unwrapped on a
    loop: within one window of `arc_m`); the first of equals, and the first NaN distance if any
    (np.argmin's)."""
    table_arc, table_north, table_east = table[0], table[1], table[2]
    closed, period, half = parameters[0] != 0.0, parameters[2], int(parameters[3])
    size = table_arc.shape[0]
    if closed:
        base = table_arc[0] + (arc_m - table_arc[0]) % period  # numba's % is Python's (np.mod's)
        shift = arc_m - base  # whole periods
        # the table's last sample repeats its first: index on the size − 1 distinct ones
        centre = min(max(np.searchsorted(table_arc, base), 0), size - 2)
    else:
        base, shift = arc_m, 0.0
        centre = min(max(np.searchsorted(table_arc, arc_m), 0), size - 1)
    best_arc, best_d2 = math.nan, math.inf
    for offset in range(-half, half + 1):
        raw = centre + offset
        if closed:
            index, laps = raw % (size - 1), raw // (size - 1)
            arc = table_arc[index] + laps * period + shift
        else:
            index = min(max(raw, 0), size - 1)
            arc = table_arc[index]
        dn, de = table_north[index] - north_m, table_east[index] - east_m
        d2 = dn * dn + de * de
        if d2 != d2:
            return arc
        if d2 < best_d2 or best_arc != best_arc:
            best_arc, best_d2 = arc, d2
    return best_arc


@njit
def route_errors_at(table: np.ndarray, parameters: np.ndarray, north_m: float, east_m: float,
                    ground_north_mps: float, ground_east_mps: float, arc_m: float, errors: np.ndarray,
                    i: int) -> tuple[float, float, float]:
    """Column i of an ERROR_ROWS block: the projection errors at the windowed nearest point about
    `arc_m`, refined on the osculating circle (within two samples), as `RoutePath.frame_errors`;
    returns (the projection's rate ṡ, the reference point's north and east)."""
    arc = window_nearest_at(table, parameters, north_m, east_m, arc_m)
    n, e, chi, kappa = curve_at(table, parameters, arc)
    errors_in_frame_at(arc, n, e, chi, kappa, north_m, east_m, ground_north_mps, ground_east_mps, math.nan, errors, i)
    step = errors[ALONG_TRACK_ERROR, i] / maximum(1.0 - errors[CURVATURE, i] * errors[CROSS_TRACK, i], 0.1)
    spacing = parameters[4]
    refined = arc + min(max(step, -2.0 * spacing), 2.0 * spacing)
    n, e, chi, kappa = curve_at(table, parameters, refined)
    errors_in_frame_at(refined, n, e, chi, kappa, north_m, east_m, ground_north_mps, ground_east_mps, math.nan, errors,
                       i)
    rate = errors[ALONG_PATH_SPEED, i] / maximum(1.0 - errors[CURVATURE, i] * errors[CROSS_TRACK, i], 0.05)
    return rate, n, e


@njit
def scheduled_airspeed_at(schedule: np.ndarray, parameters: np.ndarray, along_track_m: float) -> float:
    """The airspeed a schedule (2, M: start arcs, airspeeds) sets at arc length s (folded onto the
    route's one pass); NaN without one (the cruise, or the law's)."""
    if schedule.shape[1] == 0:
        return math.nan
    first, length = parameters[1], parameters[2]
    position = first + (along_track_m - first) % length if parameters[0] != 0.0 else along_track_m
    index = np.searchsorted(schedule[0], position, side="right") - 1
    return schedule[1, max(index, 0)]


@njit
def _window_nearest(table: np.ndarray, parameters: np.ndarray, north: np.ndarray, east: np.ndarray, arc: np.ndarray,
                    out: np.ndarray) -> None:
    for i in range(out.size):
        out[i] = window_nearest_at(table, parameters, north[i], east[i], arc[i])


@njit
def _route_errors(table: np.ndarray, parameters: np.ndarray, columns: np.ndarray, errors: np.ndarray,
                  out: np.ndarray) -> None:
    for i in range(columns.shape[1]):
        out[0, i], out[1, i], out[2, i] = route_errors_at(table, parameters, columns[0, i], columns[1, i],
                                                          columns[2, i], columns[3, i], columns[4, i], errors, i)


@njit
def _scheduled(schedule: np.ndarray, parameters: np.ndarray, along: np.ndarray, out: np.ndarray) -> None:
    for i in range(out.size):
        out[i] = scheduled_airspeed_at(schedule, parameters, along[i])


@dataclass(frozen=True, eq=False)
class RoutePath:
    """A planned `Route` with the windowed projection; `airspeed_schedule` (arc m, airspeed m/s)
    pairs set the airspeed command from where each starts (a mission's DO_CHANGE_SPEED)."""

    route: Route
    airspeed_schedule: tuple[tuple[float, float], ...] = ()
    warnings: tuple[str, ...] = ()
    _index: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        arc = self.curve._table[0]
        spacing = float(np.max(np.diff(arc))) if arc.size > 1 else SAMPLE_SPACING_M
        # a turn radius, but never less than four samples (a route of 1 m turns sampled at 0.5 m)
        window = max(min(self.route.turn_radius_m, self.curve.min_radius_m), 4.0 * spacing)
        half = int(min(MAX_WINDOW_SAMPLES, math.ceil(window / max(spacing, 1e-9))))
        object.__setattr__(self, "_index", (np.arange(-half, half + 1), half * spacing, spacing))

    @property
    def curve(self) -> SampledCurve:
        return self.route.curve

    @property
    def pieces(self) -> tuple[RoutePiece, ...]:
        return self.route.pieces

    @property
    def window_m(self) -> float:
        return float(self._index[1])

    @property
    def min_radius_m(self) -> float:
        return self.curve.min_radius_m

    @property
    def period_m(self) -> float | None:
        return self.curve.period_m

    @property
    def length_m(self) -> float:
        return self.curve.length_m

    def tightest(self) -> tuple[float, float, float, float]:
        return self.curve.tightest()

    def at(self, arc_m: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.curve.at(arc_m)

    def sample(self, north_m: ArrayLike | None = None, east_m: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
        return self.curve.sample(north_m, east_m)

    @property
    def kernel_parameters(self) -> np.ndarray:
        """ROUTE_PARAMETERS of the kernels."""
        offsets, _, spacing = self._index
        return np.append(self.curve.kernel_parameters, [float(offsets[-1]), float(spacing)])

    @property
    def schedule_block(self) -> np.ndarray:
        """The airspeed schedule as (2, M) rows of start arcs and airspeeds (M = 0 without one)."""
        return np.array([[a for a, _ in self.airspeed_schedule], [v for _, v in self.airspeed_schedule]],
                        dtype=float).reshape(2, len(self.airspeed_schedule))

    def _window_nearest(self, north_m: np.ndarray, east_m: np.ndarray, arc_m: np.ndarray) -> np.ndarray:
        """The arc length of the nearest table sample within the window about `arc_m`
        (`window_nearest_at` of each)."""
        count = north_m.size
        out = np.empty(count)
        _window_nearest(self.curve.kernel_table, self.kernel_parameters, column(north_m, count),
                        column(east_m, count), column(arc_m, count), out)
        return out

    def nearest_arc(self, north_m: ArrayLike, east_m: ArrayLike) -> np.ndarray:
        """Where a UAV starts on the route: the nearest point reached from the route's start by
        following the windowed projection (a local minimum of the distance; the UAV at home
        captures the route's first leg, not a later pass near home)."""
        north, east = np.atleast_1d(np.asarray(north_m, dtype=float)), np.atleast_1d(np.asarray(east_m, dtype=float))
        arc = np.full(north.shape, float(self.curve.arc_m[0]))
        before = arc
        for _ in range(MAX_START_SEARCH_STEPS):
            moved = self._window_nearest(north, east, arc)
            if np.array_equal(moved, arc) or np.array_equal(moved, before):  # settled (or a tie, back and forth)
                break
            before, arc = arc, moved
        return arc

    def initial_frame_memory(self, state: UAVState) -> np.ndarray:
        return self.nearest_arc(state.north_m, state.east_m)

    def frame_errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
                     ground_east_mps: np.ndarray, arc_m: np.ndarray) -> tuple[PathErrors, np.ndarray]:
        """Projection errors at the windowed nearest point (refined on the osculating circle, as
        `SampledCurve.errors`) and the projection's rate ṡ (`route_errors_at` of each)."""
        shape, columns = uav_columns(np.atleast_1d(north_m), np.atleast_1d(east_m), ground_north_mps, ground_east_mps,
                                     np.atleast_1d(arc_m))
        block = np.empty((len(ERROR_ROWS), columns.shape[1]))
        out = np.empty((3, columns.shape[1]))
        _route_errors(self.curve.kernel_table, self.kernel_parameters, columns, block, out)
        errors = replace(errors_from_block(block, shape, moving_path_rate_rps=0.0),
                         reference_north_m=out[1].reshape(shape), reference_east_m=out[2].reshape(shape))
        return errors, out[0].reshape(shape)

    def errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
               ground_east_mps: np.ndarray) -> PathErrors:
        """Errors without memory, from the route's start (`nearest_arc`): for one-off queries."""
        return self.frame_errors(north_m, east_m, ground_north_mps, ground_east_mps, self.nearest_arc(north_m, east_m))[0]

    def airspeed_command(self, along_track_m: np.ndarray) -> np.ndarray | None:
        """The scheduled airspeed at each UAV's arc length, or None without a schedule (the
        schedule's first entry is the cruise at the route's start; before it, the cruise too)."""
        if not self.airspeed_schedule:
            return None
        along = np.atleast_1d(np.asarray(along_track_m, dtype=float))
        out = np.empty(along.size)
        _scheduled(self.schedule_block, self.kernel_parameters, np.ascontiguousarray(along.ravel()), out)
        return out.reshape(along.shape)

    def piece_arc(self, along_track_m: ArrayLike) -> np.ndarray:
        """Arc lengths folded onto the route's one pass (a loop's laps wrap)."""
        along = np.asarray(along_track_m, dtype=float)
        return self.curve.wrap_arc(along) if self.curve.closed else along
