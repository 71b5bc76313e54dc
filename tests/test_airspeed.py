"""Airspeed as a control (issue 15): the kinematic plant's commanded airspeed, its range and lag,
the [uav] keys, and the trajectory's airspeed column."""

import math

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from fwguide.cli import app
from fwguide.plants import KinematicPlant
from fwguide.scenario import ScenarioError, scenario_from_mapping

from conftest import G, finite, to_toml

BANK = math.radians(30.0)


def ranged(tau=0.0, **extra):
    return KinematicPlant(20.0, BANK, min_airspeed_mps=14.0, max_airspeed_mps=24.0, airspeed_time_constant_s=tau,
                          **extra)


def fly(plant, commands, dt, bank=0.0, heading=0.0):
    state = plant.initial_state(0.0, 0.0, heading)
    for command in commands:
        state = plant.step(state, np.array([bank]), dt, airspeed_cmd_mps=np.array([command]))
    return state


def test_a_lagged_airspeed_covers_the_integral_of_its_exponential():
    # v(t) = 14 + 6·e^(−t/2) for a command of 10 m/s clipped to 14: 10 s cover 140 + 12(1 − e^(−5)) m.
    state = fly(ranged(2.0), [10.0] * 200, 0.05)
    assert state.airspeed_mps[0] == pytest.approx(14.0 + 6.0 * math.exp(-5.0), rel=1e-12)
    assert state.north_m[0] == pytest.approx(140.0 + 12.0 * (1.0 - math.exp(-5.0)), rel=1e-9)


def test_the_command_is_clipped_to_the_range_and_followed_at_once_without_a_lag():
    assert fly(ranged(), [30.0], 0.1).airspeed_mps[0] == 24.0
    assert fly(ranged(), [5.0], 0.1).airspeed_mps[0] == 14.0
    state = ranged().initial_state(0.0, 0.0, 0.0)
    assert state.airspeed_mps[0] == 20.0  # starts at cruise
    assert ranged().step(state, np.zeros(1), 0.1).airspeed_mps[0] == 20.0  # no command: cruise


@pytest.mark.parametrize("speed", [14.0, 17.0, 24.0])
def test_a_constant_bank_at_a_commanded_airspeed_closes_its_own_radius(speed):
    """Turn rate g·tan φ/v at the airspeed flown: after one period 2πv/(g tan φ) the UAV is back."""
    plant = ranged()
    period = 2.0 * math.pi * speed / (G * math.tan(BANK))
    dt = period / 4000.0
    state = fly(plant, [speed] * 4000, dt, bank=BANK)
    radius = speed**2 / (G * math.tan(BANK))
    assert math.hypot(state.north_m[0], state.east_m[0]) <= 1e-6 * radius


def test_constant_airspeed_plants_are_unchanged_by_a_command():
    plant = KinematicPlant(20.0, BANK)
    state = plant.initial_state(0.0, 0.0, 0.0)
    assert state.airspeed_mps is None
    moved = plant.step(state, np.array([0.2]), 0.1, airspeed_cmd_mps=np.array([5.0]))
    reference = plant.step(state, np.array([0.2]), 0.1)
    assert moved.north_m[0] == reference.north_m[0] and moved.heading_rad[0] == reference.heading_rad[0]


@settings(max_examples=60, deadline=None)
@given(command=st.floats(-1e6, 1e6), start=st.floats(14.0, 24.0), tau=st.floats(0.0, 100.0),
       wind=st.floats(-15.0, 15.0))
def test_any_finite_command_keeps_the_state_finite_and_in_range(command, start, tau, wind):
    plant = ranged(tau, wind_east_mps=wind)
    state = plant.initial_state(0.0, 0.0, 0.3)
    state = type(state)(**{**state.__dict__, "airspeed_mps": np.array([start])})
    nxt = plant.step(state, np.array([0.4]), 0.05, airspeed_cmd_mps=np.array([command]))
    kin = plant.kinematics(nxt)
    assert finite(nxt.north_m, nxt.east_m, nxt.heading_rad, nxt.airspeed_mps, kin.ground_speed_mps)
    assert 14.0 <= nxt.airspeed_mps[0] <= 24.0


@pytest.mark.parametrize("keys,expected", [
    ({"min_airspeed_mps": 14.0}, "give both"),
    ({"min_airspeed_mps": 22.0, "max_airspeed_mps": 30.0}, "outside the airspeed range"),
    ({"min_airspeed_mps": 20.0, "max_airspeed_mps": 18.0}, "min_airspeed_mps < max_airspeed_mps"),
    ({"min_airspeed_mps": 14.0, "max_airspeed_mps": 20.0, "airspeed_time_constant_s": -1.0}, "airspeed_time_constant_s"),
    ({"min_airspeed_mps": -3.0, "max_airspeed_mps": 20.0}, "min_airspeed_mps"),
])
def test_an_invalid_range_is_a_one_line_error_naming_the_key(keys, expected):
    with pytest.raises(ScenarioError) as info:
        scenario_from_mapping(_line(**keys))
    message = str(info.value)
    assert expected in message and "\n" not in message.strip()


def _line(**uav):
    return {"simulation": {"duration_s": 60.0, "dt_s": 0.05},
            "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": 0.0, "east_m": 0.0, "heading_deg": 0.0,
                    **uav},
            "path": {"type": "line", "north_m": 0.0, "east_m": 100.0, "course_deg": 0.0},
            "guidance": {"law": "smc-dubins"}}


def test_the_cli_rejects_an_invalid_range_with_exit_2_and_writes_nothing(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(to_toml(_line(min_airspeed_mps=22.0, max_airspeed_mps=30.0)))
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["run", str(scenario), "--out", str(out)])
    assert result.exit_code == 2 and "airspeed range" in result.output and "Traceback" not in result.output
    assert not out.exists()


def test_the_trajectory_has_the_airspeed_flown(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(to_toml(_line(min_airspeed_mps=14.0, max_airspeed_mps=24.0, airspeed_time_constant_s=2.0)))
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["run", str(scenario), "--out", str(out)])
    assert result.exit_code == 0, result.output
    table = pq.read_table(out / "trajectory.parquet")
    airspeed = table.column("airspeed_mps").to_numpy()
    # A path-following law is lateral only: the plant flies its cruise.
    np.testing.assert_allclose(airspeed, 20.0)


def test_jsbsim_flies_an_airspeed_command_through_its_throttle_loop():
    """J3Cub at a 32 m/s cruise, range 22.4–40 m/s: commanded down to 24 m/s for 20 s its true
    airspeed falls towards the command (the laws then see it) and never leaves the range."""
    from fwguide.plants.jsbsim_plant import JSBSimError, JSBSimPlant

    plant = JSBSimPlant("J3Cub", 32.0, BANK, min_airspeed_mps=22.4, max_airspeed_mps=40.0)
    state = plant.initial_state(0.0, 0.0, 0.0, altitude_m=300.0)
    seen = []
    for _ in range(400):
        state = plant.step(state, np.zeros(1), 0.05, airspeed_cmd_mps=np.array([10.0]))  # clipped to 22.4
        seen.append(float(plant.kinematics(state).airspeed_mps[0]))
    assert seen[-1] < 27.0 and min(seen) > 20.0
    assert state.airspeed_mps is not None and state.airspeed_mps[0] == seen[-1]
    with pytest.raises(JSBSimError, match="envelope"):
        JSBSimPlant("J3Cub", 32.0, BANK, min_airspeed_mps=15.0, max_airspeed_mps=40.0)
    constant = JSBSimPlant("J3Cub", 32.0, BANK)
    assert constant.kinematics(constant.initial_state(0.0, 0.0, 0.0, altitude_m=300.0)).airspeed_mps == 32.0
