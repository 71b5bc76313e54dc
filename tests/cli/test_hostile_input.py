"""Issue 16's cases, each under the same contract: the exit code; one line on stderr and no
traceback; no folder or file created; no existing file changed; a finish within a short time."""

from __future__ import annotations

import csv
import errno
import fcntl
import os
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from conftest import to_toml
from fwguide.cli import app
from fwguide.sensing.terrain import write_geotiff
from test_scenario import LINE, with_changes

runner = CliRunner()
CAMERA = ["--focal-px", "1000", "--width", "1280", "--height", "720"]
TELEMETRY_COLUMNS = ["time_s", "lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "yaw_deg", "pan_deg",
                     "tilt_deg", "pixel_u", "pixel_v"]


def snapshot(root: Path) -> dict[str, tuple[bytes, int, int]]:
    """Every file and folder under `root` with its bytes (files up to 16 MiB), size and mtime."""
    out = {}
    for path in sorted(root.rglob("*")):
        key = str(path.relative_to(root))
        if path.is_file() and not path.is_symlink():
            info = path.stat()
            out[key] = (path.read_bytes() if info.st_size <= 16 << 20 else b"", info.st_size, info.st_mtime_ns)
        else:
            out[key] = (b"", 0, 0)
    return out


def invoke(args, root: Path, code: int = 2, seconds: float = 20.0, changes_allowed: bool = False):
    """Run the CLI in-process and check the contract against the tree under `root`."""
    before = snapshot(root)
    start = time.perf_counter()
    result = runner.invoke(app, [str(a) for a in args])
    elapsed = time.perf_counter() - start
    assert result.exit_code == code, (result.exit_code, result.output, result.exception)
    if code == 2:
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
        assert "Traceback" not in result.output
        assert not isinstance(result.exception, Exception) or isinstance(result.exception, SystemExit)
    if not changes_allowed:
        assert snapshot(root) == before, "files were created or changed"
    assert elapsed < seconds, elapsed
    return result


def scenario_file(root: Path, data=None, name="s.toml") -> Path:
    path = root / name
    path.write_text(to_toml(with_changes(LINE, "simulation", duration_s=5.0) if data is None else data),
                    encoding="utf-8")
    return path


def telemetry_file(root: Path, rows=None, name="t.csv") -> Path:
    path = root / name
    rows = rows or [[0.0, 45.0, 7.0, 500.0, 0, 0, 0, 0, -60, 640, 360], [0.1, 45.0, 7.0, 500.0, 0, 0, 0, 0, -60, 640, 360]]
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(TELEMETRY_COLUMNS)
        writer.writerows(rows)
    return path


# ------------------------------------------------------------------ data loss


def test_geolocate_out_equal_to_an_input_is_refused(tmp_path):
    telemetry = telemetry_file(tmp_path)
    dem = write_geotiff(tmp_path / "dem.tif", np.full((4, 4), 100.0), 6.99, 45.01, 0.01)
    invoke(["geolocate", telemetry, *CAMERA, "--terrain-height-m", "0", "--out", telemetry], tmp_path)
    invoke(["geolocate", telemetry, *CAMERA, "--dem", dem, "--out", dem], tmp_path)
    link = tmp_path / "alias.csv"
    link.symlink_to(telemetry)
    invoke(["geolocate", telemetry, *CAMERA, "--terrain-height-m", "0", "--out", link], tmp_path)


def test_run_out_equal_to_its_scenario_is_refused(tmp_path):
    scenario = scenario_file(tmp_path, name="metrics.json")
    invoke(["run", scenario, "--out", tmp_path], tmp_path)


@pytest.mark.parametrize("command", ["run", "compare", "table1", "identify", "geolocate", "sweep", "reproduce"])
def test_empty_out_is_refused(tmp_path, monkeypatch, command):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "metrics.json").write_text("{}")
    scenario = scenario_file(tmp_path)
    args = {"run": ["run", scenario], "compare": ["compare", scenario], "table1": ["table1"],
            "identify": ["identify", "--aircraft", "c172x"],
            "geolocate": ["geolocate", telemetry_file(tmp_path), *CAMERA, "--terrain-height-m", "0"],
            "sweep": ["sweep", _sweep_file(tmp_path, '"uav.heading_deg" = [0.0, 10.0]')],
            "reproduce": ["reproduce"]}[command]
    result = invoke([*args, "--out", ""], tmp_path)
    assert "--out: empty" in result.stderr


def test_a_run_that_fails_partway_leaves_the_folder_as_it_was(tmp_path, monkeypatch):
    out = tmp_path / "X"
    invoke(["run", scenario_file(tmp_path), "--out", out], tmp_path, code=0, changes_allowed=True)
    before = snapshot(tmp_path)

    def disk_full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    import fwguide.sim.results as results
    monkeypatch.setattr(results, "plot_run", disk_full)
    data = with_changes(LINE, "simulation", duration_s=5.0)
    data["uav"]["north_m"] = 50.0
    result = invoke(["run", scenario_file(tmp_path, data, "other.toml"), "--out", out], tmp_path,
                    changes_allowed=True)
    assert "No space left on device" in result.stderr
    after = snapshot(tmp_path)
    assert {k: v for k, v in after.items() if k != "other.toml"} == {k: v for k, v in before.items() if k != "other.toml"}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".X")]  # no stage left behind


def test_a_failing_run_into_a_new_folder_creates_nothing(tmp_path, monkeypatch):
    import fwguide.sim.results as results

    monkeypatch.setattr(results, "plot_run", lambda *a, **k: (_ for _ in ()).throw(OSError(errno.ENOSPC, "full")))
    scenario = scenario_file(tmp_path)
    invoke(["run", scenario, "--out", tmp_path / "new" / "deeper"], tmp_path)


# ------------------------------------------------------------------ file-system errors on --out


def _bad_destinations(root: Path) -> dict[str, Path]:
    a_file = root / "file"
    a_file.write_text("x")
    dangling = root / "dangling"
    dangling.symlink_to(root / "nowhere")
    return {"parent is a file": a_file / "out", "dangling link": dangling, "/proc": Path("/proc/fwguide-out"),
            "300-character name": root / ("n" * 300), "exists as a file": a_file}


@pytest.mark.parametrize("case", ["parent is a file", "dangling link", "/proc", "300-character name",
                                  "exists as a file"])
@pytest.mark.parametrize("command", ["run", "compare", "geolocate", "sweep"])
def test_unwritable_destinations_exit_2(tmp_path, case, command):
    out = _bad_destinations(tmp_path)[case]
    if command == "geolocate" and case == "exists as a file":
        pytest.skip("a file is the right kind of --out for geolocate")
    scenario = scenario_file(tmp_path)
    args = {"run": ["run", scenario], "compare": ["compare", scenario, "--laws", "l1"],
            "geolocate": ["geolocate", telemetry_file(tmp_path), *CAMERA, "--terrain-height-m", "0"],
            "sweep": ["sweep", _sweep_file(tmp_path, '"uav.heading_deg" = [0.0, 10.0]'), "--processes", "1"]}[command]
    invoke([*args, "--out", out], tmp_path)


@pytest.mark.parametrize("command", ["table1", "reproduce", "identify"])
def test_unwritable_destinations_exit_2_before_any_work(tmp_path, command):
    out = _bad_destinations(tmp_path)["parent is a file"]
    args = {"table1": ["table1"], "reproduce": ["reproduce"], "identify": ["identify", "--aircraft", "c172x"]}[command]
    invoke([*args, "--out", out], tmp_path, seconds=10.0)


# ------------------------------------------------------------------ hangs and memory


def test_dem_of_tiny_cells_is_bounded(tmp_path):
    """1e-12° cells: the march would take hours at half a cell; it is capped at 1e5 steps a ray.
    The bound is for hours against minutes: the capped march takes ≈ 37 s alone and took 88 s
    beside two other jobs on two cores (2026-12-24)."""
    telemetry = telemetry_file(tmp_path)
    dem = write_geotiff(tmp_path / "dem.tif", np.full((8, 8), 100.0), 7.0 - 4e-12, 45.0 + 4e-12, 1e-12)
    out = tmp_path / "fixes.csv"
    invoke(["geolocate", telemetry, *CAMERA, "--dem", dem, "--filter", "none", "--out", out], tmp_path, code=0,
           seconds=300.0, changes_allowed=True)
    assert out.exists()


def test_grazing_ray_and_huge_range(tmp_path):
    rows = [[0.0, 45.0, 7.0, 500.0, 0, 0, 0, 0, -0.001, 640, 360]]
    telemetry = telemetry_file(tmp_path, rows)
    dem = write_geotiff(tmp_path / "dem.tif", np.full((50, 50), 100.0), 6.5, 45.5, 0.02)
    result = invoke(["geolocate", telemetry, *CAMERA, "--dem", dem, "--max-range-m", "1e9", "--out",
                     tmp_path / "f.csv"], tmp_path)
    assert "--max-range-m" in result.stderr
    invoke(["geolocate", telemetry, *CAMERA, "--dem", dem, "--max-range-m", "1e5", "--filter", "none", "--out",
            tmp_path / "f.csv"], tmp_path, code=0, seconds=60.0, changes_allowed=True)


@pytest.mark.parametrize("changes", [{"bank_limit_deg": 0.0001}, {"airspeed_mps": 1e5, "bank_limit_deg": 0.001},
                                     {"airspeed_mps": 1e200}, {"bank_limit_deg": 1e-320}, {"north_m": 1e308}])
def test_extreme_uav_numbers_exit_2(tmp_path, changes):
    data = with_changes(LINE, "uav", **changes)
    invoke(["run", scenario_file(tmp_path, data), "--out", tmp_path / "o"], tmp_path, seconds=10.0)


def test_one_degree_bank_at_300_mps_is_bounded(tmp_path):
    """The widest allowed turn radius (≈ 525 km): the Dubins limit samples at most 20 000 points an arc."""
    data = with_changes(LINE, "uav", airspeed_mps=300.0, bank_limit_deg=1.0)
    data = with_changes(data, "simulation", duration_s=2.0, dt_s=0.01)
    invoke(["run", scenario_file(tmp_path, data), "--out", tmp_path / "o"], tmp_path, code=0, seconds=60.0,
           changes_allowed=True)


@pytest.mark.parametrize("table, changes", [
    ("wind", {"north_mps": 1e200}), ("wind", {"north_mps": 80.0, "east_mps": 80.0}),
    ("wind", {"turbulence": "severe"}),
])
def test_extreme_wind_exit_2(tmp_path, table, changes):
    data = with_changes(LINE, table, **changes)
    if changes.get("turbulence"):
        data = with_changes(data, "uav", airspeed_mps=1e6)
    invoke(["run", scenario_file(tmp_path, data), "--out", tmp_path / "o"], tmp_path, seconds=10.0)


@pytest.mark.parametrize("path", [
    {"type": "curve", "shape": "spline", "points_m": [[0.0, 0.0], [1e13, 0.0], [0.0, 1e3]]},
    {"type": "waypoints", "points_m": [[0.0, 0.0], [1e7, 0.0], [-1e7, 0.0]], "turn_radius_m": 50.0},
    {"type": "orbit", "north_m": 0.0, "east_m": 0.0, "radius_m": 1e-300},
    {"type": "curve", "shape": "ellipse", "semi_major_m": 1e-200, "semi_minor_m": 1e-200},
])
def test_degenerate_or_huge_paths_exit_2(tmp_path, path):
    data = dict(LINE)
    data["path"] = path
    invoke(["run", scenario_file(tmp_path, data), "--out", tmp_path / "o"], tmp_path, seconds=10.0)


def test_route_with_more_speeds_than_legs(tmp_path):
    data = {"simulation": {"duration_s": 10.0, "dt_s": 0.05},
            "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": -300.0, "east_m": 0.0, "heading_deg": 0.0},
            "target": {"motion": "route", "waypoints_m": [[100.0, 0.0], [200.0, 0.0]], "leg_speeds_mps": [5.0, 5.0, 5.0]},
            "tracking": {"standoff_m": 150.0}}
    result = invoke(["run", scenario_file(tmp_path, data), "--out", tmp_path / "o"], tmp_path)
    assert "leg_speeds_mps" in result.stderr


def test_deeply_nested_toml(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    invoke(["run", path, "--out", tmp_path / "o"], tmp_path)
    invoke(["sweep", path, "--out", tmp_path / "o"], tmp_path)


def test_devices_and_oversized_files_are_refused(tmp_path):
    invoke(["run", "/dev/zero", "--out", tmp_path / "o"], tmp_path)
    invoke(["sweep", "/dev/zero", "--out", tmp_path / "o"], tmp_path)
    invoke(["geolocate", "/dev/zero", *CAMERA, "--terrain-height-m", "0", "--out", tmp_path / "f.csv"], tmp_path)
    big = tmp_path / "big.toml"
    big.write_bytes(b"# " + b"x" * (1 << 20) + b"\n")
    result = invoke(["run", big, "--out", tmp_path / "o"], tmp_path)
    assert "1 MiB" in result.stderr


def test_binary_and_overlong_csv(tmp_path):
    binary = tmp_path / "b.csv"
    binary.write_bytes(bytes(range(256)) * 64)
    invoke(["geolocate", binary, *CAMERA, "--terrain-height-m", "0", "--out", tmp_path / "f.csv"], tmp_path)
    long = tmp_path / "l.csv"
    long.write_text(",".join(TELEMETRY_COLUMNS) + "\n" + "1" * 200_000 + "\n")
    invoke(["geolocate", long, *CAMERA, "--terrain-height-m", "0", "--out", tmp_path / "f.csv"], tmp_path)


@pytest.mark.parametrize("option, value", [("--position-sigma-m", "1e300"), ("--attitude-sigma-deg", "1e300")])
def test_absurd_sigmas_exit_2(tmp_path, option, value):
    invoke(["geolocate", telemetry_file(tmp_path), *CAMERA, "--terrain-height-m", "0", option, value, "--out",
            tmp_path / "f.csv"], tmp_path)


def test_absurd_time_steps_exit_2(tmp_path):
    rows = [[0.0, 45.0, 7.0, 500.0, 0, 0, 0, 0, -60, 640, 360], [1e300, 45.0, 7.0, 500.0, 0, 0, 0, 0, -60, 640, 360]]
    invoke(["geolocate", telemetry_file(tmp_path, rows), *CAMERA, "--terrain-height-m", "0", "--out",
            tmp_path / "f.csv"], tmp_path)


def test_png_as_dem_is_one_line(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    png = tmp_path / "dem.png"
    plt.imsave(png, np.zeros((8, 8)))
    invoke(["geolocate", telemetry_file(tmp_path), *CAMERA, "--dem", png, "--out", tmp_path / "f.csv"], tmp_path)


# ------------------------------------------------------------------ usage errors


@pytest.mark.parametrize("args", [["run", "x.toml"], ["geolocate", "t.csv", "--focal-px", "abc"],
                                  ["geolocate", "t.csv", "--width", "12.5"], ["nosuchcommand"],
                                  ["run", "--nosuchoption"], ["compare"]])
def test_usage_errors_are_one_line(tmp_path, args):
    invoke(args, tmp_path)


def test_compare_with_no_law_names(tmp_path):
    scenario = scenario_file(tmp_path)
    invoke(["compare", scenario, "--laws", ",,,", "--out", tmp_path / "o"], tmp_path)


# ------------------------------------------------------------------ sweeps


def _sweep_file(root: Path, grid: str, name="sweep.toml") -> Path:
    base = scenario_file(root, name="base.toml")
    path = root / name
    path.write_text(f'base = "{base.name}"\n[grid]\n{grid}\n', encoding="utf-8")
    return path


@pytest.mark.parametrize("grid", ['"uav.east_m" = [100.0, "abc"]', '"uav.east_m" = [true, 100.0]',
                                  '"simulation.seed" = [18446744073709551615]', '"simulation.seed" = ["x"]'])
def test_mixed_or_out_of_range_sweep_values_write_nothing(tmp_path, grid):
    invoke(["sweep", _sweep_file(tmp_path, grid), "--out", tmp_path / "o", "--chunk-size", "1"], tmp_path)


def test_mixed_choice_values(tmp_path):
    base = scenario_file(tmp_path, name="base.toml")
    path = tmp_path / "sweep.toml"
    path.write_text(f'base = "{base.name}"\n[random]\ncount = 2\n"guidance.law" = {{ choice = ["l1", 5] }}\n')
    invoke(["sweep", path, "--out", tmp_path / "o"], tmp_path)


def test_a_second_sweep_on_a_locked_folder_exits_2(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    sweep = _sweep_file(tmp_path, '"uav.heading_deg" = [0.0, 10.0]')
    with open(out / ".sweep.lock", "a+") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        result = invoke(["sweep", sweep, "--out", out, "--processes", "1"], tmp_path, changes_allowed=True)
    assert "another sweep is running" in result.stderr


def test_a_corrupt_chunk_is_recomputed(tmp_path):
    out = tmp_path / "o"
    sweep = _sweep_file(tmp_path, '"uav.heading_deg" = [0.0, 10.0, 20.0]')
    invoke(["sweep", sweep, "--out", out, "--processes", "1", "--chunk-size", "1"], tmp_path, code=0,
           changes_allowed=True, seconds=120.0)
    import pyarrow.parquet as pq

    first = pq.read_table(out / "results.parquet").to_pylist()
    (out / "chunks" / "chunk-000001.parquet").write_bytes(b"not parquet")
    invoke(["sweep", sweep, "--out", out, "--processes", "1", "--chunk-size", "1"], tmp_path, code=0,
           changes_allowed=True, seconds=120.0)
    assert pq.read_table(out / "results.parquet").to_pylist() == first


def test_non_dask_scheduler_fails_within_the_deadline(tmp_path):
    import http.server
    import threading

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        sweep = _sweep_file(tmp_path, '"uav.heading_deg" = [0.0, 10.0]')
        invoke(["sweep", sweep, "--out", tmp_path / "o", "--scheduler", f"tcp://127.0.0.1:{server.server_port}"],
               tmp_path, seconds=40.0)
    finally:
        server.shutdown()


def test_reproduce_steps_that_are_corrupt_or_stale_are_recomputed(tmp_path):
    from fwguide.experiments.report.reproduce import _finished_step

    good = {"title": "t", "parts": [], "claims": [{"id": "C1", "verdict": "confirmed"}], "seconds": 1.0}
    cases = {"corrupt": "{not json", "truncated": '{"title": "t", "parts": [', "foreign": "[1, 2]",
             "stale": __import__("json").dumps({**good, "version": "0.0.0"}),
             "bad claim": __import__("json").dumps({**good, "version": __import__("fwguide").__version__,
                                                    "claims": [{"id": "X"}]})}
    for name, text in cases.items():
        path = tmp_path / f"{name}.json"
        path.write_text(text)
        assert _finished_step(path) is None, name
    path = tmp_path / "good.json"
    path.write_text(__import__("json").dumps({**good, "version": __import__("fwguide").__version__}))
    assert _finished_step(path) is not None


def test_killed_sweep_takes_its_workers_with_it(tmp_path):
    """kill -9 of a sweep with 2 processes: its pool workers die too (PR_SET_PDEATHSIG)."""
    import signal
    import subprocess
    import sys

    sweep = _sweep_file(tmp_path, '"uav.heading_deg" = [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0]')
    data = with_changes(LINE, "simulation", duration_s=600.0)
    scenario_file(tmp_path, data, name="base.toml")
    process = subprocess.Popen([sys.executable, "-m", "fwguide.cli", "sweep", str(sweep), "--out", str(tmp_path / "o"),
                                "--processes", "2", "--chunk-size", "1"], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)

    def children(pid):
        found = []
        for entry in Path("/proc").iterdir():
            if entry.name.isdigit():
                try:
                    fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                except OSError:
                    continue
                if int(fields[1]) == pid:
                    found.append(int(entry.name))
        return found

    deadline = time.time() + 60.0
    workers = []
    while time.time() < deadline and len(workers) < 2:
        time.sleep(0.5)
        workers = children(process.pid)
    assert len(workers) >= 2, "the pool did not start"
    time.sleep(2.0)  # let the workers run their initializer
    process.send_signal(signal.SIGKILL)
    process.wait()
    deadline = time.time() + 20.0
    alive = workers
    while time.time() < deadline and alive:
        time.sleep(0.2)
        alive = [pid for pid in alive if Path(f"/proc/{pid}").exists()
                 and "Z" not in (Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[:1] or ["Z"])]
    assert not alive, f"workers {alive} outlived the sweep"


def test_csv_over_2_gib_is_refused_without_reading_it(tmp_path):
    huge = tmp_path / "huge.csv"
    with huge.open("wb") as handle:  # sparse: no disk used
        handle.truncate((2 << 30) + 1)
    result = invoke(["geolocate", huge, *CAMERA, "--terrain-height-m", "0", "--out", tmp_path / "f.csv"], tmp_path,
                    seconds=5.0)
    assert "2 GiB" in result.stderr


def test_long_waypoint_route_is_bounded(tmp_path):
    """40 legs of 900 km (36 000 km): the 0.5 m sampling widens to keep ≤ 2e6 samples."""
    square = [[9e5, 0.0], [9e5, 9e5], [0.0, 9e5], [0.0, 0.0]]
    points = [[0.0, 0.0]] + square * 10
    data = with_changes(LINE, "simulation", duration_s=2.0, dt_s=0.05)
    data["path"] = {"type": "waypoints", "points_m": points, "turn_radius_m": 100.0}
    invoke(["run", scenario_file(tmp_path, data), "--out", tmp_path / "o"], tmp_path, code=0, seconds=60.0,
           changes_allowed=True)


# ------------------------------------------------------------------ found by a hostile pass (helper review)


@pytest.mark.parametrize("grid", ['"uav.heading_deg.x" = [1.0]', '"navigation.position_sigma_m.a" = [1.0]'])
def test_sweep_keys_with_two_dots_write_nothing(tmp_path, grid):
    invoke(["sweep", _sweep_file(tmp_path, grid), "--out", tmp_path / "o", "--processes", "1"], tmp_path)


@pytest.mark.parametrize("draw", ['"uav.east_m" = { uniform = [-1e308, 1e308] }',
                                  '"uav.heading_deg" = { normal = [1.7e308, 1e308] }'])
def test_overflowing_random_draws_write_nothing(tmp_path, draw):
    base = scenario_file(tmp_path, name="base.toml")
    path = tmp_path / "sweep.toml"
    path.write_text(f'base = "{base.name}"\n[random]\ncount = 2\n{draw}\n')
    invoke(["sweep", path, "--out", tmp_path / "o", "--processes", "1"], tmp_path)


@pytest.mark.parametrize("window", [1e-9, 0.01])
def test_tiny_estimate_window_exits_2(tmp_path, window):
    data = {"simulation": {"duration_s": 10.0, "dt_s": 0.05},
            "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": -300.0, "east_m": 0.0, "heading_deg": 0.0},
            "target": {"motion": "constant-velocity", "speed_mps": 5.0},
            "tracking": {"standoff_m": 200.0, "estimate_window_s": window}}
    invoke(["run", scenario_file(tmp_path, data), "--out", tmp_path / "o"], tmp_path)


@pytest.mark.parametrize("focal", ["1e200", "1e-200", "0.5"])
def test_absurd_focal_length_exits_2(tmp_path, focal):
    invoke(["geolocate", telemetry_file(tmp_path), "--focal-px", focal, "--width", "1280", "--height", "720",
            "--terrain-height-m", "0", "--out", tmp_path / "f.csv"], tmp_path)


@pytest.mark.parametrize("option", ["--laws", "--frames", "--plants"])
def test_compare_empty_option_names_nothing(tmp_path, option):
    invoke(["compare", scenario_file(tmp_path), option, "", "--out", tmp_path / "o"], tmp_path)


def test_geolocate_out_with_a_trailing_slash(tmp_path):
    invoke(["geolocate", telemetry_file(tmp_path), *CAMERA, "--terrain-height-m", "0", "--out", f"{tmp_path}/new/"],
           tmp_path)


def test_duration_shorter_than_a_step(tmp_path):
    data = with_changes(LINE, "simulation", duration_s=0.001, dt_s=0.01)
    invoke(["run", scenario_file(tmp_path, data), "--out", tmp_path / "o"], tmp_path)


def test_output_errors_are_one_line_not_a_traceback():
    import subprocess
    import sys

    full = subprocess.run(f"{sys.executable} -m fwguide.cli laws > /dev/full", shell=True, capture_output=True,
                          text=True, timeout=60)
    assert full.returncode == 2 and full.stderr.strip().count("\n") == 0 and "error:" in full.stderr
    ascii_out = subprocess.run([sys.executable, "-m", "fwguide.cli", "laws"], capture_output=True, timeout=60,
                               env={**os.environ, "PYTHONIOENCODING": "ascii"})
    assert ascii_out.returncode == 0 and b"\\u03c7" in ascii_out.stdout and not ascii_out.stderr


def test_sigterm_unwinds_like_ctrl_c_and_leaves_nothing_behind(tmp_path):
    """`kill` (or `timeout`) of a run: the stage beside --out is removed, nothing is created, exit 143."""
    import signal
    import subprocess
    import sys

    data = with_changes(LINE, "simulation", duration_s=3000.0)
    scenario = scenario_file(tmp_path, data, name="long.toml")
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "fwguide.cli", "run", str(scenario), "--out", str(out)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60.0
    while time.time() < deadline and not any(p.name.startswith(".out.") for p in tmp_path.iterdir()):
        time.sleep(0.1)  # until the stage exists: the run is under way
    assert any(p.name.startswith(".out.") for p in tmp_path.iterdir()), "the run did not start"
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 143, stderr
    assert stderr.strip().splitlines()[-1] == "terminated" and "Traceback" not in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.toml"]


@pytest.mark.parametrize(("signum", "raised"), [("SIGTERM", "Terminated"), ("SIGINT", "KeyboardInterrupt")])
def test_a_signal_inside_llvmlite_is_noted_and_raised_once_out_of_it(monkeypatch, signum, raised):
    """Inside llvmlite (LLVM calling back into Python as numba writes its cache) the handlers only
    note SIGTERM and Ctrl-C: raised there, the exception was printed with a traceback and dropped,
    and now and then the process died of a segmentation fault at exit. A timer tries again, and
    raises it once the command is out of llvmlite (a cold compile spends seconds in it: a review
    had a Ctrl-C wait for the whole run's end)."""
    import signal
    import sys
    import time

    from fwguide import interrupts

    handler = interrupts._terminate if signum == "SIGTERM" else interrupts._interrupt
    error = interrupts.Terminated if raised == "Terminated" else KeyboardInterrupt
    monkeypatch.setattr(interrupts, "_terminated", False)
    monkeypatch.setattr(interrupts, "_interrupted", False)
    monkeypatch.setattr(interrupts, "_raise_now", True)
    namespace = {"__name__": "llvmlite.binding.executionengine", "handler": handler, "signal": signal, "sys": sys,
                 "signum": getattr(signal, signum)}
    exec("def callback():\n    handler(signum, sys._getframe())\n", namespace)
    previous = signal.signal(signal.SIGALRM, interrupts._retry)
    try:
        start = time.monotonic()
        with pytest.raises(error):
            namespace["callback"]()  # no exception here: noted, and the timer set
            while time.monotonic() - start < 5.0:  # out of llvmlite: the timer's retry raises it
                time.sleep(0.01)
        assert time.monotonic() - start < 2.0
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    with pytest.raises(error):  # and the checks raise it too
        interrupts.raise_if_terminated()
    monkeypatch.setattr(interrupts, "_terminated", False)
    monkeypatch.setattr(interrupts, "_interrupted", False)
    interrupts.raise_if_terminated()  # nothing noted: nothing raised
    with pytest.raises(error):  # anywhere else it is raised at once
        handler(getattr(signal, signum), sys._getframe())


def test_a_sigint_the_process_was_started_to_ignore_stays_ignored(monkeypatch):
    """`cmd &` in a script (or `trap '' INT`) starts the command with SIGINT ignored; Python leaves
    it so, and so does the command: a Ctrl-C on the script does not stop it."""
    import signal

    from fwguide import interrupts

    monkeypatch.setattr(interrupts, "_raise_now", True)
    previous = [signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGALRM)]
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        interrupts.handle_termination(raise_now=False)
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is interrupts._terminate
        signal.signal(signal.SIGINT, signal.default_int_handler)
        interrupts.handle_termination(raise_now=False)
        assert signal.getsignal(signal.SIGINT) is interrupts._interrupt
    finally:
        for s, handler in zip((signal.SIGINT, signal.SIGTERM, signal.SIGALRM), previous):
            signal.signal(s, handler)


@pytest.mark.parametrize("signum", ["SIGTERM", "SIGINT"])
def test_a_signal_whose_exception_was_swallowed_still_stops_the_write(tmp_path, monkeypatch, signum):
    """SIGTERM or Ctrl-C landing where its exception is lost (a ctypes callback as numba writes
    its cache, or C code that clears it): the write it interrupted must still not commit, and the
    command must still end terminated or interrupted."""
    import signal

    from fwguide import cli_io, interrupts

    handler = interrupts._terminate if signum == "SIGTERM" else interrupts._interrupt
    error = interrupts.Terminated if signum == "SIGTERM" else KeyboardInterrupt
    monkeypatch.setattr(interrupts, "_terminated", False)
    monkeypatch.setattr(interrupts, "_interrupted", False)
    monkeypatch.setattr(interrupts, "_raise_now", True)
    out = tmp_path / "out"
    with pytest.raises(error):
        with cli_io.output_folder(str(out)) as stage:
            (stage / "a.csv").write_text("x\n")
            try:  # what the callback does with the handler's exception: prints it and goes on
                handler(getattr(signal, signum), None)
            except error:
                pass
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    with pytest.raises(error):
        with cli_io.output_file(str(tmp_path / "one.csv")) as tmp:
            tmp.write_text("x\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_ctrl_c_lost_while_the_command_imports_still_exits_130(monkeypatch, capsys):
    """A Ctrl-C while `fwguide` imports is only noted (raised inside an import, or a finaliser one
    runs, its exception can be printed and dropped); the entry point checks after the imports and
    exits 130 before the command runs. A signal then is noted and not raised."""
    import signal

    import fwguide.cli  # noqa: F401 - imported already: the entry point's import is instant
    from fwguide import console, interrupts

    ran: list[bool] = []
    monkeypatch.setattr(fwguide.cli, "main", lambda: ran.append(True))
    signals = (signal.SIGINT, signal.SIGTERM, signal.SIGALRM)
    previous = [signal.getsignal(s) for s in signals]
    monkeypatch.setattr(interrupts, "_terminated", False)
    monkeypatch.setattr(interrupts, "_interrupted", True)
    monkeypatch.setattr(interrupts, "_raise_now", True)
    try:
        signal.signal(signal.SIGINT, signal.default_int_handler)  # not the SIG_IGN a background job starts with
        with pytest.raises(SystemExit) as exited:
            console.main()
        assert signal.getsignal(signal.SIGINT) is interrupts._interrupt  # installed before the imports
        interrupts._interrupt(signal.SIGINT, None)  # while it imports: noted, not raised
    finally:
        for s, handler in zip(signals, previous):
            signal.signal(s, handler)
    assert exited.value.code == 130 and capsys.readouterr().err.strip() == "interrupted" and not ran
    monkeypatch.setattr(interrupts, "_interrupted", False)
    try:
        console.main()  # nothing noted: the command runs
    finally:
        for s, handler in zip(signals, previous):
            signal.signal(s, handler)
    assert ran == [True]
