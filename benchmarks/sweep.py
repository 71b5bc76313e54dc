"""Sweep scaling: one 2000-run Monte Carlo sweep on a Dask LocalCluster of 1 and of 2 workers (and
the default local process pool), measured side by side in this one run.

    python benchmarks/sweep.py [--runs 2000] [--out docs/results/sweep.md]

The sweep: four laws (smc-dubins, l1, npfg, vector-field) capturing a line from a random offset
(±400 m) and heading, in a random crosswind (±5 m/s), 120 s at dt = 0.01 s — 4 × (runs/4) runs;
chunks of 100 runs, each chunk one call of the compiled loop (sim/loop.py). Every configuration
must produce the identical results.parquet.

The time-optimal limit (`dubins_optimal_time_s`, issue 18's floor: ≤ 5 % of a 2000-run line
sweep): the same sweep in still air (where the limit is defined) on 2 processes, against the
limit of its starts computed in this process on one core — once per distinct start, as the sweep's
cache does, and once per run with the cache cleared before each. Last line printed: JSON.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from fwguide.atomic import write_report
from fwguide.experiments.batch.sweep import run_sweep
from fwguide.experiments.batch.sweep_spec import parse_sweep
from fwguide.sim.limit import _optimal, limit_metrics

BASE = {
    "simulation": {"duration_s": 120.0, "dt_s": 0.01},
    "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": 0.0, "east_m": 100.0, "heading_deg": 0.0},
    "wind": {"north_mps": 0.0, "east_mps": 1.0},
    "path": {"type": "line", "north_m": 0.0, "east_m": 0.0, "course_deg": 0.0},
    "guidance": {"law": "smc-dubins"},
}


def limit_share(spec, out: Path, chunk_size: int) -> dict:
    """The still-air sweep's wall time on 2 processes, and the limit of its starts on one core."""
    still = copy.deepcopy(spec.base)
    still.pop("wind", None)
    random = {"count": spec.count, "seed": spec.seed, **{k: v for k, v in spec.random.items() if not k.startswith("wind.")}}
    sweep = parse_sweep({"base": still, "grid": dict(spec.grid), "random": random}, "still air")
    start = time.perf_counter()
    outcome = run_sweep(sweep, out, chunk_size=chunk_size, workers=2)
    sweep_s = time.perf_counter() - start
    table = pq.read_table(outcome.results)
    # Each run's start as its path errors: a line of course 0 through the origin, heading = course in still air.
    y0 = table.column("uav.east_m").to_numpy()
    chi0 = np.radians(table.column("uav.heading_deg").to_numpy())
    options = {"speed_mps": BASE["uav"]["airspeed_mps"], "bank_limit_rad": math.radians(BASE["uav"]["bank_limit_deg"]),
               "reach_band_m": float(table.column("reach_band_m").to_numpy()[0])}
    starts = np.unique(np.stack([y0, chi0]), axis=1)
    limit_metrics(1.0, 1.0, np.nan, **options)  # loads the compiled kernels, as the sweep's workers have
    _optimal.cache_clear()
    begin = time.perf_counter()
    distinct = limit_metrics(starts[0], starts[1], np.full(starts.shape[1], np.nan), **options)
    distinct_s = time.perf_counter() - begin
    begin = time.perf_counter()
    for y, chi in zip(y0, chi0):
        _optimal.cache_clear()
        limit_metrics(y, chi, np.nan, **options)
    every_s = time.perf_counter() - begin
    flown = table.column("dubins_optimal_time_s").to_numpy()
    assert np.isfinite(distinct["dubins_optimal_time_s"]).all() and np.isfinite(flown).all(), "limit not computed"
    return {"sweep_s": round(sweep_s, 2), "distinct_starts": int(starts.shape[1]),
            "limit_distinct_s": round(distinct_s, 3), "limit_every_run_s": round(every_s, 3),
            "share_distinct": round(distinct_s / sweep_s, 4), "share_every_run": round(every_s / sweep_s, 4)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2000)
    parser.add_argument("--chunk-size", type=int, default=100)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    laws = ["smc-dubins", "l1", "npfg", "vector-field"]
    spec = parse_sweep({"base": BASE, "grid": {"guidance.law": laws}, "random": {
        "count": args.runs // len(laws), "seed": 1, "uav.east_m": {"uniform": [-400.0, 400.0]},
        "uav.heading_deg": {"uniform": [-180.0, 180.0]}, "wind.east_mps": {"uniform": [-5.0, 5.0]}}}, "benchmark")
    configurations = {"dask-1": {"dask_workers": 1}, "dask-2": {"dask_workers": 2}, "processes-2": {"workers": 2}}
    seconds, tables = {}, {}
    with tempfile.TemporaryDirectory() as scratch:
        for name, options in configurations.items():
            out = Path(scratch) / name
            start = time.perf_counter()
            outcome = run_sweep(spec, out, chunk_size=args.chunk_size, **options)
            seconds[name] = time.perf_counter() - start
            tables[name] = pq.read_table(outcome.results)
            print(f"{name:12s} {seconds[name]:7.1f} s  ({outcome.runs} runs, {outcome.failed} failed)", flush=True)
        limit = limit_share(spec, Path(scratch) / "still-air", args.chunk_size)
    print(f"still air    {limit['sweep_s']:7.1f} s  limit: {limit['limit_distinct_s']:.2f} s for "
          f"{limit['distinct_starts']} distinct starts ({100 * limit['share_distinct']:.1f} %), "
          f"{limit['limit_every_run_s']:.2f} s uncached ({100 * limit['share_every_run']:.1f} %)", flush=True)
    reference = tables["dask-1"]
    identical = all(t.equals(reference) for t in tables.values())
    speedup = seconds["dask-1"] / seconds["dask-2"]
    figures = {"runs": spec.runs, "chunk_size": args.chunk_size, "seconds": seconds,
               "speedup_2_vs_1_dask_workers": round(speedup, 3),
               "speedup_2_processes_vs_1_dask_worker": round(seconds["dask-1"] / seconds["processes-2"], 3),
               "identical_results": identical, "limit": limit}
    lines = ["# Sweep scaling (issue 8)", "",
             f"Measured with `python benchmarks/sweep.py {' '.join(sys.argv[1:])}` on this 2-core machine: "
             f"{spec.runs} runs (line capture by smc-dubins, l1, npfg and vector-field from a random offset and heading "
             f"in a random crosswind; 120 s at 0.01 s), "
             f"chunks of {args.chunk_size} runs, each one vectorised engine call.", "",
             "| configuration | wall time [s] | runs/s |", "|---|---|---|"]
    lines += [f"| {name} | {s:.1f} | {spec.runs / s:.1f} |" for name, s in seconds.items()]
    lines += ["", f"2 Dask workers against 1: **{speedup:.2f}×** (floor 1.6×); results identical in every "
              f"configuration: {identical}.", "",
              "The time-optimal limit (issue 18's floor: ≤ 5 % of the sweep): the same sweep in still air, where "
              f"`dubins_optimal_time_s` is defined, took {limit['sweep_s']:.1f} s on 2 processes; the limit of its "
              f"{limit['distinct_starts']} distinct starts took {limit['limit_distinct_s']:.2f} s on one core "
              f"(**{100 * limit['share_distinct']:.1f} %** of the sweep's wall time; the sweep computes it once per "
              f"distinct start and worker), and {limit['limit_every_run_s']:.2f} s uncached for all "
              f"{spec.runs} runs ({100 * limit['share_every_run']:.1f} %: every run from a start of its own)."]
    write_report(args.out, "\n".join(lines) + "\n")
    print(json.dumps(figures))
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
