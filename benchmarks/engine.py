"""Engine throughput: agent-steps per second of `simulate` for every law at N = 1 and N = 10 000
on a line (there also on one thread: what the second core adds), and at N = 10 000 on an orbit
and on a curve in the Serret–Frenet frame (a lemniscate, 350 m), against the same plant and law written for one UAV in
plain Python (floats and `math`), measured side by side in this one run.

    python benchmarks/engine.py [--seconds S] [--repeat R] [--out FILE.md]

The scalar loop is the exact per-UAV transcription of KinematicPlant (ideal inner loop) and
VectorFieldLaw on a line, so for that law both sides do the same work per agent-step; it is
checked against the engine before timing. Every law is run from the same random starts (±500 m,
any heading), 20 m/s, 30° bank limit, dt 0.01 s, nothing recorded. Each rate, the scalar loop's
too, is the best of R timed runs of at least S seconds each: on a shared host the slower runs
measure the other tenants, not the code (timeit's advice). The last line printed is JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numba
import numpy as np

from fwguide.atomic import write_text_atomic
from fwguide.guidance import LAWS, VectorFieldLaw
from fwguide.paths import LinePath, OrbitPath, shapes
from fwguide.paths.error_frames import SerretFrenetFrame
from fwguide.plants import KinematicPlant
from fwguide.sim import simulate

G = 9.80665
AIRSPEED = 20.0
BANK_LIMIT = math.radians(30.0)
DT = 0.01


def scalar_run(north, east, heading, steps, law: VectorFieldLaw):
    """One UAV, plain floats: the fastest per-UAV Python (the `math` module, no NumPy)."""
    chi_inf, k_line, k_chi = law.entry_angle_rad, law.line_gain_per_m, law.course_gain_per_s
    scale = chi_inf * 2.0 / math.pi
    turn_per_tan = G / AIRSPEED * DT
    bank = 0.0
    two_pi = 2.0 * math.pi
    for _ in range(steps):
        gn = AIRSPEED * math.cos(heading)
        ge = AIRSPEED * math.sin(heading)
        vg = math.sqrt(gn * gn + ge * ge)
        course = math.atan2(ge, gn)
        # line through the origin, course 0: y_e = east, ẏ_e = v_e, χ_e = χ
        y = east
        y_rate = ge
        chi_e = course - two_pi * math.ceil((course - math.pi) / two_pi)
        scaled = k_line * y
        offset = -scale * math.atan(scaled)
        slope = -scale * k_line / (1.0 + scaled * scaled)
        error = offset - chi_e
        error -= two_pi * math.ceil((error - math.pi) / two_pi)
        rate = slope * y_rate + k_chi * error
        along_nose = max(gn * math.cos(heading) + ge * math.sin(heading), 0.1 * vg + 1e-9)
        bank_cmd = min(max(math.atan(rate * vg * vg / (G * along_nose)), -BANK_LIMIT), BANK_LIMIT)
        bank = min(max(bank_cmd, -BANK_LIMIT), BANK_LIMIT)
        change = turn_per_tan * math.tan(bank)
        half = 0.5 * change
        chord = AIRSPEED * DT * (math.sin(half) / half if half != 0.0 else 1.0)
        mid = heading + half
        north += chord * math.cos(mid)
        east += chord * math.sin(mid)
        heading += change
        heading -= two_pi * math.ceil((heading - math.pi) / two_pi)
    return north, east, heading


def best_rate(run, seconds: float, repeat: int, steps: int) -> float:
    """The best of `repeat` rates of `run(steps)` (it returns the agent-steps it flew), its
    `steps` grown until a run lasts `seconds`."""
    best = 0.0
    for _ in range(repeat):
        while True:  # grow the run until it lasts long enough to time
            start = time.perf_counter()
            flown = run(steps)
            elapsed = time.perf_counter() - start
            if elapsed >= seconds or steps >= 10**6:
                break
            steps = int(steps * max(2.0, 1.2 * seconds / max(elapsed, 1e-6)))
        best = max(best, flown / elapsed)
    return best


def engine_rate(count: int, seconds: float, repeat: int, rng, law=None, path=None) -> float:
    plant = KinematicPlant(AIRSPEED, BANK_LIMIT)
    state = plant.initial_state(rng.uniform(-500, 500, count), rng.uniform(-500, 500, count), rng.uniform(-3, 3, count))
    law, path = law or VectorFieldLaw(), path or LinePath(0.0, 0.0, 0.0)
    # warm-up: compiles the loop once (sim/loop.py; cached on disk after the first process)
    simulate(plant, path, law, state, duration_s=5 * DT, dt_s=DT, record=False)
    return best_rate(lambda steps: count * simulate(plant, path, law, state, duration_s=steps * DT, dt_s=DT,
                                                    record=False).steps, seconds, repeat, 50)


def scalar_rate(seconds: float, repeat: int) -> float:
    law = VectorFieldLaw()

    def run(steps: int) -> int:
        scalar_run(0.0, 200.0, 0.5, steps, law)
        return steps

    return best_rate(run, seconds, repeat, 1000)


def check_scalar_matches_engine() -> float:
    plant = KinematicPlant(AIRSPEED, BANK_LIMIT)
    result = simulate(plant, LinePath(0.0, 0.0, 0.0), VectorFieldLaw(), plant.initial_state(0.0, 200.0, 0.5),
                      duration_s=30.0, dt_s=DT, record=False)
    north, east, _ = scalar_run(0.0, 200.0, 0.5, result.steps, VectorFieldLaw())
    return math.hypot(north - result.final_state.north_m[0], east - result.final_state.east_m[0])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="minimum timed duration per measurement")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per measurement, the best kept")
    parser.add_argument("--out", help="also write the table as Markdown to this file")
    args = parser.parse_args(argv)
    mismatch = check_scalar_matches_engine()
    print(f"scalar loop vs engine after 30 s of flight: {mismatch:.2e} m apart")
    if mismatch > 1e-6:
        print("scalar transcription disagrees with the engine", file=sys.stderr)
        return 1
    scalar = scalar_rate(args.seconds, args.repeat)
    print(f"scalar loop (vector field, plain Python): {scalar:.4g} agent-steps/s")
    header = (f"{'law':<14} {'N=1 line':>12} {'×':>7} {'N=1e4 line':>12} {'×':>7} {'1 thread':>10} {'2/1':>5} "
              f"{'N=1e4 orbit':>12} {'×':>7} {'N=1e4 curve SF':>14} {'×':>7}")
    curve = SerretFrenetFrame(shapes.lemniscate(0.0, 0.0, 350.0))
    print(header)
    rows, figures = [], {}
    for name in sorted(n for n in LAWS if n != "smc-dubins-weave"):
        rng = np.random.default_rng(0)
        law = LAWS[name]()
        one = engine_rate(1, args.seconds, args.repeat, rng, law)
        many = engine_rate(10_000, args.seconds, args.repeat, np.random.default_rng(1), law)
        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            single = engine_rate(10_000, args.seconds, args.repeat, np.random.default_rng(1), law)
        finally:
            numba.set_num_threads(threads)
        orbit = engine_rate(10_000, args.seconds, args.repeat, rng, law, OrbitPath(0.0, 0.0, 300.0, 1))
        frame = engine_rate(10_000, args.seconds, args.repeat, rng, law, curve)
        figures[name] = {"n1_line": round(one), "n10000_line": round(many), "n10000_line_one_thread": round(single),
                         "threads": threads, "n10000_orbit": round(orbit),
                         "n10000_curve_serret_frenet": round(frame)}
        print(f"{name:<14} {one:12.4g} {one / scalar:7.1f} {many:12.4g} {many / scalar:7.1f} {single:10.3g} "
              f"{many / single:5.2f} {orbit:12.4g} "
              f"{orbit / scalar:7.1f} {frame:14.4g} {frame / scalar:7.1f}")
        rows.append(f"| {name} | {one:.3g} | {one / scalar:.1f} | {many:.3g} | {many / scalar:.1f} | {single:.3g} | "
                    f"{many / single:.2f} | {orbit:.3g} | "
                    f"{orbit / scalar:.1f} | {frame:.3g} | {frame / scalar:.1f} |")
    if args.out:
        table = ["| law | N = 1, line | × scalar | N = 10 000, line | × scalar | one thread | × of one thread | "
                 "N = 10 000, orbit | × scalar | N = 10 000, curve (Serret–Frenet) | × scalar |",
                 "|---|---|---|---|---|---|---|---|---|---|---|", *rows,
                 f"\nScalar loop (one UAV, plain Python `math`, vector field on a line): {scalar:.3g} agent-steps/s. "
                 f"`python benchmarks/engine.py --seconds {args.seconds:g} --repeat {args.repeat} --out {args.out}`, "
                 f"2 cores, the best of {args.repeat} runs each."]
        write_text_atomic(args.out, "\n".join(table) + "\n")
    print(json.dumps({"scalar_steps_per_s": round(scalar), "laws": figures}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
