import subprocess
import sys

import numpy as np
import pytest

from fwguide import figures


def run_data(varying_airspeed=False):
    time_s = np.linspace(0.0, 30.0, 301)
    north = 20.0 * time_s
    east = 50.0 * np.exp(-time_s / 8.0)
    return {"title": "vector-field on line", "time_s": time_s, "north_m": north, "east_m": east, "path_north_m": north,
            "path_east_m": np.zeros_like(east), "reference_north_m": np.full_like(north, np.nan),
            "reference_east_m": np.full_like(east, np.nan), "cross_track_m": east,
            "bank_cmd_deg": -30.0 * np.exp(-time_s / 4.0), "bank_deg": -28.0 * np.exp(-time_s / 4.0),
            "airspeed_mps": 20.0 + (np.sin(time_s) if varying_airspeed else 0.0 * time_s)}


def tracking_data(estimate=True):
    time_s = np.linspace(0.0, 60.0, 601)
    target_north, target_east = 5.0 * time_s, np.zeros_like(time_s)
    north, east = target_north + 150.0 * np.cos(0.1 * time_s), 150.0 * np.sin(0.1 * time_s)
    return {"title": "loiter — a.toml", "time_s": time_s, "north_m": north, "east_m": east,
            "target_north_m": target_north, "target_east_m": target_east,
            "estimate_north_m": target_north + 3.0 if estimate else None,
            "estimate_east_m": target_east - 2.0 if estimate else None, "right_m": east, "ahead_m": north - target_north,
            "standoff_m": 150.0, "allowed_error_fraction": 0.1, "distance_m": np.hypot(north - target_north, east),
            "bank_deg": np.full_like(time_s, 20.0), "airspeed_mps": np.full_like(time_s, 20.0)}


def failing(*_):
    raise AssertionError("drawn in this process, not by the helper")


@pytest.mark.parametrize("name, data", [("run", run_data(varying_airspeed=True)), ("run", run_data()),
                                        ("tracking", tracking_data()), ("tracking", tracking_data(estimate=False))])
def test_the_helper_draws_what_this_process_would(tmp_path, monkeypatch, name, data):
    figures.FIGURES[name](data, tmp_path / "here.png")
    figures.prepare()
    helper = figures._helper
    assert helper is not None
    monkeypatch.setitem(figures.FIGURES, name, failing)  # this process's copy only: the helper has its own
    figures.draw(name, data, tmp_path / "helper.png")
    assert figures._helper is None and helper.returncode is not None  # used once, then gone
    assert (tmp_path / "helper.png").read_bytes() == (tmp_path / "here.png").read_bytes()


def test_a_failed_helper_leaves_the_figure_to_this_process(tmp_path, monkeypatch):
    data = run_data()
    broken = subprocess.Popen([sys.executable, "-c", "import sys; sys.exit(3)"], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE)
    broken.wait()
    monkeypatch.setattr(figures, "_helper", broken)
    figures.draw("run", data, tmp_path / "fallback.png")
    figures.run_figure(data, tmp_path / "here.png")
    assert (tmp_path / "fallback.png").read_bytes() == (tmp_path / "here.png").read_bytes()
    assert figures._helper is None


@pytest.mark.parametrize("trouble", ["another copy of the module", "too slow", "data it cannot take"])
def test_the_figure_is_drawn_here_when_the_helper_cannot_draw_it(tmp_path, monkeypatch, trouble):
    data = run_data()
    figures.run_figure(data, tmp_path / "reference.png")
    drawn_here = []

    def here(data, target):
        drawn_here.append(target)
        figures.run_figure(data, target)

    figures.prepare()
    helper = figures._helper
    assert helper is not None
    monkeypatch.setitem(figures.FIGURES, "run", here)
    if trouble == "another copy of the module":
        monkeypatch.setattr(figures, "__file__", str(tmp_path / "elsewhere" / "figures.py"))
    elif trouble == "too slow":
        monkeypatch.setattr(figures, "HELPER_TIMEOUT_S", 1e-3)  # still importing matplotlib
    else:
        data = dict(data, unpicklable=lambda: None)
    figures.draw("run", data, tmp_path / "fallback.png")
    assert drawn_here == [tmp_path / "fallback.png"] and helper.returncode is not None and figures._helper is None
    assert (tmp_path / "fallback.png").read_bytes() == (tmp_path / "reference.png").read_bytes()


def test_release_stops_an_unused_helper_and_serve_ends_without_a_request(tmp_path):
    figures.prepare()
    helper = figures._helper
    assert helper is not None
    figures.release()
    assert figures._helper is None and helper.returncode is not None
    figures.release()  # nothing to stop
    ended = subprocess.run([sys.executable, "-c", "from fwguide.figures import serve; serve()"], input=b"",
                           capture_output=True, timeout=120)
    assert ended.returncode == 0 and ended.stdout == b""
    assert not list(tmp_path.iterdir())


def test_the_console_entry_runs_the_command_and_leaves_the_collector_on():
    code = ("import gc, sys\nfrom fwguide import console\nsys.argv = ['fwguide', 'laws']\n"
            "try:\n    console.main()\nexcept SystemExit as exc:\n    assert exc.code in (0, None)\n"
            "print('collector', gc.isenabled())")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "smc-dubins" in done.stdout and done.stdout.strip().endswith("collector True")


def test_fwguide_run_leaves_no_helper_behind(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from fwguide.cli import app

    started = []
    prepare = figures.prepare

    def watched():
        prepare()
        started.append(figures._helper)

    monkeypatch.setattr(figures, "prepare", watched)
    bad = tmp_path / "bad.toml"
    bad.write_text("[uav]\nairspeed_mps = -1\n", encoding="utf-8")
    result = CliRunner().invoke(app, ["run", str(bad), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and not (tmp_path / "o").exists()
    assert started and started[-1] is not None and started[-1].returncode is not None and figures._helper is None
