"""`fwguide compare`: the same scenario flown with several laws, side by side.

On the kinematic plant at constant airspeed without random elements (turbulence, navigation
noise) the laws of one plant × frame fly as the UAVs of one engine call (`guidance.law_set`), with
the numbers each gives flown alone; elsewhere (JSBSim, an airspeed range, gusts, noise) one call
per law."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from fwguide.atomic import write_atomic, write_csv_atomic
from fwguide.build import build_setup, fly_setup
from fwguide.experiments.runs.single import SingleRun, fly, law_for, run_metrics, with_frame, with_plant
from fwguide.guidance import LAWS, GuidanceLaw
from fwguide.guidance.law_set import LawSet
from fwguide.scenario import Scenario


def unknown_laws(names: Sequence[str]) -> list[str]:
    return [n for n in names if n not in LAWS]


def compare(scenario: Scenario, laws: Sequence[str], progress: Callable[[str], None] | None = None,
            frames: Sequence[str] | None = None, plants: Sequence[str] | None = None) -> list[SingleRun]:
    """One run per plant × frame × law (plants and frames default to the scenario's own)."""
    assert scenario.guidance is not None  # a path-following scenario ([guidance] is required with [path])
    runs = []
    for plant in plants or [scenario.plant.type]:
        on_plant = with_plant(scenario, plant)
        for frame in frames or [scenario.guidance.frame]:
            framed = with_frame(on_plant, frame)
            chosen = [law_for(framed, name) for name in laws]
            if len(chosen) > 1 and _one_call(framed):
                runs += _fly_side_by_side(framed, chosen)
                if progress is not None:
                    for name in laws:
                        progress(name)
                continue
            for name, law in zip(laws, chosen):
                runs.append(fly(framed, law))
                if progress is not None:
                    progress(name)
    return runs


def _one_call(scenario: Scenario) -> bool:
    """Whether the laws can fly as the UAVs of one call with the numbers each gives alone."""
    from fwguide.build import navigation_noise

    return (scenario.plant.type == "kinematic" and scenario.uav.max_airspeed_mps is None
            and scenario.wind.turbulence == "none" and not navigation_noise(scenario).active)


def _fly_side_by_side(scenario: Scenario, laws: Sequence[GuidanceLaw]) -> list[SingleRun]:
    setup = build_setup(scenario, count=len(laws))
    setup = replace(setup, law=LawSet(tuple(laws), np.arange(len(laws))))
    result = fly_setup(setup)
    return [SingleRun(run_metrics(scenario, setup, result, uav=i), result, setup.followed_path, setup.warnings, uav=i)
            for i in range(len(laws))]


def comparison_rows(runs: Sequence[SingleRun]) -> list[dict]:
    rows = []
    for run in runs:
        row = {k: v for k, v in run.metrics.items() if k != "warnings"}
        rows.append(row)
    return rows


def write_comparison(out_dir: Path, runs: Sequence[SingleRun], title: str) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = comparison_rows(runs)
    blank = [{k: ("" if v is None or (isinstance(v, float) and not np.isfinite(v)) else v) for k, v in row.items()}
             for row in rows]  # plants differ in their metrics: the CSV has every column
    return [
        write_csv_atomic(out_dir / "comparison.csv", blank),
        write_atomic(out_dir / "comparison.png", lambda tmp: plot_comparison(runs, title, tmp)),
    ]


def plot_comparison(runs: Sequence[SingleRun], title: str, target: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 7), constrained_layout=True)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.1, 1.0])
    track = fig.add_subplot(grid[:, 0])
    cross = fig.add_subplot(grid[0, 1])
    bank = fig.add_subplot(grid[1, 1], sharex=cross)
    first = runs[0].result.trace
    assert first is not None  # fly() records the trace
    path_north, path_east = runs[0].path.sample(first.column("north_m", runs[0].uav), first.column("east_m", runs[0].uav))
    track.plot(path_east, path_north, "k--", lw=1, label="path")
    colours = plt.get_cmap("tab20")(np.linspace(0, 1, max(len(runs), 2)))
    for colour, run in zip(colours, runs):
        trace = run.result.trace
        assert trace is not None
        label = f"{run.metrics['law']} ({run.metrics['frame']}, {run.metrics['plant']})"
        track.plot(trace.column("east_m", run.uav), trace.column("north_m", run.uav), color=colour, lw=1.2, label=label)
        cross.plot(trace.time_s, trace.column("cross_track_m", run.uav), color=colour, lw=1)
        bank.plot(trace.time_s, np.degrees(trace.column("bank_rad", run.uav)), color=colour, lw=1)
    track.plot(first.column("east_m", runs[0].uav)[0], first.column("north_m", runs[0].uav)[0], "ko", label="start")
    track.set_aspect("equal", adjustable="datalim")
    track.set_xlabel("east [m]")
    track.set_ylabel("north [m]")
    track.set_title(title)
    track.legend(loc="best", fontsize=7)
    cross.set_ylabel("cross-track [m]")
    cross.axhline(0.0, color="k", lw=0.5)
    cross.grid(alpha=0.3)
    bank.set_ylabel("bank [deg]")
    bank.set_xlabel("time [s]")
    bank.grid(alpha=0.3)
    fig.savefig(target, format="png", dpi=110)
    plt.close(fig)
