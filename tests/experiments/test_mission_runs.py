"""Runs on missions: the floors of the missions issue (every planned turn within 2 m after capture
at 20 m/s, 30°, τ_φ 0.3 s, turn radius unset, smc-dubins, still air, on a lawnmower with lanes
0.5·r_min apart and on 150° turns between 100 m legs), the same missions in wind and from starts
off the route, and what a run writes (metrics and the flown legs.csv)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from fwguide.experiments.runs.mission_cases import HOME, lawnmower, mission_scenario, zigzag
from fwguide.experiments.runs.single import fly, run_to
from fwguide.frames import min_turn_radius
from fwguide.missions.export import plan_document
from fwguide.paths.route_plan import RoutePoint
from fwguide.scenario import scenario_from_mapping

R_MIN = float(min_turn_radius(20.0, math.radians(30.0)))


def _turns(run):
    record = run.result.route_record
    return [(p, f) for p, f in zip(record.route.pieces, record.flown(0)) if p.kind == "turn"]


@pytest.mark.parametrize("points", [lawnmower(0.5 * R_MIN), zigzag()], ids=["lanes-half-r_min", "150-deg-100-m"])
def test_every_planned_turn_is_flown_within_2_m(tmp_path, points):
    run = fly(mission_scenario(tmp_path, points))
    turns = _turns(run)
    assert run.metrics["mission_completed"] is True
    assert turns and all(not p.fillet_fits for p, _ in turns)  # nothing but flyable turns planned here
    worst = max(f["max_abs_cross_track_m"] for _, f in turns)
    assert worst <= 2.0, worst  # measured 1.11 (lanes) and 1.03 m (zigzag): benchmarks/missions.py
    assert run.metrics["max_abs_cross_track_m"] <= 2.0


@pytest.mark.parametrize("airspeed, wind, start, heading", [
    (15.0, (4.0, 0.0), None, None),
    (25.0, (0.0, 4.0), None, None),
    (20.0, (-2.83, -2.83), (-300.0, 200.0), 180.0),  # off the route, heading away from it
    (20.0, (0.0, 0.0), (200.0, -400.0), 90.0),
])
def test_missions_are_completed_in_wind_and_from_starts_off_the_route(tmp_path, airspeed, wind, start, heading):
    points = lawnmower(0.5 * float(min_turn_radius(airspeed, math.radians(30.0))), lanes=4)
    run = fly(mission_scenario(tmp_path, points, airspeed_mps=airspeed, wind=wind, start=start, heading_deg=heading))
    assert run.metrics["mission_completed"] is True
    worst = max(f["max_abs_cross_track_m"] for _, f in _turns(run))
    assert worst <= 2.0, worst
    assert math.isfinite(run.metrics["max_abs_cross_track_m"]) and run.metrics["max_abs_cross_track_m"] <= 4.0


def test_a_run_on_a_mission_writes_its_flown_legs_and_mission_metrics(tmp_path):
    scenario = mission_scenario(tmp_path, [(0.0, 0.0), (600.0, 0.0), (600.0, 50.0), (0.0, 50.0)], duration_s=45.0)
    run, written = run_to(scenario, tmp_path / "out")
    assert {p.name for p in written} >= {"metrics.json", "legs.csv", "trajectory.geojson"}
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["path_type"] == "mission" and metrics["mission_completed"] is False  # 45 s is not enough
    assert metrics["mission_time_s"] is None and metrics["max_abs_cross_track_m"] <= 2.0
    with open(tmp_path / "out" / "legs.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["kind"] for r in rows] == ["leg", "turn", "leg"]
    assert rows[0]["time_s"] == "0.000000" and float(rows[1]["time_s"]) == pytest.approx(30.0, abs=0.1)
    assert rows[2]["time_s"] == ""  # not reached in 45 s
    assert float(rows[1]["max_abs_bank_deg"]) > 10.0


@pytest.mark.parametrize("change", [{"guidance": {"law": "smc-dubins", "frame": "serret-frenet"}},
                                    {"navigation": {"position_sigma_m": 1.0, "course_sigma_deg": 1.0,
                                                    "correlation_time_s": 5.0}}],
                         ids=["serret-frenet", "navigation-noise"])
def test_a_mission_is_flown_in_the_serret_frenet_frame_and_with_navigation_noise(tmp_path, change):
    base = mission_scenario(tmp_path, lawnmower(0.5 * R_MIN, lanes=3))
    data = base.model_dump(exclude_defaults=True)
    data.update(change)
    run = fly(scenario_from_mapping(data))
    assert run.metrics["mission_completed"] is True
    assert run.metrics["max_abs_cross_track_m"] <= 4.0  # measured 1.03 (frame) and 3.23 m (1 m σ noise)


def test_do_change_speed_sets_the_airspeed_command_where_there_is_a_range(tmp_path):
    plan = tmp_path / "speed.plan"
    nodes = [RoutePoint(0.0, 0.0), RoutePoint(300.0, 0.0), RoutePoint(900.0, 0.0)]
    plan.write_text(json.dumps(plan_document(nodes, HOME, 60.0, 20.0, ((1, 15.0),))), encoding="utf-8")
    data = {"simulation": {"duration_s": 60.0, "dt_s": 0.02, "record_every": 5},
            "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": 0.0, "east_m": 0.0, "heading_deg": 0.0,
                    "min_airspeed_mps": 12.0, "max_airspeed_mps": 25.0, "airspeed_time_constant_s": 1.0},
            "path": {"type": "mission", "file": str(plan)}, "guidance": {"law": "smc-dubins"}}
    run = fly(scenario_from_mapping(data))
    trace = run.result.trace
    north, speed = trace.column("north_m", 0), trace.column("airspeed_mps", 0)
    assert np.all(np.abs(speed[north < 290.0] - 20.0) < 1e-9)  # the cruise until the waypoint
    assert abs(speed[-1] - 15.0) < 0.01  # then the mission's 15 m/s
