"""Sweep scaling: one 2000-run Monte Carlo sweep on a Dask LocalCluster of 1 and of 2 workers (and
the default local process pool), measured side by side in this one run.

    python benchmarks/sweep.py [--runs 2000] [--out docs/results/sweep.md]

The sweep: four laws (smc-dubins, l1, npfg, vector-field) capturing a line from a random offset
(±400 m) and heading, in a random crosswind (±5 m/s), 120 s at dt = 0.01 s — 4 × (runs/4) runs;
chunks of 100 runs, each chunk one vectorised engine call (smc-dubins on the fused loop, the others
on NumPy). Every configuration must produce the identical results.parquet. Last line printed: JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq

from fwguide.atomic import write_report
from fwguide.experiments.batch.sweep import run_sweep
from fwguide.experiments.batch.sweep_spec import parse_sweep

BASE = {
    "simulation": {"duration_s": 120.0, "dt_s": 0.01},
    "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": 0.0, "east_m": 100.0, "heading_deg": 0.0},
    "wind": {"north_mps": 0.0, "east_mps": 1.0},
    "path": {"type": "line", "north_m": 0.0, "east_m": 0.0, "course_deg": 0.0},
    "guidance": {"law": "smc-dubins"},
}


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
    reference = tables["dask-1"]
    identical = all(t.equals(reference) for t in tables.values())
    speedup = seconds["dask-1"] / seconds["dask-2"]
    figures = {"runs": spec.runs, "chunk_size": args.chunk_size, "seconds": seconds,
               "speedup_2_vs_1_dask_workers": round(speedup, 3),
               "speedup_2_processes_vs_1_dask_worker": round(seconds["dask-1"] / seconds["processes-2"], 3),
               "identical_results": identical}
    lines = ["# Sweep scaling (issue 8)", "",
             f"Measured with `python benchmarks/sweep.py {' '.join(sys.argv[1:])}` on this 2-core machine: "
             f"{spec.runs} runs (line capture by smc-dubins, l1, npfg and vector-field from a random offset and heading "
             f"in a random crosswind; 120 s at 0.01 s), "
             f"chunks of {args.chunk_size} runs, each one vectorised engine call.", "",
             "| configuration | wall time [s] | runs/s |", "|---|---|---|"]
    lines += [f"| {name} | {s:.1f} | {spec.runs / s:.1f} |" for name, s in seconds.items()]
    lines += ["", f"2 Dask workers against 1: **{speedup:.2f}×** (floor 1.6×); results identical in every "
              f"configuration: {identical}."]
    write_report(args.out, "\n".join(lines) + "\n")
    print(json.dumps(figures))
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
