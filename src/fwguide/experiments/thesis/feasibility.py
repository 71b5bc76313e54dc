"""Loiter feasibility map: the printed condition (3.31)–(3.32), the exact one, and simulation.

Grid over (v_t/v_u, R/r); every cell is one UAV of one vectorised loiter run (kinematic plant,
20 m/s, 30° bank, ideal inner loop, the Dubins law with radius r = r_min) around a
constant-velocity target, starting on the circle behind it. "Held" in simulation: the largest
distance deviation over the settled half of the run is within `held_below` of R (default 0.1 %;
the law holds a flyable circle to ~1e-6).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fwguide.experiments.thesis.reference_tracking import AIRSPEED_MPS, fly_reference_cells, reference_radius_m
from fwguide.tracking.loiter import feasible_exact, feasible_thesis, relative_period_s

RATIOS = tuple(np.round(np.arange(0.1, 0.91, 0.1), 2))
RADII = (1.2, 1.5, 1.8, 2.0, 2.2, 2.5, 2.8, 3.2, 3.6, 4.0)


@dataclass(frozen=True)
class FeasibilityCell:
    vt_over_vu: float
    r_over_rmin: float
    simulated_deviation: float
    held: bool
    thesis: bool
    exact: bool


def feasibility_map(ratios: Sequence[float] = RATIOS, radii: Sequence[float] = RADII, duration_s: float | None = None,
                    dt_s: float = 0.05, held_below: float = 1e-3) -> list[FeasibilityCell]:
    """Default duration: the settled half covers the slowest cell's revolution around its
    target twice (a slow relative circulation reaches the critical bearing late)."""
    grid = [(float(rho), float(c)) for rho in ratios for c in radii]
    rho = np.array([g[0] for g in grid])
    c = np.array([g[1] for g in grid])
    count = rho.size
    r = reference_radius_m()
    if duration_s is None:
        periods = [relative_period_s(g[0], g[1] * r, AIRSPEED_MPS) for g in grid]
        duration_s = 4.0 * max(p for p in periods if np.isfinite(p)) + 60.0
    # On the circle behind the target, heading along the clockwise tangent there (west).
    result = fly_reference_cells("loiter", rho, c, -c * r, np.zeros(count), np.full(count, -math.pi / 2),
                                 duration_s=duration_s, dt_s=dt_s, record_every=int(round(duration_s / dt_s)))
    deviation = result.metrics["max_distance_deviation_fraction"]
    thesis = np.asarray(feasible_thesis(rho, 1.0, c, 1.0))  # (N,) in, (N,) out
    exact = np.asarray(feasible_exact(rho, 1.0, c, 1.0))
    return [FeasibilityCell(g[0], g[1], float(deviation[i]), bool(deviation[i] <= held_below), bool(thesis[i]),
                            bool(exact[i])) for i, g in enumerate(grid)]


def summary(cells: list[FeasibilityCell]) -> dict:
    total = len(cells)
    exact_wrong = [c for c in cells if c.exact != c.held]
    thesis_wrong = [c for c in cells if c.thesis != c.held]
    at_two = [c for c in cells if abs(c.r_over_rmin - 2.0) < 1e-9]
    return {
        "cells": total,
        "exact_agrees": total - len(exact_wrong),
        "thesis_agrees": total - len(thesis_wrong),
        "exact_disagreements": [(c.vt_over_vu, c.r_over_rmin, round(c.simulated_deviation, 4)) for c in exact_wrong],
        "thesis_disagreements": [(c.vt_over_vu, c.r_over_rmin, round(c.simulated_deviation, 4)) for c in thesis_wrong],
        "held_at_r_equal_2rmin": {c.vt_over_vu: c.held for c in at_two},
    }
