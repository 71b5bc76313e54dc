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

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from fwguide.messages import PathErrors
from fwguide.paths.base import errors_in_frame

SAMPLE_SPACING_M = 0.5
EXTENSION_M = 5000.0
PROJECTION_CHUNK = 4096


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

    def at(self, arc_m: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(north, east, course, curvature) at arc lengths s (N,)."""
        s = self.wrap_arc(arc_m)
        arc, north, east, course, curvature = self._table
        if not self.closed:
            lo, hi = arc[0], arc[-1]
            over, under = np.maximum(s - hi, 0.0), np.maximum(lo - s, 0.0)
            inside = np.clip(s, lo, hi)
        else:
            inside = s
        n = np.interp(inside, arc, north)
        e = np.interp(inside, arc, east)
        chi = np.interp(inside, arc, course)
        kappa = np.interp(inside, arc, curvature)
        if not self.closed:
            n = n + over * np.cos(course[-1]) - under * np.cos(course[0])
            e = e + over * np.sin(course[-1]) - under * np.sin(course[0])
        return n, e, chi, kappa

    def nearest_arc(self, north_m: ArrayLike, east_m: ArrayLike) -> np.ndarray:
        """Arc length of the nearest table sample to each position (the global projection)."""
        arc, north, east, _, _ = self._table
        north_m, east_m = np.atleast_1d(north_m), np.atleast_1d(east_m)
        best = np.empty(north_m.shape)
        for start in range(0, north.size, PROJECTION_CHUNK):
            stop = start + PROJECTION_CHUNK
            d2 = (north[None, start:stop] - north_m[:, None]) ** 2 + (east[None, start:stop] - east_m[:, None]) ** 2
            i = np.argmin(d2, axis=1)
            value = d2[np.arange(i.size), i]
            if start == 0:
                best_d2, best = value, arc[start + i]
            else:
                better = value < best_d2
                best = np.where(better, arc[start + i], best)
                best_d2 = np.where(better, value, best_d2)
        return best

    def errors_at(self, arc_m: ArrayLike, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
                  ground_east_mps: np.ndarray) -> PathErrors:
        return errors_in_frame(arc_m, self.at(arc_m), north_m, east_m, ground_north_mps, ground_east_mps)

    def errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
               ground_east_mps: np.ndarray) -> PathErrors:
        """The projection frame: errors at the nearest point, refined on the osculating circle
        (Δs = x/(1 − κ·y), exact for an arc)."""
        arc = self.nearest_arc(north_m, east_m)
        first = self.errors_at(arc, north_m, east_m, ground_north_mps, ground_east_mps)
        step = first.along_track_error_m / np.maximum(1.0 - first.curvature_1pm * first.cross_track_m, 0.1)
        refined = arc + np.clip(step, -2.0 * SAMPLE_SPACING_M, 2.0 * SAMPLE_SPACING_M)
        return self.errors_at(refined, north_m, east_m, ground_north_mps, ground_east_mps)

    def sample(self, north_m: ArrayLike | None = None, east_m: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
        return self.north, self.east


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
