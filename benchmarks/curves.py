"""Curved-path measurements of docs/paths.md, one command:

    python benchmarks/curves.py

(1) the issue's floors on the varying-radius loop (R0 = 4·r_min, a = 0.15, k = 3) for smc-dubins in
both frames: steady RMS cross-track (last quarter of 300 s) with τ_φ = 0, 0.5 s and in a
0.3·v_a wind; (2) path progress on a lemniscate with projection and Serret–Frenet frames.
"""

from __future__ import annotations

import math

import numpy as np

from fwguide.guidance import make_law
from fwguide.paths import shapes
from fwguide.paths.error_frames import SerretFrenetFrame
from fwguide.plants import KinematicPlant
from fwguide.sim import simulate

V, BANK = 20.0, math.radians(30.0)
R_MIN = V**2 / (9.80665 * math.tan(BANK))


def main() -> None:
    loop = shapes.varying_radius_loop(0.0, 0.0, 4 * R_MIN, 0.15, 3)
    starts = (np.array([0.0, 300.0, -200.0]), np.array([0.0, 0.0, 250.0]), np.radians([30.0, 90.0, 200.0]))
    print(f"varying-radius loop: smallest radius {loop.min_radius_m / R_MIN:.3f}·r_min\n")
    print("| frame | τ_φ [s] | wind [m/s] | floor [m] | steady RMS y_e per start [m] | reach [s] |")
    print("|---|---|---|---|---|---|")
    for frame in ("projection", "serret-frenet"):
        for tau, wind, floor in ((0.0, 0.0, 0.5), (0.5, 0.0, 2.0), (0.0, 0.3 * V, 1.0)):
            plant = KinematicPlant(V, BANK, roll_time_constant_s=tau, wind_east_mps=wind)
            path = loop if frame == "projection" else SerretFrenetFrame(loop)
            m = simulate(plant, path, make_law("smc-dubins", roll_time_constant_s=tau), plant.initial_state(*starts),
                         duration_s=300.0, dt_s=0.01, record=False).metrics
            rms = ", ".join(f"{x:.3g}" for x in m["rms_cross_track_m"])
            reach = ", ".join(f"{x:.1f}" for x in m["reach_time_s"])
            print(f"| {frame} | {tau:g} | {wind:g} | {floor:g} | {rms} | {reach} |")
    lemniscate = shapes.lemniscate(0.0, 0.0, 600.0)
    plant = KinematicPlant(V, BANK)
    state = plant.initial_state([0.0, 30.0], [0.0, 0.0], [math.radians(135.0), math.radians(-45.0)])
    print("\nlemniscate (half-width 600 m), two starts at the crossing, 400 s (8000 m flown):\n")
    print("| frame | path progress [m] |")
    print("|---|---|")
    for frame, path in (("projection", lemniscate), ("serret-frenet", SerretFrenetFrame(lemniscate))):
        m = simulate(plant, path, make_law("smc-dubins"), state, duration_s=400.0, dt_s=0.01, record=False).metrics
        print(f"| {frame} | {', '.join(f'{x:.0f}' for x in m['path_progress_m'])} |")


if __name__ == "__main__":
    main()
