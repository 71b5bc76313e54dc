import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from fwguide.cli import app

from conftest import to_toml
from test_scenario import BROKEN, LINE, with_changes

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()

REQUIRED_COLUMNS = {"time_s", "north_m", "east_m", "heading_deg", "course_deg", "bank_deg", "bank_cmd_deg",
                    "cross_track_m", "course_error_deg", "ground_speed_mps", "airspeed_mps"}
REQUIRED_METRICS = {"law", "path_type", "min_turn_radius_m", "reach_time_s", "overshoot_m", "rms_cross_track_m",
                    "max_abs_bank_deg", "bank_total_variation_deg", "control_effort_rad2s", "warnings"}


def short(data, duration=20.0):
    return with_changes(data, "simulation", duration_s=duration)


def write(tmp_path, data, name="s.toml"):
    path = tmp_path / name
    path.write_text(to_toml(data), encoding="utf-8")
    return path


def test_run_writes_metrics_trajectory_and_plot(tmp_path):
    scenario = write(tmp_path, short(LINE, 60.0))
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(scenario), "--out", str(out)])
    assert result.exit_code == 0, result.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert REQUIRED_METRICS <= metrics.keys()
    assert metrics["law"] == "vector-field" and metrics["path_type"] == "line" and metrics["warnings"] == []
    assert math.isclose(metrics["min_turn_radius_m"], 20.0**2 / (9.80665 * math.tan(math.radians(30.0))))
    assert metrics["reach_time_s"] is not None and 0 < metrics["reach_time_s"] < 60.0
    table = pq.read_table(out / "trajectory.parquet")
    assert REQUIRED_COLUMNS <= set(table.column_names)
    assert table.num_rows == 6001
    assert table.column("east_m")[0].as_py() == 200.0
    assert (out / "trajectory.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temp files left
    assert str(out) in result.output


def test_tight_orbit_warns_on_stderr_and_in_metrics(tmp_path):
    data = short(LINE, 5.0)
    data["path"] = {"type": "orbit", "north_m": 0.0, "east_m": 0.0, "radius_m": 40.0, "direction": "ccw"}
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "fwguide.cli", "run", str(write(tmp_path, data)), "--out", str(out)],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "warning: path: orbit radius 40 m is tighter than the minimum turn radius" in result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert len(metrics["warnings"]) == 1 and "tighter" in metrics["warnings"][0]


@pytest.mark.parametrize("data,fragments", BROKEN[:8] + BROKEN[8:])
def test_invalid_scenario_exits_2_with_one_line_and_no_output(tmp_path, data, fragments):
    out = tmp_path / "never"
    result = runner.invoke(app, ["run", str(write(tmp_path, data)), "--out", str(out)])
    assert result.exit_code == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert all(f in lines[0] for f in fragments)
    assert not out.exists()


def test_missing_file_and_out_is_a_file(tmp_path):
    result = runner.invoke(app, ["run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "no such scenario file" in result.stderr
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    result = runner.invoke(app, ["run", str(write(tmp_path, short(LINE, 1.0))), "--out", str(blocker)])
    assert result.exit_code == 2 and "not a directory" in result.stderr
    assert blocker.read_text() == "x"


def test_console_script_bad_input_has_no_traceback(tmp_path):
    exe = shutil.which("fwguide", path=str(Path(sys.executable).parent))
    assert exe, "console script fwguide is installed beside the interpreter"
    bad = write(tmp_path, with_changes(LINE, "uav", bank_limit_deg=95.0))
    result = subprocess.run([exe, "run", str(bad), "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert result.stderr.strip() == f"error: {bad}: [uav] bank_limit_deg = 95.0: must be less than 80"
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args", [["--help"], ["run", "--help"], ["compare", "--help"], ["laws", "--help"]])
def test_help_is_complete(args):
    result = runner.invoke(app, args)
    assert result.exit_code == 0
    text = result.output
    if args == ["--help"]:
        assert "run" in text and "laws" in text and "[guidance]" in text  # plain text: brackets kept
    if args[0] == "run":
        assert "SCENARIO" in text and "--out" in text and "metrics.json" in text


def test_laws_lists_every_law_and_key():
    from fwguide.guidance import LAWS

    result = runner.invoke(app, ["laws"], terminal_width=200)
    assert result.exit_code == 0
    for name, law in LAWS.items():
        assert f'law = "{name}"' in result.output
        for spec in law.parameter_specs():
            assert spec.key in result.output


@pytest.mark.parametrize("example", sorted((ROOT / "examples").glob("*.toml")), ids=lambda p: p.name)
def test_examples_run(tmp_path, example):
    result = runner.invoke(app, ["run", str(example), "--out", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    if "mode" in metrics:  # a tracking example holds its distance
        assert metrics["mode"] in ("loiter", "convoy") and abs(metrics["mean_distance_error_fraction"]) < 0.05
    else:
        assert metrics["reach_time_s"] is not None  # every shipped path example is captured


def test_compare_writes_rows_per_law(tmp_path):
    scenario = write(tmp_path, short(LINE, 40.0))
    out = tmp_path / "cmp"
    result = runner.invoke(app, ["compare", str(scenario), "--laws", "smc-dubins,vector-field,l1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    import csv

    rows = list(csv.DictReader((out / "comparison.csv").open()))
    assert [r["law"] for r in rows] == ["smc-dubins", "vector-field", "l1"]
    assert {"reach_time_s", "reach_ratio", "dubins_optimal_time_s", "optimal_overshoot_m", "rms_cross_track_m"} <= rows[0].keys()
    ratios = {r["law"]: float(r["reach_ratio"]) for r in rows}
    assert ratios["smc-dubins"] < ratios["vector-field"]
    assert (out / "comparison.png").read_bytes()[:4] == b"\x89PNG"


def test_compare_orbit_has_no_limit_and_bad_law_exits_2(tmp_path):
    data = short(LINE, 10.0)
    data["path"] = {"type": "orbit", "north_m": 0.0, "east_m": 0.0, "radius_m": 150.0, "direction": "cw"}
    out = tmp_path / "cmp"
    result = runner.invoke(app, ["compare", str(write(tmp_path, data)), "--laws", "npfg", "--out", str(out)])
    assert result.exit_code == 0, result.output
    import csv

    row = next(csv.DictReader((out / "comparison.csv").open()))
    assert row["reach_ratio"] == "" and row["dubins_optimal_time_s"] == ""
    result = runner.invoke(app, ["compare", str(write(tmp_path, data)), "--laws", "npfg,warp", "--out", str(tmp_path / "x")])
    assert result.exit_code == 2 and "unknown law 'warp'" in result.stderr and not (tmp_path / "x").exists()


def test_run_line_reports_the_limit(tmp_path):
    out = tmp_path / "o"
    data = with_changes(short(LINE, 60.0), "guidance", law="smc-dubins")
    result = runner.invoke(app, ["run", str(write(tmp_path, data)), "--out", str(out)])
    assert result.exit_code == 0, result.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert 1.0 <= metrics["reach_ratio"] <= 1.15
    assert metrics["dubins_optimal_time_s"] > 0 and metrics["optimal_overshoot_m"] >= 0


def curve_scenario(duration=30.0):
    data = short(LINE, duration)
    data["path"] = {"type": "curve", "shape": "varying-radius-loop", "radius_m": 282.6, "amplitude": 0.15, "lobes": 3}
    data["uav"] = dict(data["uav"], north_m=0.0, east_m=0.0)
    return data


def test_compare_rows_per_law_and_frame(tmp_path):
    import csv

    out = tmp_path / "cmp"
    result = runner.invoke(app, ["compare", str(write(tmp_path, curve_scenario())), "--laws", "smc-dubins,npfg",
                                 "--frames", "projection,serret-frenet", "--out", str(out)])
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader((out / "comparison.csv").open()))
    assert [(r["law"], r["frame"]) for r in rows] == [("smc-dubins", "projection"), ("npfg", "projection"),
                                                     ("smc-dubins", "serret-frenet"), ("npfg", "serret-frenet")]
    assert all(r["path_type"] == "curve/varying-radius-loop" for r in rows)
    # from the loop's centre the projection's reference point jumps backwards while the UAV flies
    # out (negative progress); the virtual point moves on
    assert all(float(r["path_progress_m"]) > 200.0 for r in rows if r["frame"] == "serret-frenet")
    assert all(float(r["path_progress_m"]) < 0.0 for r in rows if r["frame"] == "projection")
    bad = runner.invoke(app, ["compare", str(write(tmp_path, curve_scenario())), "--frames", "frenet", "--out", str(tmp_path / "x")])
    assert bad.exit_code == 2 and "unknown frame 'frenet'" in bad.stderr and not (tmp_path / "x").exists()


def test_run_curve_in_serret_frenet_and_warn_where_too_tight(tmp_path):
    data = curve_scenario(20.0)
    data["guidance"] = {"law": "smc-dubins", "frame": "serret-frenet"}
    out = tmp_path / "sf"
    result = runner.invoke(app, ["run", str(write(tmp_path, data)), "--out", str(out)])
    assert result.exit_code == 0, result.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["frame"] == "serret-frenet" and metrics["path_progress_m"] > 0
    assert metrics["reach_ratio"] is None and "max_abs_cross_track_after_reach_m" in metrics
    tight = curve_scenario(5.0)
    tight["path"] = dict(tight["path"], radius_m=211.9, amplitude=0.3)
    result = runner.invoke(app, ["run", str(write(tmp_path, tight, "t.toml")), "--out", str(tmp_path / "t")])
    assert result.exit_code == 0
    assert "0.73·r_min" in result.stderr and "north" in result.stderr
    assert "0.73·r_min" in json.loads((tmp_path / "t" / "metrics.json").read_text())["warnings"][0]


def test_waypoint_mission_runs_and_a_short_leg_gets_a_dubins_turn(tmp_path):
    data = short(LINE, 20.0)
    data["path"] = {"type": "waypoints", "points_m": [[0.0, 0.0], [600.0, 0.0], [600.0, 600.0]], "turn_radius_m": 100.0}
    result = runner.invoke(app, ["run", str(write(tmp_path, data)), "--out", str(tmp_path / "w")])
    assert result.exit_code == 0, result.output
    data["path"]["points_m"] = [[0.0, 0.0], [50.0, 0.0], [50.0, 600.0]]
    result = runner.invoke(app, ["run", str(write(tmp_path, data)), "--out", str(tmp_path / "w2")])
    assert result.exit_code == 0, result.output
    legs = (tmp_path / "w2" / "legs.csv").read_text(encoding="utf-8").splitlines()
    assert legs[0].startswith("index,kind,length_m,turn_angle_deg,fillet_fits,planned_turn,extra_length_m,time_s")
    assert any(",turn," in row and ",false,dubins " in row for row in legs[1:])


def test_compare_table_reads_at_80_columns(tmp_path):
    """Issue 19: no number cut to "26…" at 80 columns; --all-columns folds rather than cuts."""
    scenario = write(tmp_path, short(LINE, 30.0))
    tables = {}
    for extra in ([], ["--all-columns"]):
        result = runner.invoke(app, ["compare", str(scenario), "--laws", "l1,npfg,smc-dubins", "--out",
                                     str(tmp_path / "o"), *extra], env={"COLUMNS": "80"})
        assert result.exit_code == 0, result.output
        table = result.stdout.split("results:")[0]
        assert "…" not in table
        assert max(len(line) for line in table.splitlines()) <= 80
        for law in ("l1", "npfg", "smc-dubins"):
            assert law in table
        tables[bool(extra)] = table
    assert "reach [s]" in tables[False] and "TV" not in tables[False] and "plant" not in tables[False]
    assert "TV" in tables[True] and "plant" in tables[True]


def test_ctrl_c_exits_130_with_one_line_and_no_output(tmp_path):
    import signal
    import time

    exe = shutil.which("fwguide", path=str(Path(sys.executable).parent))
    assert exe
    out = tmp_path / "o"
    for delay in (0.1, 0.6):  # while it imports, and (warm) while it loads and flies
        # SIGINT at its default in the command, as at a terminal: a suite started as a background job
        # of a non-interactive shell (`make test &` in a script) runs with SIGINT ignored, which the
        # command, like Python, keeps (test_a_sigint_the_process_was_started_to_ignore_stays_ignored).
        process = subprocess.Popen([exe, "run", str(ROOT / "examples" / "default.toml"), "--out", str(out)],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                   preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        time.sleep(delay)
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=120)
        assert process.returncode == 130, stderr
        assert stderr.strip() == "interrupted"
        assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
