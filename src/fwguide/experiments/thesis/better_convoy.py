"""The better convoy, flown: optimised constant-airspeed patterns against the thesis's weave.

A pattern (`patterns.optimise_pattern`: periodic, piecewise-constant curvature within ±1/r, at
the cruise airspeed) is designed for a target moving straight at ρ·v_u; for such a target it is a
fixed ground path (the period's shape repeated, each copy ρ·L further along the track). The UAV
starts on it, at the pattern's offset from the target, and follows it with the same Dubins law as
the convoy on the same kinematic plant (reference_tracking: 20 m/s, 30° bank limit, ideal inner
loop), in the Serret–Frenet frame so the virtual point never jumps between the pattern's loops.
The measure is Table 1's: max |R − R̄|/R_d over the second half of the run, R̄ the mean distance.

`better` per cell is the best flown value of three candidates — the thesis's weave flown by
convoy mode (`ours`), loiter mode commanded at an adapted radius R_c ≤ R_d (a winding pattern that
is blown outwards where the circle is not flyable; R_c brings its mean back to R_d) and the best
optimised winding pattern — with the candidate's name, so a cell where nothing beats the weave
says so. Non-winding optima are no candidate: they differ from the weave
by ≤ 0.008 on ideal kinematics (docs/results/convoy_patterns.md) and, being max-rate arcs with no
bank margin left for feedback, cannot be followed as a path (flown at (0.6, 1.4) the UAV falls
behind its phase: mean distance +218 %). Convoy mode flies the weave's reversals as line switches
and keeps its phase with the adaptive law, so the weave is the non-winding candidate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fwguide.experiments.thesis.patterns import PatternOptimum, best_patterns, integrate_curvature
from fwguide.experiments.thesis.reference_tracking import AIRSPEED_MPS, BANK_LIMIT_RAD, fly_reference_cells, reference_radius_m
from fwguide.guidance.smc import DubinsSMC
from fwguide.paths.curve import SampledCurve
from fwguide.paths.error_frames import SerretFrenetFrame
from fwguide.plants import KinematicPlant
from fwguide.build import FlightSetup, fly_setup
from fwguide.compiled import worker_context

PATH_SPACING_M = 0.5
MIN_PERIODS = 20
MIN_DURATION_S = 300.0


@dataclass(frozen=True)
class FlownPattern:
    deviation: float
    """max |R − R̄|/R_d over the settled half."""
    mean_distance_error_fraction: float
    ideal_deviation: float
    """The optimiser's value on ideal kinematics."""
    period_s: float
    winding: bool


def pattern_path(optimum: PatternOptimum, radius_m: float, periods: int) -> SampledCurve:
    """The ground path of `periods` repetitions of the pattern, starting at the UAV's start
    (target at the origin, moving north), heading north."""
    steps_per_segment = max(1, int(math.ceil(optimum.period_length_r * radius_m / optimum.curvature.size
                                             / PATH_SPACING_M)))
    step = optimum.period_length_r * radius_m / (optimum.curvature.size * steps_per_segment)
    curvature = np.tile(np.repeat(optimum.curvature / radius_m, steps_per_segment), periods)
    heading, north, east = integrate_curvature(curvature, step)
    arc = np.arange(curvature.size + 1) * step
    return SampledCurve(arc, optimum.start_along_r * radius_m + np.concatenate([[0.0], north]),
                        optimum.start_across_r * radius_m + np.concatenate([[0.0], east]),
                        np.concatenate([[0.0], heading]), np.concatenate([curvature[:1], curvature]),
                        closed=False, name="pattern")


def fly_pattern(optimum: PatternOptimum, speed_ratio: float, standoff_over_r: float, dt_s: float = 0.05) -> FlownPattern:
    """Fly one optimised pattern after a target moving north at speed_ratio·v_u from the origin."""
    r = reference_radius_m()
    period_s = optimum.period_length_r * r / AIRSPEED_MPS
    duration = max(MIN_DURATION_S, MIN_PERIODS * period_s)
    periods = int(math.ceil(duration / period_s)) + 2
    path = SerretFrenetFrame(pattern_path(optimum, r, periods))
    plant = KinematicPlant(AIRSPEED_MPS, BANK_LIMIT_RAD)
    start = plant.initial_state(optimum.start_along_r * r, optimum.start_across_r * r, 0.0)
    result = fly_setup(FlightSetup.of(plant, path, DubinsSMC(dubins_radius_m=r), start, duration_s=duration, dt_s=dt_s))
    trace = result.trace
    assert trace is not None  # recorded: fly_setup records by default
    time_s = trace.time_s
    target_north = speed_ratio * AIRSPEED_MPS * time_s
    distance = np.hypot(trace["north_m"][:, 0] - target_north, trace["east_m"][:, 0])
    settled = distance[time_s >= 0.5 * duration]
    standoff = standoff_over_r * r
    mean = float(settled.mean())
    return FlownPattern(float(np.max(np.abs(settled - mean)) / standoff), (mean - standoff) / standoff,
                        optimum.deviation, period_s, optimum.winding)


@dataclass(frozen=True)
class BetterCell:
    vt_over_vu: float
    rd_over_r: float
    better: float
    better_pattern: str
    """"weave" (nothing beat the thesis's pattern flown by convoy mode), "loiter-<R_c/R_d>" (loiter
    at a commanded radius R_c) or "winding" (the optimised winding pattern)."""
    better_mean_error_fraction: float
    loiter: float
    """The best adapted-radius loiter (NaN where none kept the mean within 2 %)."""
    winding_ideal: float
    """The best winding pattern on ideal kinematics (NaN where none was tried or converged)."""
    winding_flown: float


MEAN_ERROR_ALLOWED = 0.02
"""A candidate counts only if it keeps its mean distance within 2 % of R_d, as convoy mode does."""
LOITER_RADIUS_FRACTIONS = np.round(np.arange(0.80, 1.001, 0.02), 2)
WINDING_FROM_FRACTION = 0.6
"""Optimised winding patterns are tried from R_d ≥ 0.6·r(1 + ρ)² (0.6 of the loiter limit): below
it every optimum found is worse than the weave (docs/results/convoy_patterns.md)."""


def winding_worth_trying(speed_ratio: float, standoff_over_r: float) -> bool:
    return standoff_over_r >= WINDING_FROM_FRACTION * (1.0 + speed_ratio) ** 2


def adapted_loiter(ratios: ArrayLike, standoffs_over_r: ArrayLike,
                   duration_s: float = 900.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Loiter mode commanded at R_c = f·R_d for every f of LOITER_RADIUS_FRACTIONS (one vectorised
    run): where the circle of R_d is not flyable the UAV is blown outwards on the downwind side, and
    a smaller command brings the mean back to R_d. Returns per cell (deviation, mean error, f) of
    the best f whose mean stays within MEAN_ERROR_ALLOWED (NaN, NaN, NaN if none)."""
    ratios = np.asarray(ratios, dtype=float)
    standoffs = np.asarray(standoffs_over_r, dtype=float)
    fractions = LOITER_RADIUS_FRACTIONS
    rho = np.repeat(ratios, fractions.size)
    rd = np.repeat(standoffs, fractions.size)
    f = np.tile(fractions, ratios.size)
    r = reference_radius_m()
    result = fly_reference_cells("loiter", rho, rd * f, -rd * r, np.zeros(rho.size), np.zeros(rho.size),
                                 duration_s=duration_s, record_every=10)
    settled = result.trace["distance_m"][result.time_s >= 0.5 * duration_s]
    mean = settled.mean(axis=0)
    deviation = (np.max(np.abs(settled - mean), axis=0) / (rd * r)).reshape(ratios.size, fractions.size)
    error = ((mean - rd * r) / (rd * r)).reshape(ratios.size, fractions.size)
    score = np.where(np.abs(error) < MEAN_ERROR_ALLOWED, deviation, np.inf)
    best = np.argmin(score, axis=1)
    rows = np.arange(ratios.size)
    found = np.isfinite(score[rows, best])
    return (np.where(found, deviation[rows, best], np.nan), np.where(found, error[rows, best], np.nan),
            np.where(found, fractions[best], np.nan))


def _fly_best_winding(task: tuple[float, float, int]) -> FlownPattern | None:
    rho, c, restarts = task
    optimum = best_patterns(rho, c, restarts=restarts, families=("winding",))["winding"]
    return None if optimum is None else fly_pattern(optimum, rho, c)


def pattern_pool(workers: int) -> ProcessPoolExecutor:
    """The worker pool of the pattern optimisation, its workers started by `compiled.worker_context`
    (not forked: the parent has flown the convoy grid's parallel kernels by then)."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=worker_context())


def better_cells(grid: Sequence[tuple[float, float]], weave_deviation: Sequence[float] | np.ndarray,
                 weave_mean_error: Sequence[float] | np.ndarray, restarts: int = 2, workers: int = 2,
                 duration_s: float = 900.0) -> list[BetterCell]:
    """Per (ρ, R_d/r) cell of `grid`: the best flown candidate — the weave (`weave_deviation`,
    `weave_mean_error`, from the convoy simulation), the adapted-radius loiter and, with
    `restarts` > 0, the best optimised winding pattern (optimised in `workers` processes)."""
    ratios = [float(g[0]) for g in grid]
    standoffs = [float(g[1]) for g in grid]
    loiter, loiter_error, loiter_fraction = adapted_loiter(ratios, standoffs, duration_s)
    tasks = [(rho, c, restarts) for rho, c in zip(ratios, standoffs) if restarts > 0 and winding_worth_trying(rho, c)]
    if workers > 1 and len(tasks) > 1:
        with pattern_pool(workers) as pool:
            flown = dict(zip([t[:2] for t in tasks], pool.map(_fly_best_winding, tasks)))
    else:
        flown = {t[:2]: _fly_best_winding(t) for t in tasks}
    cells = []
    for i, (rho, c) in enumerate(zip(ratios, standoffs)):
        candidates = [("weave", float(weave_deviation[i]), float(weave_mean_error[i]))]
        if np.isfinite(loiter[i]):
            candidates.append((f"loiter-{loiter_fraction[i]:.2f}", float(loiter[i]), float(loiter_error[i])))
        pattern = flown.get((rho, c))
        if pattern is not None and abs(pattern.mean_distance_error_fraction) < MEAN_ERROR_ALLOWED:
            candidates.append(("winding", pattern.deviation, pattern.mean_distance_error_fraction))
        choice, value, error = min(candidates, key=lambda cand: cand[1])
        cells.append(BetterCell(rho, c, value, choice, error, float(loiter[i]),
                                math.nan if pattern is None else pattern.ideal_deviation,
                                math.nan if pattern is None else pattern.deviation))
    return cells
