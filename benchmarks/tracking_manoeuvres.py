"""Tracking a target that manoeuvres and hides, with the camera in the loop (issue 14), one command:

    python benchmarks/tracking_manoeuvres.py --out docs/results/tracking_manoeuvres.md

The manoeuvre set of `fwguide.experiments.thesis.manoeuvres` (90° turns, U-turns, random driving in each
mode that can fly it, stop-and-go, a speed change across the loiter/convoy boundary) in still air,
a 0.2·v_u steady wind and moderate Dryden turbulence, plus the occlusions (20 s on a straight road,
and 20 s while the car turns 60° at 3°/s) in still air. Every run carries the camera. Prints held /
in view / reacquisition / switching per run and the share of runs meeting each floor; writes the
Markdown and a CSV of every run beside it (--out). `--quick` flies the reduced set CI runs. Runs in
`--workers` processes (default 2). Last line printed: JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from fwguide.atomic import json_ready, write_csv_atomic, write_report
from fwguide.experiments.thesis.manoeuvres import CONDITIONS, cases, judge, occlusion_cases, quick_set


def _f(value: object, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "**no**"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def _judge(job: tuple[str, str]) -> dict:
    name, condition = job
    everything = {c.name: c for c in cases() + occlusion_cases()}
    return judge(everything[name], condition)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="Markdown file; the runs go to the same name .csv")
    parser.add_argument("--quick", action="store_true", help="the reduced set CI flies")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    start = time.perf_counter()
    if args.quick:
        jobs = [(c.name, condition) for c, condition in quick_set()]
    else:
        jobs = [(c.name, condition) for c in cases() for condition in CONDITIONS]
        jobs += [(c.name, "still") for c in occlusion_cases()]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = []
        for row in pool.map(_judge, jobs):
            rows.append(row)
            print(json.dumps(json_ready(row)), flush=True)
    elapsed = time.perf_counter() - start

    def share(key: str) -> str:
        judged = [r[key] for r in rows if r.get(key) is not None]
        return f"{sum(judged)}/{len(judged)}" if judged else "–"

    lines = ["# Tracking a target that manoeuvres and hides (issue 14)", "",
             f"Measured with `python benchmarks/tracking_manoeuvres.py {' '.join(sys.argv[1:])}` ({elapsed:.0f} s on "
             "this 2-core machine). Setup (`fwguide.experiments.thesis.manoeuvres`): kinematic plant, 20 m/s, 30° bank "
             "limit, roll lag τ = 0.3 s at most 60°/s, 100 m up, the Dubins law with r = r_min = 70.6 m, R_d = 150 m; "
             "the camera in the loop (800 px focal length, 1280 × 720, the default gimbal and noise, a 50 m hand-off "
             "cue); the car within 25°/s and 2.5 m/s². Conditions: still air, a 4 m/s (0.2·v_u) steady wind from the "
             "west, moderate Dryden turbulence.", "",
             "Floors: held = captured, after capture no sample beyond 2·R_d and the mean distance within 5 % of R_d "
             "on every manoeuvre-free stretch; in view ≥ 0.99 after capture outside occlusions; reacquisition ≤ 10 s; "
             "auto: a switch within 2 estimate windows of each boundary crossing, at most one per crossing.", "",
             f"Runs meeting each floor: held {share('held')}, in view {share('in_view_ok')}, reacquisition "
             f"{share('reacquisition_ok')}, switching {share('switch_ok')}.", "",
             "| case | condition | capture [s] | max R/R_d after capture | worst stretch mean error | held | "
             "in view after capture | in view ≥ 0.99 | reacquisition [s] | switches | recaptures | switching ok |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['condition']} | {_f(r['capture_time_s'], 1)} | "
                     f"{_f(r['max_distance_over_standoff'], 2)} | {_f(r['worst_stretch_mean_error'])} | {_f(r['held'])} | "
                     f"{_f(r['in_view_after_capture'])} | {_f(r['in_view_ok'])} | {_f(r['reacquisition_time_s'], 1)} | "
                     f"{r['mode_switches']} | {r['recaptures']} | {_f(r.get('switch_ok'))} |")
    write_report(args.out, "\n".join(lines) + "\n")
    if args.out is not None:
        write_csv_atomic(args.out.with_suffix(".csv"), rows)
    print(json.dumps(json_ready({"seconds": elapsed, "runs": len(rows)})))


if __name__ == "__main__":
    main()
