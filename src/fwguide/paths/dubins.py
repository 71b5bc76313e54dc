"""The time-optimal capture of a straight line by a Dubins car: the physical limit every
path-following law is measured against (issue: "reach_ratio").

Problem: from cross-track y₀ and course error χ₀, reach y = 0 with χ = 0 (any along-track
position) in least time, with ẏ = v·sin χ, χ̇ = u, |u| ≤ v/r (r = r_min). Pontryagin: the
Hamiltonian is H = 1 + λ_y·v·sin χ + λ_χ·u with λ_y constant and λ̇_χ = −λ_y·v·cos χ, so u is
bang-bang (±v/r, full bank) except on singular arcs, where λ_χ ≡ 0 forces cos χ = 0: straight
segments can only be perpendicular to the line. The candidates are therefore turn sequences
(C C, C C C, alternating directions) and C S⊥ C (turn to face the line, fly straight at it, turn
onto it). The last two arcs of C C and C C C that end on the line are in closed form
(`second_arcs`); C C C scans its first angle in 1° steps; the shortest candidate wins.

Arc of direction d (+1 right, −1 left) through angle a: χ₁ = χ₀ + d·a,
y₁ = y₀ + d·r·(cos χ₀ − cos χ₁).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import overload

import numpy as np

TWO_PI = 2.0 * math.pi
MAX_ARC_SAMPLES = 20_000


@dataclass(frozen=True)
class Segment:
    """One piece of a Dubins path — the time-optimal capture here, a route's turns in
    dubins_turns: an arc (direction ±1, angle rad) or a straight (0, length m)."""

    direction: int
    amount: float

    def length(self, radius_m: float) -> float:
        return self.amount * radius_m if self.direction else self.amount


@dataclass(frozen=True)
class OptimalCapture:
    segments: tuple[Segment, ...]
    radius_m: float
    speed_mps: float
    start_cross_track_m: float
    start_course_error_rad: float

    @property
    def time_s(self) -> float:
        """Time to reach y = 0, χ = 0 exactly."""
        return sum(s.length(self.radius_m) for s in self.segments) / self.speed_mps

    def sample(self, dt_s: float = 1e-3, band_m: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, y, χ) along the path: arcs at step dt, but at most MAX_ARC_SAMPLES per arc (an arc
        of a 1° bank limit at 300 m/s lasts hours: the step grows instead, keeping memory and time
        bounded whatever the input); a straight segment (y linear in t) by its end points and, with
        `band_m`, the exact instants where |y| = band — so a capture from thousands of kilometres
        costs no more than one from a hundred metres."""
        times = [np.array([0.0])]
        ys = [np.array([self.start_cross_track_m])]
        chis = [np.array([self.start_course_error_rad])]
        t, y, chi = 0.0, self.start_cross_track_m, self.start_course_error_rad
        r, v = self.radius_m, self.speed_mps
        for seg in self.segments:
            duration = seg.length(r) / v
            if seg.direction:
                step = max(dt_s, duration / MAX_ARC_SAMPLES)
                local = np.arange(step, duration, step)
            else:
                rate = v * math.sin(chi)
                crossings = [] if band_m is None or rate == 0.0 else \
                    [(level - y) / rate for level in (band_m, -band_m) if 0.0 < (level - y) / rate < duration]
                local = np.array(sorted(crossings))
            local = np.append(local, duration) if duration > 0 else local
            if seg.direction:
                chi_t = chi + seg.direction * v / r * local
                y_t = y + seg.direction * r * (math.cos(chi) - np.cos(chi_t))
            else:
                chi_t = np.full(local.shape, chi)
                y_t = y + v * local * math.sin(chi)
            if local.size:
                times.append(t + local)
                ys.append(y_t)
                chis.append(chi_t)
                t, y, chi = t + duration, float(y_t[-1]), float(chi_t[-1])
        return np.concatenate(times), np.concatenate(ys), np.concatenate(chis)

    def bank_total_variation(self, bank_limit_rad: float) -> float:
        """Σ|Δφ| of the bang-bang bank sequence, starting and ending wings level."""
        banks = [0.0] + [s.direction * bank_limit_rad for s in self.segments if s.amount > 0] + [0.0]
        return float(np.sum(np.abs(np.diff(banks))))


@overload
def _arc(y: float, chi: float, direction: int, angle: float, radius: float) -> tuple[float, float]: ...
@overload
def _arc(y: np.ndarray | float, chi: np.ndarray | float, direction: int, angle: np.ndarray | float,
         radius: float) -> tuple[np.ndarray | float, np.ndarray | float]: ...
def _arc(y: np.ndarray | float, chi: np.ndarray | float, direction: int, angle: np.ndarray | float,
         radius: float) -> tuple[np.ndarray | float, np.ndarray | float]:
    end = chi + direction * angle
    return y + direction * radius * (np.cos(chi) - np.cos(end)), end


def _angle_to(chi_from: np.ndarray | float, chi_to: np.ndarray | float, direction: int) -> np.ndarray:
    """Turn angle in [0, 2π) from χ_from to χ_to turning in `direction`."""
    return np.mod(direction * (chi_to - chi_from), TWO_PI)


def second_arcs(y: np.ndarray | float, chi: np.ndarray | float, direction: int,
                radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two-arc endings C(d, a) C(−d, to χ = 0) from (y, χ) that end on the line, in closed
    form: the end is y + d·r·(cos χ − 2 cos χ₁ + 1) = 0, so cos χ₁ = (d·y/r + cos χ + 1)/2 and
    χ₁ = ±arccos of it. (first angles (2, M), second angles (2, M), valid (2, M)) for the two
    roots; an end angle within 1e-9 of a full turn is none (the single arc C onto the line)."""
    y, chi = np.atleast_1d(np.asarray(y, dtype=float)), np.atleast_1d(np.asarray(chi, dtype=float))
    cosine = 0.5 * (direction * y / radius + np.cos(chi) + 1.0)
    valid = np.abs(cosine) <= 1.0
    root = np.arccos(np.clip(cosine, -1.0, 1.0))
    ends = np.stack([root, -root])
    first = _angle_to(chi[None, :], ends, direction)
    second = _angle_to(ends, 0.0, -direction)
    first = np.where(first > TWO_PI - 1e-9, 0.0, first)
    second = np.where(second > TWO_PI - 1e-9, 0.0, second)
    return first, second, np.broadcast_to(valid, first.shape)


def time_optimal_capture(y0: float, chi0: float, speed_mps: float, radius_m: float) -> OptimalCapture:
    """The least-time path from (y₀, χ₀) onto the line (y = 0, χ = 0) with turn radius r."""
    r = float(radius_m)
    chi0 = float(math.remainder(chi0, TWO_PI))
    best: tuple[float, tuple[Segment, ...]] = (math.inf, ())

    def consider(segments: list[Segment]) -> None:
        nonlocal best
        length = sum(s.length(r) for s in segments)
        if length < best[0] - 1e-12:
            best = (length, tuple(segments))

    if abs(y0) < 1e-12 and abs(chi0) < 1e-12:
        return OptimalCapture((), r, speed_mps, y0, chi0)
    scan = np.linspace(0.0, TWO_PI, 361)[:-1]
    for d1 in (1, -1):
        # C C (and C alone, when the second angle is 0)
        first, second, valid = second_arcs(y0, chi0, d1, r)
        for a1, a2 in sorted((float(f), float(g)) for f, g, ok in zip(first[:, 0], second[:, 0], valid[:, 0]) if ok):
            consider([Segment(d1, a1), Segment(-d1, a2)])
        # C S⊥ C: turn to face the line, straight, quarter turn onto it
        toward = -math.copysign(0.5 * math.pi, y0) if y0 != 0.0 else None
        if toward is not None:
            a1 = float(_angle_to(chi0, toward, d1))
            y1, _ = _arc(y0, chi0, d1, a1, r)
            straight = abs(y1) - r
            if straight >= 0.0 and math.copysign(1.0, y1) == math.copysign(1.0, y0):
                consider([Segment(d1, a1), Segment(0, straight), Segment(int(math.copysign(1.0, y0)), 0.5 * math.pi)])
        # C C C: scan the first angle (1° steps), the other two in closed form
        scan_y, scan_chi = _arc(y0, chi0, d1, scan, r)
        second, third, valid = second_arcs(scan_y, scan_chi, -d1, r)
        total = np.where(valid, scan[None, :] + second + third, np.inf)
        if np.isfinite(total).any():
            row, column = np.unravel_index(int(np.argmin(total)), total.shape)
            consider([Segment(d1, float(scan[column])), Segment(-d1, float(second[row, column])),
                      Segment(d1, float(third[row, column]))])
    if not best[1]:
        raise ArithmeticError(f"no time-optimal capture found from y0={y0}, chi0={chi0}")
    return OptimalCapture(best[1], r, speed_mps, y0, chi0)


def reach_in_band(capture: OptimalCapture, band_m: float, dt_s: float = 1e-3) -> tuple[float, float]:
    """(time after which |y| ≤ band to the end, overshoot past the line after the first
    crossing) of the optimal path, with the engine's metric definitions."""
    t, y, _ = capture.sample(dt_s, band_m)
    outside = np.nonzero(np.abs(y) > band_m * (1.0 + 1e-12))[0]
    reach = 0.0 if outside.size == 0 else float(t[min(outside[-1] + 1, t.size - 1)])
    nonzero = np.nonzero(y)[0]
    side = np.sign(y[nonzero[0]]) if nonzero.size else 0.0
    past = y * side < 0.0
    overshoot = float(np.max(np.abs(y[past]))) if past.any() else 0.0
    return reach, overshoot
