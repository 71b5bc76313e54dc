"""fwguide sweep: spec parsing, batched = single runs, failures recorded, kill + resume, Dask."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from fwguide.cli import app
from fwguide.experiments.batch import sweep
from fwguide.experiments.batch.sweep_spec import SweepError, parse_sweep
from fwguide.scenario import scenario_from_mapping

BASE = {
    "simulation": {"duration_s": 20.0, "dt_s": 0.05},
    "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": 0.0, "east_m": 100.0, "heading_deg": 0.0},
    "path": {"type": "line", "north_m": 0.0, "east_m": 0.0, "course_deg": 0.0},
    "guidance": {"law": "smc-dubins"},
}


def _sweep_text(base: Path, grid: str, random: str = "") -> str:
    return f'base = "{base.name}"\n[grid]\n{grid}\n' + (f"[random]\n{random}\n" if random else "")


@pytest.fixture
def base_file(tmp_path):
    from conftest import to_toml

    path = tmp_path / "line.toml"
    path.write_text(to_toml(BASE), encoding="utf-8")
    return path


def test_runs_are_numbered_grid_point_by_point_and_drawn_reproducibly():
    spec = parse_sweep({"base": BASE, "grid": {"uav.heading_deg": [0, 90, 180], "uav.east_m": [50, 100]},
                        "random": {"count": 4, "seed": 7, "wind.east_mps": {"uniform": [-5, 5]}}})
    assert spec.runs == 24 and spec.grid_points == 6
    rows = spec.parameters(0, 24)
    assert [r["uav.heading_deg"] for r in rows[:8]] == [0] * 8 and rows[8]["uav.heading_deg"] == 90
    assert [r["uav.east_m"] for r in rows[:8]] == [50] * 4 + [100] * 4
    winds = np.array([r["wind.east_mps"] for r in rows])
    assert np.all((-5 <= winds) & (winds <= 5)) and np.unique(winds).size == 24
    assert spec.parameters(5, 9) == rows[5:9]  # any slice draws the same values
    assert len({r["seed"] for r in rows}) == 24  # every run its own simulation seed
    again = parse_sweep({"base": BASE, "grid": {"uav.heading_deg": [0, 90, 180], "uav.east_m": [50, 100]},
                         "random": {"count": 4, "seed": 8, "wind.east_mps": {"uniform": [-5, 5]}}})
    assert again.digest() != spec.digest() and again.parameters(0, 1)[0]["wind.east_mps"] != rows[0]["wind.east_mps"]


@pytest.mark.parametrize("data, message", [
    ({"grid": {"uav.east_m": [1]}}, "'base' is missing"),
    ({"base": BASE, "grid": {"uav.eats_m": [1, 2]}}, "unknown key 'eats_m' in [uav]; allowed:"),
    ({"base": BASE, "grid": {"sky.east_m": [1, 2]}}, "unknown table 'sky'"),
    ({"base": BASE, "grid": {"uav.east_m": []}}, "a non-empty list"),
    ({"base": BASE, "random": {"count": 3, "wind.east_mps": {"uniform": [5, -5]}}}, "low < high"),
    ({"base": BASE, "random": {"count": 3, "wind.east_mps": {"gauss": [0, 1]}}}, "allowed: { uniform"),
    ({"base": BASE, "random": {"count": 0, "wind.east_mps": {"uniform": [0, 1]}}}, "count = 0"),
    ({"base": BASE, "grid": {"guidance.line_gain_per_m": [0.1, 0.2]}}, "unknown key 'line_gain_per_m' in [guidance]"),
    ({"base": {**BASE, "uav": {"airspeed_mps": -1.0}}, "grid": {"uav.east_m": [1, 2]}}, "[base]"),
])
def test_malformed_sweeps_name_the_key_and_what_is_allowed(data, message):
    with pytest.raises(SweepError, match=None) as info:
        parse_sweep(data, "s.toml")
    assert message in str(info.value)


def test_a_batched_engine_call_gives_exactly_the_single_runs_metrics(monkeypatch):
    spec = parse_sweep({"base": BASE, "grid": {"uav.heading_deg": [0, 120]},
                        "random": {"count": 3, "seed": 2, "uav.east_m": {"uniform": [-300, 300]},
                                   "wind.north_mps": {"normal": [0, 3]}, "uav.airspeed_mps": {"uniform": [15, 25]},
                                   "guidance.course_gain_per_s": {"uniform": [0.5, 2.0]}}})
    _one_call_equals_single_runs(monkeypatch, spec)


def _one_call_equals_single_runs(monkeypatch, spec) -> list[dict]:
    """The spec's runs flown as one chunk, which must go as one engine call (no fall-back to single
    runs) and give every metric of each run flown alone, value for value; the chunk's rows."""
    fly_single = sweep._fly_single

    def no_fallback(scenario):
        raise AssertionError("the batch fell back to single runs")

    monkeypatch.setattr(sweep, "_fly_single", no_fallback)
    table = sweep.run_chunk(spec.to_dict(), 0, spec.runs).to_pylist()
    monkeypatch.setattr(sweep, "_fly_single", fly_single)
    assert all(r["status"] == "ok" for r in table)
    for params, row in zip(spec.parameters(0, spec.runs), table):
        single = sweep._fly_single(scenario_from_mapping(spec.scenario_mapping(params)))
        for key, value in single.items():
            assert row[key] == value, (key, row["run_id"], row[key], value)
    return table


TRACKING_BASE = {
    "simulation": {"duration_s": 120.0, "dt_s": 0.05},
    "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": -400.0, "east_m": 0.0, "heading_deg": 0.0},
    "target": {"motion": "constant-velocity", "speed_mps": 6.0, "course_deg": 0.0},
    "tracking": {"mode": "auto", "standoff_m": 160.0},
    "guidance": {"law": "l1"},
}


def test_a_batched_tracking_call_gives_exactly_the_single_runs_metrics(monkeypatch):
    # Loiter and convoy cells (8 and 14 m/s at 160 and 110 m), starts, winds and the law's period.
    spec = parse_sweep({"base": TRACKING_BASE, "grid": {"target.speed_mps": [8.0, 14.0],
                                                        "tracking.standoff_m": [110.0, 160.0]},
                        "random": {"count": 2, "seed": 3, "uav.east_m": {"uniform": [-300, 300]},
                                   "wind.north_mps": {"normal": [0, 2]}, "target.course_deg": {"uniform": [0, 90]},
                                   "guidance.period_s": {"uniform": [14.0, 20.0]}}})
    table = _one_call_equals_single_runs(monkeypatch, spec)
    assert {r["mode"] for r in table} == {"loiter", "convoy"}


def test_a_tracking_sweep_without_guidance_batches(monkeypatch):
    base = {k: v for k, v in TRACKING_BASE.items() if k != "guidance"}
    base["simulation"] = {"duration_s": 60.0, "dt_s": 0.05}
    spec = parse_sweep({"base": base, "grid": {"tracking.standoff_m": [150.0, 200.0]}})
    table = _one_call_equals_single_runs(monkeypatch, spec)
    assert [r["status"] for r in table] == ["ok", "ok"] and {r["law"] for r in table} == {"smc-dubins"}


def test_a_failing_run_is_recorded_and_the_sweep_goes_on(tmp_path, base_file):
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text(_sweep_text(base_file, '"uav.airspeed_mps" = [20, -5, 25]'), encoding="utf-8")
    result = CliRunner().invoke(app, ["sweep", str(sweep_file), "--out", str(tmp_path / "out"), "--processes", "1"])
    assert result.exit_code == 0, result.output
    rows = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    assert [r["status"] for r in rows] == ["ok", "error", "ok"]
    assert "airspeed_mps" in rows[1]["error"] and rows[0]["error"] is None
    assert rows[2]["reach_time_s"] is not None and rows[1]["reach_time_s"] is None


def test_bad_sweep_exits_2_and_writes_nothing(tmp_path, base_file):
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text(_sweep_text(base_file, '"uav.nope" = [1, 2]'), encoding="utf-8")
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(sweep_file), "--out", str(out)])
    assert result.exit_code == 2 and "unknown key 'nope'" in result.output and not out.exists()
    assert "Traceback" not in result.output
    result = CliRunner().invoke(app, ["sweep", str(sweep_file), "--out", str(out), "--workers", "2",
                                      "--scheduler", "tcp://x:1"])
    assert result.exit_code == 2 and "give one" in result.output and not out.exists()


def test_another_sweep_in_the_same_folder_is_refused(tmp_path, base_file):
    out = tmp_path / "out"
    for grid, code in (('"uav.east_m" = [50, 100]', 0), ('"uav.east_m" = [50, 150]', 2)):
        sweep_file = tmp_path / "s.toml"
        sweep_file.write_text(_sweep_text(base_file, grid), encoding="utf-8")
        result = CliRunner().invoke(app, ["sweep", str(sweep_file), "--out", str(out), "--processes", "1"])
        assert result.exit_code == code, result.output
    assert "another sweep" in result.output


def test_a_killed_2000_run_sweep_resumes_with_every_run_exactly_once(tmp_path):
    from conftest import to_toml

    # In wind the time-optimal limit (≈ 0.17 s of root finding per run) does not apply: 2000 runs stay cheap.
    base_file = tmp_path / "windy.toml"
    base_file.write_text(to_toml({**BASE, "wind": {"north_mps": 2.0, "east_mps": 0.0}}), encoding="utf-8")
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text(_sweep_text(base_file, '"uav.heading_deg" = [0, 90, 180, 270]',
                                      'count = 500\nseed = 3\n"uav.east_m" = { uniform = [-400, 400] }'),
                          encoding="utf-8")
    out = tmp_path / "out"
    command = [sys.executable, "-m", "fwguide", "sweep", str(sweep_file), "--out", str(out), "--chunk-size", "50",
               "--processes", "1"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    chunks = out / "chunks"
    while time.monotonic() < deadline and len(list(chunks.glob("chunk-*.parquet"))) < 3:
        time.sleep(0.05)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    committed = len(list(chunks.glob("chunk-*.parquet")))
    assert 3 <= committed < 40 and not (out / "results.parquet").exists()
    finished = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert finished.returncode == 0, finished.stderr
    assert f"kept from before {committed}" in finished.stdout.replace("\n", " ")
    table = pq.read_table(out / "results.parquet")
    ids = table.column("run_id").to_pylist()
    assert ids == list(range(2000))  # every run once, in order
    assert set(table.column("status").to_pylist()) == {"ok"}
    # The resumed folder holds what an uninterrupted sweep computes (spot check of three chunks).
    spec = sweep.SweepSpec.from_dict(__import__("json").loads((out / "sweep.json").read_text())["sweep"])
    for start in (0, 1000, 1950):
        fresh = sweep.run_chunk(spec.to_dict(), start, start + 50).to_pylist()
        assert table.slice(start, 50).to_pylist() == fresh


def test_an_existing_dask_cluster_gives_the_same_results(tmp_path, base_file):
    from distributed import LocalCluster

    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text(_sweep_text(base_file, '"uav.heading_deg" = [0, 180]',
                                      'count = 10\nseed = 1\n"wind.east_mps" = { uniform = [-5, 5] }'),
                          encoding="utf-8")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        result = CliRunner().invoke(app, ["sweep", str(sweep_file), "--out", str(tmp_path / "dask"), "--scheduler",
                                          cluster.scheduler_address, "--chunk-size", "5"])
    assert result.exit_code == 0, result.output
    local = CliRunner().invoke(app, ["sweep", str(sweep_file), "--out", str(tmp_path / "local"), "--processes", "1",
                                     "--chunk-size", "5"])
    assert local.exit_code == 0, local.output
    assert (pq.read_table(tmp_path / "dask" / "results.parquet").to_pylist()
            == pq.read_table(tmp_path / "local" / "results.parquet").to_pylist())


def test_an_unreachable_scheduler_exits_2_before_writing(tmp_path, base_file):
    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text(_sweep_text(base_file, '"uav.east_m" = [50, 100]'), encoding="utf-8")
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(sweep_file), "--out", str(out), "--scheduler", "tcp://127.0.0.1:9"])
    assert result.exit_code == 2 and "cannot connect" in result.output and not out.exists()



def test_local_workers_run_parallel_kernels_after_their_parent_has(tmp_path):
    """A sweep started from a Python session that has flown a batch (a parallel kernel): forked
    workers were terminated by GNU OpenMP as soon as they ran one; they are spawned
    (`compiled.worker_context`)."""
    import textwrap

    script = tmp_path / "sweep_after_batch.py"
    script.write_text(textwrap.dedent(f'''
        import numpy as np
        from fwguide.experiments.batch.sweep import run_sweep
        from fwguide.experiments.batch.sweep_spec import parse_sweep
        from fwguide.guidance import LAWS
        from fwguide.paths.line import LinePath
        from fwguide.plants.kinematic import KinematicPlant
        from fwguide.sim import simulate

        if __name__ == "__main__":
            plant = KinematicPlant(20.0, 0.5)
            state = plant.initial_state(np.linspace(0, 100, 64), np.full(64, 150.0), np.zeros(64))
            simulate(plant, LinePath(0.0, 0.0, 0.0), LAWS["smc-dubins"](), state, duration_s=5.0, dt_s=0.05)
            spec = parse_sweep({{"base": {BASE!r}, "grid": {{"uav.east_m": [50, 100, 150, 200]}}}})
            outcome = run_sweep(spec, {str(tmp_path / "out")!r}, chunk_size=1, workers=2)
            print(outcome.runs if hasattr(outcome, "runs") else "done")
    '''))
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    table = pq.read_table(tmp_path / "out" / "results.parquet")
    assert table.column("run_id").to_pylist() == [0, 1, 2, 3]
    assert set(table.column("status").to_pylist()) == {"ok"}
