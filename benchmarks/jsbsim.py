"""Every path-following law on JSBSim beside its kinematic prediction (issue 7), one command:

    python benchmarks/jsbsim.py --out docs/results/jsbsim.md

c172x (50 m/s) and J3Cub (30 m/s), bank limit 30°, a line (start 600 m / 300 m to its right,
flying parallel) and an orbit (radius 1.8·r_min, start at the centre heading east), still air and
a 5 m/s crosswind (towards east; across the northbound line). Physics 120 Hz, guidance 20 Hz,
reach band 2 m. The kinematic prediction is the same scenario on the kinematic plant with the
bank loop's identified τ_φ. Also: identification per aircraft, and the cost of N FDMs in lock-step.
The last line printed is JSON with every figure.
"""

from __future__ import annotations

import sys
from pathlib import Path

# This file is named like the package it drives: keep `import jsbsim` from importing it.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from fwguide.atomic import json_ready, write_report  # noqa: E402
from fwguide.experiments.runs.compare import compare  # noqa: E402
from fwguide.frames import min_turn_radius  # noqa: E402
from fwguide.guidance import LAWS, make_law  # noqa: E402
from fwguide.paths import LinePath  # noqa: E402
from fwguide.plants.identification import identify_bank_response  # noqa: E402
from fwguide.plants.jsbsim_plant import JSBSimPlant  # noqa: E402
from fwguide.scenario import scenario_from_mapping  # noqa: E402
from fwguide.sim import simulate  # noqa: E402

AIRCRAFT = {"c172x": (50.0, 600.0, 150.0), "J3Cub": (30.0, 300.0, 120.0)}  # airspeed, line offset, duration
BANK_DEG = 30.0


def scenario(aircraft: str, path: str, wind_east: float):
    speed, offset, duration = AIRCRAFT[aircraft]
    radius = 1.8 * float(min_turn_radius(speed, math.radians(BANK_DEG)))
    if path == "line":
        path_table = {"type": "line", "north_m": 0.0, "east_m": 0.0, "course_deg": 0.0}
        uav = {"north_m": 0.0, "east_m": offset, "heading_deg": 0.0}
    else:
        path_table = {"type": "orbit", "north_m": 0.0, "east_m": 0.0, "radius_m": round(radius), "direction": "cw"}
        uav = {"north_m": 0.0, "east_m": 0.0, "heading_deg": 90.0}
        duration = 2.0 * math.pi * radius / speed * 1.6
    return scenario_from_mapping({
        "simulation": {"duration_s": round(duration), "dt_s": 1.0 / 120.0},
        "plant": {"type": "jsbsim", "aircraft": aircraft, "guidance_rate_hz": 20.0},
        "uav": {"airspeed_mps": speed, "bank_limit_deg": BANK_DEG, "altitude_m": 300.0, **uav},
        "wind": {"east_mps": wind_east},
        "metrics": {"reach_band_m": 2.0},
        "path": path_table,
        "guidance": {"law": "smc-dubins"},
    })


def scaling(counts=(1, 4, 16), seconds: float = 5.0) -> dict:
    """Wall time per simulated second and per aircraft-physics-step for N FDMs in lock-step."""
    out = {}
    for count in counts:
        plant = JSBSimPlant("J3Cub", 30.0, math.radians(30.0))
        state = plant.initial_state(np.zeros(count), np.linspace(50.0, 400.0, count), np.zeros(count), 300.0)
        law = make_law("smc-dubins", roll_time_constant_s=0.6)
        start = time.perf_counter()
        simulate(plant, LinePath(0.0, 0.0, 0.0), law, state, duration_s=seconds, dt_s=0.05, record=False)
        elapsed = time.perf_counter() - start
        out[count] = {"wall_per_sim_second_s": elapsed / seconds,
                      "us_per_aircraft_physics_step": elapsed / (seconds * 120 * count) * 1e6}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--laws", default=",".join(LAWS))
    args = parser.parse_args()
    laws = [name for name in args.laws.split(",") if name]
    start = time.perf_counter()
    identification = {ac: identify_bank_response(ac, AIRCRAFT[ac][0]).summary() for ac in AIRCRAFT}
    rows = []
    for aircraft in AIRCRAFT:
        for path in ("line", "orbit"):
            for wind in (0.0, 5.0):
                runs = compare(scenario(aircraft, path, wind), laws, plants=["kinematic", "jsbsim"])
                half = len(runs) // 2
                for kin, six in zip(runs[:half], runs[half:]):
                    rows.append({"aircraft": aircraft, "path": path, "wind_east_mps": wind, "law": six.metrics["law"],
                                 **{f"jsbsim_{k}": six.metrics[k] for k in ("reach_time_s", "rms_cross_track_m",
                                                                          "max_altitude_deviation_m", "max_abs_bank_deg",
                                                                          "max_sideslip_deg")},
                                 **{f"kinematic_{k}": kin.metrics[k] for k in ("reach_time_s", "rms_cross_track_m",
                                                                             "max_abs_bank_deg")}})
                print(f"{aircraft} {path} wind {wind:g}: done ({time.perf_counter() - start:.0f} s)", flush=True)
    scale = scaling()
    elapsed = time.perf_counter() - start

    def num(value, digits=3):
        return "–" if value is None or (isinstance(value, float) and not math.isfinite(value)) else f"{value:.{digits}g}"

    lines = [
        "# Guidance laws on JSBSim beside the kinematic prediction (issue 7)",
        "",
        f"Measured with `python benchmarks/jsbsim.py --out docs/results/jsbsim.md` ({elapsed:.0f} s on the 2-core "
        "machine). Bank limit 30°, physics 120 Hz, guidance 20 Hz, reach band 2 m; line: start 600 m (c172x) / "
        "300 m (J3Cub) to the right flying parallel; orbit: radius 1.8·r_min, clockwise, start at the centre "
        "heading east; wind 0 or 5 m/s towards east (a crosswind on the northbound line). 'kin' = the same "
        "scenario on the kinematic plant with the identified τ_φ. RMS cross-track over the last quarter of the run; "
        "altitude deviation is the largest |h − h_c| over the whole run, capture included.",
        "",
        "## Bank-loop identification (`fwguide identify`)",
        "",
        "| aircraft | airspeed [m/s] | t63 [s] | overshoot [%] | settling 5 % [s] | τ_φ fitted [s] |",
        "|---|---|---|---|---|---|",
        *[f"| {ac} | {d['airspeed_mps']:g} | {d['t63_s']:.3f} | {d['overshoot_percent']:.1f} | {d['settling_time_s']:.2f} | "
          f"{d['roll_time_constant_s']:.3f} |" for ac, d in identification.items()],
        "",
        "## Every law",
        "",
        "| aircraft | path | wind [m/s] | law | reach [s] JSBSim | reach [s] kin | ratio | RMS y_e [m] JSBSim | RMS y_e [m] kin | max \\|Δh\\| [m] | max bank [°] JSBSim | max bank [°] kin | max β [°] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ratio = None
        if r["jsbsim_reach_time_s"] is not None and r["kinematic_reach_time_s"] not in (None, 0.0):
            ratio = r["jsbsim_reach_time_s"] / r["kinematic_reach_time_s"]
        r["reach_ratio_jsbsim_over_kinematic"] = ratio
        lines.append(
            f"| {r['aircraft']} | {r['path']} | {r['wind_east_mps']:g} | {r['law']} | {num(r['jsbsim_reach_time_s'])} | "
            f"{num(r['kinematic_reach_time_s'])} | {num(ratio)} | {num(r['jsbsim_rms_cross_track_m'], 2)} | "
            f"{num(r['kinematic_rms_cross_track_m'], 2)} | {num(r['jsbsim_max_altitude_deviation_m'], 2)} | "
            f"{num(r['jsbsim_max_abs_bank_deg'])} | {num(r['kinematic_max_abs_bank_deg'])} | {num(r['jsbsim_max_sideslip_deg'], 2)} |")
    floor = next(r for r in rows if r["aircraft"] == "c172x" and r["path"] == "line" and r["wind_east_mps"] == 5.0
                 and r["law"] == "smc-dubins")
    lines += [
        "",
        "## Floors: smc-dubins, c172x, line, 5 m/s crosswind",
        "",
        "| figure | measured | floor |",
        "|---|---|---|",
        f"| steady RMS cross-track [m] | {floor['jsbsim_rms_cross_track_m']:.3f} | ≤ 1.0 (aim 0.5) |",
        f"| max altitude deviation [m] | {floor['jsbsim_max_altitude_deviation_m']:.2f} | ≤ 5 |",
        f"| reach time JSBSim / kinematic | {floor['reach_ratio_jsbsim_over_kinematic']:.3f} | within 0.85 … 1.15 |",
        "",
        "## N aircraft in lock-step (J3Cub, smc-dubins, 5 s simulated)",
        "",
        "| N | wall time per simulated second [s] | µs per aircraft-physics-step |",
        "|---|---|---|",
        *[f"| {n} | {d['wall_per_sim_second_s']:.3f} | {d['us_per_aircraft_physics_step']:.1f} |" for n, d in scale.items()],
        "",
    ]
    text = "\n".join(lines)
    write_report(args.out, text)
    print(json.dumps(json_ready({"identification": identification, "rows": rows, "scaling": scale,
                                 "seconds": elapsed})))


if __name__ == "__main__":
    main()
