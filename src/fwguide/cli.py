"""The `fwguide` command line. Thin: parse, call the experiment, print."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

import typer
from rich.markup import escape
from rich.table import Table

from fwguide import __version__
from fwguide.cli_io import (OneLineErrors, Terminated, console, error_console, fail, handle_termination, output_file,
                            output_folder, raise_if_terminated, warn)

if TYPE_CHECKING:
    from fwguide.experiments.runs.single import SingleRun
    from fwguide.scenario import Scenario

_T = TypeVar("_T")

RUN_OUTPUTS = ("metrics.json", "trajectory.parquet", "trajectory.png", "trajectory.geojson", "trajectory.kml", "legs.csv")
OUT_HELP = "Output folder (created if missing; its files of the same names are replaced once all are written)."

app = typer.Typer(
    cls=OneLineErrors,
    name="fwguide",
    help="Guidance (outer-loop) laws for fixed-wing UAVs: fly scenarios on a kinematic plant, "
    "report path-following metrics. Scenario files are TOML; see README.md for the reference.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # Help texts are plain: "[m/s]" is a unit, not rich markup (which would drop it).
    rich_markup_mode=None,
)

def _load_for_run(scenario: Path) -> Scenario:
    """The validated scenario (or exit 2 before anything is written), its warnings on stderr."""
    from fwguide.build import feasibility_warnings
    from fwguide.scenario import ScenarioError, load_scenario

    try:
        config = load_scenario(scenario)
    except ScenarioError as exc:
        fail(str(exc))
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
    out: str = typer.Option(..., "--out", "-o", help=OUT_HELP, show_default=False),
) -> None:
    """Fly one UAV through SCENARIO and write metrics.json, trajectory.parquet and trajectory.png to OUT.

    Invalid scenarios exit with code 2 and a one-line message; nothing is written then (OUT is
    left as it was).
    Warnings (e.g. a path tighter than the UAV can turn) go to stderr and to metrics.json.
    """
    from fwguide import figures

    figures.prepare()  # matplotlib imports in a helper process while this one loads and flies
    try:
        from fwguide.experiments.runs.single import run_to
        from fwguide.scenario import ScenarioError

        config = _load_for_run(scenario)
        if config.is_tracking:
            _run_tracking(config, scenario, out)
            return
        with output_folder(out, [scenario], RUN_OUTPUTS) as stage:
            try:
                result, written = run_to(config, stage)
            except ScenarioError as exc:
                fail(str(exc))
    finally:
        figures.release()
    table = Table(title=f"{result.metrics['law']} on {result.metrics['path_type']}", show_header=True)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in result.metrics.items():
        if key == "warnings":
            continue
        table.add_row(key, _format_value(_nullable(value)))
    console.print(table)
    console.print(f"results: {out}/ ({', '.join(p.name for p in written)})")


def _run_tracking(config: Scenario, scenario: Path, out: str) -> None:
    from fwguide.experiments.runs.track import fly_tracking, write_tracking_run
    from fwguide.scenario import ScenarioError

    with output_folder(out, [scenario], RUN_OUTPUTS) as stage:
        try:
            with console.status("tracking"):
                run = fly_tracking(config)
        except ScenarioError as exc:
            fail(str(exc))
        for message in run.metrics["warnings"]:
            if message not in config_warnings(config):
                warn(message)
        written = write_tracking_run(stage, run, f"{run.metrics['mode']} — {scenario.name}", config.simulation.origin,
                                     config.uav.altitude_m)
    assert config.tracking is not None and config.target is not None  # a tracking scenario has both (Scenario)
    table = Table(title=f"tracking ({config.tracking.mode}) on {config.target.motion} target", show_header=True)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in run.metrics.items():
        if key != "warnings":
            table.add_row(key, _format_value(_nullable(value)))
    console.print(table)
    console.print(f"results: {out}/ ({', '.join(p.name for p in written)})")


SUMMARY_COLUMNS = {"reach_time_s": "reach [s]", "reach_ratio": "ratio", "overshoot_m": "overshoot [m]",
                   "rms_cross_track_m": "rms y_e [m]", "max_abs_bank_deg": "max bank [°]",
                   "bank_total_variation_deg": "bank TV [°]"}
NARROW_COLUMNS = ("reach_time_s", "reach_ratio", "overshoot_m", "rms_cross_track_m")
"""What `compare` prints by default: law, the plant and frame where they differ, and these, so
that every number is whole at 80 columns."""


def comparison_table(runs: Sequence[SingleRun], scenario_name: str, all_columns: bool = False) -> Table:
    keys = list(SUMMARY_COLUMNS) if all_columns else list(NARROW_COLUMNS)
    labels = [("law", "law")]
    for name in ("plant", "frame"):
        if all_columns or len({run.metrics[name] for run in runs}) > 1:
            labels.append((name, name))
    table = Table(title=f"compare: {scenario_name} (every metric in comparison.csv"
                        f"{'' if all_columns else '; --all-columns for more'})", title_justify="left")
    for name, heading in labels:
        table.add_column(heading, no_wrap=True, min_width=max(len(str(run.metrics[name])) for run in runs))
    for key in keys:  # wider than the terminal (--all-columns): numbers fold onto a second line, never cut
        table.add_column(escape(SUMMARY_COLUMNS[key]), justify="right", overflow="fold")
    for run in runs:
        table.add_row(*(str(run.metrics[name]) for name, _ in labels),
                      *(_format_short(_nullable(run.metrics[key])) for key in keys))
    return table


def config_warnings(config: Scenario) -> list[str]:
    from fwguide.build import feasibility_warnings

    return feasibility_warnings(config)


@app.command()
def compare(
    scenario: Path = typer.Argument(..., help="Scenario TOML file.", show_default=False),
    out: str = typer.Option(..., "--out", "-o", help=OUT_HELP, show_default=False),
    laws: str | None = typer.Option(None, "--laws", help="Comma-separated law names (default: every law; see `fwguide laws`)."),
    frames: str | None = typer.Option(None, "--frames", help="Comma-separated frames: projection, serret-frenet "
                               "(default: the scenario's [guidance] frame)."),
    plants: str | None = typer.Option(None, "--plants", help="Comma-separated plants: kinematic, jsbsim (default: the "
                               "scenario's; kinematic of a JSBSim scenario uses the identified τ_φ)."),
    all_columns: bool = typer.Option(False, "--all-columns", help="Print every summary column (default: the ones "
                                     "that fit 80 columns; comparison.csv always has every metric)."),
) -> None:
    """Fly SCENARIO with each law (and each frame) and write comparison.csv (one row per law ×
    frame, every metric, columns law and frame) and comparison.png (overlaid ground tracks;
    cross-track and bank against time) to OUT.

    The scenario's own [guidance] keys apply to its own law; the other laws use their defaults.
    """
    from rich.progress import Progress

    from fwguide.experiments.runs.compare import compare as run_compare, unknown_laws, write_comparison
    from fwguide.guidance import LAWS

    for flag, given in (("--laws", laws), ("--frames", frames), ("--plants", plants)):
        if given is not None and not [n for n in given.split(",") if n.strip()]:
            fail(f"{flag}: {given!r} names nothing; leave the option out for the default")
    names = [n.strip() for n in laws.split(",") if n.strip()] if laws is not None else list(LAWS)
    bad = unknown_laws(names)
    if bad:
        fail(f"--laws: unknown law {bad[0]!r}; allowed: {', '.join(LAWS)}")
    if len(set(names)) != len(names):
        fail(f"--laws: a law is named twice in {laws!r}")
    from fwguide.paths.error_frames import FRAMES

    frame_names = [f.strip() for f in frames.split(",") if f.strip()] if frames else None
    for frame in frame_names or []:
        if frame not in FRAMES:
            fail(f"--frames: unknown frame {frame!r}; allowed: {', '.join(FRAMES)}")
    from fwguide.experiments.runs.single import PLANTS

    plant_names = [p.strip() for p in plants.split(",") if p.strip()] if plants else None
    for plant in plant_names or []:
        if plant not in PLANTS:
            fail(f"--plants: unknown plant {plant!r}; allowed: {', '.join(PLANTS)}")
    config = _load_for_run(scenario)
    if config.is_tracking:
        fail(f"{scenario}: compare flies path scenarios; run a tracking scenario with `fwguide run`")
    if plant_names and "jsbsim" in plant_names and config.plant.type != "jsbsim":
        fail("--plants jsbsim: the scenario must name its aircraft ([plant] type = \"jsbsim\", aircraft = ...)")
    from fwguide.scenario import ScenarioError

    with output_folder(out, [scenario], ("comparison.csv", "comparison.png")) as stage:
        with Progress(console=error_console, transient=True) as progress:
            task = progress.add_task("flying", total=len(names) * len(frame_names or [None])
                                     * len(plant_names or [None]))
            try:
                def advance(name: str) -> None:
                    raise_if_terminated()  # a SIGTERM noted inside llvmlite stops the comparison here
                    progress.advance(task)

                runs = run_compare(config, names, progress=advance, frames=frame_names, plants=plant_names)
            except ScenarioError as exc:
                fail(str(exc))
        assert config.path is not None  # not a tracking scenario (checked above)
        written = write_comparison(stage, runs, f"{config.path.type} — {scenario.name}")
    console.print(comparison_table(runs, scenario.name, all_columns))
    console.print(f"results: {out}/ ({', '.join(p.name for p in written)})")


@app.command()
def table1(
    out: str = typer.Option(..., "--out", "-o", help=OUT_HELP, show_default=False),
    duration_s: float = typer.Option(900.0, "--duration-s", help="Simulated time per cell [s] (settled = second half)."),
    pattern_restarts: int = typer.Option(2, "--pattern-restarts",
                                         help="Starts per optimised winding pattern of the better convoy (0: none)."),
) -> None:
    """Reproduce the thesis's Table 1 (convoy distance deviation) by simulation: DIR/table1.csv
    (vt_over_vu, rd_over_r, ours, thesis, difference, bound, airspeed_modulated_flown,
    airspeed_modulated_jsbsim, ...) and DIR/table1.png."""
    import math

    from fwguide.experiments.thesis.table1 import table1 as run_table1, write_table1

    if not (math.isfinite(duration_s) and 120.0 <= duration_s <= 86400.0):
        fail(f"--duration-s: {duration_s!r}; allowed: [120, 86400]")
    if not 0 <= pattern_restarts <= 6:
        fail(f"--pattern-restarts: {pattern_restarts!r}; allowed: 0 to 6")
    with output_folder(out, (), ("table1.csv", "table1.png")) as stage:
        with console.status("flying every cell of Table 1, the better convoy's candidates and the J3Cub column"):
            cells = run_table1(duration_s=duration_s, pattern_restarts=pattern_restarts)
        written = write_table1(stage, cells)
    table = Table(title="Table 1: max |R − R̄|/R_d in convoy mode")
    for name in ("v_t/v_u", "R_d/r", "ours", "thesis", "difference", "better", "pattern", "bound", "airspeed mod. (flown)",
                 "on J3Cub"):
        table.add_column(name, justify="right")
    for c in cells:
        table.add_row(f"{c.vt_over_vu:g}", f"{c.rd_over_r:g}", f"{c.ours:.3f}", _format_short(c.thesis),
                      "–" if c.difference is None else f"{c.difference:+.3f}", f"{c.better:.3f}", c.better_pattern,
                      f"{c.bound:.3f}", f"{c.airspeed_modulated_flown:.3f}", _format_short(c.airspeed_modulated_jsbsim))
    console.print(table)
    console.print(f"results: {out}/ ({', '.join(p.name for p in written)})")


@app.command()
def identify(
    aircraft: str = typer.Option(..., "--aircraft", help="JSBSim aircraft (see README).", show_default=False),
    airspeed_mps: float | None = typer.Option(None, "--airspeed-mps", help="True airspeed [m/s] (default: the aircraft's cruise)."),
    step_deg: float = typer.Option(20.0, "--step-deg", help="Bank step [°]."),
    out: str = typer.Option(..., "--out", "-o", help=OUT_HELP, show_default=False),
) -> None:
    """Measure the JSBSim bank loop's step response (t63, overshoot, settling) and write
    DIR/identification.json with the matching roll_time_constant_s for the kinematic plant, and
    DIR/identification.png (the response beside the fitted first-order lag)."""
    import math

    from fwguide.experiments.runs.identify import identify_to
    from fwguide.plants.aircraft import AIRCRAFT

    if aircraft not in AIRCRAFT:
        fail(f"--aircraft: unknown aircraft {aircraft!r}; allowed: {', '.join(AIRCRAFT)}")
    model = AIRCRAFT[aircraft]
    speed = model.cruise_airspeed_mps if airspeed_mps is None else airspeed_mps
    low, high = model.airspeed_range_mps
    if not (math.isfinite(speed) and low <= speed <= high):
        fail(f"--airspeed-mps: {speed!r} is outside {aircraft}'s envelope [{low:g}, {high:g}] m/s")
    if not (math.isfinite(step_deg) and 1.0 <= step_deg <= model.max_bank_deg - 1.0):
        fail(f"--step-deg: {step_deg!r}; allowed: [1, {model.max_bank_deg - 1.0:g}]")
    with output_folder(out, (), ("identification.json", "identification.png")) as stage:
        try:
            result, written = identify_to(aircraft, speed, step_deg, stage)
        except ValueError as exc:
            fail(str(exc))
    for key, value in result.summary().items():
        console.print(f"{key:>22}: {_format_value(value)}")
    console.print(f"results: {out}/ ({', '.join(p.name for p in written)})")


def _nullable(value: _T) -> _T | None:
    if isinstance(value, float) and value != value:
        return None
    return value


@app.command()
def laws() -> None:
    """List the guidance laws and their scenario keys ([guidance] law = NAME plus these keys)."""
    from fwguide.guidance import LAWS

    symbols = {"gt": ">", "ge": "≥", "lt": "<", "le": "≤"}
    for name, law in LAWS.items():
        table = Table(title=f"law = \"{name}\" — {law.summary}", title_justify="left", show_lines=False)
        table.add_column("key", no_wrap=True)  # a key is copied into scenarios whole
        table.add_column("default", justify="right")
        table.add_column("allowed")
        table.add_column("meaning")
        for spec in law.parameter_specs():
            allowed = ", ".join(f"{symbols[k]} {v:g}" for k, v in spec.bounds.items())
            default = "derived" if spec.default is None else f"{spec.default:g}"
            table.add_row(spec.key, default, allowed, spec.doc)
        console.print(table)


def _format_short(value: object) -> str:
    from fwguide.experiments.report.report_html import format_short

    return format_short(value)


def _format_value(value: object) -> str:
    if value is None:
        return "null"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


from fwguide import cli_batch  # noqa: E402  (after the commands above: `fwguide --help` lists them first)

cli_batch.register(app)

from fwguide import cli_mission  # noqa: E402

cli_mission.register(app)

from fwguide import cli_geolocate  # noqa: E402

cli_geolocate.register(app)

from fwguide import cli_score  # noqa: E402

cli_score.register(app)


def main() -> None:
    # A terminal or pipe that cannot encode σ, φ or — gets escapes, not a UnicodeEncodeError.
    for stream in (sys.stdout, sys.stderr):
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    try:
        handle_termination()  # raises a signal noted while the command imported
        try:
            app()
        except SystemExit as exc:  # a swallowed SIGTERM still ends the command as terminated
            if exc.code in (0, None):
                raise_if_terminated()
            raise
        raise_if_terminated()
    except KeyboardInterrupt:
        error_console.print("interrupted")
        sys.exit(130)
    except Terminated:
        error_console.print("terminated")
        sys.exit(143)


if __name__ == "__main__":
    # Run as `python -m fwguide.cli`: the commands live on fwguide.cli's app, not on __main__'s.
    from fwguide.cli import main as _main

    _main()
