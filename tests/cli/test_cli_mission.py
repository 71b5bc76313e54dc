"""`fwguide mission`: the plan of a mission file (legs.csv, mission.geojson, mission.png and a
mission.toml that `fwguide run` flies), .plan export from scenarios and its round trip, and bad
input as one line, exit 2, nothing written."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from fwguide.cli import app
from fwguide.maps import GeoOrigin
from fwguide.missions.files import read_mission
from fwguide.missions.route import mission_route

from conftest import to_toml

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "missions" / "survey.plan"
HOME = GeoOrigin(47.397742, 8.545594, 488.0)
runner = CliRunner()
LEGS_HEADER = ["index", "kind", "length_m", "turn_angle_deg", "fillet_fits", "planned_turn", "extra_length_m", "time_s",
               "max_abs_cross_track_m", "max_abs_course_error_deg", "max_abs_bank_deg"]


def _wpl(tmp_path: Path, points) -> Path:
    lat, lon = HOME.from_local([p[0] for p in points], [p[1] for p in points])
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{HOME.lat_deg!r}\t{HOME.lon_deg!r}\t{HOME.height_m!r}\t1"]
    lines += [f"{k + 1}\t0\t3\t16\t0\t0\t0\t0\t{float(a)!r}\t{float(b)!r}\t60\t1" for k, (a, b) in enumerate(zip(lat, lon))]
    path = tmp_path / "m.waypoints"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        assert reader.fieldnames == LEGS_HEADER
        return list(reader)


def test_mission_writes_the_plan_and_a_scenario_that_flies_it(tmp_path):
    mission = _wpl(tmp_path, [(100.0, 0.0), (700.0, 0.0), (700.0, 40.0), (100.0, 40.0)])
    out = tmp_path / "plan"
    result = runner.invoke(app, ["mission", str(mission), "--airspeed-mps", "20", "--bank-limit-deg", "30",
                                 "--roll-time-constant-s", "0.3", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == ["legs.csv", "mission.geojson", "mission.png", "mission.toml"]
    rows = _rows(out / "legs.csv")
    assert [r["kind"] for r in rows] == ["leg", "turn", "leg"]  # the 40 m leg between the lanes is turned past
    assert rows[1]["fillet_fits"] == "false" and rows[1]["planned_turn"].startswith("dubins ")
    assert all(r["time_s"] == "" and r["max_abs_cross_track_m"] == "" for r in rows)  # not flown
    geo = json.loads((out / "mission.geojson").read_text(encoding="utf-8"))
    kinds = [f["properties"]["kind"] for f in geo["features"]]
    assert kinds == ["route", "waypoint", "waypoint", "waypoint", "waypoint", "home"]
    first = geo["features"][1]["geometry"]["coordinates"]
    assert HOME.local(first[1], first[0])[0] == pytest.approx(100.0, abs=1e-6)
    # mission.toml: the UAV at home (100 m behind the first waypoint), heading along the first leg
    flown = tmp_path / "run"
    result = runner.invoke(app, ["run", str(out / "mission.toml"), "--out", str(flown)])
    assert result.exit_code == 0, result.output
    metrics = json.loads((flown / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["mission_completed"] is True and metrics["max_abs_cross_track_m"] <= 2.0
    rows = _rows(flown / "legs.csv")
    assert all(r["time_s"] != "" for r in rows) and float(rows[1]["max_abs_cross_track_m"]) <= 2.0


def test_a_waypoints_scenario_exports_a_plan_that_reads_back_within_a_micrometre(tmp_path):
    points = [[0.0, 0.0], [1500.0, 300.0], [-2500.0, 9000.0], [12000.0, -4000.0]]
    scenario = {"simulation": {"duration_s": 10.0, "dt_s": 0.01, "origin_lat_deg": 35.1, "origin_lon_deg": -106.6,
                               "origin_height_m": 1600.0},
                "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": 0.0, "east_m": 0.0, "heading_deg": 0.0},
                "path": {"type": "waypoints", "points_m": points, "turn_radius_m": 90.0},
                "guidance": {"law": "smc-dubins"}}
    source = tmp_path / "w.toml"
    source.write_text(to_toml(scenario), encoding="utf-8")
    plan = tmp_path / "w.plan"
    result = runner.invoke(app, ["mission", str(source), "--export-plan", str(plan)])
    assert result.exit_code == 0, result.output
    route = mission_route(read_mission(plan), None, 90.0, 20.0, None)
    back = np.array([(n.north_m, n.east_m) for n in route.nodes])
    assert np.max(np.abs(back - np.array(points))) < 1e-6
    # the same file as a mission path flies the same route as the waypoints
    scenario["path"] = {"type": "mission", "file": "w.plan", "turn_radius_m": 90.0}
    again = tmp_path / "m.toml"
    again.write_text(to_toml(scenario), encoding="utf-8")
    out = tmp_path / "check"
    assert runner.invoke(app, ["mission", str(again), "--out", str(out)]).exit_code == 0
    assert runner.invoke(app, ["mission", str(source), "--out", str(tmp_path / "check2")]).exit_code == 0
    a, b = _rows(out / "legs.csv"), _rows(tmp_path / "check2" / "legs.csv")
    assert [float(r["length_m"]) for r in a] == pytest.approx([float(r["length_m"]) for r in b], abs=1e-5)


def test_mission_help_keeps_its_units():
    result = runner.invoke(app, ["mission", "--help"], terminal_width=200)
    assert result.exit_code == 0
    assert "Airspeed [m/s]" in result.output and "Turn radius [m]" in result.output and "[path]" in result.output


@pytest.mark.parametrize("arguments, fragment", [
    (["--airspeed-mps", "20"], "needs --airspeed-mps and --bank-limit-deg"),
    (["--airspeed-mps", "20", "--bank-limit-deg", "95"], "--bank-limit-deg"),
    (["--airspeed-mps", "0", "--bank-limit-deg", "30"], "--airspeed-mps"),
    (["--airspeed-mps", "20", "--bank-limit-deg", "30", "--wind-east-mps", "nan"], "--wind-east-mps"),
    (["--airspeed-mps", "20", "--bank-limit-deg", "30", "--export-plan", "x.json"], "ending in .plan"),
    (["--airspeed-mps", "20", "--bank-limit-deg", "30", "--turn-radius-m", "0.5"], "--turn-radius-m"),
])
def test_bad_options_exit_2_with_one_line_and_write_nothing(tmp_path, arguments, fragment):
    out = tmp_path / "out"
    result = runner.invoke(app, ["mission", str(EXAMPLE), *arguments, "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert fragment in result.stderr and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert not out.exists() and not (tmp_path / "x.json").exists()


def test_bad_files_exit_2_and_write_nothing(tmp_path):
    broken = tmp_path / "broken.plan"
    broken.write_text('{"fileType": "Plan", "version": 1, "mission": {"version": 2, "plannedHomePosition": [47, 8, 0], '
                      '"items": [{"type": "SimpleItem", "command": 16, "params": [0, 0, 0, 0, null, null, 50]}]}}',
                      encoding="utf-8")
    tracking = ROOT / "examples" / "track_loiter.toml"
    line = ROOT / "examples" / "line.toml"
    cases = [([str(broken), "--airspeed-mps", "20", "--bank-limit-deg", "30"], "item 1 (NAV_WAYPOINT): has no coordinates"),
             ([str(tracking)], "fwguide mission takes a mission file or a waypoints or mission scenario"),
             ([str(line)], "[path] type = 'line'"),
             ([str(ROOT / "examples" / "mission_survey.toml"), "--airspeed-mps", "20"], "is a scenario"),
             ([str(ROOT / "examples" / "waypoints.toml"), "--export-plan", str(tmp_path / "w.plan")], "no geographic origin"),
             ([str(EXAMPLE), "--airspeed-mps", "20", "--bank-limit-deg", "30"], "give --out DIR")]
    for arguments, fragment in cases:
        out = tmp_path / "out"
        extra = [] if "give --out" in fragment or "--export-plan" in arguments else ["--out", str(out)]
        result = runner.invoke(app, ["mission", *arguments, *extra])
        assert result.exit_code == 2, (arguments, result.output)
        assert fragment in result.stderr and len(result.stderr.strip().splitlines()) == 1, (arguments, result.stderr)
        assert not out.exists() and not (tmp_path / "w.plan").exists()


def test_the_example_mission_is_planned_with_lane_to_lane_bulbs_and_its_loiter(tmp_path):
    out = tmp_path / "plan"
    result = runner.invoke(app, ["mission", str(EXAMPLE), "--airspeed-mps", "20", "--bank-limit-deg", "30",
                                 "--roll-time-constant-s", "0.3", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "DO_SET_CAM_TRIGG_DIST" in result.stderr and "no airspeed range" in result.stderr
    rows = _rows(out / "legs.csv")
    kinds = [r["kind"] for r in rows]
    assert kinds.count("loiter") == 1 and kinds.count("leg") >= 8
    radius = 20.0**2 / (9.80665 * math.tan(math.radians(30.0))) / 0.6147944916733156
    bulbs = [r for r in rows if r["planned_turn"].startswith("dubins")]
    assert len(bulbs) == 5  # one per lane change
    assert all(float(r["extra_length_m"]) > 2 * radius for r in bulbs)
