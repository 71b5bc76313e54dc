"""Tracking runs in a sweep: one batched engine call against one call per run, side by side.

    python benchmarks/sweep_tracking.py [--runs 32]

The runs: auto mode after a constant-velocity target at 8 or 14 m/s, standoff 110 or 160 m, the
UAV's start drawn across ±300 m, l1, 120 s at dt 0.05 s, kinematic plant (tests/experiments/test_sweep.py's
family). Both ways must give identical metrics. Last line printed: JSON.
"""

from __future__ import annotations

import argparse
import json
import time

from fwguide.experiments.batch import sweep
from fwguide.experiments.batch.sweep_spec import parse_sweep
from fwguide.scenario import scenario_from_mapping

BASE = {
    "simulation": {"duration_s": 120.0, "dt_s": 0.05},
    "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": -400.0, "east_m": 0.0, "heading_deg": 0.0},
    "target": {"motion": "constant-velocity", "speed_mps": 6.0, "course_deg": 0.0},
    "tracking": {"mode": "auto", "standoff_m": 160.0},
    "guidance": {"law": "l1"},
}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=32, help="a multiple of 4")
    args = parser.parse_args()
    spec = parse_sweep({"base": BASE, "grid": {"target.speed_mps": [8.0, 14.0], "tracking.standoff_m": [110.0, 160.0]},
                        "random": {"count": max(1, args.runs // 4), "seed": 3,
                                   "uav.east_m": {"uniform": [-300.0, 300.0]}}}, "benchmark")
    # Load the compiled kernels once (numba's first load in a process costs ≈ 0.5 s) before timing either way.
    sweep.run_chunk(spec.to_dict(), 0, 2)
    sweep._fly_single(scenario_from_mapping(spec.scenario_mapping(spec.parameters(0, 1)[0])))
    start = time.perf_counter()
    batched = sweep.run_chunk(spec.to_dict(), 0, spec.runs).to_pylist()
    batched_s = time.perf_counter() - start
    start = time.perf_counter()
    singles = [sweep._fly_single(scenario_from_mapping(spec.scenario_mapping(p))) for p in spec.parameters(0, spec.runs)]
    single_s = time.perf_counter() - start
    identical = all(row[key] == value for row, single in zip(batched, singles) for key, value in single.items())
    print(f"{spec.runs} tracking runs: batched {batched_s:.2f} s, one by one {single_s:.2f} s, "
          f"ratio {single_s / batched_s:.1f}×, identical {identical}")
    print(json.dumps({"runs": spec.runs, "batched_s": batched_s, "one_by_one_s": single_s,
                      "ratio": single_s / batched_s, "identical": identical}))
    return 0 if identical else 1


if __name__ == "__main__":
    raise SystemExit(main())
