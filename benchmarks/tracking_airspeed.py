"""Tracking with an airspeed range against constant airspeed (issue 15), one command:

    python benchmarks/tracking_airspeed.py --out docs/results/tracking_airspeed.md

A constant-velocity target at 6–15 m/s, R_d = 150 m, the UAV at a 20 m/s cruise with a 30° bank
limit and roll lag 0.3 s, starting 300 m behind and 150 m to the left, in still air and a 4 m/s
crosswind, in loiter (where flyable), convoy and auto; each flown at the constant cruise and with
`min_airspeed_mps = 14`, `max_airspeed_mps = 20`, `airspeed_time_constant_s = 2`. Prints, side by
side, the settled distance deviation max |R − R̄|/R_d and the capture time of both, and the
airspeed the pattern settled at; writes the Markdown and a CSV beside it (--out). Last line: JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from fwguide.atomic import json_ready, write_csv_atomic, write_report
from fwguide.scenario import scenario_from_mapping

SPEEDS = {"loiter": (6.0, 10.0, 12.0, 13.5), "convoy": (6.0, 10.0, 12.0, 13.5, 15.0),
          "auto": (6.0, 10.0, 12.0, 13.5, 15.0)}
WINDS = {"still": 0.0, "crosswind": 4.0}


def _scenario(mode: str, speed: float, wind: float, ranged: bool):
    uav = {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": -300.0, "east_m": -150.0, "heading_deg": 0.0,
           "roll_time_constant_s": 0.3, "bank_rate_limit_dps": 60.0}
    if ranged:
        uav.update(min_airspeed_mps=14.0, max_airspeed_mps=20.0, airspeed_time_constant_s=2.0)
    return scenario_from_mapping({
        "simulation": {"duration_s": 600.0, "dt_s": 0.05}, "uav": uav, "wind": {"east_mps": wind},
        "target": {"motion": "constant-velocity", "speed_mps": speed, "course_deg": 0.0},
        "tracking": {"mode": mode, "standoff_m": 150.0}})


def _fly(job: tuple[str, float, str]) -> dict:
    from fwguide.experiments.runs.track import fly_tracking

    mode, speed, wind = job
    row: dict = {"mode": mode, "target_speed_mps": speed, "wind": wind}
    for ranged, tag in ((False, "constant"), (True, "range")):
        run = fly_tracking(_scenario(mode, speed, WINDS[wind], ranged))
        m, t = run.metrics, run.result.time_s
        airspeed = run.result.column("airspeed_mps")
        row[f"{tag}_mode"] = m["mode"]
        row[f"{tag}_deviation"] = m["max_distance_deviation_fraction"]
        row[f"{tag}_mean_error"] = m["mean_distance_error_fraction"]
        row[f"{tag}_capture_s"] = m["capture_time_s"]
        row[f"{tag}_settled_airspeed_mps"] = float(np.mean(airspeed[t >= t[-1] - 100.0]))
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="Markdown results file (a CSV is written beside it)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    start = time.perf_counter()
    jobs = [(mode, speed, wind) for mode, speeds in SPEEDS.items() for speed in speeds for wind in WINDS]
    with ProcessPoolExecutor(max(1, args.workers)) as pool:
        rows = list(pool.map(_fly, jobs))
    seconds = time.perf_counter() - start
    header = ("| mode | v_t [m/s] | wind | deviation, constant | deviation, range | ratio | capture [s], constant | "
              "capture [s], range | settled airspeed [m/s] | mode flown (constant / range) |")
    lines = [header, "|" + "---|" * 10]
    for r in rows:
        ratio = r["range_deviation"] / r["constant_deviation"] if r["constant_deviation"] > 1e-9 else float("nan")
        lines.append(f"| {r['mode']} | {r['target_speed_mps']:g} | {r['wind']} | {r['constant_deviation']:.3f} | "
                     f"{r['range_deviation']:.3f} | {ratio:.2f} | {r['constant_capture_s']:.1f} | "
                     f"{r['range_capture_s']:.1f} | {r['range_settled_airspeed_mps']:.1f} | "
                     f"{r['constant_mode']} / {r['range_mode']} |")
    setup = __doc__.split("\n\n")[2].replace("\n", " ").split(" Prints,")[0]
    text = ("# Tracking with an airspeed range (issue 15)\n\nMeasured with `python benchmarks/tracking_airspeed.py "
            f"--out docs/results/tracking_airspeed.md` ({seconds:.0f} s on this 2-core machine). {setup}\n\n"
            "Deviation: max |R − R̄|/R_d over the run's settled second half (`max_distance_deviation_fraction`, "
            "Table 1's measure); ratio: range / constant.\n\n" + "\n".join(lines) + "\n")
    write_report(args.out, text)
    if args.out is not None:
        write_csv_atomic(args.out.with_suffix(".csv"), rows)
    print(json.dumps(json_ready({"seconds": seconds, "runs": 2 * len(rows)})))
    return 0


if __name__ == "__main__":
    sys.exit(main())
