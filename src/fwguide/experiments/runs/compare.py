"""`fwguide compare`: the same scenario flown with several laws, side by side."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from fwguide.atomic import write_atomic, write_csv_atomic
from fwguide.guidance import LAWS
from fwguide.scenario import Scenario
from fwguide.experiments.runs.single import SingleRun, fly, law_for, with_frame, with_plant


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
            for name in laws:
                runs.append(fly(framed, law_for(framed, name)))
                if progress is not None:
                    progress(name)
    return runs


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
    path_north, path_east = runs[0].path.sample(first.column("north_m", 0), first.column("east_m", 0))
    track.plot(path_east, path_north, "k--", lw=1, label="path")
    colours = plt.get_cmap("tab20")(np.linspace(0, 1, max(len(runs), 2)))
    for colour, run in zip(colours, runs):
        trace = run.result.trace
        assert trace is not None
        label = f"{run.metrics['law']} ({run.metrics['frame']}, {run.metrics['plant']})"
        track.plot(trace.column("east_m", 0), trace.column("north_m", 0), color=colour, lw=1.2, label=label)
        cross.plot(trace.time_s, trace.column("cross_track_m", 0), color=colour, lw=1)
        bank.plot(trace.time_s, np.degrees(trace.column("bank_rad", 0)), color=colour, lw=1)
    track.plot(first.column("east_m", 0)[0], first.column("north_m", 0)[0], "ko", label="start")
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
