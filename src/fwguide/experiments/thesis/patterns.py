"""The best constant-airspeed tracking pattern, by direct optimisation (ideal kinematics).

A periodic ground path at speed v_u with curvature κ(s) ∈ [−1/r, 1/r], piecewise constant on K
equal segments of one period of length L, seen from a target moving straight at ρ·v_u. Closure:
the UAV advances ρL along the track and 0 across it per period, and its heading turns by 0
(non-winding) or 2π (one loop around the target). Objective: max |R − R̄|/R_d with R̄ = R_d — the
measure of Table 1. Solved with SLSQP in epigraph form (variables κ, L, the pattern's offset from
the target, t), from the weave (non-winding) or from a circle (winding) and seeded random starts;
units r = v_u = 1. The optimum is the best any flown pattern of that family can do, so it tells
whether a "better convoy" than the weave exists under the same constraints.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from fwguide.tracking.weave import chord_angle_exact

SEGMENTS = 48
SAMPLES_PER_SEGMENT = 8


@dataclass(frozen=True)
class PatternOptimum:
    deviation: float
    period_length_r: float
    curvature: np.ndarray
    converged: bool
    start_along_r: float = 0.0
    """The UAV's start relative to the target, along and across its track, in r."""
    start_across_r: float = 0.0
    winding: bool = False


def integrate_curvature(curvature: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Headings and positions at the ends of steps of constant curvature, integrated exactly
    (each step an arc: chord = step·sinc(κ·step/2) along the mid-step heading), from heading 0 at
    the origin."""
    turn = curvature * step
    heading = np.cumsum(turn)
    middle = heading - 0.5 * turn
    chord = step * np.sinc(0.5 * turn / np.pi)
    return heading, np.cumsum(chord * np.cos(middle)), np.cumsum(chord * np.sin(middle))


def _relative(x: np.ndarray, rho: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    k = np.repeat(x[:SEGMENTS], SAMPLES_PER_SEGMENT)
    ds = x[SEGMENTS] / k.size
    _, along, across = integrate_curvature(k, ds)
    s = np.arange(1, k.size + 1) * ds
    return along, across, x[SEGMENTS + 1] + along - rho * s, x[SEGMENTS + 2] + across


def optimise_pattern(speed_ratio: float, standoff_over_r: float, winding: bool, start: np.ndarray,
                     max_iterations: int = 500) -> PatternOptimum:
    rho, c = float(speed_ratio), float(standoff_over_r)
    turn = 2.0 * math.pi if winding else 0.0

    def distance(x: np.ndarray) -> np.ndarray:
        _, _, px, py = _relative(x, rho)
        return np.hypot(px, py)

    def deviation(x: np.ndarray) -> float:
        r = distance(x)
        return float(np.max(np.abs(r - r.mean())) / c)

    closure = [
        lambda x: _relative(x, rho)[0][-1] - rho * x[SEGMENTS],
        lambda x: _relative(x, rho)[1][-1],
        lambda x: np.sum(x[:SEGMENTS]) * x[SEGMENTS] / SEGMENTS - turn,
        lambda x: np.mean(distance(x)) - c,
    ]
    constraints = [{"type": "eq", "fun": (lambda f: lambda y: f(y[:-1]))(f)} for f in closure]
    constraints.append({"type": "ineq", "fun": lambda y: y[-1] * c - np.abs(distance(y[:-1]) - distance(y[:-1]).mean())})
    bounds = [(-1.0, 1.0)] * SEGMENTS + [(2.0 * math.pi if winding else 0.5, 80.0), (-10 * c, 10 * c), (-10 * c, 10 * c),
                                         (0.0, 5.0)]
    y0 = np.concatenate([start, [deviation(start)]])
    result = minimize(lambda y: y[-1], y0, method="SLSQP", bounds=bounds, constraints=constraints,
                      options={"maxiter": max_iterations, "ftol": 1e-10})
    x = result.x[:-1]
    converged = bool(result.success and all(abs(f(x)) < 1e-6 for f in closure))
    return PatternOptimum(deviation(x), float(x[SEGMENTS]), x[:SEGMENTS].copy(), converged,
                          float(x[SEGMENTS + 1]), float(x[SEGMENTS + 2]), winding)


def weave_start(speed_ratio: float, standoff_over_r: float) -> np.ndarray:
    alpha = chord_angle_exact(speed_ratio)
    quarter = SEGMENTS // 4
    profile = np.concatenate([np.ones(quarter), -np.ones(2 * quarter), np.ones(SEGMENTS - 3 * quarter)])
    return np.concatenate([profile, [4.0 * alpha, -standoff_over_r, 0.0]])


def best_patterns(speed_ratio: float, standoff_over_r: float, restarts: int = 2, seed: int = 0,
                  families: Sequence[str] = ("non_winding", "winding")) -> dict[str, PatternOptimum | None]:
    """{"non_winding": PatternOptimum | None, "winding": ...}: the best converged optimum of each
    family over the structured start and seeded random starts."""
    rng = np.random.default_rng([seed, int(speed_ratio * 1000), int(standoff_over_r * 1000)])
    c = standoff_over_r
    starts_flat = [weave_start(speed_ratio, c)]
    starts_flat += [np.concatenate([rng.uniform(-1, 1, SEGMENTS), [L, -c * rng.uniform(0.5, 1.0), c * rng.uniform(-0.7, 0.7)]])
                    for L in (8.0, 16.0)[:restarts]]
    loop = 2.0 * math.pi * c
    factors = (1.0, 1.5, 1.25, 2.0, 1.1, 1.75)[:max(restarts, 1)]
    starts_wind = [np.concatenate([np.clip(2 * math.pi / (loop * f) + 0.3 * rng.standard_normal(SEGMENTS), -1, 1),
                                   [loop * f, 0.0, 0.0]]) for f in factors]
    out = {}
    for name, winding, starts in (("non_winding", False, starts_flat), ("winding", True, starts_wind)):
        if name not in families:
            continue
        found = [optimise_pattern(speed_ratio, c, winding, s) for s in starts]
        good = [f for f in found if f.converged]
        out[name] = min(good, key=lambda f: f.deviation, default=None)
    return out
