"""The `fwguide` command line. Thin: parse, call the experiment, print."""

from __future__ import annotations

import sys
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from fwguide import __version__

app = typer.Typer(
    name="fwguide",
    help="Guidance (outer-loop) laws for fixed-wing UAVs: fly scenarios on a kinematic plant, "
    "report path-following metrics. Scenario files are TOML; see README.md for the reference.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
console = Console()
error_console = Console(stderr=True, highlight=False, soft_wrap=True)


def fail(message: str, code: int = 2) -> None:
    """One line on stderr, no traceback, exit code 2 (bad input)."""
    error_console.print(f"error: {message}", markup=False)
    raise typer.Exit(code)


def warn(message: str) -> None:
    error_console.print(f"warning: {message}", markup=False)


def _check_out_dir(out: Path) -> None:
    if out.exists() and not out.is_dir():
        fail(f"--out {out}: exists and is not a directory")


def _load_for_run(scenario: Path, out: Path):
    """The validated scenario (or exit 2 before anything is written), its warnings on stderr."""
    from fwguide.scenario import ScenarioError, feasibility_warnings, load_scenario

    try:
        config = load_scenario(scenario)
    except ScenarioError as exc:
        fail(str(exc))
    _check_out_dir(out)
    for message in feasibility_warnings(config):
        warn(message)
    return config


@app.callback(invoke_without_command=True)
def _root(version: bool = typer.Option(False, "--version", help="Print the version and exit.")) -> None:
    if version:
        console.print(f"fwguide {__version__}")
        raise typer.Exit(0)


@app.command()
def run(
    scenario: Path = typer.Argument(..., help="Scenario TOML file.", show_default=False),
    out: Path = typer.Option(..., "--out", "-o", help="Output folder (created if missing).", show_default=False),
) -> None:
    """Fly one UAV through SCENARIO and write metrics.json, trajectory.parquet and trajectory.png to OUT.

    Invalid scenarios exit with code 2 and a one-line message; nothing is written then.
    Warnings (e.g. a path tighter than the UAV can turn) go to stderr and to metrics.json.
    """
    from fwguide.experiments.single import run_to

    config = _load_for_run(scenario, out)
    result, written = run_to(config, out)
    table = Table(title=f"{result.metrics['law']} on {result.metrics['path_type']}", show_header=True)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in result.metrics.items():
        if key == "warnings":
            continue
        table.add_row(key, _format_value(_nullable(value)))
    console.print(table)
    console.print(f"results: {out}/ ({', '.join(p.name for p in written)})")


@app.command()
def compare(
    scenario: Path = typer.Argument(..., help="Scenario TOML file.", show_default=False),
    out: Path = typer.Option(..., "--out", "-o", help="Output folder (created if missing).", show_default=False),
    laws: str = typer.Option("", "--laws", help="Comma-separated law names (default: every law; see `fwguide laws`)."),
    frames: str = typer.Option("", "--frames", help="Comma-separated frames: projection, serret-frenet "
                               "(default: the scenario's [guidance] frame)."),
) -> None:
    """Fly SCENARIO with each law (and each frame) and write comparison.csv (one row per law ×
    frame, every metric, columns law and frame) and comparison.png (overlaid ground tracks;
    cross-track and bank against time) to OUT.

    The scenario's own [guidance] keys apply to its own law; the other laws use their defaults.
    """
    from rich.progress import Progress

    from fwguide.experiments.compare import compare as run_compare, unknown_laws, write_comparison
    from fwguide.guidance import LAWS

    names = [n.strip() for n in laws.split(",") if n.strip()] if laws else list(LAWS)
    bad = unknown_laws(names)
    if bad:
        fail(f"--laws: unknown law {bad[0]!r}; allowed: {', '.join(LAWS)}")
    if len(set(names)) != len(names):
        fail(f"--laws: a law is named twice in {laws!r}")
    from fwguide.paths.frames import FRAMES

    frame_names = [f.strip() for f in frames.split(",") if f.strip()] if frames else None
    for frame in frame_names or []:
        if frame not in FRAMES:
            fail(f"--frames: unknown frame {frame!r}; allowed: {', '.join(FRAMES)}")
    config = _load_for_run(scenario, out)
    with Progress(console=error_console, transient=True) as progress:
        task = progress.add_task("flying", total=len(names) * len(frame_names or [None]))
        runs = run_compare(config, names, progress=lambda name: progress.advance(task), frames=frame_names)
    written = write_comparison(out, runs, f"{config.path.type} — {scenario.name}")
    shown = {"reach_time_s": "reach [s]", "reach_ratio": "ratio", "overshoot_m": "overshoot [m]",
             "rms_cross_track_m": "rms y_e [m]", "max_abs_bank_deg": "max bank [°]",
             "bank_total_variation_deg": "bank TV [°]"}
    table = Table(title=f"comparison on {scenario.name} (all metrics in comparison.csv)")
    table.add_column("law", no_wrap=True)
    table.add_column("frame", no_wrap=True)
    for heading in shown.values():
        table.add_column(heading, justify="right")
    for run in runs:
        table.add_row(run.metrics["law"], run.metrics["frame"], *(_format_short(_nullable(run.metrics[c])) for c in shown))
    console.print(table)
    console.print(f"results: {out}/ ({', '.join(p.name for p in written)})")


def _nullable(value):
    if isinstance(value, float) and value != value:
        return None
    return value


@app.command()
def laws() -> None:
    """List the guidance laws and their scenario keys (\\[guidance] law = NAME plus these keys)."""
    from fwguide.guidance import LAWS

    symbols = {"gt": ">", "ge": "≥", "lt": "<", "le": "≤"}
    for name, law in LAWS.items():
        table = Table(title=f"law = \"{name}\" — {law.summary}", title_justify="left", show_lines=False)
        table.add_column("key")
        table.add_column("default", justify="right")
        table.add_column("allowed")
        table.add_column("meaning")
        for spec in law.parameter_specs():
            allowed = ", ".join(f"{symbols[k]} {v:g}" for k, v in spec.bounds.items())
            default = "derived" if spec.default is None else f"{spec.default:g}"
            table.add_row(spec.key, default, allowed, spec.doc)
        console.print(table)


def _format_short(value) -> str:
    if value is None:
        return "–"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _format_value(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def main() -> None:
    try:
        app()
    except KeyboardInterrupt:
        error_console.print("interrupted")
        sys.exit(130)


if __name__ == "__main__":
    main()
