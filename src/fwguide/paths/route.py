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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from fwguide.messages import PathErrors, UAVState
from fwguide.paths.base import errors_in_frame
from fwguide.paths.curve import SAMPLE_SPACING_M, SampledCurve
from fwguide.paths.route_plan import Route, RoutePiece

MAX_WINDOW_SAMPLES = 4000
MAX_START_SEARCH_STEPS = 100_000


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

    def _window_nearest(self, north_m: np.ndarray, east_m: np.ndarray, arc_m: np.ndarray) -> np.ndarray:
        """The arc length of the nearest table sample within the window about `arc_m` (unwrapped
        on a loop: the answer is within one window of `arc_m`)."""
        table_arc, table_north, table_east = self.curve._table[:3]
        offsets = self._index[0]
        size = table_arc.size
        if self.curve.closed:
            period = self.curve.length_m
            base = table_arc[0] + np.mod(arc_m - table_arc[0], period)
            shift = arc_m - base  # whole periods
            # the table's last sample repeats its first: index on the size − 1 distinct ones
            centre = np.clip(np.searchsorted(table_arc, base), 0, size - 2)
            raw = centre[:, None] + offsets[None, :]
            index = np.mod(raw, size - 1)
            laps = np.floor_divide(raw, size - 1)
            arcs = table_arc[index] + laps * period + shift[:, None]
        else:
            centre = np.clip(np.searchsorted(table_arc, arc_m), 0, size - 1)
            index = np.clip(centre[:, None] + offsets[None, :], 0, size - 1)
            arcs = table_arc[index]
        d2 = (table_north[index] - north_m[:, None]) ** 2 + (table_east[index] - east_m[:, None]) ** 2
        best = np.argmin(d2, axis=1)
        return arcs[np.arange(best.size), best]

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
        `SampledCurve.errors`) and the projection's rate ṡ."""
        north, east = np.atleast_1d(north_m), np.atleast_1d(east_m)
        arc = self._window_nearest(north, east, np.atleast_1d(np.asarray(arc_m, dtype=float)))
        first = errors_in_frame(arc, self.curve.at(arc), north, east, ground_north_mps, ground_east_mps)
        step = first.along_track_error_m / np.maximum(1.0 - first.curvature_1pm * first.cross_track_m, 0.1)
        # within two samples of the table point (samples are wider than 0.5 m on very long routes)
        spacing = self._index[2]
        refined = arc + np.clip(step, -2.0 * spacing, 2.0 * spacing)
        errors = errors_in_frame(refined, self.curve.at(refined), north, east, ground_north_mps, ground_east_mps)
        rate = errors.along_path_speed_mps / np.maximum(1.0 - errors.curvature_1pm * errors.cross_track_m, 0.05)
        return errors, rate

    def errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
               ground_east_mps: np.ndarray) -> PathErrors:
        """Errors without memory, from the route's start (`nearest_arc`): for one-off queries."""
        return self.frame_errors(north_m, east_m, ground_north_mps, ground_east_mps, self.nearest_arc(north_m, east_m))[0]

    def airspeed_command(self, along_track_m: np.ndarray) -> np.ndarray | None:
        """The scheduled airspeed at each UAV's arc length, or None without a schedule (the
        schedule's first entry is the cruise at the route's start; before it, the cruise too)."""
        if not self.airspeed_schedule:
            return None
        starts = np.array([a for a, _ in self.airspeed_schedule])
        speeds = np.array([v for _, v in self.airspeed_schedule])
        position = self.piece_arc(along_track_m)
        index = np.searchsorted(starts, position, side="right") - 1
        return speeds[np.maximum(index, 0)]

    def piece_arc(self, along_track_m: ArrayLike) -> np.ndarray:
        """Arc lengths folded onto the route's one pass (a loop's laps wrap)."""
        along = np.asarray(along_track_m, dtype=float)
        return self.curve.wrap_arc(along) if self.curve.closed else along
