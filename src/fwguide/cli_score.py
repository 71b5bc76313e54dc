"""`fwguide score`: a PX4 log's flown path against its mission; `register(app)` adds it to the CLI
(cli.py calls it: this module does not import cli)."""

from __future__ import annotations

import math
from pathlib import Path

import typer

from fwguide.cli_io import check_ranges, console, fail, output_folder, warn


def score(
    log_file: Path = typer.Argument(..., metavar="LOG", help="A PX4 flight log (.ulg).", show_default=False),
    out: str = typer.Option(..., "--out", "-o", help="Output folder for legs.csv, score.json, score.png and "
                            "track.geojson (created if missing; its files of the same names are replaced once all "
                            "are written).", show_default=False),
    mission: Path | None = typer.Option(None, "--mission", help="The mission flown: a QGroundControl .plan or QGC WPL "
                                        "110 file (default: the legs of the log's position_setpoint_triplet).",
                                        show_default=False),
    simulate: str | None = typer.Option(None, "--simulate", metavar="LAW", help="Also fly the mission in fwguide with "
                                        "this law (`fwguide laws`) at the planning speed (the log's mean airspeed, "
                                        "else its ground speed) and mean wind, from where the log starts; its run "
                                        "goes to DIR/simulated/.", show_default=False),
    bank_limit_deg: float | None = typer.Option(None, "--bank-limit-deg", help="Bank limit the turns are planned for "
                                                "[°] (default: the log's FW_R_LIM, else 30).", show_default=False),
    turn_radius_m: float | None = typer.Option(None, "--turn-radius-m", help="Turn radius [m] (default: from the "
                                               "airspeed, bank limit and wind; docs/missions.md).", show_default=False),
    roll_time_constant_s: float = typer.Option(0.0, "--roll-time-constant-s", help="The bank loop's τ_φ [s], for the "
                                               "default turn radius and --simulate."),
    reach_band_m: float = typer.Option(1.0, "--reach-band-m", help="|cross-track| that counts as on the route [m]."),
    geoid_offset_m: float | None = typer.Option(None, "--geoid-offset-m", help="The geoid's height above the WGS-84 "
                                                "ellipsoid [m], for a log with AMSL heights (only the heights of "
                                                "track.geojson use it).",
                                                show_default=False),
) -> None:
    """Score a flown path against its mission: plan the mission's turns as `fwguide mission`
    does, project the log's track on the route as a run's UAV is, and write DIR/legs.csv (every
    leg, turn and loiter with its flown figures), DIR/score.json (a run's metrics where they apply,
    plus the log's mean wind and airspeed, null when not logged), DIR/score.png and
    DIR/track.geojson. Without --mission, the log's setpoint legs (written as DIR/setpoints.plan);
    fewer than 2 waypoints exits 2. Bad input exits 2; nothing is written then.
    """
    from fwguide.experiments.runs.score import SCORE_OUTPUTS, score_log, simulate_mission, write_score
    from fwguide.flightlogs.ulog import LogError, read_log
    from fwguide.guidance import LAWS
    from fwguide.scenario import ScenarioError

    from fwguide.scenario_ranges import MAX_BANK_LIMIT_DEG, MIN_BANK_LIMIT_DEG

    if bank_limit_deg is not None and not (math.isfinite(bank_limit_deg)
                                           and MIN_BANK_LIMIT_DEG <= bank_limit_deg < MAX_BANK_LIMIT_DEG):
        fail(f"--bank-limit-deg: {bank_limit_deg!r}; allowed: [{MIN_BANK_LIMIT_DEG:g}, {MAX_BANK_LIMIT_DEG:g})")
    check_ranges((("--turn-radius-m", turn_radius_m, 1.0, 1e5),
                  ("--roll-time-constant-s", roll_time_constant_s, 0.0, 10.0),
                  ("--reach-band-m", reach_band_m, 1e-3, 1e4),
                  ("--geoid-offset-m", geoid_offset_m, -200.0, 200.0)))
    if simulate is not None and simulate not in LAWS:
        fail(f"--simulate: {simulate!r}; allowed: {', '.join(LAWS)}")
    outputs = SCORE_OUTPUTS + (("setpoints.plan",) if mission is None else ()) + (("simulated",) if simulate else ())
    inputs = [log_file] + ([mission] if mission is not None else [])
    with output_folder(out, inputs, outputs) as stage:  # checked before the log is read
        try:
            log = read_log(log_file)
            result = score_log(log, mission, stage, bank_limit_deg=bank_limit_deg, turn_radius_m=turn_radius_m,
                               reach_band_m=reach_band_m, roll_time_constant_s=roll_time_constant_s,
                               geoid_offset_m=geoid_offset_m)
            simulated = None
            if simulate is not None:
                simulated = simulate_mission(result, simulate, stage / "simulated")
            write_score(stage, result, simulated)
        except (LogError, ScenarioError, ValueError) as exc:
            fail(str(exc))
    if log.damaged:
        warn(f"{log_file}: damaged in places; pyulog skipped what it could not read")
    for message in result.metrics["warnings"]:
        warn(message)
    metrics = result.metrics
    console.print(f"{metrics['samples']} samples over {metrics['duration_s']:.1f} s; route {result.check.path.length_m:.0f} m, "
                  f"turn radius {metrics['turn_radius_m']:.1f} m (bank limit {metrics['bank_limit_deg']:g}° from "
                  f"{metrics['bank_limit_source']})")
    for key in ("mission_completed", "mission_time_s", "max_abs_cross_track_m", "rms_cross_track_m", "max_abs_bank_deg",
                "airspeed_mps", "wind_north_mps", "wind_east_mps"):
        value = metrics[key]
        console.print(f"{key:>22}: {'null' if value is None or (isinstance(value, float) and math.isnan(value)) else value}")
    console.print(f"results: {out}/ ({', '.join(outputs)})")


def register(app: typer.Typer) -> None:
    app.command()(score)
