"""JSBSim 6-DOF plant: trimmed start, inner loops, identification, closed loop, errors."""

import csv
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from fwguide.cli import app
from fwguide.experiments.runs.single import fly, with_plant
from fwguide.guidance import make_law
from fwguide.paths import LinePath
from fwguide.plants.identification import identify_bank_response
from fwguide.plants.jsbsim_plant import JSBSimError, JSBSimPlant
from fwguide.scenario import ScenarioError, scenario_from_mapping
from fwguide.sim import simulate

from conftest import to_toml

runner = CliRunner()
D = math.radians

CUB_LINE = {
    "simulation": {"duration_s": 30.0, "dt_s": 1.0 / 120.0},
    "plant": {"type": "jsbsim", "aircraft": "J3Cub", "guidance_rate_hz": 20.0},
    "uav": {"airspeed_mps": 30.0, "bank_limit_deg": 30.0, "north_m": 0.0, "east_m": 120.0, "heading_deg": 0.0,
            "altitude_m": 300.0},
    "wind": {"east_mps": 5.0},
    "metrics": {"reach_band_m": 2.0},
    "path": {"type": "line", "north_m": 0.0, "east_m": 0.0, "course_deg": 0.0},
    "guidance": {"law": "smc-dubins"},
}


def changed(table, **values):
    data = {k: dict(v) for k, v in CUB_LINE.items()}
    data[table].update(values)
    return data


def test_trimmed_start_at_the_scenarios_pose_and_wind():
    plant = JSBSimPlant("c172x", 50.0, D(30.0), wind_north_mps=0.0, wind_east_mps=5.0)
    state = plant.initial_state(100.0, -250.0, D(60.0), 400.0)
    assert state.north_m[0] == pytest.approx(100.0, abs=0.05) and state.east_m[0] == pytest.approx(-250.0, abs=0.05)
    assert math.degrees(state.heading_rad[0]) == pytest.approx(60.0, abs=0.1)
    assert state.airspeed_true_mps[0] == pytest.approx(50.0, abs=0.05)
    assert state.altitude_m[0] == pytest.approx(400.0, abs=0.01)
    # Ground velocity = air velocity along the heading + wind.
    assert state.ground_east_mps[0] == pytest.approx(50.0 * math.sin(D(60.0)) + 5.0, abs=0.3)
    assert state.ground_north_mps[0] == pytest.approx(50.0 * math.cos(D(60.0)), abs=0.3)
    for _ in range(100):  # 5 s wings level: the inner loops hold the trim
        state = plant.step(state, np.zeros(1), 0.05)
    assert abs(state.altitude_m[0] - 400.0) < 1.0 and abs(state.airspeed_true_mps[0] - 50.0) < 0.5
    assert abs(math.degrees(state.bank_rad[0])) < 1.0


def test_bank_hold_step_response_is_identified():
    result = identify_bank_response("c172x", 50.0)
    assert 0.2 < result.t63_s < 1.5
    assert result.overshoot_percent < 20.0
    assert result.roll_time_constant_s == pytest.approx(result.t63_s, rel=0.3)
    bank = np.asarray(result.bank_deg)
    assert abs(bank[-1] - 20.0) < 1.0  # holds the step (integrator absorbs the torque)


def test_lock_step_batch_equals_separate_runs():
    plant = JSBSimPlant("J3Cub", 30.0, D(30.0))
    path = LinePath(0.0, 0.0, 0.0)
    law = make_law("smc-dubins", roll_time_constant_s=0.6)
    starts = ([0.0, 50.0], [80.0, -150.0], [0.0, D(90.0)])
    batch = simulate(plant, path, law, plant.initial_state(*starts, altitude_m=300.0), duration_s=6.0, dt_s=0.05)
    for i in range(2):
        single = simulate(plant, path, law, plant.initial_state(*(s[i] for s in starts), altitude_m=300.0),
                          duration_s=6.0, dt_s=0.05)
        np.testing.assert_array_equal(batch.trace.column("cross_track_m", i), single.trace.column("cross_track_m", 0))
        assert batch.metrics["max_altitude_deviation_m"][i] == single.metrics["max_altitude_deviation_m"][0]


def test_closed_loop_capture_converges_in_crosswind_and_matches_the_kinematic_prediction():
    scenario = scenario_from_mapping(CUB_LINE)
    six_dof = fly(scenario).metrics
    assert six_dof["plant"] == "jsbsim/J3Cub"
    assert six_dof["reach_time_s"] is not None and six_dof["reach_time_s"] == six_dof["reach_time_s"]
    assert six_dof["rms_cross_track_m"] < 1.0
    assert six_dof["max_altitude_deviation_m"] < 5.0
    kinematic = fly(with_plant(scenario, "kinematic")).metrics
    assert kinematic["plant"] == "kinematic"
    assert six_dof["reach_time_s"] == pytest.approx(kinematic["reach_time_s"], rel=0.15)


@pytest.mark.parametrize("table,values,expected", [
    ("plant", {"aircraft": "F-35"}, "[plant]"),
    ("plant", {"aircraft": None}, "aircraft missing"),
    ("uav", {"airspeed_mps": 60.0}, "outside J3Cub's envelope"),
    ("uav", {"bank_limit_deg": 60.0}, "at most 45"),
    ("simulation", {"dt_s": 0.03}, "1/1000"),
    ("plant", {"guidance_rate_hz": 7.0}, "whole number"),
    ("wind", {"turbulence": "light"}, "turbulence"),
    ("uav", {"roll_time_constant_s": 0.3}, "roll_time_constant_s"),
])
def test_bad_jsbsim_scenarios_are_clear_errors(table, values, expected):
    data = changed(table, **values)
    if values.get("aircraft", "") is None:
        del data["plant"]["aircraft"]
    with pytest.raises(ScenarioError, match=None) as info:
        scenario_from_mapping(data)
    assert expected in str(info.value) and "\n" not in str(info.value)


def test_aircraft_on_a_kinematic_plant_is_rejected():
    data = changed("plant", type="kinematic")
    with pytest.raises(ScenarioError, match="aircraft is set"):
        scenario_from_mapping(data)


def test_unknown_aircraft_and_trim_failure_exit_2_without_output(tmp_path):
    with pytest.raises(JSBSimError, match="unknown"):
        JSBSimPlant("nope", 30.0, D(30.0))
    high = tmp_path / "high.toml"
    high.write_text(to_toml(changed("uav", altitude_m=12000.0)), encoding="utf-8")
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(high), "--out", str(out)])
    assert result.exit_code == 2
    assert "does not trim" in result.output and "Traceback" not in result.output
    assert not out.exists()
    result = runner.invoke(app, ["identify", "--aircraft", "nope", "--out", str(out)])
    assert result.exit_code == 2 and "unknown aircraft" in result.output and not out.exists()


def test_identify_and_compare_on_both_plants(tmp_path):
    out = tmp_path / "id"
    result = runner.invoke(app, ["identify", "--aircraft", "J3Cub", "--out", str(out)])
    assert result.exit_code == 0, result.output
    import json

    data = json.loads((out / "identification.json").read_text())
    assert {"t63_s", "overshoot_percent", "settling_time_s", "roll_time_constant_s", "response"} <= set(data)
    assert (out / "identification.png").stat().st_size > 0
    scenario = tmp_path / "cub.toml"
    scenario.write_text(to_toml(changed("simulation", duration_s=10.0)), encoding="utf-8")
    cmp = tmp_path / "cmp"
    result = runner.invoke(app, ["compare", str(scenario), "--plants", "kinematic,jsbsim", "--laws", "smc-dubins,l1",
                                 "--out", str(cmp)])
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader((cmp / "comparison.csv").open()))
    assert [(r["law"], r["plant"]) for r in rows] == [("smc-dubins", "kinematic"), ("l1", "kinematic"),
                                                      ("smc-dubins", "jsbsim/J3Cub"), ("l1", "jsbsim/J3Cub")]
    assert rows[0]["max_altitude_deviation_m"] == "" and float(rows[2]["max_altitude_deviation_m"]) < 5.0
    line = tmp_path / "line.toml"
    kinematic = changed("plant", type="kinematic")
    del kinematic["plant"]["aircraft"]
    line.write_text(to_toml(kinematic), encoding="utf-8")
    result = runner.invoke(app, ["compare", str(line), "--plants", "jsbsim", "--out", str(tmp_path / "x")])
    assert result.exit_code == 2 and "name its aircraft" in result.output
