"""Verdicts on the thesis's path-following and geolocation claims C1–C7, computed from our runs.

Same contract as claims_tracking: each `verdict_cN` returns {"id", "statement", "verdict":
"confirmed" | "refuted" | "partly", "evidence": {...}} by the rule in its docstring. The runs are
on the kinematic plant (20 m/s, 30° bank limit, every law's defaults); `dt_s` trades accuracy for
time (`fwguide reproduce --quick` uses a coarser step).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from fwguide.frames import min_turn_radius
from fwguide.guidance import LAWS, DubinsSMC, make_law
from fwguide.paths import LinePath, OrbitPath
from fwguide.messages import UAVState
from fwguide.plants import KinematicPlant
from fwguide.build import FlightSetup, fly_setup

SMC = ("smc-linear", "smc-mixed", "smc-arctan", "smc-dubins")
SPEED_MPS, BANK_LIMIT_RAD = 20.0, math.radians(30.0)
CONVERGED_RMS_M = 0.05


def _plant() -> KinematicPlant:
    return KinematicPlant(SPEED_MPS, BANK_LIMIT_RAD)


def line_starts(plant: KinematicPlant) -> UAVState:
    """7 offsets × 12 course errors (−150° … 180°) from a northbound line."""
    y0 = np.repeat([-500.0, -100.0, -10.0, 10.0, 50.0, 200.0, 500.0], 12)
    chi0 = np.tile(np.radians(np.arange(-150, 181, 30)), 7)
    return plant.initial_state(0.0 * y0, y0, chi0)


def orbit_starts(plant: KinematicPlant) -> UAVState:
    """At the centre, inside, near, outside and far from a 200 m orbit, 8 bearings and headings."""
    radius = np.repeat([0.0, 50.0, 190.0, 210.0, 400.0, 900.0], 8)
    bearing = np.tile(np.radians(np.arange(0, 360, 45)), 6)
    heading = np.tile(np.radians([0, 135, -90, 180, 45, -45, 90, -135]), 6)
    return plant.initial_state(radius * np.cos(bearing), radius * np.sin(bearing), heading)


def verdict_c1(dt_s: float = 0.01, duration_s: float = 100.0) -> dict:
    """C1: every surface drives (y_e, χ_e) to 0 for lines and circles. Confirmed if every start of
    every sliding surface on a line and on cw/ccw orbits reaches the 1 m band and ends with RMS
    |y_e| < 0.05 m over the last quarter; partly if all reach but some stay above; refuted if any
    start never reaches."""
    plant = _plant()
    paths: dict[str, LinePath | OrbitPath] = {"line": LinePath(0.0, 0.0, 0.0),
                                              "orbit-cw": OrbitPath(0.0, 0.0, 200.0, 1),
                                              "orbit-ccw": OrbitPath(0.0, 0.0, 200.0, -1)}
    worst, never = {}, {}
    for name in SMC:
        for label, path in paths.items():
            state = line_starts(plant) if label == "line" else orbit_starts(plant)
            m = fly_setup(FlightSetup.of(plant, path, LAWS[name](), state, duration_s=duration_s, dt_s=dt_s),
                          record=False).metrics
            worst[f"{name}/{label}"] = float(np.max(m["rms_cross_track_m"]))
            never[f"{name}/{label}"] = int(np.sum(~np.isfinite(m["reach_time_s"])))
    verdict = ("refuted" if any(never.values()) else
               "confirmed" if max(worst.values()) < CONVERGED_RMS_M else "partly")
    return {"id": "C1", "statement": "every sliding surface drives (y_e, chi_e) to 0 for lines and circles",
            "verdict": verdict,
            "evidence": {"starts_per_case": {"line": 84, "orbit": 48}, "worst_steady_rms_m": worst,
                         "starts_never_reached": never, "rms_threshold_m": CONVERGED_RMS_M}}


@functools.lru_cache(maxsize=None)
def line_reach_times(name: str, dt_s: float = 0.01) -> tuple[float, ...]:
    plant = _plant()
    result = fly_setup(FlightSetup.of(plant, LinePath(0.0, 0.0, 0.0), LAWS[name](), line_starts(plant), duration_s=90.0,
                                      dt_s=dt_s), record=False)
    return tuple(float(t) for t in result.metrics["reach_time_s"])


def verdict_c2(dt_s: float = 0.01) -> dict:
    """C2: the arctan surface's transient is shorter than the linear one's. Confirmed if its median
    reach time is lower and it is no slower (within 0.05 s) from ≥ 90 % of the starts; partly if
    only the median is lower; refuted otherwise."""
    arctan = np.array(line_reach_times("smc-arctan", dt_s))
    linear = np.array(line_reach_times("smc-linear", dt_s))
    share = float(np.mean(arctan <= linear + 0.05))
    median_lower = bool(np.nanmedian(arctan) < np.nanmedian(linear))
    verdict = "confirmed" if median_lower and share >= 0.9 else ("partly" if median_lower else "refuted")
    return {"id": "C2", "statement": "the arctan surface's transient is shorter than the linear surface's",
            "verdict": verdict,
            "evidence": {"median_reach_s": {"smc-arctan": float(np.nanmedian(arctan)),
                                            "smc-linear": float(np.nanmedian(linear))},
                         "share_of_starts_no_slower": share, "starts": int(arctan.size)}}


def verdict_c3(dt_s: float = 0.01) -> dict:
    """C3: the Dubins surface's transient is the shortest of all, without tuning. Confirmed if, with
    every law's defaults, smc-dubins has the lowest median reach time of all laws and is the fastest
    (within 0.05 s) from ≥ 90 % of the starts; partly if only the median is the lowest."""
    medians = {name: float(np.nanmedian(line_reach_times(name, dt_s))) for name in LAWS}
    times = {name: np.array(line_reach_times(name, dt_s)) for name in LAWS}
    fastest_everywhere = np.min(np.stack([times[n] for n in LAWS if n != "smc-dubins"]), axis=0)
    share = float(np.mean(times["smc-dubins"] <= fastest_everywhere + 0.05))
    rank = sorted(medians, key=lambda name: medians[name])
    best = rank[0] == "smc-dubins"
    verdict = "confirmed" if best and share >= 0.9 else ("partly" if best else "refuted")
    return {"id": "C3", "statement": "the Dubins surface's transient is the shortest of all, without tuning",
            "verdict": verdict,
            "evidence": {"median_reach_s": medians, "rank": rank, "share_of_starts_fastest": share}}


def verdict_c4(dt_s: float = 0.001) -> dict:
    """C4: the reaching time of §4 holds from any point of the Dubins surface. Confirmed if from
    points on s = 0 (|y| = 5–70 m, both sides) the measured time to the ε band is within 2 % (+2 ms)
    of r·(arccos(1 − |y|/r) − arccos(1 − ε/r))/v for ε = 1 and 2 m; refuted otherwise."""
    r = DubinsSMC().direction_radius(float(min_turn_radius(SPEED_MPS, BANK_LIMIT_RAD)))
    plant = _plant()
    y = np.array([5.0, 20.0, 45.0, 70.0, -5.0, -20.0, -45.0, -70.0])
    chi0 = -np.sign(y) * np.arccos(1.0 - np.abs(y) / r)
    worst, worst_error = -math.inf, 0.0
    for epsilon in (1.0, 2.0):
        result = fly_setup(FlightSetup.of(plant, LinePath(0.0, 0.0, 0.0), DubinsSMC(), plant.initial_state(0.0 * y, y, chi0),
                                          duration_s=8.0, dt_s=dt_s, reach_band_m=epsilon), record=False)
        predicted = r * (np.arccos(1.0 - np.abs(y) / r) - math.acos(1.0 - epsilon / r)) / SPEED_MPS
        error = np.abs(result.metrics["reach_time_s"] - predicted)
        worst = max(worst, float(np.max(error - (0.02 * predicted + 0.002))))
        worst_error = max(worst_error, float(np.max(error / predicted)))
    verdict = "confirmed" if worst <= 0.0 else "refuted"
    return {"id": "C4", "statement": "the reaching time of section 4 holds from any point of the Dubins surface",
            "verdict": verdict, "evidence": {"start_offsets_m": y.tolist(), "bands_m": [1.0, 2.0],
                                             "worst_relative_error": worst_error, "tolerance": "2 % + 2 ms"}}


def c5_runs(dt_s: float = 0.01) -> list[dict]:
    """smc-dubins in the Serret–Frenet frame on three curves from 80 m right of the path, the
    virtual point 150 m behind the UAV's projection: |x_s|, |y_s| against time."""
    from fwguide.paths import shapes
    from fwguide.paths.error_frames import SerretFrenetFrame

    r_min = float(min_turn_radius(SPEED_MPS, BANK_LIMIT_RAD))
    curves = [shapes.lemniscate(0.0, 0.0, 600.0), shapes.varying_radius_loop(0.0, 0.0, 4 * r_min, 0.15, 3),
              shapes.ellipse(0.0, 0.0, 500.0, 300.0)]
    plant = _plant()
    runs = []
    for curve in curves:
        n0, e0, chi, _ = curve.at(np.array([40.0]))
        state = plant.initial_state(n0 - 80 * np.sin(chi), e0 + 80 * np.cos(chi), chi)
        result = fly_setup(FlightSetup.of(plant, SerretFrenetFrame(curve, start_offset_m=-150.0), make_law("smc-dubins"),
                                          state, duration_s=120.0, dt_s=dt_s, record_every=max(1, int(round(0.1 / dt_s)))))
        trace = result.trace
        assert trace is not None  # recorded: fly_setup records by default
        runs.append({"name": curve.name, "time_s": trace.time_s,
                     "x": np.abs(trace["along_track_error_m"][:, 0]),
                     "y": np.abs(trace["cross_track_m"][:, 0])})
    return runs


def verdict_c5(runs: list[dict]) -> dict:
    """C5: in the Serret–Frenet frame x_s goes to 0 first, then y_s decreases monotonically to 0
    (`runs` from c5_runs). Confirmed if on every curve |x_s| ≤ 1 m before |y_s| ≤ 1 m and |y_s|
    never rises after that by more than 10 % of its value then; partly if the order holds
    everywhere but the decrease is not monotone on some curve; refuted if the order fails."""
    evidence, order_ok, monotone = {}, True, True
    for run in runs:
        t, x, y = run["time_s"], run["x"], run["y"]
        tx = float(t[np.nonzero(x > 1.0)[0][-1] + 1])
        ty = float(t[np.nonzero(y > 1.0)[0][-1] + 1])
        after = y[t >= tx]
        rise = float(np.max(after - np.minimum.accumulate(after)))
        order_ok &= tx < ty
        monotone &= rise <= 0.1 * after[0]
        evidence[run["name"]] = {"x_settled_s": tx, "y_settled_s": ty, "y_when_x_settled_m": float(after[0]),
                                 "largest_rise_after_m": rise, "final_y_m": float(y[-1])}
    verdict = "refuted" if not order_ok else ("confirmed" if monotone else "partly")
    return {"id": "C5", "statement": "x_s goes to 0 first, then y_s decreases monotonically to 0",
            "verdict": verdict, "evidence": evidence}


def verdict_c6() -> dict:
    """C6: the geolocation of §7 recovers the target's position. Confirmed if on exact data the
    thesis construction, the general ray and the geodetic path all recover it within 1e-6 m
    (1e-3 m through lat/lon); refuted otherwise."""
    from fwguide.experiments.thesis.geolocation_error import exactness

    exact = exactness()
    ok = (exact["thesis_max_error_m"] < 1e-6 and exact["ray_max_error_m"] < 1e-6
          and exact["geodetic_max_error_m"] < 1e-3)
    return {"id": "C6", "statement": "the geolocation of section 7 recovers the target's position",
            "verdict": "confirmed" if ok else "refuted", "evidence": exact}


def verdict_c7(runs_count: int = 10) -> dict:
    """C7: finite differences give the target's speed. Confirmed if exact on exact fixes (< 1e-6
    m/s) and usable on the reference noise (velocity RMS after 20 s < 1 m/s); partly if exact only;
    refuted if not even exact."""
    from fwguide.experiments.thesis.geolocation_error import moving_analysis

    moving = moving_analysis(runs_count=runs_count)
    exact = moving["fd_exact_max_error_mps"] < 1e-6
    noisy = moving["velocity_rms_mps"]["finite differences (3.20)"]
    verdict = ("confirmed" if noisy < 1.0 else "partly") if exact else "refuted"
    return {"id": "C7", "statement": "finite differences of the fixes give the target's speed",
            "verdict": verdict, "evidence": moving}
