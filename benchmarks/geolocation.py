"""Geolocation error analysis of issue 5, one command:

    python benchmarks/geolocation.py --out docs/results/geolocation.md

Reference: UAV orbiting a stationary target at 150 m radius, 100 m above it, 20 m/s, 20 Hz;
f = 1000 px, 1280 × 720; σ: GPS 2 m horizontal / 3 m vertical, attitude 1° per axis, gimbal
0.5°, pixel 2 px. Moving target: 10 m/s, UAV on a scripted 250 m orbit around it, 60 s. Writes
the markdown table (atomically) and prints it; the last line printed is JSON with the figures.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from fwguide.atomic import json_ready, write_report
from fwguide.experiments.thesis.geolocation_error import error_budget, exactness, moving_analysis, stationary_analysis


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="markdown file to write")
    parser.add_argument("--runs", type=int, default=100, help="Monte Carlo runs of the stationary case")
    parser.add_argument("--moving-runs", type=int, default=50, help="Monte Carlo runs of the moving case")
    args = parser.parse_args()
    start = time.perf_counter()
    exact = exactness()
    stationary = stationary_analysis(runs_count=args.runs)
    moving = moving_analysis(runs_count=args.moving_runs)
    budget = error_budget()
    elapsed = time.perf_counter() - start
    s = stationary
    lines = [
        "# Geolocation error analysis (issue 5)",
        "",
        f"Measured with `python benchmarks/geolocation.py --out docs/results/geolocation.md` "
        f"({elapsed:.0f} s on the 2-core machine). Reference orbit: 150 m radius, 100 m above the target, "
        "20 m/s, 20 Hz, f = 1000 px, 1280 × 720, gimbal pointing error wobbling ±3° pan / ±2° tilt so the "
        "target is off-centre; noise σ GPS 2 m horizontal / 3 m vertical, attitude 1° per axis, gimbal 0.5°, "
        "pixel 2 px, white per frame unless stated (the last row: GPS and attitude errors first-order "
        "Gauss–Markov with a 20 s correlation time, closer to a real navigation solution).",
        "",
        "## Exact data (floors 1e-6 m in NED, 1e-3 m through lat/lon)",
        "",
        "| construction | largest error [m] |",
        "|---|---|",
        f"| thesis (3.4)–(3.12), local NED | {exact['thesis_max_error_m']:.2e} |",
        f"| general pixel ray, local NED | {exact['ray_max_error_m']:.2e} |",
        f"| thesis vs ray | {exact['thesis_vs_ray_max_m']:.2e} |",
        f"| `fwguide geolocate` pipeline, WGS-84 through pymap3d | {exact['geodetic_max_error_m']:.2e} |",
        "",
        f"## Stationary target, {s['runs']} Monte Carlo runs of one orbit ({s['frames_per_run']} frames each)",
        "",
        "Single frame: every frame of every run. Filtered: the estimate at the end of the orbit, one per run. "
        "`kalman q=0.5`: CV model expecting a moving target; `stationary`: CV with the velocity known to be 0 "
        "(the covariance-weighted mean of the orbit's fixes); `calibrated`: target and yaw/tilt bias estimated "
        "together by least squares on the pixels (`fwguide.sensing.calibration`).",
        "",
        "| case | single CEP [m] | single CE90 [m] | kalman q=0.5 CEP [m] | stationary CEP [m] | stationary CE90 [m] | calibrated CEP [m] | ratio stationary/single (floor ≤ 0.5) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, name in (("no_bias", "reference noise"), ("yaw_bias", "reference noise + 1° yaw bias"),
                        ("correlated", "reference noise, GPS/attitude Gauss–Markov T = 20 s")):
        lines.append(
            f"| {name} | {s[f'{label}_single_cep_m']:.2f} | {s[f'{label}_single_ce90_m']:.2f} | "
            f"{s[f'{label}_kalman_cep_m']:.2f} | {s[f'{label}_kalman_stationary_cep_m']:.2f} | "
            f"{s[f'{label}_kalman_stationary_ce90_m']:.2f} | {s[f'{label}_calibrated_cep_m']:.2f} | "
            f"{s[f'{label}_kalman_stationary_cep_m'] / s[f'{label}_single_cep_m']:.3f} |")
    lines += [
        "",
        f"Estimated yaw bias (truth 1°): mean {s['yaw_bias_estimated_yaw_bias_mean_deg']:.3f}°, "
        f"s.d. {s['yaw_bias_estimated_yaw_bias_sd_deg']:.3f}° over the runs; without a bias: mean "
        f"{s['no_bias_estimated_yaw_bias_mean_deg']:.3f}°, s.d. {s['no_bias_estimated_yaw_bias_sd_deg']:.3f}°.",
        "",
        "## Error budget: single-frame CEP with one source at a time",
        "",
        "| source | CEP [m] | CE90 [m] |",
        "|---|---|---|",
        *[f"| {name} | {c:.2f} | {c90:.2f} |" for name, (c, c90) in budget.items()],
        "",
        f"## Moving target, 10 m/s, {moving['runs']} runs of 60 s: velocity error RMS over t ≥ {moving['settle_s']:g} s (floor ≤ 0.5 m/s)",
        "",
        "| estimator | velocity RMS error [m/s] |",
        "|---|---|",
        *[f"| {name} | {value:.3f} |" for name, value in moving["velocity_rms_mps"].items()],
        "",
        f"Finite differences (3.20) on exact fixes: largest velocity error {moving['fd_exact_max_error_mps']:.1e} m/s.",
        "",
    ]
    text = "\n".join(lines)
    write_report(args.out, text)
    figures = {"exact": exact, "stationary": stationary, "moving": moving, "budget": budget, "seconds": elapsed}
    print(json.dumps(json_ready(figures)))


if __name__ == "__main__":
    main()
