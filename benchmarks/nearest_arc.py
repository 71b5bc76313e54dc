"""The nearest table sample of a sampled curve, side by side in this run: the scan of every sample
(`paths.curve.nearest_arc_at`) against the windowed search (`nearest_arc_windowed`, what
`SampledCurve.nearest_arc`, a Serret–Frenet frame's start and the projection frame's every step
use), on the 20 001-sample lemniscate of 350 m, for 10 000 positions within ±500 m; and what it
makes of a projection-frame run of the vector field on that curve (one UAV and 1000).

    python benchmarks/nearest_arc.py [--out FILE.md]

Microseconds per position, one thread, the best of five passes; the two must agree to the bit
(checked before timing). The last line printed is JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable

import numba
import numpy as np

from fwguide.atomic import write_text_atomic
from fwguide.guidance import VectorFieldLaw
from fwguide.paths import shapes
from fwguide.paths.curve import SampledCurve, nearest_arc_at, nearest_arc_windowed
from fwguide.plants import KinematicPlant
from fwguide.sim import simulate


@numba.njit  # not cached: it inlines the kernels, whose edits a cache here would not see
def _scan_all(table: np.ndarray, north: np.ndarray, east: np.ndarray, out: np.ndarray) -> None:
    for i in range(out.size):
        out[i] = nearest_arc_at(table, north[i], east[i])


@numba.njit  # not cached: it inlines the kernels, whose edits a cache here would not see
def _windowed_all(table: np.ndarray, north: np.ndarray, east: np.ndarray, out: np.ndarray) -> None:
    for i in range(out.size):
        out[i] = nearest_arc_windowed(table, north[i], east[i])


def per_position_us(search: Callable[..., None], table: np.ndarray, north: np.ndarray, east: np.ndarray) -> float:
    out = np.empty(north.size)
    search(table, north[:2], east[:2], out[:2])  # compiles
    best = math.inf
    for _ in range(5):
        start = time.perf_counter()
        search(table, north, east, out)
        best = min(best, time.perf_counter() - start)
    return 1e6 * best / north.size


def projection_rate(curve: SampledCurve, count: int, duration_s: float) -> float:
    plant = KinematicPlant(20.0, math.radians(30.0))
    rng = np.random.default_rng(0)
    state = plant.initial_state(rng.uniform(-500, 500, count), rng.uniform(-500, 500, count), rng.uniform(-3, 3, count))
    law = VectorFieldLaw()
    simulate(plant, curve, law, state, duration_s=0.05, dt_s=0.01, record=False)
    best = 0.0
    for _ in range(3):
        start = time.perf_counter()
        result = simulate(plant, curve, law, state, duration_s=duration_s, dt_s=0.01, record=False)
        best = max(best, count * result.steps / (time.perf_counter() - start))
    return best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="also write the table as Markdown to this file")
    args = parser.parse_args(argv)
    curve = shapes.lemniscate(0.0, 0.0, 350.0)
    table = curve.kernel_table
    rng = np.random.default_rng(1)
    north, east = rng.uniform(-500.0, 500.0, (2, 10_000))
    want, got = np.empty(north.size), np.empty(north.size)
    _scan_all(table, north, east, want)
    _windowed_all(table, north, east, got)
    if not np.array_equal(want, got):
        print("the windowed search disagrees with the scan", file=sys.stderr)
        return 1
    numba.set_num_threads(1)
    scan = per_position_us(_scan_all, table, north, east)
    windowed = per_position_us(_windowed_all, table, north, east)
    numba.set_num_threads(int(getattr(numba.config, "NUMBA_NUM_THREADS")))
    one, many = projection_rate(curve, 1, 60.0), projection_rate(curve, 1000, 2.0)
    lines = [f"nearest sample of {north.size} positions, {table.shape[1]} samples: scan {scan:.2f} µs, "
             f"windowed {windowed:.3f} µs a position ({scan / windowed:.0f}×)",
             f"projection frame, vector field: one UAV {one:.3g} steps/s, 1000 UAVs {many:.3g} agent-steps/s"]
    print("\n".join(lines))
    if args.out:
        table_md = ["| measure | value |", "|---|---|",
                    f"| scan of every sample [µs a position] | {scan:.2f} |",
                    f"| windowed search [µs a position] | {windowed:.3f} |",
                    f"| × | {scan / windowed:.0f} |",
                    f"| projection frame, one UAV [steps/s] | {one:.3g} |",
                    f"| projection frame, 1000 UAVs [agent-steps/s] | {many:.3g} |",
                    f"\nThe 350 m lemniscate's {table.shape[1]} samples, {north.size} positions within ±500 m, one "
                    f"thread for the searches (the best of five passes); the runs on 2 cores. "
                    f"`python benchmarks/nearest_arc.py --out {args.out}`."]
        write_text_atomic(args.out, "\n".join(table_md) + "\n")
    print(json.dumps({"scan_us": scan, "windowed_us": windowed, "projection_one_uav_steps_per_s": round(one),
                      "projection_1000_uavs_agent_steps_per_s": round(many)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
