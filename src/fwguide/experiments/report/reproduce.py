"""`fwguide reproduce`: every experiment of the project, every thesis claim C1–C12 judged by the
software, one self-contained report.

Steps (each a section of DIR/report.html; its claims go to DIR/claims.json): path following and
the time-optimal limit (C1–C4), curves and the Serret–Frenet frame (C5), geolocation and its
error table (C6, C7), the loiter feasibility map (C8, C9), Table 1 with the better convoy and the
bound (C10–C12), mode choice, JSBSim against the kinematic prediction. `quick` trades resolution
for time (coarser steps, fewer Monte Carlo runs, no optimised convoy patterns) so that it runs in
CI. Each finished step is kept in DIR/steps/<step>.json (atomically); running the same command
again after an interruption reuses them (`fresh=True` recomputes).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from fwguide import __version__
from fwguide.atomic import json_ready, write_json_atomic, write_text_atomic
from fwguide.files import InputFileError, read_text_capped
from fwguide.experiments.report.report_html import Section, render

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from fwguide.experiments.thesis.table1 import Table1Cell

STEPS_DIR = "steps"


@dataclass(frozen=True)
class Settings:
    quick: bool

    @property
    def dt_s(self) -> float:
        return 0.02 if self.quick else 0.01


def _pyplot() -> ModuleType:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _figure(width: float = 8.0, height: float = 4.5) -> tuple[ModuleType, Figure, Axes]:
    plt = _pyplot()
    figure, axes = plt.subplots(figsize=(width, height), constrained_layout=True)
    return plt, figure, axes


def step_pathfollow(settings: Settings) -> tuple[Section, list[dict]]:
    from fwguide.experiments.thesis import claims_pathfollow as cp
    from fwguide.guidance import LAWS, DubinsSMC
    from fwguide.paths import LinePath
    from fwguide.build import FlightSetup, fly_setup
    from fwguide.sim.limit import limit_metrics

    claims = [cp.verdict_c1(settings.dt_s), cp.verdict_c2(settings.dt_s), cp.verdict_c3(settings.dt_s),
              cp.verdict_c4(0.002 if settings.quick else 0.001)]
    section = Section("Chapter 2 — path following with sliding surfaces (THESIS §1–§5)")
    section.text("Kinematic plant, 20 m/s, 30° bank limit, every law with its defaults; 84 starts around a "
                 "northbound line (offsets 10–500 m, course errors −150°…180°) and 48 around 200 m orbits. "
                 "Reach time: the last time |y_e| leaves the 1 m band.")
    medians = claims[2]["evidence"]["median_reach_s"]
    names = sorted(medians, key=medians.get)
    plt, fig, ax = _figure()
    ax.barh(names, [medians[n] for n in names], color=["C3" if n == "smc-dubins" else "C0" for n in names])
    ax.invert_yaxis()
    ax.set_xlabel("median reach time over 84 line starts [s]")
    section.figure(fig, "Median time to reach a line, every law at its defaults", "fig-reach")
    plt.close(fig)
    # The time-optimal limit: Dubins against the exact minimum-time capture.
    plant = cp._plant()
    y0 = np.repeat([10.0, 100.0, 500.0], 6)
    chi0 = np.tile(np.radians([-150.0, -60.0, 0.0, 60.0, 150.0, 180.0]), 3)
    reach = fly_setup(FlightSetup.of(plant, LinePath(0.0, 0.0, 0.0), DubinsSMC(), plant.initial_state(0.0 * y0, y0, chi0),
                                     duration_s=80.0, dt_s=settings.dt_s), record=False).metrics["reach_time_s"]
    limit = limit_metrics(y0, chi0, reach, speed_mps=cp.SPEED_MPS, bank_limit_rad=cp.BANK_LIMIT_RAD, reach_band_m=1.0)
    ratio = limit["reach_ratio"]
    section.text(f"Against the time-optimal capture (18 starts): smc-dubins reach time / optimum median "
                 f"{np.median(ratio):.3f}, max {np.max(ratio):.3f}, min {np.min(ratio):.3f} (1 = optimal).")
    section.table(["law", "median reach [s]"], [[n, medians[n]] for n in names if n in LAWS])
    section.claims(claims)
    claims[1]["figure"] = claims[2]["figure"] = "fig-reach"
    return section, claims


def step_curves(settings: Settings) -> tuple[Section, list[dict]]:
    from fwguide.experiments.thesis import claims_pathfollow as cp

    runs = cp.c5_runs(settings.dt_s)
    claim = cp.verdict_c5(runs)
    section = Section("Chapter 2 — curved paths and the Serret–Frenet frame (THESIS §6)")
    section.text("smc-dubins in the Serret–Frenet frame on a lemniscate, a varying-radius loop and an ellipse; the "
                 "UAV starts 80 m right of the path, the virtual point 150 m behind its projection.")
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(runs), figsize=(10, 3.2), constrained_layout=True)
    for ax, run in zip(axes, runs):
        ax.semilogy(run["time_s"], np.maximum(run["x"], 1e-4), label="|x_s|")
        ax.semilogy(run["time_s"], np.maximum(run["y"], 1e-4), label="|y_s|")
        ax.set_title(run["name"], fontsize=9)
        ax.set_xlabel("t [s]")
    axes[0].legend()
    section.figure(fig, "Along-track |x_s| settles first, then |y_s| (C5)", "fig-c5")
    plt.close(fig)
    section.claims([claim])
    claim["figure"] = "fig-c5"
    return section, [claim]


def step_geolocation(settings: Settings) -> tuple[Section, list[dict]]:
    from fwguide.experiments.thesis import claims_pathfollow as cp
    from fwguide.experiments.thesis.geolocation_error import stationary_analysis

    claims = [cp.verdict_c6(), cp.verdict_c7(runs_count=5 if settings.quick else 30)]
    runs = 3 if settings.quick else 30
    stationary = stationary_analysis(runs_count=runs)
    section = Section("Chapter 3 — target geolocation from a pan-tilt camera (THESIS §7)")
    section.text(f"Reference orbit (250 m, 120 m altitude) around a stationary target, reference sensor noise; "
                 f"{runs} Monte Carlo orbits per case. CEP = median horizontal error, CE90 = 90th percentile.")
    rows = []
    for case in ("no_bias", "yaw_bias", "correlated"):
        rows.append([case.replace("_", " "), stationary[f"{case}_single_cep_m"], stationary[f"{case}_kalman_cep_m"],
                     stationary[f"{case}_kalman_stationary_cep_m"], stationary[f"{case}_calibrated_cep_m"]])
    section.table(["case", "single frame CEP [m]", "Kalman CEP [m]", "stationary filter CEP [m]",
                   "bias-calibrated CEP [m]"], rows)
    velocity = claims[1]["evidence"]["velocity_rms_mps"]
    section.table(["velocity estimator (10 m/s target)", "RMS error after 20 s [m/s]"],
                  [[k, v] for k, v in velocity.items()])
    plt, fig, ax = _figure(8.0, 4.0)
    labels = ("single frame", "Kalman", "stationary filter", "bias-calibrated")
    width = 0.2
    for j, label in enumerate(labels):
        ax.bar(np.arange(len(rows)) + (j - 1.5) * width, [row[j + 1] for row in rows], width, label=label)
    ax.set_xticks(np.arange(len(rows)), [row[0] for row in rows])
    ax.set_ylabel("CEP [m]")
    ax.legend()
    section.figure(fig, "Geolocation CEP per error case and estimator (C6, C7)", "fig-geolocation")
    plt.close(fig)
    section.claims(claims)
    for claim in claims:
        claim["figure"] = "fig-geolocation"
    return section, claims


def step_loiter(settings: Settings) -> tuple[Section, list[dict]]:
    from fwguide.experiments.thesis.claims_tracking import verdict_c8, verdict_c9
    from fwguide.experiments.thesis.feasibility import feasibility_map

    cells = feasibility_map()
    claims = [verdict_c8(cells), verdict_c9(cells)]
    section = Section("Chapter 3 — loitering around a moving target and its feasibility (THESIS §8)")
    section.text("Loiter mode on a constant-velocity target over a grid of v_t/v_u and R/r; held = the distance "
                 "stays within 0.1 % of R after settling. The exact condition derived from the turn-rate limit is "
                 "R ≥ r(1 + v_t/v_u)².")
    plt, fig, ax = _figure(7.0, 4.5)
    rho = np.array([c.vt_over_vu for c in cells])
    radius = np.array([c.r_over_rmin for c in cells])
    held = np.array([c.held for c in cells])
    ax.scatter(rho[held], radius[held], marker="o", color="C2", label="held (simulation)")
    ax.scatter(rho[~held], radius[~held], marker="x", color="C3", label="not held")
    grid = np.linspace(0.05, 0.95, 100)
    ax.plot(grid, (1 + grid) ** 2, "k-", label="exact: R = r(1 + ρ)²")
    ax.axhline(2.0, color="grey", ls=":", label="thesis: R = 2r")
    ax.set_xlabel("v_t / v_u")
    ax.set_ylabel("R / r")
    ax.set_ylim(1.0, 4.2)
    ax.legend(fontsize=8)
    section.figure(fig, "Loiter feasibility: simulation against the exact and the printed conditions", "fig-loiter")
    plt.close(fig)
    section.claims(claims)
    for claim in claims:
        claim["figure"] = "fig-loiter"
    return section, claims


def step_convoy(settings: Settings) -> tuple[Section, list[dict]]:
    from fwguide.experiments.thesis.claims_tracking import verdict_c10, verdict_c11, verdict_c12
    from fwguide.experiments.thesis.feasibility import feasibility_map
    from fwguide.experiments.thesis.table1 import table1, table1_figure

    cells = table1(duration_s=600.0 if settings.quick else 900.0, pattern_restarts=0 if settings.quick else 2)
    loiter = {(c.vt_over_vu, c.r_over_rmin): c.simulated_deviation
              for c in feasibility_map(ratios=(0.3, 0.4), radii=(1.2, 1.4, 1.6, 1.8, 2.0))}
    capture_runs = _convoy_capture_runs(settings)
    claims = [verdict_c10(cells, capture_runs=capture_runs), verdict_c11(cells, capture_runs=capture_runs),
              verdict_c12([c for c in cells if c.vt_over_vu < 0.5], loiter)]
    section = Section("Chapter 3 — convoy mode and Table 1 (THESIS §9)")
    section.text("Convoy mode (adaptive double path) on a constant-velocity target; value = max |R − R̄|/R_d over "
                 "the settled half, R̄ the mean distance (which the adaptive law holds at R_d). 'better' is the best "
                 "flown constant-airspeed pattern (weave, adapted-radius loiter"
                 + ("" if settings.quick else ", optimised winding pattern") + "); 'bound' the lower bound for "
                 "non-winding patterns; 'airspeed mod. (flown)' convoy flown with an airspeed range of 70–100 % of cruise (τ_v = 2 s); "
                 "'on J3Cub' the same on JSBSim's J3Cub at a 32 m/s cruise (22.4–32 m/s, its TECS loop), rows 0.6–0.8.")
    fig = table1_figure(cells, _pyplot())
    section.figure(fig, "Table 1: ours (o), thesis (x), ideal weave (dotted), bound (dashed), airspeed-modulated "
                   "(squares), better convoy (triangles)", "fig-table1")
    _pyplot().close(fig)
    section.table(["v_t/v_u", "R_d/r", "ours", "thesis", "difference", "better", "pattern", "bound", "airspeed mod. (flown)",
                   "on J3Cub"],
                  [[c.vt_over_vu, c.rd_over_r, c.ours, c.thesis, c.difference, c.better, c.better_pattern, c.bound,
                    c.airspeed_modulated_flown, c.airspeed_modulated_jsbsim] for c in cells])
    held = sum(r["held"] for r in capture_runs)
    section.text(f"From other starts (capture, docs/tracking.md): convoy flown from {len(capture_runs)} starts "
                 f"({_capture_starts_text(settings)}) in rows 0.5–0.8 at R_d/r = 1.4 and 2.0: {held} held; "
                 "the settled deviation differs from the reference start's by at most "
                 f"{max(abs(r['max_distance_deviation_fraction'] - _ours(cells, r)) for r in capture_runs):.3f}.")
    section.claims(claims)
    for claim in claims:
        claim["figure"] = "fig-table1"
    return section, claims


def _capture_starts_text(settings: Settings) -> str:
    distances, bearings = _capture_grid(settings)
    return f"{', '.join(f'{d:g}' for d in distances)}·R_d × {len(bearings)} bearings × towards/away"


def _capture_grid(settings: Settings) -> tuple[tuple[float, ...], tuple[int, ...]]:
    return ((1.5, 4.0), (0, 90, 180, 270)) if settings.quick else ((1.5, 4.0, 12.0), tuple(range(0, 360, 45)))


def _ours(cells: list[Table1Cell], run: dict[str, Any]) -> float:
    return next(c.ours for c in cells if (c.vt_over_vu, c.rd_over_r) == (run["vt_over_vu"], run["rd_over_r"]))


def _convoy_capture_runs(settings: Settings) -> list[dict]:
    """Convoy from the capture grid in rows 0.5–0.8 at R_d/r = 1.4 and 2.0, still air (C10, C11)."""
    from fwguide.experiments.thesis.capture_grid import cells_for, fly_mode, grid_starts

    distances, bearings = _capture_grid(settings)
    cells, _ = cells_for((0.5, 0.6, 0.7, 0.8), (1.4, 2.0), ("still",), ("convoy",))
    return fly_mode(cells, grid_starts(distances, bearings), extra_s=600.0)


def mode_map_with_range(ratios: Sequence[float], standoffs_over_r: Sequence[float]) -> list[list]:
    """Rows [ρ, mode name per R_d/r] of auto's choice (allowed error 20 %) on the reference setup
    flown with Table 1's airspeed range."""
    from fwguide.experiments.thesis.reference_tracking import AIRSPEED_MPS, BANK_LIMIT_RAD, reference_radius_m
    from fwguide.experiments.thesis.table1 import AIRSPEED_RANGE_FRACTION
    from fwguide.tracking.choice import MODE_NAMES
    from fwguide.tracking.modes import TrackingController

    r = reference_radius_m()
    low, high = (f * AIRSPEED_MPS for f in AIRSPEED_RANGE_FRACTION)
    controller = TrackingController("auto", np.asarray(standoffs_over_r, dtype=float) * r, r, AIRSPEED_MPS,
                                    allowed_error_fraction=0.2, min_airspeed_mps=low, max_airspeed_mps=high,
                                    bank_limit_rad=BANK_LIMIT_RAD)
    return [[rho] + [MODE_NAMES[int(m)] for m in controller.mode_choice(np.full(len(standoffs_over_r), rho * AIRSPEED_MPS))]
            for rho in ratios]


def step_modes(settings: Settings) -> tuple[Section, list[dict]]:
    from fwguide import scenarios
    from fwguide.experiments.runs.track import fly_tracking
    from fwguide.tracking.choice import MODE_NAMES, choose_mode

    section = Section("Chapter 3 — choosing loiter or convoy (THESIS §10)")
    ratios, standoffs = (0.2, 0.4, 0.5, 0.6, 0.7, 0.8), (1.4, 2.0, 3.0, 4.0)
    rows = []
    for rho in ratios:
        rows.append([rho] + [MODE_NAMES[choose_mode(rho, c, 0.2)[0]] for c in standoffs])
    section.text("Mode chosen for an allowed error of 20 % of R_d (rows v_t/v_u, columns R_d/r; 'none': neither "
                 "mode meets it, and auto flies convoy with a warning).")
    section.table(["v_t/v_u"] + [f"R_d/r = {c:g}" for c in standoffs], rows)
    section.text("The same with Table 1's airspeed range, 70–100 % of cruise (v_t/v_u and r at the cruise): loiter "
                 "where R_d ≥ (v* + v_t)²/(g·tan φ_max) at the airspeed it flies, convoy judged at the airspeed its "
                 "pattern flies (docs/tracking.md, 'Airspeed as a control').")
    section.table(["v_t/v_u"] + [f"R_d/r = {c:g}" for c in standoffs], mode_map_with_range(ratios, standoffs))
    run = fly_tracking(scenarios.load("track_auto_convoy.toml"))
    metrics = run.metrics
    plt, fig, ax = _figure(8.0, 3.5)
    ax.plot(run.result.time_s, run.result.column("distance_m") / 150.0, lw=1)
    ax.axhline(1.0, color="k", lw=0.5)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance / R_d")
    section.figure(fig, f"Auto mode after a 15 m/s target: distance to it (mode chosen: {metrics['mode']})",
                   "fig-modes")
    plt.close(fig)
    section.text(f"Auto mode after a 15 m/s target, R_d = 150 m (examples/track_auto_convoy.toml): estimated "
                 f"speed {metrics['estimated_target_speed_mps']:.2f} m/s, mode {metrics['mode']}, mean distance "
                 f"error {100 * metrics['mean_distance_error_fraction']:.2f} %, max deviation "
                 f"{metrics['max_distance_deviation_fraction']:.3f}·R_d.")
    return section, []


def step_jsbsim(settings: Settings) -> tuple[Section, list[dict]]:
    from fwguide import scenarios
    from fwguide.experiments.runs.single import fly, with_plant

    section = Section("Beyond the thesis — the same law on a 6-DOF JSBSim aircraft")
    scenario = scenarios.load("jsbsim_j3cub_crosswind_line.toml")
    if settings.quick:
        scenario = scenario.model_copy(update={"simulation": scenario.simulation.model_copy(update={"duration_s": 30.0})})
    six_dof_run = fly(scenario)
    kinematic_run = fly(with_plant(scenario, "kinematic"))
    six_dof, kinematic = six_dof_run.metrics, kinematic_run.metrics
    plt, fig, ax = _figure(8.0, 3.5)
    for run, label in ((six_dof_run, "JSBSim J3Cub"), (kinematic_run, "kinematic, identified τ_φ")):
        trace = run.result.trace
        assert trace is not None  # fly() records the trace
        ax.plot(trace.time_s, trace.column("cross_track_m", 0), lw=1, label=label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("cross-track [m]")
    ax.legend()
    section.figure(fig, "smc-dubins capturing a line in a 5 m/s crosswind: 6-DOF against kinematic", "fig-jsbsim")
    plt.close(fig)
    section.text("smc-dubins capturing a line from 120 m in a 5 m/s crosswind on the J3Cub (our inner loops), "
                 "against the kinematic plant with the identified bank time constant.")
    keys = ("reach_time_s", "rms_cross_track_m", "max_abs_bank_deg")
    section.table(["metric", "JSBSim J3Cub", "kinematic prediction"],
                  [[k, six_dof[k], kinematic[k]] for k in keys]
                  + [["max_altitude_deviation_m", six_dof.get("max_altitude_deviation_m"), None]])
    return section, []


STEPS: dict[str, Callable[[Settings], tuple[Section, list[dict]]]] = {
    "pathfollow": step_pathfollow, "curves": step_curves, "geolocation": step_geolocation, "loiter": step_loiter,
    "convoy": step_convoy, "modes": step_modes, "jsbsim": step_jsbsim,
}


def _finished_step(path: Path) -> dict | None:
    """A step saved by this version of fwguide, whole and well-formed; None (recompute) for a
    missing, corrupt, foreign or stale (another version's) file."""
    try:
        data = json.loads(read_text_capped(path, "reproduce step", limit=64 << 20))
    except (InputFileError, json.JSONDecodeError, RecursionError):
        return None
    well_formed = (isinstance(data, dict) and data.get("version") == __version__
                   and isinstance(data.get("title"), str) and isinstance(data.get("parts"), list)
                   and isinstance(data.get("seconds"), (int, float))
                   and isinstance(data.get("claims"), list)
                   and all(isinstance(c, dict) and isinstance(c.get("id"), str) and c["id"][1:].isdigit()
                           and isinstance(c.get("verdict"), str) for c in data["claims"]))
    return data if well_formed else None


def reproduce(out_dir: Path, quick: bool = False, fresh: bool = False,
              progress: Callable[[str], None] | None = None) -> tuple[list[Path], list[dict]]:
    """Run (or reuse) every step; write DIR/report.html and DIR/claims.json atomically."""
    out_dir = Path(out_dir)
    steps_dir = out_dir / STEPS_DIR
    steps_dir.mkdir(parents=True, exist_ok=True)
    settings = Settings(quick)
    sections, claims, timings = [], [], {}
    for name, function in STEPS.items():
        cached = steps_dir / f"{name}{'-quick' if quick else ''}.json"
        if progress:
            progress(name)
        data = None if fresh else _finished_step(cached)
        if data is None:
            start = time.perf_counter()
            section, step_claims = function(settings)
            data = {"title": section.title, "parts": section.parts, "claims": json_ready(step_claims),
                    "seconds": time.perf_counter() - start, "version": __version__}
            write_json_atomic(cached, data)
        sections.append(Section(data["title"], data["parts"]))
        claims.extend(data["claims"])
        timings[name] = data["seconds"]
    claims.sort(key=lambda c: int(c["id"][1:]))
    for claim in claims:
        claim.setdefault("figure", None)
    summary = Section("Verdicts")
    summary.claims(claims)
    summary.text("Step times [s]: " + ", ".join(f"{k} {v:.0f}" for k, v in timings.items())
                 + (" (quick settings)." if quick else "."))
    intro = ("Every claim of the thesis judged by fwguide's own simulations; each verdict follows from the measured "
             "evidence by a rule stated in fwguide.experiments.thesis.claims_*.")
    report = write_text_atomic(out_dir / "report.html", render("fwguide — thesis claims reproduced", intro,
                                                               [summary] + sections))
    claims_path = write_json_atomic(out_dir / "claims.json", claims)
    return [report, claims_path], claims
