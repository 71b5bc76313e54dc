"""`fwguide mission`: check a ground-station mission before flight, and export `.plan`;
`register(app)` adds it to the CLI (cli.py calls it: this module does not import cli)."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import typer
from rich.table import Table

from fwguide.cli_io import check_ranges, console, fail, output_file, output_folder, warn


def mission(
    file: Path = typer.Argument(..., metavar="FILE", help="A QGroundControl .plan or QGC WPL 110 file, or a scenario "
                                "(.toml) whose [path] is waypoints or mission.", show_default=False),
    airspeed_mps: float | None = typer.Option(None, "--airspeed-mps", help="Airspeed [m/s] (mission files; a scenario "
                                              "has its own).", show_default=False),
    bank_limit_deg: float | None = typer.Option(None, "--bank-limit-deg", help="Bank limit [°] (mission files).",
                                                show_default=False),
    wind_north_mps: float = typer.Option(0.0, "--wind-north-mps", help="Steady wind towards north [m/s]: the turns are "
                                         "planned for the worst-case ground speed."),
    wind_east_mps: float = typer.Option(0.0, "--wind-east-mps", help="Steady wind towards east [m/s]."),
    roll_time_constant_s: float = typer.Option(0.0, "--roll-time-constant-s", help="The bank loop's τ_φ [s] (`fwguide "
                                               "identify` measures it): the turns leave it bank headroom."),
    turn_radius_m: float | None = typer.Option(None, "--turn-radius-m", help="Turn radius [m] (default: from the "
                                               "airspeed, bank limit, wind and τ_φ; docs/missions.md).",
                                               show_default=False),
    out: str | None = typer.Option(None, "--out", "-o", help="Output folder for legs.csv, mission.geojson, mission.png "
                                   "and mission.toml (created if missing; its files of the same names are replaced "
                                   "once all are written).", show_default=False),
    export: str | None = typer.Option(None, "--export-plan", help="Also (or only) write the route as a QGroundControl "
                                      ".plan to this file.", show_default=False),
) -> None:
    """Check a mission before flight: plan its turns (a fillet where it fits, else a Dubins turn
    back onto the next leg) and write DIR/legs.csv (every leg, turn and loiter, its length, turn
    angle, whether a fillet fits, the turn planned and its extra length), DIR/mission.geojson
    (with a geographic origin), DIR/mission.png and, for a mission file, DIR/mission.toml (a
    scenario for `fwguide run`: the UAV at home heading along the first leg, smc-dubins). Bad
    input exits 2 with one line; nothing is written then.
    """
    from fwguide.experiments.runs.mission import (MISSION_OUTPUTS, NO_ORIGIN, check_mission_file, check_scenario,
                                                  export_plan, write_mission)
    from fwguide.missions.files import MissionFileError
    from fwguide.scenario import ScenarioError, load_scenario

    if out is None and export is None:
        fail("give --out DIR (the mission check) or --export-plan OUT.plan, or both")
    check_ranges((("--wind-north-mps", wind_north_mps, -100.0, 100.0),
                  ("--wind-east-mps", wind_east_mps, -100.0, 100.0),
                  ("--roll-time-constant-s", roll_time_constant_s, 0.0, 600.0)))
    if export is not None and not export.endswith(".plan"):
        fail(f"--export-plan {export}: give a file name ending in .plan")
    is_scenario = file.suffix.lower() == ".toml"
    try:
        if is_scenario:
            given = [flag for flag, value in (("--airspeed-mps", airspeed_mps), ("--bank-limit-deg", bank_limit_deg),
                                              ("--turn-radius-m", turn_radius_m)) if value is not None]
            if given or wind_north_mps or wind_east_mps or roll_time_constant_s:
                fail(f"{given[0] if given else 'the wind and τ_φ options'}: {file} is a scenario; its [uav], [wind] and "
                     "[path] set these")
            check = check_scenario(load_scenario(file))
        else:
            if airspeed_mps is None or bank_limit_deg is None:
                fail(f"{file}: a mission file needs --airspeed-mps and --bank-limit-deg")
            check = check_mission_file(file, Path(out) if out is not None else None, airspeed_mps=airspeed_mps,
                                       bank_limit_deg=bank_limit_deg, wind_north_mps=wind_north_mps,
                                       wind_east_mps=wind_east_mps, roll_time_constant_s=roll_time_constant_s,
                                       turn_radius_m=turn_radius_m)
    except (ScenarioError, MissionFileError) as exc:
        fail(str(exc) if is_scenario else _as_options(str(exc)))
    for message in check.warnings:
        warn(message)
    inputs = [file] + ([Path(check.scenario.path.file)] if check.scenario.path is not None
                       and check.scenario.path.type == "mission" else [])
    if out is not None and export is not None and os.path.abspath(out) == os.path.abspath(export):
        fail(f"--out and --export-plan both name {out}; give the folder and the .plan file different names")
    if export is not None and check.origin is None:
        fail(NO_ORIGIN)
    written: list[Path] = []
    # both destinations checked before anything is written; the .plan lands first, then DIR's files
    with contextlib.ExitStack() as stack:
        stage = stack.enter_context(output_folder(out, inputs, MISSION_OUTPUTS)) if out is not None else None
        plan = stack.enter_context(output_file(export, inputs, flag="--export-plan")) if export is not None else None
        if plan is not None:
            export_plan(plan, check)
            written.append(Path(str(export)))
        if stage is not None:
            written += [Path(str(out)) / p.name for p in write_mission(stage, check)]
    table = Table(title=f"mission: {file.name}", show_header=False)
    for key, value in check.summary().items():
        table.add_row(key, f"{value:.1f}" if isinstance(value, float) else str(value))
    console.print(table)
    console.print(f"results: {', '.join(str(p) for p in written)}")


OPTION_NAMES = (("[uav]: airspeed_mps", "--airspeed-mps"), ("[uav] airspeed_mps", "--airspeed-mps"),
                ("[uav] bank_limit_deg", "--bank-limit-deg"), ("[path] turn_radius_m", "--turn-radius-m"),
                ("[uav] roll_time_constant_s", "--roll-time-constant-s"),
                ("[wind]: wind speed", "--wind-north-mps, --wind-east-mps: wind speed"))


def _as_options(message: str) -> str:
    """A mission file's check is a scenario built from the options: its errors name the options."""
    for prefix in ("mission: ", "mission.toml: "):
        message = message.removeprefix(prefix)
    for field, option in OPTION_NAMES:
        message = message.replace(field, option)
    return message.removeprefix("[path] ")


def register(app: typer.Typer) -> None:
    app.command()(mission)
