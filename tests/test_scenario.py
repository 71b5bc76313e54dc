import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fwguide.experiments.runs.single import fly
from fwguide.build import build_setup
from fwguide.scenario import ScenarioError, load_scenario, parse_scenario_text

from conftest import to_toml

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.toml"))

LINE = {
    "simulation": {"duration_s": 120.0, "dt_s": 0.01, "record_every": 1, "seed": 0},
    "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "roll_time_constant_s": 0.0, "bank_rate_limit_dps": 90.0,
            "north_m": 0.0, "east_m": 200.0, "heading_deg": 0.0, "altitude_m": 100.0},
    "wind": {"north_mps": 0.0, "east_mps": 0.0},
    "metrics": {"reach_band_m": 1.0},
    "path": {"type": "line", "north_m": 0.0, "east_m": 0.0, "course_deg": 0.0},
    "guidance": {"law": "vector-field"},
}


def with_changes(base, table, **changes):
    data = {k: dict(v) for k, v in base.items()}
    data[table].update(changes)
    return data


def test_issue_schema_line_and_orbit_work_as_written():
    line = parse_scenario_text(to_toml(LINE))
    assert line.path.type == "line" and line.uav.bank_rate_limit_dps == 90.0
    orbit = with_changes(LINE, "path")
    orbit["path"] = {"type": "orbit", "north_m": 0.0, "east_m": 0.0, "radius_m": 150.0, "direction": "cw"}
    parsed = parse_scenario_text(to_toml(orbit))
    assert parsed.path.radius_m == 150.0
    setup = build_setup(parsed)
    assert setup.path.direction == 1 and math.isclose(setup.plant.bank_limit_rad, math.radians(30.0))


@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.name)
def test_examples_load(example):
    load_scenario(example)


def test_optional_tables_and_keys_default():
    minimal = {k: v for k, v in LINE.items() if k not in ("wind", "metrics")}
    minimal["uav"] = {k: v for k, v in LINE["uav"].items()
                      if k not in ("roll_time_constant_s", "bank_rate_limit_dps", "altitude_m")}
    minimal["simulation"] = {"duration_s": 10.0, "dt_s": 0.01}
    s = parse_scenario_text(to_toml(minimal))
    assert s.wind.east_mps == 0.0 and s.metrics.reach_band_m == 1.0 and s.uav.bank_rate_limit_dps is None
    assert s.simulation.record_every == 1 and s.simulation.seed == 0 and s.uav.altitude_m == 100.0


BROKEN = [
    (with_changes(LINE, "uav", bank_limit_deg=80.0), ["[uav] bank_limit_deg", "80.0", "less than 80"]),
    (with_changes(LINE, "uav", airspeed_mps=0), ["[uav] airspeed_mps", "greater than 0"]),
    (with_changes(LINE, "uav", airspeed_mps="20"), ["[uav] airspeed_mps", "'20'", "number"]),
    (with_changes(LINE, "uav", north_m=True), ["[uav] north_m", "True"]),
    (with_changes(LINE, "simulation", dt_s=0.2), ["[simulation] dt_s", "0.2", "less than or equal to 0.1"]),
    (with_changes(LINE, "simulation", duration_s=86400.0, dt_s=0.001), ["[simulation]", "steps", "1e+07"]),
    (with_changes(LINE, "simulation", record_every=0), ["[simulation] record_every", "0"]),
    (with_changes(LINE, "simulation", duration_s=float("inf")), ["[simulation] duration_s", "inf", "finite"]),
    (with_changes(LINE, "path", radius_m=150.0), ["[path] radius_m", "not a key of type 'line'", "course_deg"]),
    (with_changes(LINE, "path", type="spiral"), ["[path]", "'spiral'", "allowed: line, orbit, waypoints, mission, curve"]),
    (with_changes(LINE, "guidance", law="nope"), ["[guidance]", "'nope'", "'vector-field'"]),
    (with_changes(LINE, "guidance", line_gain_per_m=-0.1), ["[guidance] line_gain_per_m", "-0.1", "greater than 0"]),
    (with_changes(LINE, "guidance", gain=1.0), ["[guidance] gain", "not a key of law 'vector-field'"]),
    (with_changes(LINE, "wind", speed_mps=3.0), ["[wind] speed_mps", "not a key", "north_mps, east_mps"]),
    ({k: v for k, v in LINE.items() if k != "path"}, ["[path] is missing"]),
    ({**LINE, "plants": {"type": "x"}}, ["[plants] is not a known table"]),
]


@pytest.mark.parametrize("data,fragments", BROKEN)
def test_invalid_scenarios_name_field_value_and_allowed(data, fragments):
    with pytest.raises(ScenarioError) as info:
        parse_scenario_text(to_toml(data), "s.toml")
    message = str(info.value)
    assert "\n" not in message and message.startswith("s.toml: ")
    for fragment in fragments:
        assert fragment in message, (fragment, message)


def test_missing_key_and_orbit_direction():
    data = with_changes(LINE, "uav")
    del data["uav"]["heading_deg"]
    with pytest.raises(ScenarioError, match=r"\[uav\] heading_deg is missing"):
        parse_scenario_text(to_toml(data))
    data = with_changes(LINE, "path")
    data["path"] = {"type": "orbit", "north_m": 0.0, "east_m": 0.0, "radius_m": 150.0, "direction": "left"}
    with pytest.raises(ScenarioError, match=r"\[path\] direction = 'left'.*'cw' or 'ccw'"):
        parse_scenario_text(to_toml(data))


def test_unreadable_inputs(tmp_path):
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ScenarioError, match="is a directory"):
        load_scenario(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff\xfe[simulation]")
    with pytest.raises(ScenarioError, match="not UTF-8"):
        load_scenario(bad)
    bad.write_text("[simulation\nduration_s = 1", encoding="utf-8")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(bad)


# --- the fuzz test: ≥ 1000 generated files, valid and broken -------------------------------

finite_floats = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False)
junk = st.one_of(st.text(max_size=5), st.booleans(), st.lists(st.integers(), max_size=2), st.just(float("nan")),
                 st.just(float("inf")), st.integers(min_value=-10**6, max_value=10**6),
                 st.floats(min_value=-1e9, max_value=1e9, allow_nan=False))


@st.composite
def valid_scenarios(draw):
    path = draw(st.one_of(
        st.fixed_dictionaries({"type": st.just("line"), "north_m": finite_floats, "east_m": finite_floats,
                               "course_deg": st.floats(-720, 720)}),
        st.fixed_dictionaries({"type": st.just("orbit"), "north_m": finite_floats, "east_m": finite_floats,
                               "radius_m": st.floats(1.0, 2000.0), "direction": st.sampled_from(["cw", "ccw"])}),
    ))
    uav = {
        "airspeed_mps": draw(st.floats(1.0, 80.0)),
        "bank_limit_deg": draw(st.floats(1.0, 79.0)),
        "north_m": draw(finite_floats), "east_m": draw(finite_floats), "heading_deg": draw(st.floats(-1000, 1000)),
    }
    if draw(st.booleans()):
        uav["roll_time_constant_s"] = draw(st.floats(0.0, 3.0))
    if draw(st.booleans()):
        uav["bank_rate_limit_dps"] = draw(st.floats(1.0, 500.0))
    data = {
        "simulation": {"duration_s": draw(st.floats(0.05, 2.0)), "dt_s": draw(st.floats(0.005, 0.1)),
                       "record_every": draw(st.integers(1, 20))},
        "uav": uav,
        "path": path,
        "guidance": {"law": "vector-field"},
    }
    if draw(st.booleans()):
        data["wind"] = {"north_mps": draw(st.floats(-50, 50)), "east_mps": draw(st.floats(-50, 50))}
    if draw(st.booleans()):
        data["metrics"] = {"reach_band_m": draw(st.floats(0.01, 50.0))}
    if draw(st.booleans()):
        data["guidance"]["line_gain_per_m"] = draw(st.floats(1e-4, 1.0))
    return data


@st.composite
def broken_or_valid(draw):
    data = draw(valid_scenarios())
    mutation = draw(st.sampled_from(["none", "drop_key", "drop_table", "extra_key", "extra_table", "junk_value",
                                     "out_of_range", "bad_tag"]))
    tables = sorted(data)
    table = draw(st.sampled_from(tables))
    keys = sorted(data[table])
    if mutation == "drop_key" and keys:
        del data[table][draw(st.sampled_from(keys))]
    elif mutation == "drop_table":
        del data[table]
    elif mutation == "extra_key":
        data[table][draw(st.sampled_from(["radius_m", "course_deg", "speed", "direction", "law", "k"]))] = 1.0
    elif mutation == "extra_table":
        data[draw(st.sampled_from(["bogus", "plant2", "winds"]))] = {"a": 1}
    elif mutation == "junk_value" and keys:
        data[table][draw(st.sampled_from(keys))] = draw(junk)
    elif mutation == "out_of_range":
        choice = draw(st.sampled_from([("simulation", "dt_s", 0.5), ("simulation", "duration_s", -1.0),
                                       ("uav", "bank_limit_deg", 85.0), ("uav", "airspeed_mps", -3.0),
                                       ("metrics", "reach_band_m", 0.0), ("simulation", "record_every", 0)]))
        data.setdefault(choice[0], {})[choice[1]] = choice[2]
    elif mutation == "bad_tag":
        data["path"]["type"] = draw(st.sampled_from(["spline", "", "LINE"]))
    return data


@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(broken_or_valid())
def test_fuzz_loader_each_file_runs_or_fails_with_one_line(data):
    try:
        text = to_toml(data)
    except TypeError:
        return
    try:
        scenario = parse_scenario_text(text, "fuzz.toml")
    except ScenarioError as exc:
        message = str(exc)
        assert message.startswith("fuzz.toml: ") and "\n" not in message and len(message) < 400
        return
    run = fly(scenario)
    assert np.isfinite(run.result.trace["bank_cmd_rad"]).all()
    assert np.isfinite(run.result.trace["north_m"]).all()


CURVES = [
    {"type": "curve", "shape": "ellipse", "semi_major_m": 300.0, "semi_minor_m": 200.0, "direction": "ccw"},
    {"type": "curve", "shape": "lemniscate", "size_m": 500.0},
    {"type": "curve", "shape": "spiral", "radius_m": 150.0, "growth_m_per_turn": 80.0, "turns": 2.0},
    {"type": "curve", "shape": "varying-radius-loop", "radius_m": 282.6, "amplitude": 0.15, "lobes": 3},
    {"type": "curve", "shape": "spline", "points_m": [[0.0, 0.0], [300.0, 100.0], [200.0, 400.0]], "closed": True},
    {"type": "waypoints", "points_m": [[0.0, 0.0], [500.0, 0.0], [500.0, 500.0]], "turn_radius_m": 100.0, "loop": True},
]


@pytest.mark.parametrize("path", CURVES, ids=lambda p: p.get("shape", p["type"]))
def test_curve_and_waypoint_tables_build(path):
    data = with_changes(LINE, "path")
    data["path"] = path
    setup = build_setup(parse_scenario_text(to_toml(data)))
    assert setup.path.length_m > 0


@pytest.mark.parametrize("path,fragment", [
    ({"type": "curve", "shape": "ellipse", "semi_major_m": 300.0, "semi_minor_m": 200.0, "lobes": 3},
     "[path] lobes = 3 is not a key of type 'curve/ellipse'"),
    ({"type": "curve", "shape": "circle"}, "shape = 'circle': allowed: line, orbit, waypoints, mission, curve"),
    ({"type": "curve", "shape": "varying-radius-loop", "radius_m": 100.0, "amplitude": 1.5, "lobes": 3},
     "[path] amplitude = 1.5: must be less than 1"),
    ({"type": "waypoints", "points_m": [[0.0, 0.0]], "turn_radius_m": 50.0}, "[path] points_m"),
    ({"type": "curve", "shape": "spline", "points_m": [[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]]}, "spline points must be distinct"),
])
def test_invalid_curves(path, fragment):
    data = with_changes(LINE, "path")
    data["path"] = path
    with pytest.raises(ScenarioError) as info:
        build_setup(parse_scenario_text(to_toml(data), "s.toml"))
    assert fragment in str(info.value), str(info.value)


def test_path_union_has_every_curve_shape_once_and_each_tag_builds_its_own_table():
    from fwguide.scenario_paths import CURVE_SHAPES, PATH_MODELS

    assert [tag for tag in PATH_MODELS if tag.startswith("curve/")] == [f"curve/{name}" for name in CURVE_SHAPES]
    assert {f"curve/{name}": model for name, model in CURVE_SHAPES.items()}.items() <= PATH_MODELS.items()
    for tag, model in PATH_MODELS.items():
        kind, _, shape = tag.partition("/")
        fields = model.model_fields
        assert fields["type"].annotation.__args__ == (kind,)
        if shape:
            assert fields["shape"].annotation.__args__ == (shape,)
