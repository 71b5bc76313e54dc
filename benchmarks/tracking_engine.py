"""Tracking throughput: steps per second of one UAV in convoy mode with capture, and the wall time
of 2000 tracking runs, through the compiled tracking loop and through the NumPy engine loop
(`simulate(..., compiled=False)`: the same kernels, one call per step), side by side in this run.

    python benchmarks/tracking_engine.py [--out FILE.md]

- One UAV: examples/track_convoy_capture.toml's hard start (8·R_d ahead of a 15 m/s car, heading
  away), convoy mode, 900 s at dt 0.05 s; without the camera and with it (gimbal, projection,
  noise, flat-ground fix and its covariance, Kalman filter: the NumPy loop flies 120 s of it, to
  keep the benchmark short), and the example as it is (auto mode, the camera: `make demo`'s run).
  Floors: ≥ 5e5 steps/s without the camera, ≥ 1e5 with it.
- 2000 runs: auto mode on the capture grid (`experiments.thesis.capture_grid`: ρ, R_d/r, wind and
  64 starts per cell; the first 2000 of its 2112 runs), 900 s at dt 0.05 s each, as one batch
  (the compiled loop spreads its UAVs over both cores). The NumPy loop flies the same batch for
  30 s and is scaled to 900 s. Floor: ≤ 120 s on 2 cores.
Both ways give the same numbers (tests/sim/test_tracking_loop.py). The last line printed is JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from fwguide.build import FlightSetup, build_setup
from fwguide.experiments.thesis.capture_grid import batch_columns, cells_for, grid_starts
from fwguide.experiments.thesis.reference_tracking import AIRSPEED_MPS, BANK_LIMIT_RAD, reference_radius_m
from fwguide.guidance.smc import DubinsSMC
from fwguide.plants import KinematicPlant
from fwguide.scenario import load_scenario
from fwguide.sim import simulate
from fwguide.targets import ConstantVelocityTargets
from fwguide.tracking.modes import TrackingController
from fwguide.tracking.provider import TrackingProvider

EXAMPLE = Path(__file__).parents[1] / "examples" / "track_convoy_capture.toml"
RUNS = 2000
DURATION_S = 900.0
DT_S = 0.05


def timed(setup: FlightSetup, compiled: bool, duration_s: float) -> float:
    start = time.perf_counter()
    simulate(setup.plant, setup.path, setup.law, setup.initial_state, duration_s=duration_s, dt_s=setup.dt_s,
             record=False, seed=setup.seed, compiled=compiled)
    return time.perf_counter() - start


def one_uav(camera: bool, mode: str = "convoy") -> FlightSetup:
    scenario = load_scenario(EXAMPLE)
    tracking = scenario.tracking.model_copy(update={"mode": mode})
    scenario = scenario.model_copy(update={"tracking": tracking, **({} if camera else {"camera": None})})
    return build_setup(scenario)


def grid_batch(count: int) -> FlightSetup:
    """The first `count` runs of auto mode on the capture grid, as one batch."""
    cells, _ = cells_for((0.3, 0.55, 0.7, 0.8), (1.4, 2.0, 3.0), ("still", "across", "against"), ("auto",))
    starts = grid_starts((1.5, 4.0, 12.0, 25.0), tuple(range(0, 360, 45)))
    rows = [(cell, start) for cell in cells for start in starts][:count]
    r = reference_radius_m()
    rho, standoff, wind_n, wind_e, _, north, east, heading = batch_columns(rows)
    plant = KinematicPlant(AIRSPEED_MPS, BANK_LIMIT_RAD, wind_north_mps=wind_n, wind_east_mps=wind_e)
    target = ConstantVelocityTargets(np.zeros(len(rows)), np.zeros(len(rows)), rho * AIRSPEED_MPS, np.zeros(len(rows)))
    controller = TrackingController("auto", standoff, r, AIRSPEED_MPS, allowed_error_fraction=0.2)
    return FlightSetup.of(plant, TrackingProvider(controller, target), DubinsSMC(dubins_radius_m=r),
                          plant.initial_state(north, east, heading), duration_s=DURATION_S, dt_s=DT_S)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="also write the table as Markdown to this file")
    args = parser.parse_args(argv)
    steps = DURATION_S / DT_S + 1
    plain = one_uav(camera=False)
    timed(plain, True, 10.0)  # load the kernels once
    compiled_s = min(timed(plain, True, DURATION_S) for _ in range(3))
    numpy_s = timed(plain, False, DURATION_S)
    camera = one_uav(camera=True)
    timed(camera, True, 10.0)
    camera_s = min(timed(camera, True, DURATION_S) for _ in range(3))
    camera_rate = steps / camera_s
    camera_duration = 120.0
    camera_numpy_rate = (camera_duration / DT_S + 1) / timed(camera, False, camera_duration)
    auto = one_uav(camera=True, mode="auto")  # the example as it is: `make demo`'s run
    auto_rate = steps / min(timed(auto, True, DURATION_S) for _ in range(3))
    auto_numpy_rate = (camera_duration / DT_S + 1) / timed(auto, False, camera_duration)
    print(f"one UAV, convoy with capture, {DURATION_S:g} s: compiled {steps / compiled_s:.3g} steps/s, NumPy loop "
          f"{steps / numpy_s:.3g} steps/s ({numpy_s / compiled_s:.0f}×); with the camera: compiled "
          f"{camera_rate:.3g} steps/s, NumPy loop {camera_numpy_rate:.3g} ({camera_rate / camera_numpy_rate:.0f}×); "
          f"auto mode with the camera: compiled {auto_rate:.3g}, NumPy loop {auto_numpy_rate:.3g}", flush=True)
    batch = grid_batch(RUNS)
    batch_s = timed(batch, True, DURATION_S)
    short = 30.0
    numpy_batch_s = timed(batch, False, short) * DURATION_S / short
    print(f"{RUNS} runs × {DURATION_S:g} s: compiled {batch_s:.1f} s, NumPy loop ≈ {numpy_batch_s:.0f} s "
          f"(30 s flown, scaled; {numpy_batch_s / batch_s:.0f}×)", flush=True)
    figures = {"one_uav_steps_per_s": steps / compiled_s, "one_uav_numpy_steps_per_s": steps / numpy_s,
               "camera_steps_per_s": camera_rate, "camera_numpy_steps_per_s": camera_numpy_rate,
               "auto_camera_steps_per_s": auto_rate, "auto_camera_numpy_steps_per_s": auto_numpy_rate, "runs_2000_s": batch_s, "runs_2000_numpy_s": numpy_batch_s}
    if args.out:
        table = [
            "| measure | compiled loop | NumPy loop | × | floor |", "|---|---|---|---|---|",
            f"| one UAV, convoy with capture, no camera [steps/s] | {steps / compiled_s:.3g} | {steps / numpy_s:.3g} | "
            f"{numpy_s / compiled_s:.0f} | ≥ 5e5 |",
            f"| one UAV, with the camera [steps/s] | {camera_rate:.3g} | {camera_numpy_rate:.3g} | "
            f"{camera_rate / camera_numpy_rate:.0f} | ≥ 1e5 |",
            f"| one UAV, auto mode with the camera (the example as it is) [steps/s] | {auto_rate:.3g} | "
            f"{auto_numpy_rate:.3g} | {auto_rate / auto_numpy_rate:.0f} | – |",
            f"| {RUNS} runs × {DURATION_S:g} s on the capture grid [s] | {batch_s:.1f} | ≈ {numpy_batch_s:.0f} | "
            f"{numpy_batch_s / batch_s:.0f} | ≤ 120 |",
            f"\n`python benchmarks/tracking_engine.py --out {args.out}`, 2 cores. The NumPy loop runs the same "
            "kernels, one call per step (`simulate(..., compiled=False)`); with the camera it flies 120 s."]
        out = Path(args.out)
        temporary = out.with_name(out.name + ".tmp")
        temporary.write_text("\n".join(table) + "\n", encoding="utf-8")
        temporary.replace(out)
    print(json.dumps({k: round(v, 3) for k, v in figures.items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
