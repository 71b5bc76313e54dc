"""Ground targets: piecewise motion within a car's limits, evaluated exactly at any time.

A track is a list of segments k starting at t_k at (n_k, e_k) with course χ_k, speed v_k, turn
rate ω_k and acceleration a_k (never both ω_k and a_k non-zero). Within a segment
χ(t) = χ_k + ω_k·τ, v(t) = v_k + a_k·τ, and the position is the exact integral: an arc, or a
straight line along χ_k of length v_k·τ + a_k·τ²/2. Every motion model builds such a track:

- constant-velocity (speed, course);
- route: waypoints driven in order at per-leg speeds, stopping at the last one;
- stop-and-go: along a course, `go_s` moving then `stop_s` at rest, repeated;
- random (seeded): straight legs and turns of random duration, a new speed for every leg within
  [speed_min, speed_max], turn rates up to `turn_rate_max`.

`MotionLimits` makes the last three physical (docs/tracking.md, "Target motion"): speed changes at
most at `acceleration_max_mps2` (a stop is a deceleration), turns at most at `turn_rate_max_rps`
and at most at a lateral acceleration v·ω ≤ `acceleration_max_mps2`. A route slows for each bend
at a waypoint to the corner speed a_max/ω_max, turns there at ω_max (a U-turn is a half circle of
radius a_max/ω_max²) until it points at the next waypoint, and brakes to a stop at the last one.

`state(t)` is vectorised over times (and broadcasts with an (N,)-batch of tracks built by
`ConstantVelocityTargets` for sweeps over target speed).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import njit
from fwguide.frames import wrap_angle
from fwguide.messages import TargetState

if TYPE_CHECKING:
    from fwguide.messages import Kinematics


@dataclass(frozen=True)
class TargetTrack:
    """Segments (K,) sorted by start time; the first starts at t = 0 and the last lasts forever."""

    start_s: np.ndarray
    north_m: np.ndarray
    east_m: np.ndarray
    course_rad: np.ndarray
    speed_mps: np.ndarray
    turn_rate_rps: np.ndarray

    acceleration_mps2: np.ndarray

    @classmethod
    def from_segments(cls, north_m: float, east_m: float,
                      segments: Iterable[tuple[float, float, float, float, float]]) -> "TargetTrack":
        """Chain (duration_s, course_rad at start, speed_mps at start, turn_rate_rps,
        acceleration_mps2) segments from a start point; the last segment's duration is ignored
        (it lasts forever, so it must not accelerate). A segment turns or accelerates, not both."""
        rows: list[tuple[float, float, float, float, float, float, float]] = []
        t, n, e = 0.0, float(north_m), float(east_m)
        for duration, course, speed, rate, acceleration in segments:
            if rate != 0.0 and acceleration != 0.0:
                raise ValueError(f"segment at t = {t:g} s turns ({rate!r} rad/s) and accelerates "
                                 f"({acceleration!r} m/s²); split it")
            rows.append((t, n, e, course, speed, rate, acceleration))
            dn, de, _, _ = _advance(course, speed, rate, acceleration, duration)
            n, e, t = n + dn, e + de, t + duration
        if rows and rows[-1][6] != 0.0:
            raise ValueError("the last segment lasts forever and must not accelerate")
        columns = np.array(rows, dtype=float).reshape(-1, 7).T
        return cls(*columns)

    @functools.cached_property
    def segment_block(self) -> np.ndarray:
        """The segments as rows (start, north, east, course, speed, turn rate, acceleration) × K."""
        if self.start_s.size == 0:
            raise ValueError("a target track needs at least one segment")
        return np.ascontiguousarray(np.stack([self.start_s, self.north_m, self.east_m, self.course_rad, self.speed_mps,
                                              self.turn_rate_rps, self.acceleration_mps2]).astype(float))

    def state(self, time_s: ArrayLike) -> TargetState:
        t = np.ascontiguousarray(np.atleast_1d(np.asarray(time_s, dtype=float)))
        out = np.empty((5, t.size))
        _track_states(self.segment_block, t, out)
        return TargetState(*(out[row].reshape(t.shape) for row in range(5)))


@njit
def track_state_at(segments: np.ndarray, time_s: float) -> tuple[float, float, float, float, float]:
    """(north, east, north_mps, east_mps, turn rate) of a TargetTrack (`segment_block`) at t: the
    segment started last by then (the first before its start), advanced by `advance_at`."""
    count = segments.shape[1]
    k = 0
    while k + 1 < count and segments[0, k + 1] <= time_s:
        k += 1
    dn, de, course, speed = advance_at(segments[3, k], segments[4, k], segments[5, k], segments[6, k],
                                       time_s - segments[0, k])
    return (segments[1, k] + dn, segments[2, k] + de, speed * math.cos(course), speed * math.sin(course),
            segments[5, k])


@njit
def _track_states(segments: np.ndarray, times: np.ndarray, out: np.ndarray) -> None:
    for j in range(times.size):
        out[0, j], out[1, j], out[2, j], out[3, j], out[4, j] = track_state_at(segments, times[j])


@njit
def advance_at(course0: float, speed0: float, rate: float, acceleration: float,
               tau: float) -> tuple[float, float, float, float]:
    """Displacement (north, east), course and speed after τ: an arc at constant speed and turn
    rate, or a straight line at constant acceleration."""
    course = course0 + rate * tau
    speed = speed0 + acceleration * tau
    if abs(rate * tau) > 1e-9:
        return (speed0 * (math.sin(course) - math.sin(course0)) / rate,
                speed0 * (math.cos(course0) - math.cos(course)) / rate, course, speed)
    length = speed0 * tau + 0.5 * acceleration * tau * tau
    return length * math.cos(course0), length * math.sin(course0), course, speed


def _advance(course0: float, speed0: float, rate: float, acceleration: float,
             tau: float) -> tuple[float, float, float, float]:
    """`advance_at` of Python floats (the segment builders')."""
    dn, de, course, speed = advance_at(float(course0), float(speed0), float(rate), float(acceleration), float(tau))
    return float(dn), float(de), float(course), float(speed)


CAR_TURN_RATE_MAX_DPS = 25.0
"""Default turn-rate limit: an urban 90° corner (radius ≈ 12 m at 20 km/h) or a U-turn, ≈ 25°/s."""
CAR_ACCELERATION_MAX_MPS2 = 2.5
"""Default acceleration limit, along and across the road: 0–100 km/h in 11 s, and the lateral
acceleration of ordinary driving (≈ 0.25 g)."""


@dataclass(frozen=True)
class MotionLimits:
    """How hard the target can turn and change speed (defaults: an ordinary car, driven normally)."""

    turn_rate_max_rps: float = math.radians(CAR_TURN_RATE_MAX_DPS)
    acceleration_max_mps2: float = CAR_ACCELERATION_MAX_MPS2

    def __post_init__(self) -> None:
        if not (math.isfinite(self.turn_rate_max_rps) and self.turn_rate_max_rps > 0.0):
            raise ValueError(f"turn_rate_max = {self.turn_rate_max_rps!r} rad/s: must be > 0")
        if not (math.isfinite(self.acceleration_max_mps2) and self.acceleration_max_mps2 > 0.0):
            raise ValueError(f"acceleration_max_mps2 = {self.acceleration_max_mps2!r}: must be > 0")

    @property
    def corner_speed_mps(self) -> float:
        """The speed of the tightest turn: lateral acceleration a_max at ω_max."""
        return self.acceleration_max_mps2 / self.turn_rate_max_rps

    def turn_rate_at(self, speed_mps: float) -> float:
        """The largest turn rate at a speed: min(ω_max, a_max/v)."""
        if speed_mps <= 0.0:
            return self.turn_rate_max_rps
        return min(self.turn_rate_max_rps, self.acceleration_max_mps2 / speed_mps)


class _Driver:
    """Builds segments while keeping the target's position, course and speed."""

    def __init__(self, north_m: float, east_m: float, course_rad: float, speed_mps: float, limits: MotionLimits):
        self.start = (float(north_m), float(east_m))
        self.north, self.east = float(north_m), float(east_m)
        self.course, self.speed = float(course_rad), float(speed_mps)
        self.limits = limits
        self.segments: list[tuple[float, float, float, float, float]] = []
        self.time_s = 0.0

    def _add(self, duration: float, rate: float = 0.0, acceleration: float = 0.0) -> None:
        if duration <= 0.0:
            return
        self.segments.append((duration, self.course, self.speed, rate, acceleration))
        dn, de, course, speed = _advance(self.course, self.speed, rate, acceleration, duration)
        self.north, self.east = self.north + float(dn), self.east + float(de)
        self.course, self.speed = float(course), max(float(speed), 0.0)
        self.time_s += duration

    def hold(self, duration_s: float) -> None:
        self._add(duration_s)

    def change_speed(self, speed_mps: float) -> None:
        a = self.limits.acceleration_max_mps2
        delta = float(speed_mps) - self.speed
        self._add(abs(delta) / a, acceleration=math.copysign(a, delta))
        self.speed = float(speed_mps)  # exact, not the integral's rounding

    def turn(self, angle_rad: float, rate_rps: float | None = None) -> None:
        """Turn by `angle_rad` (positive clockwise) at `rate_rps`, at most (and by default) the
        largest rate the speed allows."""
        rate = self.limits.turn_rate_at(self.speed)
        rate = rate if rate_rps is None else min(rate_rps, rate)
        self._add(abs(angle_rad) / rate, rate=math.copysign(rate, angle_rad))

    def drive(self, distance_m: float, cruise_mps: float, exit_mps: float) -> None:
        """Cover `distance_m` straight ahead, cruising at most at `cruise_mps` and arriving at
        `exit_mps` when the distance allows it (else as near to it as a_max allows)."""
        a = self.limits.acceleration_max_mps2
        if distance_m <= 0.0:
            return
        if self.speed > cruise_mps:  # slower leg ahead: brake to it first
            distance_m -= (self.speed**2 - cruise_mps**2) / (2.0 * a)
            self.change_speed(cruise_mps)
            if distance_m <= 0.0:
                return
        v0 = self.speed
        exit_mps = min(exit_mps, cruise_mps, math.sqrt(v0 * v0 + 2.0 * a * distance_m))
        exit_mps = max(exit_mps, math.sqrt(max(v0 * v0 - 2.0 * a * distance_m, 0.0)))
        # Within these bounds the peak is never below the entry or the exit speed.
        peak = math.sqrt(min(cruise_mps**2, (2.0 * a * distance_m + v0 * v0 + exit_mps**2) / 2.0))
        up = max(peak * peak - v0 * v0, 0.0) / (2.0 * a)
        down = max(peak * peak - exit_mps**2, 0.0) / (2.0 * a)
        cruise = max(distance_m - up - down, 0.0)
        self.change_speed(peak)
        if cruise > 0.0 and peak > 0.0:
            self.hold(cruise / peak)
        self.change_speed(exit_mps)

    def track(self) -> TargetTrack:
        return TargetTrack.from_segments(*self.start, [*self.segments, (0.0, self.course, self.speed, 0.0, 0.0)])


def constant_velocity(north_m: float, east_m: float, speed_mps: float, course_rad: float) -> TargetTrack:
    return TargetTrack.from_segments(north_m, east_m, [(0.0, course_rad, speed_mps, 0.0, 0.0)])


def route(north_m: float, east_m: float, waypoints_m: Iterable[Sequence[float]], leg_speeds_mps: Iterable[float],
          limits: MotionLimits = MotionLimits()) -> TargetTrack:
    """Legs from the start through each waypoint at its leg's speed, within `limits`; at rest at
    the last waypoint. Starts at the first leg's speed on the course to the first waypoint.

    A bend at a waypoint is driven at min(leg speeds, a_max/ω_max): the car brakes before the
    waypoint, turns there (towards the tangent of its turning circle through the next waypoint, so
    it passes every waypoint) and accelerates on the next leg. A bend whose next waypoint would lie
    inside the turning circle is driven slower (the circle tighter) until it lies outside. A straight-on waypoint only changes the speed
    (to the slower leg's speed at the waypoint)."""
    points = [(float(north_m), float(east_m))] + [(float(n), float(e)) for n, e in waypoints_m]
    speeds = [float(v) for v in leg_speeds_mps]
    if len(speeds) == 1:
        speeds = speeds * (len(points) - 1)
    if len(speeds) != len(points) - 1:
        raise ValueError(f"leg_speeds_mps: {len(speeds)} values for {len(points) - 1} legs; give one or one per leg")
    for speed in speeds:
        if not (math.isfinite(speed) and speed > 0.0):
            raise ValueError(f"leg_speeds_mps: {speed!r}; every leg speed must be > 0")
    legs = [(p0, p1, v) for p0, p1, v in zip(points[:-1], points[1:], speeds) if p0 != p1]
    if not legs:
        return constant_velocity(north_m, east_m, 0.0, 0.0)
    courses = [math.atan2(p1[1] - p0[1], p1[0] - p0[0]) for p0, p1, _ in legs]
    lengths = [math.hypot(p1[0] - p0[0], p1[1] - p0[1]) for p0, p1, _ in legs]
    # Speed at each waypoint: the slower leg, the corner speed at a bend, 0 at the end; then
    # lowered where braking to the next waypoint's speed needs it (lengths of the polyline).
    node = [min(legs[i][2], legs[i + 1][2], _bend_speed(limits, float(wrap_angle(courses[i + 1] - courses[i])),
                                                         lengths[i + 1]))
            for i in range(len(legs) - 1)] + [0.0]
    a = limits.acceleration_max_mps2
    for i in range(len(node) - 2, -1, -1):
        node[i] = min(node[i], math.sqrt(node[i + 1] ** 2 + 2.0 * a * lengths[i + 1]))
    driver = _Driver(north_m, east_m, courses[0], min(legs[0][2], math.sqrt(node[0] ** 2 + 2.0 * a * lengths[0])),
                     limits)
    for i, (_, (n1, e1), cruise) in enumerate(legs):
        distance = math.hypot(n1 - driver.north, e1 - driver.east)
        driver.drive(distance, cruise, node[i])
        if i + 1 < len(legs):
            turn = _turn_towards(driver, legs[i + 1][1])
            for _ in range(12):  # the next waypoint inside the turning circle: slow down (tighter)
                if turn is not None:
                    break
                driver.change_speed(0.5 * driver.speed)
                turn = _turn_towards(driver, legs[i + 1][1])
            driver.turn(turn if turn is not None else _bend_towards(driver, legs[i + 1][1]))
    driver.change_speed(0.0)  # braking planned on the polyline can leave a little speed: stop
    return driver.track()


def _bend_speed(limits: MotionLimits, bend_rad: float, next_leg_m: float) -> float:
    """The speed for a bend at a waypoint: the corner speed a_max/ω_max, and slow enough that the
    next waypoint lies outside the turning circle (L > 2R·sin|θ|, with a 20 % margin)."""
    if abs(bend_rad) <= 1e-9:
        return math.inf
    speed = limits.corner_speed_mps
    reach = abs(math.sin(bend_rad))
    if reach > 1e-9:
        speed = min(speed, 0.8 * limits.turn_rate_max_rps * next_leg_m / (2.0 * reach))
    return speed


def _bend_towards(driver: _Driver, point: tuple[float, float]) -> float:
    """The bearing of `point` from the target, relative to its course (positive clockwise)."""
    return float(wrap_angle(math.atan2(point[1] - driver.east, point[0] - driver.north) - driver.course))


def _turn_towards(driver: _Driver, point: tuple[float, float]) -> float | None:
    """The turn (positive clockwise) after which the target, turning at its largest rate, heads
    straight for `point`: the tangent from its turning circle, χ_f = β ± asin(R/D); None when the
    point lies inside that circle."""
    wanted = _bend_towards(driver, point)
    side = 1.0 if wanted >= 0.0 else -1.0  # a U-turn (exactly 180°) goes right
    rate = driver.limits.turn_rate_at(driver.speed)
    radius = driver.speed / rate
    centre_n = driver.north + radius * math.cos(driver.course + side * math.pi / 2.0)
    centre_e = driver.east + radius * math.sin(driver.course + side * math.pi / 2.0)
    dn, de = point[0] - centre_n, point[1] - centre_e
    distance = math.hypot(dn, de)
    if distance <= radius * (1.0 + 1e-9):
        return None
    final = math.atan2(de, dn) + side * math.asin(radius / distance)
    angle = float(wrap_angle(side * (final - driver.course))) % (2.0 * math.pi)
    if angle > 2.0 * math.pi - 1e-9:  # already heading there: −0 rounded up to a full circle
        angle = 0.0
    return side * angle


def stop_and_go(north_m: float, east_m: float, speed_mps: float, course_rad: float, go_s: float, stop_s: float,
                horizon_s: float = 86_400.0, limits: MotionLimits = MotionLimits()) -> TargetTrack:
    """Along a course: `go_s` moving (from rest up to `speed_mps` and braking to rest again, at
    a_max; the first cycle starts at speed), then `stop_s` at rest, repeated over `horizon_s`.
    A `go_s` too short to reach the speed peaks at a_max·go_s/2; the first cycle, already at
    speed, moves for at least the braking time v/a_max (longer than `go_s` when that is shorter)."""
    if not (go_s > 0.0 and stop_s > 0.0):
        raise ValueError(f"go_s = {go_s!r}, stop_s = {stop_s!r}: both must be > 0")
    a = limits.acceleration_max_mps2
    driver = _Driver(north_m, east_m, course_rad, speed_mps, limits)
    cycles = min(int(math.ceil(horizon_s / (go_s + stop_s))), 100_000)
    for cycle in range(cycles):
        start = driver.speed
        # Peak v with (v − v0)/a + v/a + cruise = go_s.
        peak = min(speed_mps, (a * go_s + start) / 2.0)
        peak = max(peak, start)
        cruise = go_s - (peak - start) / a - peak / a
        driver.change_speed(peak)
        driver.hold(max(cruise, 0.0))
        driver.change_speed(0.0)
        driver.hold(stop_s)
    return driver.track()


def random_manoeuvres(north_m: float, east_m: float, course_rad: float, seed: int, speed_min_mps: float,
                      speed_max_mps: float, turn_rate_max_rps: float, mean_leg_s: float = 20.0,
                      horizon_s: float = 3600.0, acceleration_max_mps2: float = CAR_ACCELERATION_MAX_MPS2) -> TargetTrack:
    """Seeded: alternate straight legs (exponential durations, mean `mean_leg_s`, the new speed
    reached at `acceleration_max_mps2` within the leg) and turns (20°–120°, at a rate drawn
    uniformly in [0.2, 1]·`turn_rate_max_rps`, at most the lateral limit a_max/v)."""
    if not 0.0 <= speed_min_mps <= speed_max_mps:
        raise ValueError(f"speed range [{speed_min_mps!r}, {speed_max_mps!r}]: need 0 ≤ min ≤ max")
    limits = MotionLimits(turn_rate_max_rps, acceleration_max_mps2)
    rng = np.random.default_rng(seed)
    driver = _Driver(north_m, east_m, course_rad, rng.uniform(speed_min_mps, speed_max_mps), limits)
    while driver.time_s < horizon_s:
        leg_start = driver.time_s
        leg = rng.exponential(mean_leg_s)
        driver.change_speed(rng.uniform(speed_min_mps, speed_max_mps))
        driver.hold(leg - (driver.time_s - leg_start))
        fraction = rng.uniform(0.2, 1.0)
        angle = rng.uniform(math.radians(20.0), math.radians(120.0)) * rng.choice([-1.0, 1.0])
        if driver.speed > 0.0:
            driver.turn(angle, fraction * turn_rate_max_rps)
        else:
            driver.course += angle  # at rest a car can steer before it moves off
    return driver.track()


@dataclass(frozen=True)
class ConstantVelocityTargets:
    """N independent constant-velocity targets (a batch for sweeps), arrays (N,)."""

    north_m: np.ndarray
    east_m: np.ndarray
    north_mps: np.ndarray
    east_mps: np.ndarray
    speed_mps: np.ndarray | None = None
    """With `course_rad`: the positions are n₀ + (v·t)·cos χ, e₀ + (v·t)·sin χ, as each target's own
    `constant_velocity` track computes them (a batch of scenarios flies the numbers each would)."""
    course_rad: np.ndarray | None = None

    @classmethod
    def from_speed_course(cls, north_m: ArrayLike, east_m: ArrayLike, speed_mps: ArrayLike,
                          course_rad: ArrayLike) -> ConstantVelocityTargets:
        """N targets from their starts, speeds and courses (those of `constant_velocity` tracks)."""
        speed = np.asarray(speed_mps, dtype=float)
        course = np.asarray(course_rad, dtype=float)
        return cls(np.asarray(north_m, dtype=float), np.asarray(east_m, dtype=float), speed * np.cos(course),
                   speed * np.sin(course), speed, course)

    @functools.cached_property
    def target_block(self) -> np.ndarray:
        """Rows (north, east, north_mps, east_mps, speed, course) per target; speed and course NaN
        where the batch was given velocities (`constant_velocity_at`)."""
        count = np.broadcast_shapes(*(np.shape(v) for v in (self.north_m, self.east_m, self.north_mps,
                                                              self.east_mps)))
        size = int(np.prod(count)) if count else 1
        block = np.full((6, size), np.nan)
        for row, value in enumerate((self.north_m, self.east_m, self.north_mps, self.east_mps)):
            block[row] = np.ravel(np.broadcast_to(np.asarray(value, dtype=float), count))
        if self.speed_mps is not None and self.course_rad is not None:
            block[4] = np.ravel(np.broadcast_to(np.asarray(self.speed_mps, dtype=float), count))
            block[5] = np.ravel(np.broadcast_to(np.asarray(self.course_rad, dtype=float), count))
        return block

    def state(self, time_s: float) -> TargetState:
        block = self.target_block
        out = np.empty((5, block.shape[1]))
        _constant_velocity_states(block, float(time_s), out)
        shape = np.shape(self.north_m)
        return TargetState(*(out[row].reshape(shape) if shape else out[row] for row in range(5)))


@njit
def constant_velocity_at(block: np.ndarray, i: int, time_s: float) -> tuple[float, float, float, float, float]:
    """Target i of a ConstantVelocityTargets `target_block` at t: with a speed and course the
    position is n₀ + (v·t)·cos χ, e₀ + (v·t)·sin χ, as each target's own `constant_velocity` track
    computes it (a batch of scenarios flies the numbers each would); else n₀ + v_n·t, e₀ + v_e·t."""
    if block[4, i] == block[4, i]:
        length = block[4, i] * time_s + 0.0  # TargetTrack's straight segment: v·τ + a·τ²/2, a = 0
        north, east = block[0, i] + length * math.cos(block[5, i]), block[1, i] + length * math.sin(block[5, i])
    else:
        north, east = block[0, i] + block[2, i] * time_s, block[1, i] + block[3, i] * time_s
    return north, east, block[2, i] + 0.0, block[3, i] + 0.0, 0.0


@njit
def _constant_velocity_states(block: np.ndarray, time_s: float, out: np.ndarray) -> None:
    for i in range(block.shape[1]):
        out[0, i], out[1, i], out[2, i], out[3, i], out[4, i] = constant_velocity_at(block, i, time_s)


def velocity_through_air(target: TargetState, kinematics: Kinematics) -> tuple[np.ndarray, np.ndarray]:
    """u = v_t − w (north, east): the target's velocity relative to the air mass, in the wind the
    UAVs' kinematics report. The relative motion UAV–target depends on it alone."""
    return target.north_mps - kinematics.wind_north_mps, target.east_mps - kinematics.wind_east_mps

