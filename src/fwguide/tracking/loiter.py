"""Loiter mode: circle a moving ground target at radius R, THESIS §8 (3.31)–(3.46), Fig 3.5.

Geometry. With T the target, P the UAV, n̂ = (P − T)/|P − T| and τ̂ the circle's tangent in the
direction of circulation (λ = +1 clockwise), the desired UAV velocity is the one whose velocity
relative to the target is along τ̂ (3.33). In the air-mass frame (wind w, target velocity
relative to the air u = v_t − w, airspeed v_a): a_d = u + μ·τ̂ with |a_d| = v_a,
μ = −u·τ̂ + √(v_a² − (u·n̂)²); the path course χ_p is the direction of a_d + w. Errors for the
Dubins sliding law: e₁ = y_e = λ(R − d), e₂ = χ − χ_p (3.42)–(3.43), ẏ_e = −λ·(v − v_t)·n̂, and
the feed-forward χ̇_p = ∂χ_p/∂θ·θ̇ + ∂χ_p/∂χ_u·ω_t (bearing rate θ̇ of the relative motion,
target turn rate ω_t) by central differences.

Where the circle cannot be held at all (v_a < |u·n̂|: the target's normal speed exceeds the
UAV's) the desired air velocity is v_a along sgn(u·n̂)·n̂ — keeping up radially as well as it can;
every output stays finite (at the target itself the UAV is taken as 0.001·R due north of it).

Feasibility. `feasible_thesis` is the printed (3.31)–(3.32): v_t ≤ v_u·(R − r)/r and v_u > v_t.
`feasible_exact` is the condition derived from the turn-radius limit (docs/tracking.md): holding
the circle needs the ground-path turn rate χ̇ = (v_a/R)·(ρ sin θ + S)²/S, S = √(1 − ρ² cos² θ),
ρ = |u|/v_a, to stay below v_a/r for every bearing θ; its maximum is at θ = 90° (flying against
the target's motion), so the circle is flyable iff ρ < 1 and R ≥ r·(1 + ρ)².
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import (ALONG_PATH_SPEED, ALONG_TRACK, ALONG_TRACK_ERROR, COURSE_ERROR, CROSS_TRACK,
                              CROSS_TRACK_RATE, CURVATURE, ERROR_ROWS, MOVING_PATH_RATE, PATH_COURSE, PATH_COURSE_RATE,
                              elementwise, maximum, njit, sign, wrap)
from fwguide.messages import PathErrors
from fwguide.messages import TargetState
from fwguide.paths.base import errors_from_block, uav_columns
from fwguide.tracking.intercept import collision_course_at

CENTRE_FLOOR_FRACTION = 1e-3
DIFFERENCE_STEP_RAD = 1e-4


def feasible_thesis(target_speed_mps: ArrayLike, airspeed_mps: ArrayLike, radius_m: np.ndarray | float,
                    turn_radius_m: np.ndarray | float) -> np.ndarray | np.bool_:
    """THESIS (3.31)–(3.32) as printed: v_t ≤ v_u·(R − r)/r and v_u > v_t."""
    v_t, v_u = np.asarray(target_speed_mps, dtype=float), np.asarray(airspeed_mps, dtype=float)
    return (v_t <= v_u * (radius_m - turn_radius_m) / turn_radius_m) & (v_u > v_t)


@njit
def feasible_exact_at(target_speed_mps: float, airspeed_mps: float, radius_m: float, turn_radius_m: float) -> bool:
    """ρ < 1 and R ≥ r·(1 + ρ)², ρ = (target speed relative to the air)/airspeed."""
    rho = target_speed_mps / airspeed_mps
    widened = 1.0 + rho
    return rho < 1.0 and radius_m >= turn_radius_m * (widened * widened)


def feasible_exact(target_speed_mps: ArrayLike, airspeed_mps: ArrayLike, radius_m: ArrayLike,
                   turn_radius_m: ArrayLike) -> np.ndarray | np.bool_:
    """`feasible_exact_at` of each value."""
    return np.asarray(elementwise(feasible_exact_at, target_speed_mps, airspeed_mps, radius_m, turn_radius_m))


def required_turn_rate_ratio(rho: ArrayLike, radius_over_r: ArrayLike, bearing_rad: ArrayLike) -> np.ndarray | float:
    """χ̇·r/v_a needed to hold the circle at bearing θ from the target's course (1 = the limit)."""
    rho = np.asarray(rho, dtype=float)
    s = np.sqrt(np.maximum(1.0 - (rho * np.cos(bearing_rad)) ** 2, 1e-300))
    return (rho * np.sin(bearing_rad) + s) ** 2 / s / np.asarray(radius_over_r, dtype=float)


@njit
def desired_course_at(n_hat_n: float, n_hat_e: float, u_n: float, u_e: float, wind_n: float, wind_e: float,
                      airspeed: float, lam: float) -> tuple[float, bool]:
    """χ_p and whether the point is holdable, for unit radial n̂ and relative-air target velocity u
    (THESIS (3.33)): the air velocity a = u + μ·τ̂ along the circle's tangent τ̂ = λ·(−n̂_e, n̂_n)
    with |a| = v_a; where |u·n̂| > v_a no μ exists and a points along ±n̂ at full airspeed."""
    tau_n, tau_e = -lam * n_hat_e, lam * n_hat_n
    u_tau = u_n * tau_n + u_e * tau_e
    u_norm = u_n * n_hat_n + u_e * n_hat_e
    discriminant = airspeed * airspeed - u_norm * u_norm
    holdable = discriminant >= 0.0
    mu = -u_tau + math.sqrt(maximum(discriminant, 0.0))
    if holdable:
        a_n, a_e = u_n + mu * tau_n, u_e + mu * tau_e
    else:
        a_n, a_e = airspeed * sign(u_norm) * n_hat_n, airspeed * sign(u_norm) * n_hat_e
    return math.atan2(a_e + wind_e, a_n + wind_n), holdable


@njit
def _desired_courses(columns: np.ndarray, course: np.ndarray, holdable: np.ndarray) -> None:
    """`desired_course_at` of each column of (n̂_n, n̂_e, u_n, u_e, w_n, w_e, v_a, λ)."""
    for i in range(course.size):
        course[i], holdable[i] = desired_course_at(columns[0, i], columns[1, i], columns[2, i], columns[3, i],
                                                   columns[4, i], columns[5, i], columns[6, i], columns[7, i])


def desired_course(n_hat_n: np.ndarray, n_hat_e: np.ndarray, u_n: np.ndarray, u_e: np.ndarray,
                   wind_n: np.ndarray | float, wind_e: np.ndarray | float, airspeed: np.ndarray | float,
                   lam: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
    """χ_p and whether the point is holdable, for unit radial n̂ and relative-air target velocity u
    (`desired_course_at` per UAV; arrays broadcast together)."""
    arguments = (n_hat_n, n_hat_e, u_n, u_e, wind_n, wind_e, airspeed, lam)
    shape, columns = uav_columns(*arguments)
    course, holdable = np.empty(columns.shape[1]), np.empty(columns.shape[1], dtype=bool)
    _desired_courses(columns, course, holdable)
    return course.reshape(shape), holdable.reshape(shape)


@njit
def loiter_errors_at(radius: float, lam: float, intercept_beyond_m: float, north_m: float, east_m: float,
                     ground_north_mps: float, ground_east_mps: float, target_north_m: float, target_east_m: float,
                     target_north_mps: float, target_east_mps: float, target_turn_rate_rps: float,
                     airspeed_mps: float, wind_north_mps: float, wind_east_mps: float, errors: np.ndarray,
                     i: int) -> None:
    """Column i of an ERROR_ROWS block: the errors to the circle of `radius` about the target,
    direction λ (`LoiterGeometry.errors`; `intercept_beyond_m` NaN: never the collision course)."""
    d_n, d_e = north_m - target_north_m, east_m - target_east_m
    distance = math.hypot(d_n, d_e)
    cross_track = lam * (radius - distance)
    floor = CENTRE_FLOOR_FRACTION * radius
    if distance < floor:  # at the centre: as if just north of it
        d_n, d_e, distance = floor, 0.0, floor
    n_n, n_e = d_n / distance, d_e / distance
    u_n, u_e = target_north_mps - wind_north_mps, target_east_mps - wind_east_mps
    chi_p = desired_course_at(n_n, n_e, u_n, u_e, wind_north_mps, wind_east_mps, airspeed_mps, lam)[0]
    rel_n, rel_e = ground_north_mps - target_north_mps, ground_east_mps - target_east_mps
    bearing_rate = (d_n * rel_e - d_e * rel_n) / (distance * distance)
    # dχ_p/dθ by central differences over the bearing (and over the target's course when it turns)
    h = DIFFERENCE_STEP_RAD
    c, s = math.cos(h), math.sin(h)
    plus = desired_course_at(n_n * c - n_e * s, n_n * s + n_e * c, u_n, u_e, wind_north_mps, wind_east_mps,
                             airspeed_mps, lam)[0]
    minus = desired_course_at(n_n * c + n_e * s, -n_n * s + n_e * c, u_n, u_e, wind_north_mps, wind_east_mps,
                              airspeed_mps, lam)[0]
    course_rate = wrap(plus - minus) / (2.0 * h) * bearing_rate
    if target_turn_rate_rps != 0.0:
        up = desired_course_at(n_n, n_e, u_n * c - u_e * s, u_n * s + u_e * c, wind_north_mps, wind_east_mps,
                               airspeed_mps, lam)[0]
        down = desired_course_at(n_n, n_e, u_n * c + u_e * s, -u_n * s + u_e * c, wind_north_mps, wind_east_mps,
                                 airspeed_mps, lam)[0]
        course_rate = course_rate + wrap(up - down) / (2.0 * h) * target_turn_rate_rps
    course = math.atan2(ground_east_mps, ground_north_mps)
    course_error = wrap(course - chi_p)
    speed = math.hypot(ground_north_mps, ground_east_mps)
    cross_track_rate = -lam * (d_n * rel_n + d_e * rel_e) / distance
    curvature = lam / radius
    # What a fixed circle of this radius would turn at, κ·v_g cos χ_e/(1 − κ·y_e) = λ·v_g cos χ_e/d:
    # the rest of χ̇_p is the circle's own motion (a law without χ̇_p feed-forward, L1, adds it).
    moving_rate = course_rate - lam * speed * math.cos(course_error) / distance
    if distance > intercept_beyond_m:  # far out: the collision course to the target instead
        chi_p = collision_course_at(-d_n, -d_e, target_north_mps, target_east_mps, airspeed_mps, wind_north_mps,
                                    wind_east_mps)
        course_error = wrap(course - chi_p)
        cross_track = cross_track_rate = course_rate = moving_rate = curvature = 0.0
    errors[CROSS_TRACK, i] = cross_track
    errors[CROSS_TRACK_RATE, i] = cross_track_rate
    errors[ALONG_PATH_SPEED, i] = speed * math.cos(course_error)
    errors[COURSE_ERROR, i] = course_error
    errors[PATH_COURSE, i] = chi_p
    errors[CURVATURE, i] = curvature
    errors[PATH_COURSE_RATE, i] = course_rate
    errors[MOVING_PATH_RATE, i] = moving_rate
    errors[ALONG_TRACK, i] = math.atan2(d_e, d_n) * (lam * radius)
    errors[ALONG_TRACK_ERROR, i] = 0.0


@njit
def _loiter_errors(c: np.ndarray, errors: np.ndarray) -> None:
    """`loiter_errors_at` of each column of c, rows in `loiter_errors_at`'s argument order."""
    for i in range(c.shape[1]):
        loiter_errors_at(c[0, i], c[1, i], c[2, i], c[3, i], c[4, i], c[5, i], c[6, i], c[7, i], c[8, i], c[9, i],
                         c[10, i], c[11, i], c[12, i], c[13, i], c[14, i], errors, i)


@dataclass(frozen=True)
class LoiterGeometry:
    """Circle of `radius_m` (scalar or (N,)) about the target; direction +1 cw, −1 ccw."""

    radius_m: float | np.ndarray
    direction: int | np.ndarray = 1
    intercept_beyond_m: float | np.ndarray | None = None
    """Beyond this distance from the target, fly the collision course to it instead (the air
    velocity u + μ·(−n̂) whose velocity relative to the target points straight at it: the
    fastest closing; the circle's field there would pursue the target)."""

    def errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
               ground_east_mps: np.ndarray, target: TargetState, airspeed_mps: np.ndarray | float,
               wind_north_mps: np.ndarray | float = 0.0, wind_east_mps: np.ndarray | float = 0.0) -> PathErrors:
        beyond = math.nan if self.intercept_beyond_m is None else self.intercept_beyond_m
        arguments = (self.radius_m, self.direction, beyond, north_m, east_m, ground_north_mps, ground_east_mps,
                     target.north_m, target.east_m, target.north_mps, target.east_mps, target.turn_rate_rps,
                     airspeed_mps, wind_north_mps, wind_east_mps)
        shape, columns = uav_columns(*arguments)
        block = np.empty((len(ERROR_ROWS), columns.shape[1]))
        _loiter_errors(columns, block)
        return errors_from_block(block, shape, along_track_error_m=0.0)


def relative_period_s(speed_ratio: float, radius_m: float, airspeed_mps: float, samples: int = 4096) -> float:
    """Time for one revolution around the target, ∮ R dθ/μ(θ) with μ the relative speed along the
    circle (where holdable; inf if some bearing cannot be held)."""
    rho = float(speed_ratio)
    theta = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    # target along +x, clockwise circulation: τ = (sin θ, −cos θ) for n = (cos θ, sin θ)
    u_tau = rho * np.sin(theta)
    u_norm = rho * np.cos(theta)
    discriminant = 1.0 - u_norm**2
    if np.any(discriminant < 0.0):
        return float("inf")
    mu = (-u_tau + np.sqrt(discriminant)) * airspeed_mps
    return float(np.sum(radius_m / mu) * (2.0 * np.pi / samples))
