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

import numpy as np

from fwguide.compiled import njit

TWO_PI = 2.0 * math.pi
MAX_ARC_SAMPLES = 20_000


@njit
def segment_layout(direction: int, amount: float, chi: float, radius_m: float, speed_mps: float, dt_s: float,
                   band_m: float, y: float) -> tuple[float, float, int, float, float]:
    """How a segment from (y, χ) is sampled: (duration, step, samples on the step grid, first and
    second band crossing of a straight in time order or NaN). An arc: samples at step·(k+1) for
    k < grid, then its end; a straight: its crossings of |y| = band, then its end; the end only if
    the duration is > 0."""
    duration = (amount * radius_m if direction else amount) / speed_mps
    if direction:
        step = max(dt_s, duration / MAX_ARC_SAMPLES)
        return duration, step, int(math.ceil((duration - step) / step)) if duration > step else 0, math.nan, math.nan
    climb = speed_mps * math.sin(chi)
    first, second = math.nan, math.nan
    if band_m == band_m and climb != 0.0:
        for level in (band_m, -band_m):
            crossing = (level - y) / climb
            if 0.0 < crossing < duration:
                if first != first:
                    first = crossing
                else:
                    first, second = min(first, crossing), max(first, crossing)
    return duration, 0.0, 0, first, second


@njit
def segment_sample(direction: int, y: float, chi: float, radius_m: float, speed_mps: float, local_s: float,
                   cos_start: float) -> tuple[float, float]:
    """(y, χ) at `local_s` into a segment from (y, χ): an arc of direction d, y + d·r·(cos χ − cos χ₁)
    with χ₁ = χ + (d·v/r)·t; a straight, y + v·t·sin χ (`cos_start` = cos χ)."""
    if direction:
        chi_t = chi + direction * speed_mps / radius_m * local_s
        return y + direction * radius_m * (cos_start - math.cos(chi_t)), chi_t
    return y + speed_mps * local_s * math.sin(chi), chi


@njit
def segment_local(k: int, grid: int, step: float, duration: float, first: float, second: float) -> float:
    """The time into a segment of its sample k (`segment_layout`): grid, crossings, end."""
    if k < grid:
        return step + k * step
    k -= grid
    if first == first:
        if k == 0:
            return first
        k -= 1
        if second == second:
            if k == 0:
                return second
            k -= 1
    return duration


@njit
def segment_count(grid: int, duration: float, first: float, second: float) -> int:
    return grid + (first == first) + (second == second) + (duration > 0.0)


@njit
def _sample_count(y0: float, chi0: float, radius_m: float, speed_mps: float, directions: np.ndarray,
                  amounts: np.ndarray, dt_s: float, band_m: float) -> int:
    total, y, chi = 1, y0, chi0
    for j in range(directions.size):
        duration, step, grid, first, second = segment_layout(directions[j], amounts[j], chi, radius_m, speed_mps, dt_s,
                                                             band_m, y)
        count = segment_count(grid, duration, first, second)
        if count:
            y, chi = segment_sample(directions[j], y, chi, radius_m, speed_mps,
                                    segment_local(count - 1, grid, step, duration, first, second), math.cos(chi))
        total += count
    return total


@njit
def _fill_samples(y0: float, chi0: float, radius_m: float, speed_mps: float, directions: np.ndarray,
                  amounts: np.ndarray, dt_s: float, band_m: float, out: np.ndarray) -> None:
    out[0, 0], out[1, 0], out[2, 0] = 0.0, y0, chi0
    at, t, y, chi = 1, 0.0, y0, chi0
    for j in range(directions.size):
        duration, step, grid, first, second = segment_layout(directions[j], amounts[j], chi, radius_m, speed_mps, dt_s,
                                                             band_m, y)
        cos_start = math.cos(chi)
        count = segment_count(grid, duration, first, second)
        for k in range(count):
            local = segment_local(k, grid, step, duration, first, second)
            out[0, at + k] = t + local
            out[1, at + k], out[2, at + k] = segment_sample(directions[j], y, chi, radius_m, speed_mps, local, cos_start)
        if count:
            t, y, chi = out[0, at + count - 1], out[1, at + count - 1], out[2, at + count - 1]
        at += count


@njit
def _reach_overshoot(y0: float, chi0: float, radius_m: float, speed_mps: float, directions: np.ndarray,
                     amounts: np.ndarray, dt_s: float, band_m: float) -> tuple[float, float]:
    """`reach_in_band` of the sampled path (`OptimalCapture.sample`) without sampling it whole. On
    an arc y is monotone between the instants where sin χ = 0 (ẏ = v·sin χ): there the samples
    outside the band are a prefix or suffix, found by bisection, and the far side's largest |y| is
    at a piece's end; the samples beside those instants, the arc's end and a straight's few samples
    are taken one by one. Every sample is computed as `sample` computes it, so the result is
    the same: the time of the sample after the last one outside, and the overshoot."""
    threshold = band_m * (1.0 + 1e-12)
    side = 0.0 if y0 == 0.0 else (1.0 if y0 > 0.0 else -1.0)
    overshoot, reach = 0.0, 0.0
    pending = abs(y0) > threshold  # the last sample outside so far has no successor yet
    t, y, chi = 0.0, y0, chi0
    for j in range(directions.size):
        direction = directions[j]
        duration, step, grid, first, second = segment_layout(direction, amounts[j], chi, radius_m, speed_mps, dt_s,
                                                             band_m, y)
        count = segment_count(grid, duration, first, second)
        if count == 0:
            continue
        cos_start = math.cos(chi)
        # The sample indices taken one by one: all of them while the side is unknown, else those
        # beside each instant where sin χ = 0 and those after the step grid.
        singles = np.zeros(count, dtype=np.bool_)
        if side == 0.0 or not direction:
            singles[:] = True
        else:
            singles[grid:] = True
            rate = direction * speed_mps / radius_m
            low, high = min(chi, chi + rate * duration), max(chi, chi + rate * duration)
            m = math.ceil(low / math.pi)
            while m * math.pi <= high:
                centre = int(math.floor((m * math.pi - chi) / rate / step)) - 1
                for k in range(max(centre - 3, 0), min(centre + 4, grid)):
                    singles[k] = True
                m += 1
        k = 0
        while k < count:
            if singles[k]:
                local = segment_local(k, grid, step, duration, first, second)
                value = segment_sample(direction, y, chi, radius_m, speed_mps, local, cos_start)[0]
                if pending:
                    reach, pending = t + local, False
                if abs(value) > threshold:
                    reach, pending = t + local, True
                if side == 0.0 and value != 0.0:
                    side = 1.0 if value > 0.0 else -1.0
                if value * side < 0.0:
                    overshoot = max(overshoot, abs(value))
                k += 1
                continue
            end = k  # a monotone run of grid samples k … end
            while end + 1 < count and not singles[end + 1]:
                end += 1
            local_a = segment_local(k, grid, step, duration, first, second)
            local_b = segment_local(end, grid, step, duration, first, second)
            y_a = segment_sample(direction, y, chi, radius_m, speed_mps, local_a, cos_start)[0]
            y_b = segment_sample(direction, y, chi, radius_m, speed_mps, local_b, cos_start)[0]
            if pending:
                reach, pending = t + local_a, False
            if abs(y_b) > threshold:
                reach, pending = t + local_b, True
            elif abs(y_a) > threshold:
                low_k, high_k = k, end  # outside at low_k, inside at high_k
                while high_k - low_k > 1:
                    middle = (low_k + high_k) // 2
                    local_m = segment_local(middle, grid, step, duration, first, second)
                    if abs(segment_sample(direction, y, chi, radius_m, speed_mps, local_m, cos_start)[0]) > threshold:
                        low_k = middle
                    else:
                        high_k = middle
                reach = t + segment_local(high_k, grid, step, duration, first, second)
            for value in (y_a, y_b):
                if value * side < 0.0:
                    overshoot = max(overshoot, abs(value))
            k = end + 1
        local = segment_local(count - 1, grid, step, duration, first, second)
        y, chi = segment_sample(direction, y, chi, radius_m, speed_mps, local, cos_start)
        t = t + local
    if pending:  # the last sample is outside: its own time
        reach = t
    return reach, overshoot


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
        costs no more than one from a hundred metres (`segment_sample`)."""
        y0, chi0, radius, speed, dt = self.kernel_arguments(dt_s)
        directions, amounts = self.segment_arrays()
        band = math.nan if band_m is None else float(band_m)
        count = _sample_count(y0, chi0, radius, speed, directions, amounts, dt, band)
        out = np.empty((3, count))
        _fill_samples(y0, chi0, radius, speed, directions, amounts, dt, band, out)
        return out[0], out[1], out[2]

    def kernel_arguments(self, dt_s: float) -> tuple[float, float, float, float, float]:
        """(y₀, χ₀, r, v, dt) as floats for the sampling kernels, or ValueError where they cannot
        sample the path: r and v finite and > 0, dt finite and > 0, and a finite duration (a path
        of ~1e308 s would never end its scan of the sin χ = 0 instants)."""
        radius, speed, dt = float(self.radius_m), float(self.speed_mps), float(dt_s)
        for name, value in (("radius_m", radius), ("speed_mps", speed), ("dt_s", dt)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0 to sample a capture, got {value!r}")
        if not math.isfinite(self.time_s):
            raise ValueError(f"the capture lasts {self.time_s!r} s (radius_m={radius!r}, speed_mps={speed!r}): "
                             "too long to sample")
        return float(self.start_cross_track_m), float(self.start_course_error_rad), radius, speed, dt

    def segment_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(directions, amounts) of the segments, as the kernels take them."""
        return (np.array([s.direction for s in self.segments], dtype=np.int64),
                np.array([s.amount for s in self.segments], dtype=float))

    def bank_total_variation(self, bank_limit_rad: float) -> float:
        """Σ|Δφ| of the bang-bang bank sequence, starting and ending wings level."""
        banks = [0.0] + [s.direction * bank_limit_rad for s in self.segments if s.amount > 0] + [0.0]
        return float(sum(abs(after - before) for before, after in zip(banks, banks[1:])))  # in order, as np.sum of so few


@njit
def second_arcs(y: float, chi: float, direction: int, radius: float,
                cos_chi: float = math.nan) -> tuple[float, float, float, float, bool]:
    """The two-arc endings C(d, a) C(−d, to χ = 0) from (y, χ) that end on the line, in closed
    form: the end is y + d·r·(cos χ − 2 cos χ₁ + 1) = 0, so cos χ₁ = (d·y/r + cos χ + 1)/2 and
    χ₁ = ±arccos of it. (first angle, second angle) of the root +arccos, then of −arccos, and
    whether they exist; an angle within 1e-9 of a full turn is none (the single arc C onto the line).
    `cos_chi`: cos χ where the caller has it already."""
    cosine = 0.5 * (direction * y / radius + (math.cos(chi) if cos_chi != cos_chi else cos_chi) + 1.0)
    root = math.acos(min(max(cosine, -1.0), 1.0))
    first_a, second_a = _arc_pair(chi, root, direction)
    first_b, second_b = _arc_pair(chi, -root, direction)
    return first_a, second_a, first_b, second_b, abs(cosine) <= 1.0


@njit
def mod_two_pi(x: float) -> float:
    """x mod 2π in [0, 2π) exactly as Python's `x % (2π)` (fmod, then + 2π below 0), without fmod
    for |x| < 4π: there one subtraction of 2π is exact (Sterbenz), and that is every angle here."""
    if -2.0 * TWO_PI < x < 2.0 * TWO_PI:
        if x >= TWO_PI:
            x = x - TWO_PI
        elif x <= -TWO_PI:
            x = x + TWO_PI
        if x < 0.0:
            return x + TWO_PI
        return 0.0 if x == 0.0 else x
    return x % TWO_PI


@njit
def _arc_pair(chi: float, end: float, direction: int) -> tuple[float, float]:
    """(turn from χ to `end` in `direction`, turn from `end` to 0 the other way), each in [0, 2π)
    with a turn within 1e-9 of a full one taken as none."""
    first = mod_two_pi(direction * (end - chi))
    second = mod_two_pi(-direction * (0.0 - end))
    return 0.0 if first > TWO_PI - 1e-9 else first, 0.0 if second > TWO_PI - 1e-9 else second


@njit
def _optimal_segments(y0: float, chi0: float, radius: float, scan: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """(count, directions (3,), amounts (3,)) of the shortest candidate (module docstring): for
    each first direction C C (both roots, in ascending order), C S⊥ C, and C C C with its first
    angle from `scan` and the other two in closed form; a candidate must be shorter by 1e-12 to win."""
    best = math.inf
    count = 0
    directions, amounts = np.zeros(3, dtype=np.int64), np.zeros(3)
    for d1 in (1, -1):
        a1, a2, b1, b2, valid = second_arcs(y0, chi0, d1, radius)
        if valid:
            if (b1, b2) < (a1, a2):
                a1, a2, b1, b2 = b1, b2, a1, a2
            for first, second in ((a1, a2), (b1, b2)):
                length = 0.0 + first * radius + second * radius
                if length < best - 1e-12:
                    best, count = length, 2
                    directions[0], directions[1], amounts[0], amounts[1] = d1, -d1, first, second
        if y0 != 0.0:  # C S⊥ C: turn to face the line, straight, quarter turn onto it
            toward = -math.copysign(0.5 * math.pi, y0)
            first = mod_two_pi(d1 * (toward - chi0))
            y1 = y0 + d1 * radius * (math.cos(chi0) - math.cos(chi0 + d1 * first))
            straight = abs(y1) - radius
            if straight >= 0.0 and math.copysign(1.0, y1) == math.copysign(1.0, y0):
                length = 0.0 + first * radius + straight + 0.5 * math.pi * radius
                if length < best - 1e-12:
                    best, count = length, 3
                    directions[0], directions[1], directions[2] = d1, 0, int(math.copysign(1.0, y0))
                    amounts[0], amounts[1], amounts[2] = first, straight, 0.5 * math.pi
        # C C C: the first angle scanned, the other two in closed form; the least total wins, the
        # + root's before the − root's and the smaller first angle on a tie
        cos_start = math.cos(chi0)
        shortest_a, pick_a = math.inf, (0.0, 0.0, 0.0)
        shortest_b, pick_b = math.inf, (0.0, 0.0, 0.0)
        for column in range(scan.size):
            end = chi0 + d1 * scan[column]
            cos_end = math.cos(end)
            a1, a2, b1, b2, valid = second_arcs(y0 + d1 * radius * (cos_start - cos_end), end, -d1, radius, cos_end)
            if valid:
                total_a, total_b = scan[column] + a1 + a2, scan[column] + b1 + b2
                if total_a < shortest_a:
                    shortest_a, pick_a = total_a, (scan[column], a1, a2)
                if total_b < shortest_b:
                    shortest_b, pick_b = total_b, (scan[column], b1, b2)
        shortest, pick = (shortest_a, pick_a) if shortest_a <= shortest_b else (shortest_b, pick_b)
        if shortest < math.inf:
            length = 0.0 + pick[0] * radius + pick[1] * radius + pick[2] * radius
            if length < best - 1e-12:
                best, count = length, 3
                directions[0], directions[1], directions[2] = d1, -d1, d1
                amounts[0], amounts[1], amounts[2] = pick
    return count, directions, amounts


_SCAN = np.linspace(0.0, TWO_PI, 361)[:-1]
"""The first angles C C C is scanned over: 1° steps."""


def time_optimal_capture(y0: float, chi0: float, speed_mps: float, radius_m: float) -> OptimalCapture:
    """The least-time path from (y₀, χ₀) onto the line (y = 0, χ = 0) with turn radius r."""
    r = float(radius_m)
    chi0 = float(math.remainder(chi0, TWO_PI))
    if abs(y0) < 1e-12 and abs(chi0) < 1e-12:
        return OptimalCapture((), r, speed_mps, y0, chi0)
    count, directions, amounts = _optimal_segments(float(y0), chi0, r, _SCAN)
    if count == 0:
        raise ArithmeticError(f"no time-optimal capture found from y0={y0}, chi0={chi0}")
    return OptimalCapture(tuple(Segment(int(directions[j]), float(amounts[j])) for j in range(count)), r, speed_mps,
                          y0, chi0)


def reach_in_band(capture: OptimalCapture, band_m: float, dt_s: float = 1e-3) -> tuple[float, float]:
    """(time after which |y| ≤ band to the end, overshoot past the line after the first
    crossing) of the optimal path, with the engine's metric definitions."""
    y0, chi0, radius, speed, dt = capture.kernel_arguments(dt_s)
    directions, amounts = capture.segment_arrays()
    reach, overshoot = _reach_overshoot(y0, chi0, radius, speed, directions, amounts, dt, float(band_m))
    return float(reach), float(overshoot)
