"""Missions flown with their planned turns, on a grid of airspeeds, winds and starts.

    python benchmarks/missions.py [--out docs/results/missions.md]

Two missions — a lawnmower of 6 lanes 400 m long and 0.5·r_min apart (r_min at the airspeed and
30°), and six 100 m legs with 150° turns between them — written as .plan files and flown by
`[path] type = "mission"` with the default turn radius (docs/missions.md), smc-dubins, τ_φ 0.3 s,
dt 0.02 s (`fwguide.experiments.runs.mission_cases`, which the tests fly too); airspeeds 15, 20,
25 m/s, still air and 4 m/s towards north, east and south-west; then the lawnmower
at 20 m/s from three starts off the route. Printed per run: completed, the worst |cross-track| over
the planned turns, over the whole mission after capture, the extra length of the turns, and the
turn radius planned; then, at 20 m/s in still air, the worst turn against the bank fraction m of an
explicit turn radius r_min/m.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

from fwguide.atomic import write_atomic
from fwguide.experiments.runs.mission_cases import lawnmower, mission_scenario, zigzag
from fwguide.experiments.runs.single import fly
from fwguide.frames import min_turn_radius

BANK_DEG = 30.0


def fly_mission(folder: Path, points, airspeed: float, wind: tuple[float, float], start=None, heading_deg=None,
                turn_radius_m=None) -> dict:
    run = fly(mission_scenario(folder, points, airspeed_mps=airspeed, wind=wind, start=start, heading_deg=heading_deg,
                               turn_radius_m=turn_radius_m, record_every=50))
    record = run.result.route_record
    turns = [f["max_abs_cross_track_m"] for p, f in zip(record.route.pieces, record.flown(0)) if p.kind == "turn"]
    return {"completed": run.metrics["mission_completed"], "worst_turn_m": max(turns),
            "max_after_capture_m": run.metrics["max_abs_cross_track_m"], "mission_time_s": run.metrics["mission_time_s"],
            "extra_length_m": record.route.route.extra_length_m, "turn_radius_m": record.route.route.turn_radius_m}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="Also write the tables as markdown here.")
    args = parser.parse_args()
    started = time.perf_counter()
    rows = []
    margins = []
    with tempfile.TemporaryDirectory() as folder:
        for airspeed in (15.0, 20.0, 25.0):
            r_min = float(min_turn_radius(airspeed, math.radians(BANK_DEG)))
            for wind in ((0.0, 0.0), (4.0, 0.0), (0.0, 4.0), (-2.83, -2.83)):
                for name, points in (("lanes 0.5·r_min", lawnmower(0.5 * r_min)), ("150° / 100 m", zigzag())):
                    result = fly_mission(Path(folder), points, airspeed, wind)
                    rows.append((name, f"{airspeed:g}", f"{wind[0]:g}, {wind[1]:g}", "on the route", result))
                    print(rows[-1][:4], result, flush=True)
        r_min = float(min_turn_radius(20.0, math.radians(BANK_DEG)))
        for start, heading in (((-300.0, 200.0), 180.0), ((200.0, -400.0), 90.0), ((0.0, 0.0), 180.0)):
            result = fly_mission(Path(folder), lawnmower(0.5 * r_min), 20.0, (0.0, 0.0), start, heading)
            rows.append(("lanes 0.5·r_min", "20", "0, 0", f"({start[0]:g}, {start[1]:g}) heading {heading:g}°", result))
            print(rows[-1][:4], result, flush=True)
        for fraction in (0.9, 0.8, 0.7, 0.6, 0.5):
            lanes = fly_mission(Path(folder), lawnmower(0.5 * r_min), 20.0, (0.0, 0.0), turn_radius_m=r_min / fraction)
            zig = fly_mission(Path(folder), zigzag(), 20.0, (0.0, 0.0), turn_radius_m=r_min / fraction)
            margins.append((fraction, r_min / fraction, lanes["worst_turn_m"], zig["worst_turn_m"]))
            print(margins[-1], flush=True)
    elapsed = time.perf_counter() - started
    lines = ["# Missions flown with their planned turns", "",
             "Measured by `python benchmarks/missions.py --out docs/results/missions.md` "
             f"({elapsed:.0f} s on 2 cores): smc-dubins, 30°, τ_φ 0.3 s, dt 0.02 s, default turn radius "
             "(docs/missions.md).", "",
             "| mission | airspeed [m/s] | wind n, e [m/s] | start | completed | worst turn [m] | max after capture [m] "
             "| mission time [s] | extra length [m] | turn radius [m] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name, airspeed, wind, start, r in rows:
        lines.append(f"| {name} | {airspeed} | {wind} | {start} | {r['completed']} | {r['worst_turn_m']:.3f} | "
                     f"{r['max_after_capture_m']:.3f} | {r['mission_time_s']:.1f} | {r['extra_length_m']:.0f} | "
                     f"{r['turn_radius_m']:.1f} |")
    lines += ["", "An explicit turn radius r_min/m at 20 m/s, still air: the worst planned turn against m "
              "(the default's m is 0.615 at 30° and τ_φ 0.3 s).", "",
              "| m | turn radius [m] | lanes 0.5·r_min [m] | 150° / 100 m [m] |", "|---|---|---|---|"]
    lines += [f"| {m:g} | {r:.1f} | {a:.3f} | {b:.3f} |" for m, r, a, b in margins]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out is not None:
        write_atomic(args.out, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    worst = max(r["worst_turn_m"] for *_, r in rows)
    print(json.dumps({"runs": len(rows), "worst_turn_m": worst, "all_completed": all(r["completed"] for *_, r in rows),
                      "seconds": round(elapsed, 1)}))
    return 0 if worst <= 2.0 else 1


if __name__ == "__main__":
    sys.exit(main())
