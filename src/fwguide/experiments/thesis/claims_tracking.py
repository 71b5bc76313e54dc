"""Verdicts on the thesis's chapter-3 tracking claims C8–C12, computed from our simulations.

Each function returns {"id", "statement", "verdict": "confirmed" | "refuted" | "partly",
"evidence": {...}}; the verdict follows from the evidence by the rule written in its docstring,
never from the claim itself.
"""

from __future__ import annotations

from collections.abc import Callable

from fwguide.experiments.thesis.feasibility import FeasibilityCell
from fwguide.experiments.thesis.table1 import Table1Cell


def verdict_c8(cells: list[FeasibilityCell]) -> dict:
    """C8: loitering is feasible under (3.31)–(3.32) and always for R ≥ 2r. Refuted if the printed
    condition admits a cell the simulation cannot hold, or some cell with R ≥ 2r is not held."""
    admitted_not_held = [(c.vt_over_vu, c.r_over_rmin, round(c.simulated_deviation, 3)) for c in cells
                         if c.thesis and not c.held]
    big_not_held = [(c.vt_over_vu, c.r_over_rmin) for c in cells if c.r_over_rmin >= 2.0 and not c.held]
    exact_wrong = [(c.vt_over_vu, c.r_over_rmin, round(c.simulated_deviation, 4)) for c in cells if c.exact != c.held]
    refuted = bool(admitted_not_held or big_not_held)
    return {"id": "C8", "statement": "loitering is feasible under (3.31)-(3.32) and always for R >= 2r",
            "verdict": "refuted" if refuted else "confirmed",
            "evidence": {"cells": len(cells), "printed_condition_admits_but_not_held": admitted_not_held,
                         "not_held_with_R_ge_2r": big_not_held,
                         "exact_condition": "v_t < v_u and R >= r (1 + v_t/v_u)^2",
                         "exact_condition_disagreements": exact_wrong}}


def verdict_c9(cells: list[FeasibilityCell]) -> dict:
    """C9: loitering keeps the distance constant. Confirmed if every exact-feasible cell is held;
    partly if held there but not in every cell the printed condition admits; refuted otherwise."""
    feasible = [c for c in cells if c.exact]
    worst = max((c.simulated_deviation for c in feasible), default=float("nan"))
    all_held = all(c.held for c in feasible)
    admitted = [c for c in cells if c.thesis]
    verdict = "refuted" if not all_held else ("confirmed" if all(c.held for c in admitted) else "partly")
    return {"id": "C9", "statement": "loitering keeps the distance constant", "verdict": verdict,
            "evidence": {"feasible_cells": len(feasible), "worst_deviation_where_feasible": worst,
                         "worst_deviation_where_only_printed_condition_admits":
                             max((c.simulated_deviation for c in admitted if not c.exact), default=None)}}


def _from_any_start(cells: list[Table1Cell], runs: list[dict] | None, rows: Callable[[float], bool]) -> dict | None:
    """Evidence from the capture grid: how many runs held, and how far their settled deviation
    (Table 1's measure, second half of each run) lies from the reference start's (`ours`)."""
    if runs is None:
        return None
    ours = {(c.vt_over_vu, c.rd_over_r): c.ours for c in cells}
    chosen = [r for r in runs if rows(r["vt_over_vu"]) and (r["vt_over_vu"], r["rd_over_r"]) in ours]
    if not chosen:
        return None
    gaps = [abs(r["max_distance_deviation_fraction"] - ours[(r["vt_over_vu"], r["rd_over_r"])]) for r in chosen]
    return {"runs": len(chosen), "held": sum(r["held"] for r in chosen),
            "worst_settled_deviation": max(r["max_distance_deviation_fraction"] for r in chosen),
            "largest_difference_from_reference_start": max(gaps)}


def verdict_c10(cells: list[Table1Cell], tolerance: float = 0.03, capture_runs: list[dict] | None = None) -> dict:
    """C10: convoy keeps the distance inside Table 1's bounds. Confirmed if ours ≤ thesis in every
    cell the thesis gives; partly if ours ≤ thesis + tolerance everywhere; refuted otherwise. With
    `capture_runs` (the capture grid, `experiments.thesis.capture_grid`), a run from some start that is
    not held, or settles more than `tolerance` away from the reference start, makes it at most
    partly."""
    compared = [c for c in cells if c.thesis is not None]
    excess = max(c.ours - c.thesis for c in compared if c.thesis is not None)  # (true for all: narrows)
    above = sum(c.ours > c.thesis for c in compared if c.thesis is not None)
    verdict = "confirmed" if excess <= 0 else ("partly" if excess <= tolerance else "refuted")
    starts = _from_any_start(cells, capture_runs, lambda rho: rho >= 0.5)
    if starts is not None and verdict == "confirmed" and (
            starts["held"] < starts["runs"] or starts["largest_difference_from_reference_start"] > tolerance):
        verdict = "partly"
    return {"id": "C10", "statement": "convoy mode keeps the distance inside Table 1's bounds", "verdict": verdict,
            "evidence": {"cells": len(compared), "cells_above_thesis": above, "largest_excess": excess,
                         "tolerance": tolerance, "from_any_start": starts}}


def verdict_c11(cells: list[Table1Cell], capture_runs: list[dict] | None = None) -> dict:
    """C11: for v_t > 0.7 v_u convoy keeps the error under 20 % of R_d. Confirmed if every such cell
    simulated is below 0.2 — and, with `capture_runs`, every such run from the capture grid is
    held and settles below 0.2 — refuted otherwise."""
    fast = [c for c in cells if c.vt_over_vu > 0.7]
    worst = max(c.ours for c in fast)
    starts = _from_any_start(cells, capture_runs, lambda rho: rho > 0.7)
    ok = worst < 0.2 and (starts is None or (starts["held"] == starts["runs"]
                                            and starts["worst_settled_deviation"] < 0.2))
    return {"id": "C11", "statement": "for v_t > 0.7 v_u convoy keeps the error under 20% of R_d",
            "verdict": "confirmed" if ok else "refuted",
            "evidence": {"cells": [(c.vt_over_vu, c.rd_over_r, round(c.ours, 4)) for c in fast], "worst": worst,
                         "from_any_start": starts}}


def verdict_c12(convoy_cells: list[Table1Cell], loiter_deviation: dict) -> dict:
    """C12: for v_t < 0.5 v_u convoy's error is large and loitering is the better choice. `large`
    = above 0.2·R_d. Confirmed if convoy is large and loiter better in every slow cell; partly
    if convoy is large everywhere but loiter better only in some; refuted if convoy is not large."""
    slow = [c for c in convoy_cells if c.vt_over_vu < 0.5]
    large = all(c.ours > 0.2 for c in slow)
    better = [(c.vt_over_vu, c.rd_over_r) for c in slow if loiter_deviation[(c.vt_over_vu, c.rd_over_r)] < c.ours]
    if not large:
        verdict = "refuted"
    else:
        verdict = "confirmed" if len(better) == len(slow) else "partly"
    return {"id": "C12", "statement": "for v_t < 0.5 v_u convoy's error is large and loitering is the better choice",
            "verdict": verdict,
            "evidence": {"convoy": {f"{c.vt_over_vu}/{c.rd_over_r}": round(c.ours, 4) for c in slow},
                         "loiter": {f"{k[0]}/{k[1]}": round(v, 4) for k, v in loiter_deviation.items()},
                         "loiter_better_in": better}}
