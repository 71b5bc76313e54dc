"""Tracking capture from the whole grid of starts (issue 13), one command:

    python benchmarks/tracking_capture.py --out docs/results/tracking_capture.md

Grid: start distance {1.5, 4, 12, 25}·R_d × 8 bearings from the target's course × heading towards
or away from the target (64 starts) for every cell ρ = v_t/v_u ∈ {0.3, 0.55, 0.7, 0.8} × R_d/r ∈
{1.4, 2.0, 3.0} × wind {still air, 0.2·v_u across the target's course, 0.2·v_u against it} ×
mode (loiter where feasible, convoy for ρ ≥ 0.5, auto always), allowed_error_fraction = 0.2, each
run lasting its capture_time_bound_s + 600 s (`fwguide.experiments.thesis.capture_grid`), at constant
airspeed and again with Table 1's airspeed range (70–100 % of cruise, τ_v = 2 s). Every mode's
cells are flown as one batch. Prints, per mode, the share held, capture time against its bound,
undershoot and the deviation after capture, with the floors; writes the Markdown and a CSV of
every run beside it (--out). Last line printed: JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from fwguide.atomic import json_ready, write_csv_atomic, write_report
from fwguide.experiments.thesis.capture_grid import cells_for, floors, fly_mode, grid_starts
from fwguide.experiments.thesis.table1 import AIRSPEED_RANGE_FRACTION, AIRSPEED_TIME_CONSTANT_S

DISTANCES = (1.5, 4.0, 12.0, 25.0)
BEARINGS_DEG = tuple(range(0, 360, 45))
RATIOS = (0.3, 0.55, 0.7, 0.8)
STANDOFFS = (1.4, 2.0, 3.0)
WINDS = ("still", "across", "against")
MODES = ("loiter", "convoy", "auto")
FLIGHTS = {"constant": None, "range 70–100 %": AIRSPEED_RANGE_FRACTION}
"""Constant airspeed, then Table 1's airspeed range (14–20 m/s, τ_v = 2 s), which the modes command."""


def _f(value, digits=3):
    return "–" if value is None or value != value else f"{value:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="Markdown file; the runs go to the same name .csv")
    parser.add_argument("--dt-s", type=float, default=0.05)
    args = parser.parse_args()
    start = time.perf_counter()
    starts = grid_starts(DISTANCES, BEARINGS_DEG)
    records, summary, infeasible_by = [], {}, {}
    for flight, airspeed_range in FLIGHTS.items():
        cells, infeasible = cells_for(RATIOS, STANDOFFS, WINDS, MODES, airspeed_range_fraction=airspeed_range)
        infeasible_by[flight] = infeasible
        for mode in MODES:
            mode_cells = [c for c in cells if c.mode == mode]
            began = time.perf_counter()
            runs = fly_mode(mode_cells, starts, dt_s=args.dt_s, airspeed_range_fraction=airspeed_range,
                            airspeed_time_constant_s=0.0 if airspeed_range is None else AIRSPEED_TIME_CONSTANT_S)
            for run in runs:
                run["airspeed"] = flight
            key = mode if airspeed_range is None else f"{mode}, {flight}"
            summary[key] = {**floors(runs), "cells": len(mode_cells), "seconds": time.perf_counter() - began}
            records += runs
            print(f"{key}: {json.dumps(json_ready(summary[key]))}", flush=True)
            if mode == "auto":  # by the mode auto chooses at the start ("none": neither is feasible, it convoys)
                for choice in ("loiter", "convoy", "none"):
                    chosen = [r for r in runs if r["auto_choice"] == choice]
                    if chosen:
                        summary[f"{key} → {choice}"] = {
                            **floors(chosen), "seconds": math.nan,
                            "cells": len({(r["vt_over_vu"], r["rd_over_r"], r["wind"]) for r in chosen})}
    elapsed = time.perf_counter() - start
    lines = ["# Tracking capture from the whole grid of starts (issue 13)", "",
             f"Measured with `python benchmarks/tracking_capture.py {' '.join(sys.argv[1:])}` ({elapsed:.0f} s on this "
             "2-core machine). Reference setup: kinematic plant, 20 m/s, 30° bank limit, ideal inner loop, the Dubins "
             "law with r = r_min, constant-velocity target; 64 starts per cell (distance {1.5, 4, 12, 25}·R_d × 8 "
             "bearings × heading towards/away), each run lasting its capture_time_bound_s + 600 s. Cells: ρ ∈ "
             "{0.3, 0.55, 0.7, 0.8} × R_d/r ∈ {1.4, 2, 3} × wind {still, 0.2·v_u across, 0.2·v_u against}; loiter "
             "where feasible, convoy for ρ ≥ 0.5, auto always. Infeasible (|v_t − w| ≥ 0.95·v_a, left out): "
             + (", ".join(sorted({f"ρ {c.speed_ratio:g} wind {c.wind}" for c in infeasible_by["constant"]})) or "none")
             + ". The grid is flown twice: at constant airspeed, and with Table 1's airspeed range (70–100 % of "
             "cruise, τ_v = 2 s; rows marked 'range'), where the modes command the airspeed and loiter is flown "
             "wherever its exact condition with the range holds (R_d ≥ (v* + |u|)²/(g·tan φ_max)).", "",
             "Held = captured within the run, no sample beyond 2·R_d after capture, mean distance after capture within "
             "3 % of R_d. Capture allowances: median of capture/(1.5·bound + 2 periods) ≤ 1, max of "
             "capture/(3·bound + 2 periods) ≤ 1. Undershoot floors: ≤ 0.15 from starts at ≥ 4·R_d; from nearer "
             "starts ≤ 0.15 above the start's geometric minimum (the best escape turn, "
             "`capture_grid.geometric_minimum_undershoot`).", "",
             "| mode | cells | runs | held | median capture / allowance | max capture / allowance | within max allowance | "
             "capture < bound | max undershoot (≥ 4·R_d) | max undershoot above geometric (nearer) | "
             "median max dev. after capture | max abs mean error after capture |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for mode, s in summary.items():
        if not s.get("runs"):
            continue
        lines.append(f"| {mode} | {s['cells']} | {s['runs']} | {100 * s['held_share']:.1f} % | "
                     f"{_f(s['median_capture_over_allowance'], 2)} | {_f(s['max_capture_over_allowance'], 2)} | "
                     f"{100 * s['share_within_max_allowance']:.1f} % | "
                     f"{s['capture_below_bound']} | {_f(s['max_undershoot_far'])} | "
                     f"{_f(s['max_undershoot_near_above_geometric'])} | {_f(s['median_max_deviation_after_capture'])} | "
                     f"{_f(s['max_abs_mean_error_after_capture'])} |")
    worst = sorted((r for r in records if math.isfinite(r["capture_time_s"])),
                   key=lambda r: -r["capture_time_s"] / (3.0 * r["capture_time_bound_s"] + 2.0 * r["pattern_period_s"]))
    lines += ["", "Slowest captures against their allowance (3·bound + 2 periods):", "",
              "| mode | airspeed | ρ | R_d/r | wind | start | capture [s] | bound [s] | period [s] | ratio |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in worst[:10]:
        allowance = 3.0 * r["capture_time_bound_s"] + 2.0 * r["pattern_period_s"]
        lines.append(f"| {r['mode']} | {r['airspeed']} | {r['vt_over_vu']:g} | {r['rd_over_r']:g} | {r['wind']} | "
                     f"{r['start_distance_over_rd']:g}·R_d at {r['start_bearing_deg']}°, {r['heading']} | "
                     f"{r['capture_time_s']:.1f} | {r['capture_time_bound_s']:.1f} | {r['pattern_period_s']:.1f} | "
                     f"{r['capture_time_s'] / allowance:.2f} |")
    not_held = [r for r in records if not r["held"]]
    lines += ["", f"Runs not held: {len(not_held)}."]
    for r in not_held[:20]:
        lines.append(f"- {r['mode']} ({r['airspeed']}) ρ {r['vt_over_vu']:g}, R_d/r {r['rd_over_r']:g}, {r['wind']}, "
                     f"{r['start_distance_over_rd']:g}·R_d at {r['start_bearing_deg']}° {r['heading']}: capture "
                     f"{_f(r['capture_time_s'], 1)} s, lost {_f(r['lost_time_fraction'])}, mean error "
                     f"{_f(r['mean_distance_error_fraction_after_capture'])}")
    write_report(args.out, "\n".join(lines) + "\n")
    if args.out is not None:
        write_csv_atomic(args.out.with_suffix(".csv"), records)
    print(json.dumps(json_ready({"summary": summary, "seconds": elapsed})))


if __name__ == "__main__":
    main()
