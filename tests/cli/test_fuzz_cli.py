"""Fuzz every command's options and input files in-process (hypothesis + typer's CliRunner), under
the contract of tests/cli/test_hostile_input.py: exit 0 or 2 and nothing else; on 2 one line on
stderr, no traceback, no file created or changed; on 0 only OUT changed; each case quick.

2010 cases in all (derandomized, so CI sees the same ones every time): run 300, geolocate 450,
sweep 200, compare 140, 500 of table1, reproduce and identify (invalid only: a valid one flies
for minutes), and 420 of free-form argv. A fixed number of each command's cases is valid by
construction and must exit 0 (≥ 220 valid runs of ≤ 2000 steps in all; each test asserts its
share); the others carry at least one hostile element."""

from __future__ import annotations

import csv
import math
import os
import tempfile
import time
from pathlib import Path

from hypothesis import HealthCheck, given, settings, strategies as st
from typer.testing import CliRunner

from conftest import to_toml
from fwguide.cli import app
from test_hostile_input import snapshot
from test_scenario import LINE, with_changes

runner = CliRunner()
CASE_SECONDS = 30.0
HOSTILE = [math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -1.0, 1e-320, 5e-324, 1e13, 2**64, -(2**63), 0, 1,
           0.5, 80.0, 301.0, 1e-9, "abc", "", "20", True, False, [], [1.0], [[0.0, 0.0]]]
OPTION_TEXT = ["nan", "inf", "-inf", "1e308", "-1", "0", "1e-320", "abc", "", "12.5", "1e5", "100001", "99999999999",
               " ", "--", "-", "\x00", "é", "0x10"]


def _settings(examples: int):
    return settings(max_examples=examples, deadline=None, derandomize=True, database=None,
                    suppress_health_check=list(HealthCheck))


class Tally:
    def __init__(self):
        self.valid = 0
        self.cases = 0


def check(args, root: Path, out: Path | None, expect_valid: bool | None = None, tally: Tally | None = None):
    """Invoke and check the contract; returns the exit code."""
    before = snapshot(root)
    start = time.perf_counter()
    result = runner.invoke(app, [str(a) for a in args])
    elapsed = time.perf_counter() - start
    inputs = {p.name: p.read_text(errors="replace")[:600] for p in root.iterdir()
              if p.is_file() and p.suffix in (".toml", ".csv")}
    context = (args, result.exit_code, result.output[-800:], repr(result.exception), inputs)
    assert result.exit_code in (0, 2), context
    assert "Traceback" not in result.output, context
    if result.exit_code == 2:
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), context
        assert snapshot(root) == before, ("files created or changed", context)
    else:
        after = snapshot(root)
        # Only OUT (a folder, or geolocate's file) may have changed.
        prefix = None if out is None else str(out.relative_to(root))
        changed = {k for k in set(before) | set(after) if before.get(k) != after.get(k)}
        assert prefix is not None and all(k == prefix or k.startswith(prefix + "/") for k in changed), (changed, context)
    if expect_valid is not None:
        assert (result.exit_code == 0) == expect_valid, context
    assert elapsed < CASE_SECONDS, (elapsed, context)
    if tally is not None:
        tally.cases += 1
        tally.valid += result.exit_code == 0
    return result.exit_code


def destinations(root: Path, kind: str) -> list[Path | str]:
    """OUT candidates: new (valid), and the hostile ones."""
    a_file = root / "existing.file"
    a_file.write_text("keep me")
    dangling = root / "dangling"
    dangling.symlink_to(root / "nowhere")
    fresh = root / "out" / ("result.csv" if kind == "file" else "")
    return [fresh, "", a_file / "x", dangling, Path("/proc/fwguide"), root / ("n" * 300)] + \
        ([a_file, root / "s.toml"] if kind == "folder" else [root])


def fresh_out(root: Path, kind: str = "folder") -> Path:
    return root / "out" / ("result.csv" if kind == "file" else "")


def fuzz(examples: int, valid_examples: int):
    """Decorate `case(data, valid)`: `valid_examples` valid runs by construction (they must exit
    0), then `examples − valid_examples` hostile ones (at least one hostile element each)."""
    def wrap(case):
        valid = _settings(valid_examples)(given(st.data())(lambda data: case(data, True)))
        hostile = _settings(examples - valid_examples)(given(st.data())(lambda data: case(data, False)))

        def run_all():
            valid()
            hostile()
        return run_all
    return wrap


def mutate(data: dict, draw) -> dict:
    """The scenario with one key set to a hostile value (the result may still be valid)."""
    data = {k: dict(v) for k, v in data.items()}
    table = draw(st.sampled_from(sorted(data)))
    keys = sorted(data[table]) + ["nosuchkey"]
    key = draw(st.sampled_from(keys))
    data[table][key] = draw(st.sampled_from(HOSTILE))
    return data


def short_line(draw) -> dict:
    steps = draw(st.integers(20, 2000))
    dt = draw(st.sampled_from([0.01, 0.02, 0.05]))
    data = with_changes(LINE, "simulation", duration_s=round(steps * dt, 6), dt_s=dt)
    path = draw(st.sampled_from(["line", "orbit", "waypoints"]))
    if path == "orbit":
        data["path"] = {"type": "orbit", "north_m": 0.0, "east_m": 0.0, "radius_m": 150.0, "direction": "cw"}
    elif path == "waypoints":
        data["path"] = {"type": "waypoints", "points_m": [[0.0, 0.0], [500.0, 0.0], [500.0, 500.0]],
                        "turn_radius_m": 80.0}
    return data


# ------------------------------------------------------------------ run

RUN = Tally()


@fuzz(300, 60)
def _fuzz_run(data, valid):
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        hostile = "" if valid else data.draw(st.sampled_from(["scenario", "out", "both"]))
        scenario = short_line(data.draw)
        if data.draw(st.integers(0, 6)) == 0:  # a tracking scenario now and then
            scenario = {"simulation": scenario["simulation"], "uav": {**scenario["uav"], "north_m": -300.0},
                        "target": {"motion": "constant-velocity", "speed_mps": 5.0},
                        "tracking": {"standoff_m": 150.0}}
        if hostile in ("scenario", "both"):
            scenario = mutate(scenario, data.draw)
        (root / "s.toml").write_text(to_toml(scenario))
        out = data.draw(st.sampled_from(destinations(root, "folder")[1:])) if hostile in ("out", "both") \
            else fresh_out(root)
        fresh = out == fresh_out(root)
        check(["run", root / "s.toml", "--out", out], root, root / "out" if fresh else None,
              True if valid else (None if fresh else False), RUN)


def test_fuzz_run():
    _fuzz_run()
    assert RUN.cases == 300 and RUN.valid >= 60, vars(RUN)


# ------------------------------------------------------------------ geolocate

GEOLOCATE = Tally()
GEO_OPTIONS = {"--focal-px": "1000", "--width": "1280", "--height": "720", "--terrain-height-m": "0",
               "--filter": "kalman", "--model": "imm", "--position-sigma-m": "2", "--attitude-sigma-deg": "1",
               "--max-range-m": "10000", "--acceleration-psd": "0.01", "--principal-u": "640"}


def telemetry(root: Path, draw, corrupt: bool) -> Path:
    path = root / "t.csv"
    rows = [[0.1 * k, 45.0, 7.0 + 1e-5 * k, 500.0, 0, 0, 3.0 * k, 0, -60, 640 + k, 360] for k in range(12)]
    if corrupt:
        row, column = draw(st.integers(0, 11)), draw(st.integers(0, 10))
        rows[row][column] = draw(st.sampled_from(["", "abc", "nan", "inf", "1e300", "-1e300", "99999", "-5"]))
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time_s", "lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "yaw_deg", "pan_deg",
                         "tilt_deg", "pixel_u", "pixel_v"])
        writer.writerows(rows)
    return path


@fuzz(450, 110)
def _fuzz_geolocate(data, valid):
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "s.toml").write_text("not used")
        hostile = "" if valid else data.draw(st.sampled_from(["telemetry", "options", "out"]))
        source = telemetry(root, data.draw, corrupt=hostile == "telemetry")
        options = dict(GEO_OPTIONS)
        options["--filter"] = data.draw(st.sampled_from(["none", "fd", "kalman"]))
        options["--position-sigma-m"] = repr(data.draw(st.floats(0.0, 100.0)))
        options["--terrain-height-m"] = repr(data.draw(st.floats(-100.0, 400.0)))
        for _ in range(data.draw(st.integers(1, 2)) if hostile == "options" else 0):
            flag = data.draw(st.sampled_from(sorted(options) + ["--dem", "--pixel-sigma-px", "--manoeuvre-psd"]))
            options[flag] = data.draw(st.sampled_from(OPTION_TEXT + ["cv", "ca", "none", "fd", "1.0"]))
        out = data.draw(st.sampled_from(destinations(root, "file")[1:] + [source])) if hostile == "out" \
            else fresh_out(root, "file")
        fresh = out == fresh_out(root, "file")
        args = ["geolocate", source, *[x for flag, value in options.items() for x in (flag, value)], "--out", out]
        check(args, root, root / "out" if fresh else None, True if valid else (None if fresh else False), GEOLOCATE)


def test_fuzz_geolocate():
    _fuzz_geolocate()
    assert GEOLOCATE.cases == 450 and GEOLOCATE.valid >= 100, vars(GEOLOCATE)


# ------------------------------------------------------------------ sweep

SWEEP = Tally()
SWEEP_VALUES = ["[0.0, 10.0]", "[0.0]", "[100.0, \"abc\"]", "[true, 1.0]", "[]", "[nan]", "[1e308]", "\"x\"",
                "{ uniform = [0, 1] }", "[18446744073709551615]", "[[1.0, 2.0]]"]


@fuzz(200, 40)
def _fuzz_sweep(data, valid):
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        base = with_changes(LINE, "simulation", duration_s=data.draw(st.floats(0.5, 5.0)), dt_s=0.05)
        (root / "s.toml").write_text(to_toml(base))
        if valid:
            headings = data.draw(st.lists(st.floats(-180.0, 180.0, allow_nan=False), min_size=1, max_size=3))
            key, values, section = "uav.heading_deg", "[" + ", ".join(repr(h) for h in headings) + "]", "grid"
            chunk = data.draw(st.sampled_from(["1", "100"]))
        else:
            key = data.draw(st.sampled_from(["uav.heading_deg", "uav.east_m", "simulation.seed", "guidance.law",
                                             "uav.nosuch", "nosuch.key", "uav"]))
            values = data.draw(st.sampled_from(SWEEP_VALUES))
            section = data.draw(st.sampled_from(["grid", "random", "other"]))
            chunk = data.draw(st.sampled_from(["1", "100", "0", "abc"]))
        body = f'"{key}" = {values}' if section != "random" else f'count = 2\n"{key}" = {{ choice = {values} }}'
        (root / "sweep.toml").write_text(f'base = "s.toml"\n[{section}]\n{body}\n')
        out = fresh_out(root) if valid or data.draw(st.booleans()) else data.draw(
            st.sampled_from(destinations(root, "folder")[1:]))
        fresh = out == fresh_out(root)
        if not valid and fresh and (key, values, section) in (("uav.heading_deg", "[0.0, 10.0]", "grid"),
                                                              ("uav.heading_deg", "[0.0]", "grid"),
                                                              ("uav.east_m", "[0.0, 10.0]", "grid"),
                                                              ("uav.east_m", "[0.0]", "grid")):
            chunk = "0"  # keep every non-valid case hostile
        check(["sweep", root / "sweep.toml", "--out", out, "--processes", "1", "--chunk-size", chunk], root,
              root / "out" if fresh else None, True if valid else (None if fresh else False), SWEEP)


def test_fuzz_sweep():
    _fuzz_sweep()
    assert SWEEP.cases == 200 and SWEEP.valid >= 40, vars(SWEEP)


# ------------------------------------------------------------------ compare

COMPARE = Tally()


@fuzz(140, 20)
def _fuzz_compare(data, valid):
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        scenario = with_changes(LINE, "simulation", duration_s=data.draw(st.floats(1.0, 5.0)), dt_s=0.05)
        if valid:
            laws, frames, plants = data.draw(st.sampled_from(["l1", "npfg", "smc-dubins"])), "", ""
        else:
            scenario = mutate(scenario, data.draw) if data.draw(st.booleans()) else scenario
            laws = data.draw(st.sampled_from(["l1", "l1,npfg", ",,,", "nope", "l1,l1", "", " , "]))
            frames = data.draw(st.sampled_from(["", "projection", "serret-frenet", "nope"]))
            plants = data.draw(st.sampled_from(["", "kinematic", "jsbsim", "nope"]))
        (root / "s.toml").write_text(to_toml(scenario))
        out = fresh_out(root) if valid or data.draw(st.booleans()) else data.draw(
            st.sampled_from(destinations(root, "folder")[1:]))
        fresh = out == fresh_out(root)
        args = ["compare", root / "s.toml", "--laws", laws, "--out", out]
        args += ["--frames", frames] if frames else []
        args += ["--plants", plants] if plants else []
        check(args, root, root / "out" if fresh else None, True if valid else (None if fresh else False), COMPARE)


def test_fuzz_compare():
    _fuzz_compare()
    assert COMPARE.cases == 140 and COMPARE.valid >= 20, vars(COMPARE)


# ------------------------------------------------------------------ invalid only: table1, reproduce, identify

INVALID = Tally()


@_settings(500)
@given(st.data())
def _fuzz_invalid_only(data):
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "s.toml").write_text("x = 1")
        command = data.draw(st.sampled_from(["table1"] * 4 + ["reproduce"] * 3 + ["identify"] * 3))
        bad_out = data.draw(st.sampled_from(destinations(root, "folder")[1:]))  # every one is refused
        if data.draw(st.booleans()):  # or a name of any text under a file
            bad_out = root / "existing.file" / data.draw(st.text("abcé-_. ", min_size=1, max_size=12)).strip("/")
        good_out = root / "out"
        if command == "table1":
            variant = data.draw(st.sampled_from(["duration", "restarts", "out"]))
            duration = data.draw(st.one_of(st.sampled_from(["nan", "inf", "abc", ""]),
                                           st.floats(max_value=119.9).map(repr),
                                           st.floats(min_value=86400.1).map(repr))) if variant == "duration" else "900"
            restarts = data.draw(st.sampled_from(["-1", "7", "abc", "1.5"])) if variant == "restarts" else "2"
            out = bad_out if variant == "out" else good_out
            args = ["table1", "--duration-s", duration, "--pattern-restarts", restarts, "--out", out]
        elif command == "reproduce":
            args = ["reproduce", "--out", bad_out] + data.draw(st.sampled_from([[], ["--quick"], ["--nosuch"]]))
        else:
            variant = data.draw(st.sampled_from(["aircraft", "airspeed", "step", "out"]))
            aircraft = data.draw(st.sampled_from(["", "nope", "C172X", "c172"])) if variant == "aircraft" else "c172x"
            speed = data.draw(st.one_of(st.sampled_from(["nan", "abc"]), st.floats(max_value=34.9).map(repr),
                                        st.floats(min_value=60.1).map(repr))) if variant == "airspeed" else "50"
            step = data.draw(st.sampled_from(["nan", "0", "90", "-20", "abc"])) if variant == "step" else "20"
            out = bad_out if variant == "out" else good_out
            args = ["identify", "--aircraft", aircraft, "--airspeed-mps", speed, "--step-deg", step, "--out", out]
        check(args, root, None, False, INVALID)


def test_fuzz_table1_reproduce_identify_invalid():
    _fuzz_invalid_only()
    assert INVALID.cases == 500, vars(INVALID)


# ------------------------------------------------------------------ free-form argv

# table1, reproduce and identify are left out here: with any folder name after --out they fly
# for minutes (their invalid cases are the test above).
TOKENS = ["run", "compare", "geolocate", "sweep", "laws", "--out", "-o", "--help",
          "--version", "--laws", "--width", "--focal-px", "--dem", "--workers", "--scheduler", "--processes",
          "--chunk-size", "--quick", "--fresh", "x.toml", "", "-", "--", "nan", "1e309", "é", "s.toml"]
FREE = Tally()


@_settings(420)
@given(st.lists(st.sampled_from(TOKENS), min_size=0, max_size=6))
def _fuzz_argv(tokens):
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "s.toml").write_text("not a scenario")
        args = [str(root / t) if t.endswith(".toml") else t for t in tokens]
        is_help = any(t in ("--help", "--version") for t in tokens) or not tokens or tokens in (["laws"],)
        before = snapshot(root)
        cwd = os.getcwd()
        os.chdir(root)  # a relative --out lands in the case's folder, never in the repository
        try:
            result = runner.invoke(app, args)
        finally:
            os.chdir(cwd)
        assert result.exit_code in (0, 2), (args, result.exit_code, result.output[-500:], repr(result.exception))
        assert "Traceback" not in result.output
        assert snapshot(root) == before
        if result.exit_code == 2:
            lines = [line for line in result.stderr.splitlines() if line.strip()]
            assert len(lines) == 1 and lines[0].startswith("error: "), (args, result.stderr)
        else:  # --help, --version, `laws`, or nothing to do: printed, and nothing written (checked above)
            assert is_help or "laws" in tokens or "--" in tokens, (args, result.output[-500:])
        FREE.cases += 1


def test_fuzz_free_form_argv():
    _fuzz_argv()
    assert FREE.cases == 420
