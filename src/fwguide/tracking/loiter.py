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

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fwguide.frames import wrap_angle
from fwguide.messages import PathErrors
from fwguide.messages import TargetState
from fwguide.tracking.intercept import collision_course

CENTRE_FLOOR_FRACTION = 1e-3
DIFFERENCE_STEP_RAD = 1e-4


def feasible_thesis(target_speed_mps: ArrayLike, airspeed_mps: ArrayLike, radius_m: np.ndarray | float,
                    turn_radius_m: np.ndarray | float) -> np.ndarray | np.bool_:
    """THESIS (3.31)–(3.32) as printed: v_t ≤ v_u·(R − r)/r and v_u > v_t."""
    v_t, v_u = np.asarray(target_speed_mps, dtype=float), np.asarray(airspeed_mps, dtype=float)
    return (v_t <= v_u * (radius_m - turn_radius_m) / turn_radius_m) & (v_u > v_t)


def feasible_exact(target_speed_mps: ArrayLike, airspeed_mps: ArrayLike, radius_m: ArrayLike,
                   turn_radius_m: ArrayLike) -> np.ndarray | np.bool_:
    """ρ < 1 and R ≥ r·(1 + ρ)², ρ = (target speed relative to the air)/airspeed."""
    rho = np.asarray(target_speed_mps, dtype=float) / np.asarray(airspeed_mps, dtype=float)
    return (rho < 1.0) & (np.asarray(radius_m) >= np.asarray(turn_radius_m) * (1.0 + rho) ** 2)


def required_turn_rate_ratio(rho: ArrayLike, radius_over_r: ArrayLike, bearing_rad: ArrayLike) -> np.ndarray | float:
    """χ̇·r/v_a needed to hold the circle at bearing θ from the target's course (1 = the limit)."""
    rho = np.asarray(rho, dtype=float)
    s = np.sqrt(np.maximum(1.0 - (rho * np.cos(bearing_rad)) ** 2, 1e-300))
    return (rho * np.sin(bearing_rad) + s) ** 2 / s / np.asarray(radius_over_r, dtype=float)


def desired_course(n_hat_n: np.ndarray, n_hat_e: np.ndarray, u_n: np.ndarray, u_e: np.ndarray,
                    wind_n: np.ndarray | float, wind_e: np.ndarray | float, airspeed: np.ndarray | float,
                    lam: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
    """χ_p and whether the point is holdable, for unit radial n̂ and relative-air target velocity u."""
    tau_n, tau_e = -lam * n_hat_e, lam * n_hat_n
    u_tau = u_n * tau_n + u_e * tau_e
    u_norm = u_n * n_hat_n + u_e * n_hat_e
    discriminant = airspeed * airspeed - u_norm * u_norm
    holdable = discriminant >= 0.0
    mu = -u_tau + np.sqrt(np.maximum(discriminant, 0.0))
    a_n = np.where(holdable, u_n + mu * tau_n, airspeed * np.sign(u_norm) * n_hat_n)
    a_e = np.where(holdable, u_e + mu * tau_e, airspeed * np.sign(u_norm) * n_hat_e)
    return np.arctan2(a_e + wind_e, a_n + wind_n), holdable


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
        lam = self.direction
        radius = np.asarray(self.radius_m, dtype=float)
        d_n = north_m - target.north_m
        d_e = east_m - target.east_m
        distance = np.hypot(d_n, d_e)
        cross_track = lam * (radius - distance)
        floor = CENTRE_FLOOR_FRACTION * radius
        near = distance < floor
        d_n = np.where(near, np.broadcast_to(floor, distance.shape), d_n)
        d_e = np.where(near, 0.0, d_e)
        distance = np.where(near, np.broadcast_to(floor, distance.shape), distance)
        n_n, n_e = d_n / distance, d_e / distance
        u_n = target.north_mps - wind_north_mps
        u_e = target.east_mps - wind_east_mps
        chi_p, _ = desired_course(n_n, n_e, u_n, u_e, wind_north_mps, wind_east_mps, airspeed_mps, lam)
        rel_n = ground_north_mps - target.north_mps
        rel_e = ground_east_mps - target.east_mps
        bearing_rate = (d_n * rel_e - d_e * rel_n) / (distance * distance)
        h = DIFFERENCE_STEP_RAD
        c, s = np.cos(h), np.sin(h)
        plus, _ = desired_course(n_n * c - n_e * s, n_n * s + n_e * c, u_n, u_e, wind_north_mps, wind_east_mps,
                                  airspeed_mps, lam)
        minus, _ = desired_course(n_n * c + n_e * s, -n_n * s + n_e * c, u_n, u_e, wind_north_mps, wind_east_mps,
                                   airspeed_mps, lam)
        d_chi_d_bearing = wrap_angle(plus - minus) / (2.0 * h)
        course_rate = d_chi_d_bearing * bearing_rate
        if np.any(target.turn_rate_rps != 0.0):
            up, _ = desired_course(n_n, n_e, u_n * c - u_e * s, u_n * s + u_e * c, wind_north_mps, wind_east_mps,
                                    airspeed_mps, lam)
            down, _ = desired_course(n_n, n_e, u_n * c + u_e * s, -u_n * s + u_e * c, wind_north_mps,
                                      wind_east_mps, airspeed_mps, lam)
            course_rate = course_rate + wrap_angle(up - down) / (2.0 * h) * target.turn_rate_rps
        course = np.arctan2(ground_east_mps, ground_north_mps)
        course_error = wrap_angle(course - chi_p)
        speed = np.hypot(ground_north_mps, ground_east_mps)
        cross_track_rate = -lam * (d_n * rel_n + d_e * rel_e) / distance
        curvature = lam / radius
        # What a fixed circle of this radius would turn at, κ·v_g cos χ_e/(1 − κ·y_e) = λ·v_g cos χ_e/d:
        # the rest of χ̇_p is the circle's own motion (a law without χ̇_p feed-forward, L1, adds it).
        moving_rate = course_rate - lam * speed * np.cos(course_error) / distance
        if self.intercept_beyond_m is not None:
            far = distance > self.intercept_beyond_m
            if np.any(far):
                intercept = collision_course(-d_n, -d_e, target.north_mps, target.east_mps, airspeed_mps,
                                             wind_north_mps, wind_east_mps)
                chi_p = np.where(far, intercept, chi_p)
                course_error = wrap_angle(course - chi_p)
                cross_track = np.where(far, 0.0, cross_track)
                cross_track_rate = np.where(far, 0.0, cross_track_rate)
                course_rate = np.where(far, 0.0, course_rate)
                moving_rate = np.where(far, 0.0, moving_rate)
                curvature = np.where(far, 0.0, curvature)
        return PathErrors(
            cross_track_m=cross_track,
            cross_track_rate_mps=cross_track_rate,
            along_path_speed_mps=speed * np.cos(course_error),
            course_error_rad=course_error,
            path_course_rad=chi_p,
            curvature_1pm=curvature,
            path_course_rate_rps=course_rate,
            moving_path_rate_rps=moving_rate,
            along_track_m=np.arctan2(d_e, d_n) * (lam * radius),
        )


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
