"""The built-in curves of `[path] type = "curve"` and waypoint missions, as SampledCurves.

Every shape is centred on (north, east) and flown clockwise seen from above unless
`direction = "ccw"` (which reverses the parameter). Derivatives are analytic.

ellipse              n = a·cos θ, e = b·sin θ
lemniscate           Bernoulli's figure-eight, n = A·cos θ/(1 + sin²θ), e = A·sin θ·cos θ/(1 + sin²θ)
spiral               Archimedean, r = R₀ + g·θ/2π for θ ∈ [0, 2π·turns] (open)
varying-radius-loop  r(θ) = R₀·(1 + a·sin kθ), the thesis's "circuit with changing radius" (§6,
                     reading: x = r cos θ, y = r sin θ with r varying sinusoidally around the loop)
spline               a C² cubic spline through the points, parametrised by chord length, periodic
                     when closed
waypoints            straight legs joined by circular fillets of the turn radius, tangent to both
                     legs (the path turns before the waypoint and does not pass through it), or
                     Dubins turns where a fillet does not fit (paths.route_plan)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from fwguide.paths.curve import SAMPLE_SPACING_M, SampledCurve, sampled
from fwguide.paths.route_plan import MAX_CURVE_SAMPLES, RoutePoint, plan_route

DENSE = 20001


def _spacing(length_m: float) -> float:
    return max(SAMPLE_SPACING_M, float(length_m) / MAX_CURVE_SAMPLES)


def _orient(theta: np.ndarray, n: np.ndarray, e: np.ndarray, dn: np.ndarray, de: np.ndarray, ddn: np.ndarray, dde: np.ndarray,
            cw: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    if cw:
        return theta, n, e, dn, de, ddn, dde
    # reverse the direction of travel: θ → −θ flips first derivatives, keeps second ones
    return theta, n, -e, dn, -de, ddn, -dde


def _polar(theta: np.ndarray, r: np.ndarray, dr: np.ndarray,
           ddr: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    c, s = np.cos(theta), np.sin(theta)
    n, e = r * c, r * s
    dn, de = dr * c - r * s, dr * s + r * c
    ddn = ddr * c - 2 * dr * s - r * c
    dde = ddr * s + 2 * dr * c - r * s
    return n, e, dn, de, ddn, dde


def _shift(curve: SampledCurve, north_m: float, east_m: float) -> SampledCurve:
    return SampledCurve(curve.arc_m, curve.north + north_m, curve.east + east_m, curve.course, curve.curvature,
                        curve.closed, curve.name)


def ellipse(north_m: float, east_m: float, semi_major_m: float, semi_minor_m: float, cw: bool = True) -> SampledCurve:
    theta = np.linspace(0.0, 2 * math.pi, DENSE)
    a, b = semi_major_m, semi_minor_m
    parts = (a * np.cos(theta), b * np.sin(theta), -a * np.sin(theta), b * np.cos(theta), -a * np.cos(theta), -b * np.sin(theta))
    return _shift(sampled(*_orient(theta, *parts, cw), True, "ellipse"), north_m, east_m)


def lemniscate(north_m: float, east_m: float, size_m: float, cw: bool = True) -> SampledCurve:
    theta = np.linspace(0.0, 2 * math.pi, DENSE)
    s, c = np.sin(theta), np.cos(theta)
    d = 1.0 + s * s
    n = size_m * c / d
    e = size_m * s * c / d
    # derivatives by the quotient rule
    dd = 2 * s * c
    dn = size_m * (-s * d - c * dd) / d**2
    de = size_m * ((c * c - s * s) * d - s * c * dd) / d**2
    # second derivatives numerically on the dense grid (the closed forms are long; error O(h²) ≈ 1e-7)
    ddn = np.gradient(dn, theta, edge_order=2)
    dde = np.gradient(de, theta, edge_order=2)
    return _shift(sampled(*_orient(theta, n, e, dn, de, ddn, dde, cw), True, "lemniscate"), north_m, east_m)


def spiral(north_m: float, east_m: float, radius_m: float, growth_m_per_turn: float, turns: float,
           cw: bool = True) -> SampledCurve:
    theta = np.linspace(0.0, 2 * math.pi * turns, max(DENSE, int(2000 * turns)))
    g = growth_m_per_turn / (2 * math.pi)
    parts = _polar(theta, radius_m + g * theta, np.full(theta.shape, g), np.zeros(theta.shape))
    return _shift(sampled(*_orient(theta, *parts, cw), False, "spiral"), north_m, east_m)


def varying_radius_loop(north_m: float, east_m: float, radius_m: float, amplitude: float, lobes: int,
                        cw: bool = True) -> SampledCurve:
    theta = np.linspace(0.0, 2 * math.pi, DENSE)
    r = radius_m * (1.0 + amplitude * np.sin(lobes * theta))
    dr = radius_m * amplitude * lobes * np.cos(lobes * theta)
    ddr = -radius_m * amplitude * lobes * lobes * np.sin(lobes * theta)
    parts = _polar(theta, r, dr, ddr)
    return _shift(sampled(*_orient(theta, *parts, cw), True, "varying-radius-loop"), north_m, east_m)


def spline(north_m: float, east_m: float, points_m: ArrayLike, closed: bool = True) -> SampledCurve:
    points = np.asarray(points_m, dtype=float)
    if closed and not np.allclose(points[0], points[-1]):
        points = np.vstack([points, points[:1]])
    chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    if np.any(np.diff(chord) <= 0.0):
        raise ValueError("spline points must be distinct, consecutive points apart")
    from scipy.interpolate import CubicSpline  # imported here: scipy costs every command's start

    fit = CubicSpline(chord, points, bc_type="periodic" if closed else "natural")
    t = np.linspace(0.0, chord[-1], max(DENSE, int(chord[-1] / _spacing(chord[-1])) + 1))
    p, d1, d2 = fit(t), fit(t, 1), fit(t, 2)
    curve = sampled(t, p[:, 0], p[:, 1], d1[:, 0], d1[:, 1], d2[:, 0], d2[:, 1], closed, "spline")
    return _shift(curve, north_m, east_m)


def waypoints(north_m: float, east_m: float, points_m: ArrayLike, turn_radius_m: float, loop: bool = False) -> SampledCurve:
    """Legs joined by flyable turns (paths.route_plan): a fillet, an arc of the turn radius
    tangent to both legs starting d = R·tan(|Δ|/2) before the corner (Δ the change of course),
    where it fits; else a Dubins turn back onto the next leg at its start."""
    pts = np.asarray(points_m, dtype=float) + np.array([north_m, east_m])
    return plan_route([RoutePoint(float(n), float(e)) for n, e in pts], turn_radius_m, loop).curve
