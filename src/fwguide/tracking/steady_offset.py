"""The steady offset of the geometric laws (carrot, nlgl, plos) on a loiter circle, predicted.

These laws steer at a point on the path and have no feed-forward of its curvature: on a circle
they settle on a concentric circle of their own, where the course rate their geometry commands
equals the rate the circle needs. The derivation (docs/laws/geometric.md, "Steady offset on a
circle"), quasi-static and in still air:

- A UAV at bearing θ from the target, at distance d, flying the loiter field's course χ_p(θ)
  (`loiter.desired_course`, THESIS (3.33)) keeps d: its velocity relative to the target is along
  the circle, at μ(θ) = −u·τ̂ + √(v_a² − (u·n̂)²). It then needs the course rate
  Ω(θ, d) = χ_p'(θ)·μ(θ)/d (a fixed circle, u = 0: Ω = v_a/d).
- Flying parallel to the circle (χ_e = 0) at y_e = R − d inside it (curvature κ = 1/R), each law
  commands a course rate of its own, c(y_e):
  carrot  c = k_χ·atan2(S_y(δ) − y_e, S_x(δ));
  plos    c = k₁·atan2(S_y(D) − y_e, S_x(D)) + k₂·atan2(S_y(Δ) − y_e, S_x(Δ));
  nlgl    c = 2·v·sin η/L₁, η = atan2(S_y(s*) − y_e, S_x(s*)), 1 − cos κs* = κ²(L₁² − y_e²)/(2(1 − κy_e));
  with S(s) = (sin κs/κ, (1 − cos κs)/κ) the path's point s ahead of the projection.
- c(y_e(θ)) = Ω(θ, R − y_e(θ)) at every bearing gives y_e(θ); the offset is the time mean of
  d − R over a revolution (dt = d·dθ/μ).

On a fixed circle this is the exact steady state. On a moving one it holds while the law follows
the changing Ω quickly against the revolution (carrot's and plos's course loops: within 3 % of the
flown mean at ρ = 0.3); nlgl's slower response (a forced swing of ±19 m at R = 155 m, ρ = 0.3)
shifts its flown mean 25 % beyond the prediction (tests/tracking/test_tracking_laws.py).
"""

from __future__ import annotations

import math

import numpy as np

from fwguide.guidance.base import GuidanceLaw
from fwguide.guidance.geometric import CarrotLaw, NonlinearGuidanceLaw, PursuitLineOfSightLaw
from fwguide.tracking.loiter import desired_course
from fwguide.tracking.weave import brentq


DIFFERENCE_STEP_RAD = 1e-5


def _bearing_to_point_ahead(cross_track_m: float, curvature_1pm: float, arc_m: float) -> float:
    angle = curvature_1pm * arc_m
    along = math.sin(angle) / curvature_1pm
    right = (1.0 - math.cos(angle)) / curvature_1pm
    return math.atan2(right - cross_track_m, along)


def parallel_course_rate(law: GuidanceLaw, cross_track_m: float, radius_m: float, speed_mps: float) -> float:
    """c(y_e): the course rate `law` (carrot, nlgl or plos) commands flying parallel to a circle
    of `radius_m` (clockwise) at `cross_track_m` inside it, rad/s (the module docstring)."""
    kappa = 1.0 / radius_m
    y = cross_track_m
    if isinstance(law, CarrotLaw):
        return law.course_gain_per_s * _bearing_to_point_ahead(y, kappa, law.lookahead_m)
    if isinstance(law, PursuitLineOfSightLaw):
        return (law.pursuit_gain_per_s * _bearing_to_point_ahead(y, kappa, law.pursuit_distance_m)
                + law.line_of_sight_gain_per_s * _bearing_to_point_ahead(y, kappa, law.line_of_sight_distance_m))
    if isinstance(law, NonlinearGuidanceLaw):
        reach = law.l1_distance_m
        half = kappa * kappa * (reach * reach - y * y) / (2.0 * (1.0 - kappa * y))
        if not 0.0 <= half <= 2.0:
            raise ValueError(f"nlgl: the L₁ circle ({reach:g} m) does not cut the circle from {y:g} m off it")
        arc = math.acos(1.0 - half) / kappa
        eta = min(max(_bearing_to_point_ahead(y, kappa, arc), -0.5 * math.pi), 0.5 * math.pi)
        return 2.0 * speed_mps * math.sin(eta) / reach
    raise ValueError(f"law {law.name!r}: the steady-offset prediction covers carrot, nlgl and plos")


def _field(bearing_rad: float, speed_ratio: float, airspeed_mps: float) -> tuple[float, float]:
    """(χ_p, μ) of the clockwise loiter field at bearing θ, target moving north at ρ·v_a, still air."""
    n_n, n_e = math.cos(bearing_rad), math.sin(bearing_rad)
    u_n = speed_ratio * airspeed_mps
    course, _ = desired_course(np.array(n_n), np.array(n_e), np.array(u_n), np.array(0.0), 0.0, 0.0, airspeed_mps, 1)
    tau_n = -n_e  # clockwise tangent (−n_e, n_n)
    mu = -u_n * tau_n + math.sqrt(max(airspeed_mps ** 2 - (u_n * n_n) ** 2, 0.0))
    return float(course), mu


def predicted_loiter_offset_m(law: GuidanceLaw, standoff_m: float, airspeed_mps: float, speed_ratio: float = 0.0,
                              samples: int = 720) -> float:
    """The time-mean distance minus R_d of `law` (carrot, nlgl or plos) on a loiter circle of
    `standoff_m` about a target at ρ = `speed_ratio`·v_a, still air (negative: inside). ValueError
    where the balance has no solution (the law cannot hold a concentric circle there)."""
    if not 0.0 <= speed_ratio < 1.0:
        raise ValueError(f"speed_ratio = {speed_ratio!r}: the prediction needs 0 ≤ ρ < 1")
    radius = float(standoff_m)
    limit = radius
    if isinstance(law, NonlinearGuidanceLaw):
        limit = min(limit, law.l1_distance_m)
    low, high = -0.999 * limit, 0.999 * limit
    total_distance = total_time = 0.0
    h = DIFFERENCE_STEP_RAD
    for bearing in np.linspace(0.0, 2.0 * math.pi, samples, endpoint=False):
        _, mu = _field(bearing, speed_ratio, airspeed_mps)
        turn = math.remainder(_field(bearing + h, speed_ratio, airspeed_mps)[0]
                              - _field(bearing - h, speed_ratio, airspeed_mps)[0], 2.0 * math.pi) / (2.0 * h)

        def balance(y: float, turn: float = turn, mu: float = mu) -> float:
            return parallel_course_rate(law, y, radius, airspeed_mps) - turn * mu / (radius - y)

        if balance(low) * balance(high) > 0.0:
            raise ValueError(f"law {law.name!r} holds no concentric circle near R = {radius:g} m at bearing "
                             f"{math.degrees(bearing):.0f}°")
        y = brentq(balance, low, high, xtol=1e-9)
        distance = radius - y
        weight = distance / mu
        total_distance += distance * weight
        total_time += weight
    return total_distance / total_time - radius
