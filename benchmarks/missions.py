"""Missions flown with their planned turns, on a grid of airspeeds, winds and starts.

    python benchmarks/missions.py [--out docs/results/missions.md]

Two missions — a lawnmower of 6 lanes 400 m long and 0.5·r_min apart (r_min at the airspeed and
30°), and six 100 m legs with 150° turns between them — written as .plan files and flown by
`[path] type = "mission"` with the default turn radius (docs/missions.md), smc-dubins, τ_φ 0.3 s,
dt 0.02 s; airspeeds 15, 20, 25 m/s, still air and 4 m/s towards north, east and south-west; then the lawnmower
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
from fwguide.experiments.runs.single import fly
from fwguide.frames import min_turn_radius
from fwguide.maps import GeoOrigin
from fwguide.missions.export import plan_document
from fwguide.paths.route_plan import RoutePoint
from fwguide.scenario import scenario_from_mapping

ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)
BANK_DEG = 30.0


def lawnmower(spacing: float, lanes: int = 6, length: float = 400.0) -> list[tuple[float, float]]:
    points: list[tuple[float, float]] = []
    for k in range(lanes):
        ends = [(0.0, spacing * k), (length, spacing * k)]
        points += ends if k % 2 == 0 else ends[::-1]
    return points


def zigzag(turn_deg: float = 150.0, legs: int = 6, length: float = 100.0) -> list[tuple[float, float]]:
    points, course = [(0.0, 0.0)], 0.0
    for k in range(legs):
        north, east = points[-1]
        points.append((north + length * math.cos(course), east + length * math.sin(course)))
        course += math.radians(turn_deg) * (1 if k % 2 == 0 else -1)
    return points


def fly_mission(folder: Path, points, airspeed: float, wind: tuple[float, float], start=None, heading_deg=None,
                turn_radius_m=None) -> dict:
    plan = folder / "m.plan"
    plan.write_text(json.dumps(plan_document([RoutePoint(*p) for p in points], ORIGIN, 60.0, airspeed)),
                    encoding="utf-8")
    first = math.degrees(math.atan2(points[1][1] - points[0][1], points[1][0] - points[0][0]))
    north, east = start if start is not None else points[0]
    path = {"type": "mission", "file": str(plan)}
    if turn_radius_m is not None:
        path["turn_radius_m"] = turn_radius_m
    ground = max(airspeed - math.hypot(*wind), 1.0)
    length = sum(math.dist(a, b) for a, b in zip(points, points[1:]))
    scenario = scenario_from_mapping({
        "simulation": {"duration_s": round(4.0 * length / ground + 200.0), "dt_s": 0.02, "record_every": 50},
        "uav": {"airspeed_mps": airspeed, "bank_limit_deg": BANK_DEG, "roll_time_constant_s": 0.3, "north_m": north,
                "east_m": east, "heading_deg": first if heading_deg is None else heading_deg},
        "wind": {"north_mps": wind[0], "east_mps": wind[1]},
        "path": path, "guidance": {"law": "smc-dubins"}})
    run = fly(scenario)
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
