"""Tracking capture from a grid of starts: every mode, target speed, standoff and wind (issue 13).

A cell is (ρ = v_t/v_u, R_d/r, wind, mode) on the reference setup (kinematic plant, 20 m/s, 30°
bank limit, ideal inner loop, the Dubins law with r = r_min), a constant-velocity target moving
north from the origin. Each cell is flown from every start of the grid: distance × bearing from
the target's course (clockwise) × heading towards or away from the target. All the cells of one
mode are flown as one batch (one engine call). A run lasts its own capture_time_bound_s + 600 s
(the batch runs to the longest; a run's capture only counts if it is confirmed within its own
duration). Modes: loiter where feasible (R_d ≥ r(1 + ρ_air)², ρ_air = |v_t − w|/v_a), convoy
for ρ ≥ 0.5, auto always; a cell whose target cannot be followed (|v_t − w| ≥ 0.95·v_a) is
infeasible and left out.

"Held": captured (within the run), no sample beyond 2·R_d after capture, and the mean distance
after capture within 3 % of R_d.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fwguide.experiments.thesis.reference_tracking import AIRSPEED_MPS, BANK_LIMIT_RAD, reference_radius_m
from fwguide.guidance.smc import DubinsSMC
from fwguide.plants import KinematicPlant
from fwguide.build import FlightSetup, fly_setup
from fwguide.tracking.provider import TrackingProvider
from fwguide.targets import ConstantVelocityTargets
from fwguide.tracking.loiter import feasible_exact
from fwguide.tracking.choice import CONVOY, LOITER, NONE
from fwguide.tracking.modes import TrackingController
from fwguide.tracking.speed_range import loiter_feasible_with_range

WINDS = {"still": (0.0, 0.0), "across": (0.0, 0.2), "against": (-0.2, 0.0)}
"""Wind (north, east) as shares of v_u for a target moving north: none, across its course, against it."""
FOLLOWABLE_FRACTION = 0.95
HELD_MEAN_FRACTION = 0.03
EXTRA_S = 600.0


@dataclass(frozen=True)
class Cell:
    speed_ratio: float
    standoff_over_r: float
    wind: str
    mode: str


def grid_starts(distances: Sequence[float], bearings_deg: Sequence[float],
                headings: Sequence[str] = ("towards", "away")) -> list[tuple[float, float, str]]:
    """(distance/R_d, bearing rad, heading name) of every start."""
    return [(d, math.radians(b), h) for d in distances for b in bearings_deg for h in headings]


def cells_for(ratios: Sequence[float], standoffs_over_r: Sequence[float], winds: Sequence[str],
              modes: Sequence[str] = ("loiter", "convoy", "auto"),
              airspeed_range_fraction: tuple[float, float] | None = None) -> tuple[list[Cell], list[Cell]]:
    """(cells flown, cells infeasible): loiter where the circle is flyable (with the airspeed range
    `airspeed_range_fraction` of v_u where given: its exact condition, `speed_range`), convoy for
    ρ ≥ 0.5, auto always; a target the UAV cannot follow through the air is infeasible."""
    flown: list[Cell] = []
    infeasible: list[Cell] = []
    r = reference_radius_m()
    for rho in ratios:
        for c in standoffs_over_r:
            for wind in winds:
                wn, we = WINDS[wind]
                air_ratio = math.hypot(rho - wn, -we)
                if airspeed_range_fraction is None:
                    loiter_ok = bool(feasible_exact(air_ratio, 1.0, c, 1.0))
                else:
                    low, high = (f * AIRSPEED_MPS for f in airspeed_range_fraction)
                    loiter_ok = bool(loiter_feasible_with_range(air_ratio * AIRSPEED_MPS, c * r, BANK_LIMIT_RAD, low,
                                                                high))
                for mode in modes:
                    if mode == "loiter" and not loiter_ok:
                        continue
                    if mode == "convoy" and rho < 0.5:
                        continue
                    cell = Cell(rho, c, wind, mode)
                    (infeasible if air_ratio >= FOLLOWABLE_FRACTION else flown).append(cell)
    return flown, infeasible


def geometric_minimum_undershoot(start_north_m: ArrayLike, start_east_m: ArrayLike, heading_rad: ArrayLike,
                                 target_north_mps: ArrayLike, target_east_mps: ArrayLike, wind_north_mps: ArrayLike,
                                 wind_east_mps: ArrayLike, standoff_m: ArrayLike, radius_m: float,
                                 airspeed_mps: float = AIRSPEED_MPS, headings: int = 72, horizon_s: float = 600.0,
                                 dt_s: float = 0.25) -> np.ndarray:
    """The smallest undershoot an escape can achieve from each start (N,): over turning left or
    right at the full rate onto any of `headings` headings and then flying straight, the best
    closest approach to the target over `horizon_s`. An upper bound on the true minimum over all
    bank histories (the family is a subset of them)."""
    p_n = np.asarray(start_north_m, dtype=float)[:, None, None]
    p_e = np.asarray(start_east_m, dtype=float)[:, None, None]
    u_n = (np.asarray(target_north_mps, dtype=float) - np.asarray(wind_north_mps, dtype=float))[:, None, None]
    u_e = (np.asarray(target_east_mps, dtype=float) - np.asarray(wind_east_mps, dtype=float))[:, None, None]
    psi0 = np.asarray(heading_rad, dtype=float)[:, None, None]
    turn = np.linspace(0.0, 2.0 * math.pi, headings, endpoint=False)[None, :, None]
    direction = np.array([1.0, -1.0])[None, None, :]
    omega = airspeed_mps / radius_m
    standoff_m = np.asarray(standoff_m, dtype=float)
    times = np.arange(0.0, horizon_s + dt_s, dt_s)
    closest: np.ndarray = np.full(p_n.shape[:1] + (headings, 2), np.inf)  # (N, headings, 2)
    for t in times:
        turned = np.minimum(t * omega, turn)
        turn_time = turned / omega
        psi = psi0 + direction * turned
        # displacement of the arc, then straight at the final heading
        arc_n = (np.sin(psi) - np.sin(psi0)) * radius_m * direction
        arc_e = -(np.cos(psi) - np.cos(psi0)) * radius_m * direction
        straight = t - turn_time
        x_n = arc_n + airspeed_mps * straight * np.cos(psi)
        x_e = arc_e + airspeed_mps * straight * np.sin(psi)
        distance = np.hypot(p_n - u_n * t + x_n, p_e - u_e * t + x_e)
        closest = np.minimum(closest, distance)
    best = closest.reshape(closest.shape[0], -1).max(axis=1)
    start = np.hypot(p_n[:, 0, 0], p_e[:, 0, 0])
    return np.maximum((np.minimum(standoff_m, start) - best) / standoff_m, 0.0)


def batch_columns(rows: Sequence[tuple[Cell, tuple[float, float, str]]]) -> tuple[np.ndarray, ...]:
    """(ρ, R_d, wind north, wind east, start distance, UAV north, east, heading) of (cell, start) runs: the
    target at the origin moving north, the UAV at its start's distance·R_d and bearing, heading
    towards or away from the target."""
    r = reference_radius_m()
    rho = np.array([c.speed_ratio for c, _ in rows])
    standoff = np.array([c.standoff_over_r for c, _ in rows]) * r
    wind_n = np.array([WINDS[c.wind][0] for c, _ in rows]) * AIRSPEED_MPS
    wind_e = np.array([WINDS[c.wind][1] for c, _ in rows]) * AIRSPEED_MPS
    distance = np.array([s[0] for _, s in rows]) * standoff
    bearing = np.array([s[1] for _, s in rows])
    north, east = distance * np.cos(bearing), distance * np.sin(bearing)
    towards = np.arctan2(-east, -north)
    heading = np.where(np.array([s[2] == "towards" for _, s in rows]), towards, towards + math.pi)
    return rho, standoff, wind_n, wind_e, distance, north, east, heading


def fly_mode(cells: list[Cell], starts: Sequence[tuple[float, float, str]], dt_s: float = 0.05,
             extra_s: float = EXTRA_S, airspeed_range_fraction: tuple[float, float] | None = None,
             airspeed_time_constant_s: float = 0.0) -> list[dict]:
    """Fly every (cell, start) of one mode in one batch; one record per run. With
    `airspeed_range_fraction` (low, high) the plant flies an airspeed command within low·v_u …
    high·v_u (lag `airspeed_time_constant_s`) and the modes command it."""
    if not cells:
        return []
    modes = {c.mode for c in cells}
    if len(modes) != 1:
        raise ValueError(f"one mode per batch, got {sorted(modes)}")
    mode = modes.pop()
    r = reference_radius_m()
    rows = [(cell, start) for cell in cells for start in starts]
    rho, standoff, wind_n, wind_e, distance, north, east, heading = batch_columns(rows)
    count = len(rows)
    low, high = (None, None) if airspeed_range_fraction is None else \
        (airspeed_range_fraction[0] * AIRSPEED_MPS, airspeed_range_fraction[1] * AIRSPEED_MPS)
    plant = KinematicPlant(AIRSPEED_MPS, BANK_LIMIT_RAD, wind_north_mps=wind_n, wind_east_mps=wind_e,
                           min_airspeed_mps=low, max_airspeed_mps=high, airspeed_time_constant_s=airspeed_time_constant_s)
    target = ConstantVelocityTargets(np.zeros(count), np.zeros(count), rho * AIRSPEED_MPS, np.zeros(count))
    controller = TrackingController(mode, standoff, r, AIRSPEED_MPS, allowed_error_fraction=0.2,
                                    min_airspeed_mps=low, max_airspeed_mps=high,
                                    bank_limit_rad=None if low is None else BANK_LIMIT_RAD)
    state = plant.initial_state(north, east, heading)
    plan = controller.capture_plan(north, east, plant.kinematics(state), target.state(0.0))
    own_duration = plan["bound_s"] + extra_s
    setup = FlightSetup.of(plant, TrackingProvider(controller, target), DubinsSMC(dubins_radius_m=r), state,
                           duration_s=float(np.max(own_duration)), dt_s=dt_s)
    m = fly_setup(setup, record=False).metrics
    chosen = controller.mode_choice(np.hypot(rho * AIRSPEED_MPS - wind_n, wind_e))
    choice = {LOITER: "loiter", CONVOY: "convoy", NONE: "none"}
    geometric = np.zeros(count)
    near = distance < 4.0 * standoff  # the floor compares nearer starts with their geometric minimum
    if near.any():
        geometric[near] = geometric_minimum_undershoot(north[near], east[near], heading[near], rho[near] * AIRSPEED_MPS,
                                                       np.zeros(near.sum()), wind_n[near], wind_e[near], standoff[near],
                                                       r)
    records = []
    for i, (cell, start) in enumerate(rows):
        capture = float(m["capture_time_s"][i])
        confirmed = math.isfinite(capture) and capture + float(m["pattern_period_s"][i]) <= own_duration[i] + 1e-9
        lost = float(m["lost_time_fraction"][i])
        mean_after = float(m["mean_distance_error_fraction_after_capture"][i])
        held = bool(confirmed and lost == 0.0 and abs(mean_after) <= HELD_MEAN_FRACTION)
        records.append({
            "mode": mode, "auto_choice": choice[int(chosen[i])] if mode == "auto" else mode,
            "vt_over_vu": cell.speed_ratio, "rd_over_r": cell.standoff_over_r, "wind": cell.wind,
            "start_distance_over_rd": start[0], "start_bearing_deg": round(math.degrees(start[1])), "heading": start[2],
            "held": held, "capture_time_s": capture if confirmed else math.nan,
            "capture_time_bound_s": float(m["capture_time_bound_s"][i]),
            "pattern_period_s": float(m["pattern_period_s"][i]),
            "capture_band_fraction": float(m["capture_band_fraction"][i]),
            "capture_undershoot_fraction": float(m["capture_undershoot_fraction"][i]),
            "geometric_minimum_undershoot": float(geometric[i]),
            "lost_time_fraction": lost,
            "mean_distance_error_fraction_after_capture": mean_after,
            "max_distance_deviation_fraction_after_capture": float(m["max_distance_deviation_fraction_after_capture"][i]),
            "max_distance_deviation_fraction": float(m["max_distance_deviation_fraction"][i]),
            "recaptures": int(m["recaptures"][i]),
            "duration_s": float(own_duration[i]),
        })
    return records


def floors(records: list[dict]) -> dict:
    """The issue's floors over a set of runs: held share; capture time against 1.5·bound + 2
    periods (median of the ratio) and 3·bound + 2 periods (max); undershoot from starts at
    ≥ 4·R_d (max), and above the geometric minimum from nearer starts (max)."""
    if not records:
        return {}
    held = np.array([r["held"] for r in records])
    capture = np.array([r["capture_time_s"] for r in records])
    bound = np.array([r["capture_time_bound_s"] for r in records])
    period = np.array([r["pattern_period_s"] for r in records])
    far = np.array([r["start_distance_over_rd"] >= 4.0 for r in records])
    undershoot = np.array([r["capture_undershoot_fraction"] for r in records])
    excess = undershoot - np.array([r["geometric_minimum_undershoot"] for r in records])
    ok = np.isfinite(capture)
    median_ratio = capture / (1.5 * bound + 2.0 * period)
    max_ratio = capture / (3.0 * bound + 2.0 * period)
    return {
        "runs": len(records),
        "held_share": float(held.mean()),
        "median_capture_over_allowance": float(np.median(median_ratio[ok])) if ok.any() else math.nan,
        "max_capture_over_allowance": float(np.max(max_ratio[ok])) if ok.any() else math.nan,
        "share_within_max_allowance": float(np.mean(max_ratio[ok] <= 1.0)) if ok.any() else math.nan,
        "capture_below_bound": int(np.sum(capture[ok] < bound[ok] - 1e-9)),
        "max_undershoot_far": float(undershoot[far].max()) if far.any() else math.nan,
        "max_undershoot_near_above_geometric": float(excess[~far].max()) if (~far).any() else math.nan,
        "median_max_deviation_after_capture": float(np.nanmedian([r["max_distance_deviation_fraction_after_capture"]
                                                                  for r in records])),
        "max_abs_mean_error_after_capture": float(np.nanmax(np.abs([r["mean_distance_error_fraction_after_capture"]
                                                                    for r in records]))),
    }
