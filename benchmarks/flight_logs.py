"""PX4 logs of fwguide's own flights, read back: geolocation and scoring round trips on a grid.

    python benchmarks/flight_logs.py [--out docs/results/flight-logs.md]

Missions (a 4-leg zigzag with 120° turns, 300 m legs; the 6-lane lawnmower of docs/missions.md)
flown by smc-dubins at 20 m/s, τ_φ 0.3 s, dt 0.02 s, recorded every step, in still air and in a
4 m/s wind, from the first waypoint and from off the route; each flight written as a ULog file
(`experiments.runs.flight_log`) with a gimbal pointed at a ground point, logged in the earth and
in the heading frame. Printed per flight: the largest error of a second ground point geolocated
back from detections synthesised with the log's poses (40 detection times, half on samples, half
between them), in-process and through `fwguide geolocate`'s CSV (10 decimals of a degree, heights to
1e-6 m); the largest difference of `fwguide score`'s metre figures (rms, overshoot, after-reach
and after-capture cross-track, progress, every leg's max cross-track) from the flight's own; and
the difference of its mission time.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pymap3d

from fwguide.atomic import write_atomic
from fwguide.experiments.runs.flight_log import write_flight_log
from fwguide.experiments.runs.geolocate import geolocate_frames, write_geolocation_csv
from fwguide.experiments.runs.log_geolocate import log_frames, synthesise_detections
from fwguide.experiments.runs.mission_cases import HOME, lawnmower, mission_scenario, zigzag
from fwguide.experiments.runs.score import score_log
from fwguide.experiments.runs.single import fly
from fwguide.flightlogs.ulog import read_log
from fwguide.sensing.camera import PinholeCamera
from fwguide.sensing.camera_noise import CameraNoise
from fwguide.sensing.geolocation import Geolocator
from fwguide.sensing.terrain import FlatTerrain

CAMERA = PinholeCamera(800.0, 1280, 720)
METRES = ("rms_cross_track_m", "overshoot_m", "max_abs_cross_track_after_reach_m", "max_abs_cross_track_m",
          "path_progress_m")


def _distance_m(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    north, east, down = pymap3d.geodetic2ned(a[:, 0], a[:, 1], a[:, 2], b[:, 0], b[:, 1], b[:, 2])
    return np.sqrt(north**2 + east**2 + down**2)


def _round_trip(log_path: Path, aim: np.ndarray, duration_s: float, folder: Path) -> tuple[float, float]:
    log = read_log(log_path)
    target = np.array(HOME.geodetic(aim[0] + 18.0, aim[1] - 12.0, 0.0)).reshape(1, 3)
    # even ones on the 0.02 s samples, odd ones between them
    times = np.round(np.linspace(0.0, duration_s, 40) / 0.02) * 0.02 + np.where(np.arange(40) % 2 == 1, 0.0123, 0.0)
    times = np.clip(times, 0.0, duration_s)
    detections, in_view = synthesise_detections(log, CAMERA, target, times)
    frames = log_frames(log, detections, "detections").frames
    run = geolocate_frames(frames, Geolocator(CAMERA, FlatTerrain(float(target[0, 2]))), CameraNoise(), "none")
    seen = np.flatnonzero(in_view)
    in_process = float(_distance_m(run.target_geodetic[seen], np.repeat(target, seen.size, axis=0)).max())
    out = write_geolocation_csv(folder / "fixes.csv", run)
    with out.open() as handle:
        rows = [r for r in csv.DictReader(handle) if r["status"] == "measured"]
    fixes = np.array([[float(r["target_lat_deg"]), float(r["target_lon_deg"]), float(r["target_alt_m"])] for r in rows])
    through_csv = float(_distance_m(fixes, np.repeat(target, len(rows), axis=0)).max())
    return in_process, through_csv


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="also write the table as markdown here")
    args = parser.parse_args()
    started = time.perf_counter()
    lines = ["| mission | wind [m/s] | start | gimbal frame | geolocation in-process [m] | through the CSV [m] | "
             "score − own, metres [m] | mission time difference [s] |", "|---|---|---|---|---|---|---|---|"]
    worst = {"in": 0.0, "csv": 0.0, "score": 0.0}
    missions = {"zigzag 120°": zigzag(120.0, legs=4, length_m=300.0), "lawnmower": lawnmower(35.0)}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, points in missions.items():
            for wind in ((0.0, 0.0), (4.0 / math.sqrt(2), -4.0 / math.sqrt(2))):
                for start_name, start, heading in (("first waypoint", None, None), ("off the route", (-150.0, 120.0), 200.0)):
                    scenario = mission_scenario(folder, points, wind=wind, start=start, heading_deg=heading,
                                                record_every=1)
                    run = fly(scenario)
                    duration = float(run.result.trace.time_s[-1])
                    aim = np.array([float(np.mean([p[0] for p in points])), float(np.mean([p[1] for p in points])), 0.0])
                    for frame in ("earth", "heading"):
                        log_path = write_flight_log(folder / f"{frame}.ulg", run.result, HOME, wind_mps=wind,
                                                    aim_ned=aim, gimbal_frame=frame)
                        in_process, through_csv = _round_trip(log_path, aim, duration, folder)
                        score = score_log(read_log(log_path), folder / "m.plan", folder,
                                          turn_radius_m=run.path.route.turn_radius_m, roll_time_constant_s=0.3)
                        gaps = [abs(score.metrics[k] - run.metrics[k]) for k in METRES]
                        for own, scored in zip(run.result.route_record.flown(0), score.record.flown(0)):
                            if math.isfinite(own["max_abs_cross_track_m"]):
                                gaps.append(abs(own["max_abs_cross_track_m"] - scored["max_abs_cross_track_m"]))
                        time_gap = abs(score.metrics["mission_time_s"] - run.metrics["mission_time_s"])
                        worst.update({"in": max(worst["in"], in_process), "csv": max(worst["csv"], through_csv),
                                      "score": max(worst["score"], max(gaps))})
                        line = (f"| {name} | {math.hypot(*wind):.0f} | {start_name} | {frame} | {in_process:.1e} | "
                                f"{through_csv:.1e} | {max(gaps):.1e} | {time_gap:.1e} |")
                        lines.append(line)
                        print(line, flush=True)
    elapsed = time.perf_counter() - started
    summary = (f"\nWorst: geolocation {worst['in']:.1e} m in-process (floor 1e-6), {worst['csv']:.1e} m through the "
               f"CSV (floor 2e-5); score {worst['score']:.1e} m from the flights' own metrics (floor 1e-6). "
               f"{elapsed:.0f} s.")
    print(summary)
    ok = worst["in"] <= 1e-6 and worst["csv"] <= 2e-5 and worst["score"] <= 1e-6
    if args.out:
        text = ("# Flight logs read back\n\n`python benchmarks/flight_logs.py --out docs/results/flight-logs.md`"
                " (its docstring says what is measured).\n\n" + "\n".join(lines) + "\n" + summary + "\n")
        write_atomic(args.out, lambda target: target.write_text(text, encoding="utf-8"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
