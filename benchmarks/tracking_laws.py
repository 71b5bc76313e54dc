"""Every law in every tracking mode (issue 17), one command:

    python benchmarks/tracking_laws.py --out docs/results/tracking_laws.md

Each of the 11 laws flies loiter at ρ = 0.3, R_d = 2.2·r and convoy at (ρ, R_d/r) = (0.3, 1.6),
(0.5, 1.2), (0.5, 1.6), (0.7, 1.4) — loiter infeasible there — from 8 starts at 3·R_d (bearings
every 45°, alternately towards and away from the target), kinematic plant at 20 m/s, 30° bank,
still air, dt 0.05 s. Loiter lasts 8 relative revolutions (the settled half: 4 whole ones), convoy
600 s. Per law and cell: captured starts, the latest capture, and the worst start's settled mean
distance error and max deviation (shares of R_d, over the run's last half). For carrot, nlgl and
plos on the loiter also the offset `tracking.steady_offset` predicts. Floors (tests/
test_tracking_laws.py): the feedback laws ≤ 2 % mean and ≤ 5 % max on the loiter, ≤ 5 % mean in
convoy. Last line printed: JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from fwguide.atomic import json_ready, write_report
from fwguide.frames import min_turn_radius
from fwguide.guidance import LAWS, make_law
from fwguide.plants import KinematicPlant
from fwguide.sim.tracking import simulate_tracking
from fwguide.targets import ConstantVelocityTargets
from fwguide.tracking.loiter import relative_period_s
from fwguide.tracking.modes import TrackingController
from fwguide.tracking.steady_offset import predicted_loiter_offset_m

AIRSPEED_MPS = 20.0
BANK_LIMIT_RAD = math.radians(30.0)
TURN_RADIUS_M = float(min_turn_radius(AIRSPEED_MPS, BANK_LIMIT_RAD))
CELLS = (("loiter", 0.3, 2.2), ("convoy", 0.3, 1.6), ("convoy", 0.5, 1.2), ("convoy", 0.5, 1.6),
         ("convoy", 0.7, 1.4))
GEOMETRIC = ("carrot", "nlgl", "plos")
STARTS = 8


def fly(law_name: str, mode: str, rho: float, over: float, dt_s: float) -> dict:
    standoff = over * TURN_RADIUS_M
    duration = 8.0 * relative_period_s(rho, standoff, AIRSPEED_MPS) if mode == "loiter" else 600.0
    bearing = np.linspace(0.0, 2.0 * np.pi, STARTS, endpoint=False)
    north, east = 3.0 * standoff * np.cos(bearing), 3.0 * standoff * np.sin(bearing)
    heading = np.arctan2(-east, -north) + np.where(np.arange(STARTS) % 2 == 1, math.pi, 0.0)
    plant = KinematicPlant(AIRSPEED_MPS, BANK_LIMIT_RAD)
    target = ConstantVelocityTargets(np.zeros(STARTS), np.zeros(STARTS), np.full(STARTS, rho * AIRSPEED_MPS),
                                     np.zeros(STARTS))
    law = make_law(law_name, {"dubins_radius_m": TURN_RADIUS_M} if law_name == "smc-dubins" else {})
    controller = TrackingController(mode, standoff, TURN_RADIUS_M, AIRSPEED_MPS)
    m = simulate_tracking(plant, law, controller, target, plant.initial_state(north, east, heading),
                          duration_s=duration, dt_s=dt_s, record_every=400).metrics
    capture = m["capture_time_s"]
    row = {"law": law_name, "mode": mode, "ratio": rho, "standoff_over_r": over, "duration_s": duration,
           "captured": int(np.isfinite(capture).sum()),
           "latest_capture_s": float(np.nanmax(capture)) if np.isfinite(capture).any() else None,
           "mean_error": float(np.max(np.abs(m["mean_distance_error_fraction"]))),
           "flown_offset": float(np.mean(m["mean_distance_error_fraction"])),
           "max_deviation": float(np.max(m["max_distance_deviation_fraction"]))}
    if mode == "loiter" and law_name in GEOMETRIC:
        row["predicted_offset"] = predicted_loiter_offset_m(make_law(law_name), standoff, AIRSPEED_MPS, rho) / standoff
    return row


def _f(value, digits=4):
    return "–" if value is None else f"{value:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="Markdown file")
    parser.add_argument("--dt-s", type=float, default=0.05)
    args = parser.parse_args()
    began = time.perf_counter()
    rows = []
    for mode, rho, over in CELLS:
        for name in LAWS:
            rows.append(fly(name, mode, rho, over, args.dt_s))
    lines = ["# Every law in every tracking mode", "",
             "Measured by `python benchmarks/tracking_laws.py --out docs/results/tracking_laws.md` "
             f"({time.perf_counter() - began:.0f} s on this 2-core machine). {STARTS} starts per cell at 3·R_d; "
             "mean = the worst start's |settled mean distance − R_d|/R_d, max = its settled max deviation "
             "(Table 1's measure), both over the run's last half.", ""]
    for mode, rho, over in CELLS:
        lines += [f"## {mode}, ρ = {rho}, R_d = {over}·r", "",
                  "| law | captured | latest capture (s) | mean | max |" + (" mean offset flown | predicted |"
                                                                          if mode == "loiter" else ""),
                  "|---|---|---|---|---|" + ("---|---|" if mode == "loiter" else "")]
        for row in rows:
            if (row["mode"], row["ratio"], row["standoff_over_r"]) != (mode, rho, over):
                continue
            line = (f"| {row['law']} | {row['captured']}/{STARTS} | {_f(row['latest_capture_s'], 1)} | "
                    f"{_f(row['mean_error'])} | {_f(row['max_deviation'])} |")
            if mode == "loiter":
                line += f" {_f(row['flown_offset'])} | {_f(row.get('predicted_offset'))} |"
            lines.append(line)
        lines.append("")
    write_report(args.out, "\n".join(lines))
    print(json.dumps(json_ready({"rows": rows, "seconds": time.perf_counter() - began})))


if __name__ == "__main__":
    main()
