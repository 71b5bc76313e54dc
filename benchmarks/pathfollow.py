"""Path-following benchmark: every law against the time-optimal limit, in wind, with an inner-loop
lag, in excess wind, in turbulence and with navigation noise. One command:

    python benchmarks/pathfollow.py [--out docs/results/pathfollow.md] [--quick]

Prints Markdown tables (and writes them to --out). Kinematic plant, v_a = 20 m/s, φ_max = 30°,
dt = 0.01 s, every law with its defaults. Start grid: |y_e0| ∈ {10, 50, 100, 200, 500} m ×
χ_e0 ∈ {−150°, −120°, …, 180°} (60 starts), right of a northbound line.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from fwguide.atomic import write_atomic
from fwguide.guidance import LAWS, make_law
from fwguide.paths import LinePath, OrbitPath
from fwguide.plants import KinematicPlant
from fwguide.sensing import NavigationNoise
from fwguide.sim import simulate
from fwguide.sim.limit import limit_metrics
from fwguide.turbulence import DrydenTurbulence

V = 20.0
BANK = math.radians(30.0)
DT = 0.01
OFFSETS = [10.0, 50.0, 100.0, 200.0, 500.0]
COURSES_DEG = list(range(-150, 181, 30))


def grid():
    y0 = np.repeat(OFFSETS, len(COURSES_DEG))
    chi0 = np.tile(np.radians(COURSES_DEG), len(OFFSETS))
    return y0, chi0


def table(headers, rows):
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(rows_item) + " |" for rows_item in rows]
    return "\n".join(lines)


def fmt(x, digits=3):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}g}" if abs(x) < 1e4 else f"{x:.3g}"


def still_air(tau, duration):
    y0, chi0 = grid()
    plant = KinematicPlant(V, BANK, roll_time_constant_s=tau)
    state = plant.initial_state(0.0 * y0, y0, chi0)
    rows, medians = [], {}
    for name in LAWS:
        law = make_law(name, roll_time_constant_s=tau)
        m = simulate(plant, LinePath(0.0, 0.0, 0.0), law, state, duration_s=duration, dt_s=DT, record=False).metrics
        lim = limit_metrics(y0, chi0, m["reach_time_s"], speed_mps=V, bank_limit_rad=BANK, reach_band_m=1.0)
        ratio = lim["reach_ratio"]
        excess = m["overshoot_m"] - lim["optimal_overshoot_m"]
        tv = m["bank_total_variation_deg"] / lim["optimal_bank_total_variation_deg"]
        never = int(np.isnan(m["reach_time_s"]).sum())
        medians[name] = float(np.nanmedian(ratio))
        rows.append([name, fmt(np.nanmedian(ratio)), fmt(np.nanmax(ratio)), fmt(np.nanmin(ratio)), fmt(np.max(excess), 2),
                     fmt(np.median(tv), 3), fmt(np.max(tv), 3), str(never)])
    rank = sorted(medians, key=medians.get)
    headers = ["law", "median reach_ratio", "max reach_ratio", "min reach_ratio", "max overshoot beyond optimal [m]",
               "median bank TV / bang-bang", "max bank TV / bang-bang", "starts never reached"]
    return table(headers, rows), rank


WIND_FRACTIONS = [0.2, 0.5, 0.8]
WIND_DIRECTIONS = {"cross": (0.0, 1.0), "head": (-1.0, 0.0), "tail": (1.0, 0.0)}
STEADY_STARTS = [(0.0, 50.0, 0.0), (0.0, -80.0, 90.0), (0.0, 150.0, 180.0)]


def steady_wind(tau, duration):
    """Steady RMS cross-track (last quarter) on a line, wind across/against/along it, and on a
    200 m orbit for the winds its radius allows ((v_a + w)²/(g·tan φ_max) ≤ R)."""
    cases = [(d, f) for d in WIND_DIRECTIONS for f in WIND_FRACTIONS]
    north, east, heading, wn, we = [], [], [], [], []
    for direction, fraction in cases:
        for n0, e0, h0 in STEADY_STARTS:
            north.append(n0), east.append(e0), heading.append(math.radians(h0))
            wn.append(WIND_DIRECTIONS[direction][0] * fraction * V), we.append(WIND_DIRECTIONS[direction][1] * fraction * V)
    radius = 200.0
    orbit_fractions = [f for f in WIND_FRACTIONS if (V + f * V) ** 2 / (9.80665 * math.tan(BANK)) <= radius]
    rows = []
    for name in LAWS:
        law = make_law(name, roll_time_constant_s=tau)
        plant = KinematicPlant(V, BANK, roll_time_constant_s=tau, wind_north_mps=np.array(wn), wind_east_mps=np.array(we))
        state = plant.initial_state(np.array(north), np.array(east), np.array(heading))
        m = simulate(plant, LinePath(0.0, 0.0, 0.0), law, state, duration_s=duration, dt_s=DT, record=False).metrics
        rms = m["rms_cross_track_m"].reshape(len(cases), len(STEADY_STARTS)).max(axis=1)
        row = [name] + [fmt(x, 2) for x in rms]
        o_wn = np.repeat([f * V for f in orbit_fractions], 2)
        plant = KinematicPlant(V, BANK, roll_time_constant_s=tau, wind_north_mps=o_wn, wind_east_mps=0.0 * o_wn)
        starts = np.tile([0.0, 400.0], len(orbit_fractions))
        state = plant.initial_state(starts, 0.0 * starts, np.tile([0.0, math.pi], len(orbit_fractions)))
        m = simulate(plant, OrbitPath(0.0, 0.0, radius, 1), law, state, duration_s=duration, dt_s=DT, record=False).metrics
        row += [fmt(x, 2) for x in m["rms_cross_track_m"].reshape(len(orbit_fractions), 2).max(axis=1)]
        rows.append(row)
    headers = ["law"] + [f"line {d} {f:g}·v_a" for d, f in cases] + [f"orbit R=200 m {f:g}·v_a" for f in orbit_fractions]
    return table(headers, rows)


def excess_wind(duration):
    """Wind 1.2·v_a across a northbound line: heading's largest distance from into-wind over the
    last half, and the mean ground drift speed over it."""
    rows = []
    wind = 1.2 * V
    into_wind = math.atan2(-wind, 0.0)  # wind blows towards east, so into-wind is west (−90°)
    for name in ("npfg", "l1", "smc-dubins", "vector-field"):
        plant = KinematicPlant(V, BANK, wind_east_mps=wind)
        state = plant.initial_state(np.zeros(3), np.array([0.0, -200.0, 200.0]), np.radians([0.0, 90.0, -90.0]))
        result = simulate(plant, LinePath(0.0, 0.0, 0.0), LAWS[name](), state, duration_s=duration, dt_s=DT, record_every=10)
        trace = result.trace
        half = trace.time_s >= 0.5 * duration
        heading = trace["heading_rad"][half]
        off = np.abs(np.angle(np.exp(1j * (heading - into_wind)))).max()
        t = trace.time_s[half]
        drift = (trace["east_m"][half][-1] - trace["east_m"][half][0]) / (t[-1] - t[0])
        bounded = bool(np.all(np.isfinite(trace["bank_cmd_rad"])))
        rows.append([name, fmt(math.degrees(off), 3), fmt(float(np.max(drift)), 3), fmt(float(np.min(drift)), 3), "yes" if bounded else "no"])
    headers = ["law", "max heading off into-wind [deg], last half", "max downwind drift [m/s]", "min downwind drift [m/s]", "finite commands"]
    return table(headers, rows)


def robustness(duration):
    starts = [(0.0, 50.0, 0.0), (0.0, -100.0, 60.0), (0.0, 200.0, -120.0)]
    north, east, heading = (np.array(c, dtype=float) for c in zip(*starts))
    heading = np.radians(heading)
    columns = ["light", "moderate", "severe", "nav 1 m / 1°", "nav 3 m / 3°, 2 s"]
    rows = []
    for name in LAWS:
        law = make_law(name, roll_time_constant_s=0.2)
        row = [name]
        for level in ("light", "moderate", "severe"):
            plant = KinematicPlant(V, BANK, roll_time_constant_s=0.2, turbulence=DrydenTurbulence(level, 100.0, V))
            state = plant.initial_state(north, east, heading, rng=np.random.default_rng(11))
            m = simulate(plant, LinePath(0.0, 0.0, 0.0), law, state, duration_s=duration, dt_s=DT, record=False, seed=5).metrics
            row.append(fmt(float(np.sqrt(np.mean(m["rms_cross_track_m"] ** 2))), 3))
        for nav in (NavigationNoise(1.0, math.radians(1.0), 0.0), NavigationNoise(3.0, math.radians(3.0), 2.0)):
            plant = KinematicPlant(V, BANK, roll_time_constant_s=0.2)
            state = plant.initial_state(north, east, heading)
            m = simulate(plant, LinePath(0.0, 0.0, 0.0), law, state, duration_s=duration, dt_s=DT, record=False, seed=5,
                         navigation=nav).metrics
            row.append(fmt(float(np.sqrt(np.mean(m["rms_cross_track_m"] ** 2))), 3))
        rows.append(row)
    return table(["law"] + [f"RMS y_e [m], {c}" for c in columns], rows)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="also write the Markdown here")
    parser.add_argument("--quick", action="store_true", help="shorter runs (for a smoke test)")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    long_run = 60.0 if args.quick else 150.0
    sections = []
    for tau in (0.0, 0.5):
        text, rank = still_air(tau, long_run)
        sections.append(f"### Still air, τ_φ = {tau:g} s\n\n{text}\n\nRank by median reach_ratio: {', '.join(rank)}.")
        print(sections[-1] + "\n", flush=True)
    for tau in (0.0, 0.5):
        sections.append(f"### Steady wind: steady RMS cross-track [m], τ_φ = {tau:g} s\n\n{steady_wind(tau, 2 * long_run)}")
        print(sections[-1] + "\n", flush=True)
    sections.append(f"### Wind 1.2·v_a across the line\n\n{excess_wind(2 * long_run)}")
    print(sections[-1] + "\n", flush=True)
    sections.append(f"### Robustness: RMS cross-track [m] over the last quarter, τ_φ = 0.2 s\n\n{robustness(long_run)}")
    print(sections[-1] + "\n", flush=True)
    elapsed = time.perf_counter() - started
    header = (f"Measured by `python benchmarks/pathfollow.py{' --quick' if args.quick else ''}` "
              f"({elapsed:.0f} s on this machine). v_a = {V:g} m/s, φ_max = 30°, dt = {DT} s, defaults of every law.\n")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        document = "## Path-following benchmark\n\n" + header + "\n" + "\n\n".join(sections) + "\n"
        write_atomic(args.out, lambda tmp: tmp.write_text(document, encoding="utf-8"))
    print(header)
    return 0


if __name__ == "__main__":
    sys.exit(main())
