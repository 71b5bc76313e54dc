"""`fwguide table1`: the thesis's Table 1 (convoy distance deviation) by simulation, THESIS §9.

Every cell (v_t/v_u, R_d/r) is one UAV of one vectorised run: kinematic plant (v_u = 20 m/s,
φ_max = 30°, ideal inner loop), the Dubins law with its radius equal to r = r_min, convoy mode
on a constant-velocity target, the UAV starting R_d behind it on its track. The value is
max |R − R̄|/R_d over the settled part of the run (its second half), R̄ the mean distance there
— the "nominal" value, which the adaptive law drives to R_d (docs/tracking.md has why this
definition is the thesis's: it reproduces its table within 0.02 on the ideal weave).
Columns: ours (the simulation), thesis (THESIS §9, empty where it has none), difference, better
and better_pattern (the better convoy, flown: the best of the weave, an adapted-radius loiter and
an optimised winding pattern, `better_convoy`), bound
(the lower bound for non-winding constant-airspeed patterns, `deviation_bound`),
airspeed_modulated_flown (convoy flown with an airspeed range of 70–100 % of cruise,
`airspeed_time_constant_s` = 2 s, from the same start and by the same measure: the regulated
pattern, which commands the airspeed, `tracking.speed_range`; the thesis's weave is a
constant-airspeed pattern),
airspeed_modulated_jsbsim (the same flight on JSBSim's J3Cub at a 32 m/s cruise, 22.4–32 m/s,
r = r_min at 32 m/s; in rows JSBSIM_ROWS only, where issue 15 compares the 6-DOF plant with the
kinematic one; those 15 cells cost about a minute; empty elsewhere),
ideal_weave (the same measure on the ideal four-arc weave of the exact chord angle), and the
mean-distance errors (mean − R_d)/R_d of ours and of the flown modulated variant.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from fwguide.atomic import write_atomic
from fwguide.experiments.thesis.better_convoy import better_cells
from fwguide.experiments.thesis.reference_tracking import AIRSPEED_MPS, fly_reference_cells, reference_radius_m
from fwguide.sim.tracking import TrackingResult
from fwguide.tracking.weave import chord_angle_exact, line_offset, predicted_convoy_deviation

if TYPE_CHECKING:
    from matplotlib.figure import Figure

THESIS_TABLE1 = {
    0.5: (None, 0.365, 0.275, 0.225, 0.195),
    0.6: (0.32, 0.235, 0.19, 0.16, 0.135),
    0.7: (0.185, 0.15, 0.125, 0.10, 0.085),
    0.8: (0.085, 0.07, 0.06, 0.05, 0.045),
}
ROWS = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8)
COLUMNS = (1.2, 1.4, 1.6, 1.8, 2.0)


@dataclass(frozen=True)
class Table1Cell:
    vt_over_vu: float
    rd_over_r: float
    ours: float
    thesis: float | None
    ideal_weave: float
    mean_distance_error_fraction: float
    bound: float
    airspeed_modulated_flown: float
    airspeed_modulated_flown_mean_error_fraction: float
    better: float
    better_pattern: str
    better_mean_error_fraction: float
    airspeed_modulated_jsbsim: float | None = None

    @property
    def difference(self) -> float | None:
        return None if self.thesis is None else self.ours - self.thesis


AIRSPEED_RANGE_FRACTION = (0.7, 1.0)
"""The airspeed-modulated variant may fly anywhere in 70–100 % of cruise (a TECS airspeed
command; 14 m/s at the 20 m/s cruise keeps a stall margin for a small UAV)."""
AIRSPEED_TIME_CONSTANT_S = 2.0
"""τ_v of the modulated variant's airspeed response."""
JSBSIM_AIRCRAFT = "J3Cub"
JSBSIM_CRUISE_MPS = 32.0
"""The J3Cub's cruise for the 6-DOF column: 70 % of it, 22.4 m/s, is inside its 22–40 m/s envelope."""
JSBSIM_ROWS = (0.6, 0.7, 0.8)


def simulate_modulated_cells(ratios: ArrayLike, standoffs_over_r: ArrayLike, duration_s: float = 900.0,
                             dt_s: float = 0.05) -> tuple[dict[str, np.ndarray], TrackingResult]:
    """`simulate_convoy_cells` with the airspeed range AIRSPEED_RANGE_FRACTION flown (lag
    AIRSPEED_TIME_CONSTANT_S) by the regulated pattern, from the same starts."""
    return simulate_convoy_cells(ratios, standoffs_over_r, duration_s, dt_s, convoy_pattern="regulated",
                                 airspeed_range_fraction=AIRSPEED_RANGE_FRACTION,
                                 airspeed_time_constant_s=AIRSPEED_TIME_CONSTANT_S)


def simulate_modulated_jsbsim_cells(ratios: ArrayLike, standoffs_over_r: ArrayLike, duration_s: float = 900.0,
                                    dt_s: float = 0.05) -> tuple[dict[str, np.ndarray], TrackingResult]:
    """`simulate_modulated_cells` on JSBSim's JSBSIM_AIRCRAFT at JSBSIM_CRUISE_MPS (its airspeed loop
    in place of the lag), the same starts in units of its r."""
    return simulate_convoy_cells(ratios, standoffs_over_r, duration_s, dt_s, convoy_pattern="regulated",
                                 airspeed_range_fraction=AIRSPEED_RANGE_FRACTION, aircraft=JSBSIM_AIRCRAFT,
                                 airspeed_mps=JSBSIM_CRUISE_MPS)


def simulate_convoy_cells(ratios: ArrayLike, standoffs_over_r: ArrayLike, duration_s: float = 900.0,
                          dt_s: float = 0.05, **flight: Any) -> tuple[dict[str, np.ndarray], TrackingResult]:
    """(metrics dict of (N,) arrays, result) for convoy runs at each (ρ, R_d/r) pair, each UAV
    starting R_d behind its target on the right-hand line of the exact weave; `flight`: keywords
    of `fly_reference_cells` (pattern, airspeed range, aircraft and cruise)."""
    ratios = np.asarray(ratios, dtype=float)
    r = reference_radius_m(flight.get("airspeed_mps", AIRSPEED_MPS))
    standoff = np.asarray(standoffs_over_r, dtype=float) * r
    alpha = np.array([chord_angle_exact(rho) for rho in ratios])
    result = fly_reference_cells("convoy", ratios, standoffs_over_r, -standoff, line_offset(alpha, r),
                                 np.zeros(ratios.size), duration_s=duration_s, dt_s=dt_s,
                                 record_every=max(1, int(round(0.5 / dt_s))), **flight)
    return result.metrics, result


def deviation_bound(speed_ratio: ArrayLike, standoff_over_r: ArrayLike) -> np.ndarray | float:
    """Lower bound of max |R − R̄|/R_d for a constant-airspeed pattern that does not wind around
    the target, in the short-reversal approximation (docs/tracking.md): r(√(1−ρ²) − ρ·arccos ρ)/R_d."""
    rho = np.asarray(speed_ratio, dtype=float)
    return (np.sqrt(1.0 - rho * rho) - rho * np.arccos(rho)) / np.asarray(standoff_over_r, dtype=float)


def table1(rows: Sequence[float] = ROWS, columns: Sequence[float] = COLUMNS, duration_s: float = 900.0,
           pattern_restarts: int = 2, workers: int = 2, jsbsim: bool = True) -> list[Table1Cell]:
    """Every cell; `pattern_restarts` starts per optimised winding pattern of the better convoy
    (0: the better convoy's candidates are the weave and the adapted loiter only); `jsbsim`: fly
    the airspeed_modulated_jsbsim column."""
    grid = [(rho, c) for rho in rows for c in columns]
    ratios, standoffs = [g[0] for g in grid], [g[1] for g in grid]
    metrics, _ = simulate_convoy_cells(ratios, standoffs, duration_s)
    better = better_cells(grid, metrics["max_distance_deviation_fraction"], metrics["mean_distance_error_fraction"],
                          restarts=pattern_restarts, workers=workers, duration_s=duration_s)
    modulated, _ = simulate_modulated_cells(ratios, standoffs, duration_s)
    on_jsbsim = [i for i, (rho, _) in enumerate(grid) if jsbsim and rho in JSBSIM_ROWS]
    six_dof: dict[int, float] = {}
    if on_jsbsim:
        flown, _ = simulate_modulated_jsbsim_cells([ratios[i] for i in on_jsbsim], [standoffs[i] for i in on_jsbsim],
                                                   duration_s)
        six_dof = dict(zip(on_jsbsim, (float(v) for v in flown["max_distance_deviation_fraction"])))
    cells = []
    for i, (rho, c) in enumerate(grid):
        thesis_row = THESIS_TABLE1.get(rho)
        thesis = None if thesis_row is None else thesis_row[columns.index(c)] if c in columns else None
        cells.append(Table1Cell(rho, c, float(metrics["max_distance_deviation_fraction"][i]), thesis,
                                predicted_convoy_deviation(rho, c), float(metrics["mean_distance_error_fraction"][i]),
                                float(deviation_bound(rho, c)),
                                float(modulated["max_distance_deviation_fraction"][i]),
                                float(modulated["mean_distance_error_fraction"][i]),
                                better[i].better, better[i].better_pattern, better[i].better_mean_error_fraction,
                                six_dof.get(i)))
    return cells


def write_table1(out_dir: Path, cells: list[Table1Cell]) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["vt_over_vu", "rd_over_r", "ours", "thesis", "difference", "better", "better_pattern", "bound",
                     "airspeed_modulated_flown", "ideal_weave", "mean_distance_error_fraction",
                     "better_mean_error_fraction", "airspeed_modulated_flown_mean_error_fraction",
                     "airspeed_modulated_jsbsim"])

    def cell(value: float | None) -> str:
        return "" if value is None else f"{value:.4f}"

    for c in cells:
        writer.writerow([f"{c.vt_over_vu:g}", f"{c.rd_over_r:g}", cell(c.ours), cell(c.thesis), cell(c.difference),
                         cell(c.better), c.better_pattern, cell(c.bound), cell(c.airspeed_modulated_flown),
                         cell(c.ideal_weave), cell(c.mean_distance_error_fraction),
                         cell(c.better_mean_error_fraction), cell(c.airspeed_modulated_flown_mean_error_fraction),
                         cell(c.airspeed_modulated_jsbsim)])
    text = buffer.getvalue()

    def write_csv(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    return [write_atomic(out_dir / "table1.csv", write_csv),
            write_atomic(out_dir / "table1.png", lambda tmp: _plot(cells, tmp))]


def _plot(cells: list[Table1Cell], target: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = table1_figure(cells, plt)
    fig.savefig(target, format="png", dpi=110)
    plt.close(fig)


def table1_figure(cells: list[Table1Cell], plt: ModuleType) -> Figure:
    fig, ax = plt.subplots(figsize=(8, 5), constrained_layout=True)
    rows = sorted({c.vt_over_vu for c in cells})
    colours = plt.get_cmap("viridis")(np.linspace(0, 0.9, len(rows)))
    for colour, rho in zip(colours, rows):
        row = [c for c in cells if c.vt_over_vu == rho]
        x = [c.rd_over_r for c in row]
        ax.plot(x, [c.ours for c in row], "o-", color=colour, label=f"ours, v_t/v_u = {rho:g}")
        ax.plot(x, [c.ideal_weave for c in row], ":", color=colour)
        ax.plot(x, [c.bound for c in row], "--", color=colour, lw=0.8)
        ax.plot(x, [c.airspeed_modulated_flown for c in row], "s", color=colour, ms=3)
        six_dof = [(c.rd_over_r, c.airspeed_modulated_jsbsim) for c in row if c.airspeed_modulated_jsbsim is not None]
        if six_dof:
            ax.plot(*zip(*six_dof), "D", color=colour, ms=4, mfc="none")
        ax.plot(x, [c.better for c in row], "^", color=colour, ms=5)
        thesis = [(c.rd_over_r, c.thesis) for c in row if c.thesis is not None]
        if thesis:
            ax.plot(*zip(*thesis), "x", color=colour, markersize=9)
    ax.set_xlabel("R_d / r")
    ax.set_ylabel("max |R − R̄| / R_d")
    ax.set_title("Table 1: convoy deviation (o ours, x thesis, dotted ideal weave, dashed bound,\n"
                 "squares airspeed-modulated (flown, 70–100 % of cruise; open diamonds on J3Cub), triangles better convoy)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return fig
