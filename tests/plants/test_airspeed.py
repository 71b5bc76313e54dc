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


@pytest.mark.parametrize("aircraft, cruise, low, high, commands", [
    ("J3Cub", 32.0, 22.4, 32.0, (22.4, 23.6, 27.0, 32.0)),
    ("c172x", 50.0, 35.0, 60.0, (35.0, 45.0, 55.0)),
])
def test_jsbsim_holds_any_speed_of_its_range_in_alternating_turns(aircraft, cruise, low, high, commands):
    """The energy loop with its trim schedule: after slowing from the cruise, ±30° turns reversed
    every 12 s. With separate loops (a throttle PI on speed, the elevator on height) J3Cub swung
    19.5–25.2 m/s at a 22.4 m/s command and strayed 6 m in height."""
    from fwguide.plants.jsbsim_plant import JSBSimPlant

    plant = JSBSimPlant(aircraft, cruise, BANK, min_airspeed_mps=low, max_airspeed_mps=high)
    count = len(commands)
    state = plant.initial_state(np.zeros(count), np.zeros(count), np.zeros(count), altitude_m=300.0)
    command = np.array(commands)
    speeds, heights = [], []
    for k in range(3000):
        t = k * 0.05
        bank = 0.0 if t < 30.0 else BANK * np.sign(math.sin(2.0 * math.pi * (t - 30.0) / 24.0))
        state = plant.step(state, np.full(count, bank), 0.05, airspeed_cmd_mps=command)
        if t >= 60.0:
            speeds.append(plant.kinematics(state).airspeed_mps)
            heights.append(state.altitude_m)
    speed, height = np.array(speeds), np.array(heights)
    assert np.all(np.sqrt(np.mean((speed - command) ** 2, axis=0)) <= 0.3), speed
    assert np.all(np.abs(speed - command).max(axis=0) <= 0.8)
    assert np.all(np.abs(height - 300.0).max(axis=0) <= 3.0)


def test_jsbsim_range_whose_slow_end_cannot_turn_at_the_bank_limit_is_refused():
    from fwguide.plants.jsbsim_plant import JSBSimError, JSBSimPlant

    plant = JSBSimPlant("J3Cub", 30.0, math.radians(45.0), min_airspeed_mps=22.0, max_airspeed_mps=40.0)
    with pytest.raises(JSBSimError, match="min_airspeed_mps .*bank_limit_deg"):
        plant.initial_state(0.0, 0.0, 0.0, altitude_m=300.0)


# -- tracking with an airspeed range ------------------------------------------------------------

def test_loiter_feasibility_with_a_range_is_the_derived_condition():
    from fwguide.tracking.loiter import feasible_exact
    from fwguide.tracking.speed_range import loiter_feasible_with_range

    capability = G * math.tan(BANK)  # 5.66 m/s²; R_d = 150 m allows (v + |u|)² ≤ 849
    feasible = loiter_feasible_with_range(np.array([12.0, 13.5, 14.0]), 150.0, BANK, 14.0, 20.0)
    # 12: flown at 14, (26)² = 676; 13.5: at 15, (28.5)² = 812; 14: at 15.6, (29.6)² = 873.
    assert feasible.tolist() == [True, True, False]
    # Below v_min it is R ≥ r(1 + ρ)² at v_min.
    speeds = np.linspace(0.5, 12.5, 25)
    for radius in (80.0, 150.0, 300.0):
        expected = feasible_exact(speeds, 14.0, radius, 14.0**2 / capability)
        np.testing.assert_array_equal(loiter_feasible_with_range(speeds, radius, BANK, 14.0, 20.0), expected)


def _tracking(mode, speed, start, wind_east, ranged_speed=True, duration=500.0):
    uav = {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": start[0], "east_m": start[1],
           "heading_deg": start[2], "roll_time_constant_s": 0.3, "bank_rate_limit_dps": 60.0}
    if ranged_speed:
        uav.update(min_airspeed_mps=14.0, max_airspeed_mps=20.0, airspeed_time_constant_s=2.0)
    return scenario_from_mapping({
        "simulation": {"duration_s": duration, "dt_s": 0.05}, "uav": uav, "wind": {"east_mps": wind_east},
        "target": {"motion": "constant-velocity", "speed_mps": speed, "course_deg": 0.0},
        "tracking": {"mode": mode, "standoff_m": 150.0}})


STARTS = {"behind": (-300.0, -150.0, 0.0), "ahead": (400.0, 100.0, 180.0), "beside": (0.0, 400.0, 90.0)}
WINDS_EAST = {"still": 0.0, "crosswind": 4.0}


@pytest.mark.parametrize("mode,speed", [("loiter", 10.0), ("loiter", 13.0), ("convoy", 11.0), ("convoy", 15.0),
                                        ("auto", 12.0)])
def test_tracking_with_a_range_holds_from_every_start(mode, speed):
    """20 m/s cruise, 14–20 m/s range, τ_v = 2 s, R_d = 150 m, from three starts (behind, ahead,
    beside) in still air and a crosswind: captured, never beyond 2·R_d after capture, the last
    100 s within 2 % of R_d on average and 10 % at most, the airspeed inside the range. Loiter at
    10–13 m/s is infeasible at the constant cruise (R_d < r(1 + ρ)²). The six starts fly as one
    batch (`build.build_batch`, which gives each UAV its single run's numbers: tests/experiments)."""
    from fwguide.build import build_batch, fly_setup
    from fwguide.sim.tracking import TrackingResult

    cases = [(start, wind) for start in STARTS for wind in WINDS_EAST]
    result = TrackingResult.of(fly_setup(build_batch([_tracking(mode, speed, STARTS[start], WINDS_EAST[wind])
                                                      for start, wind in cases])))
    t = result.time_s
    for uav, case in enumerate(cases):
        distance = result.column("distance_m", uav) / 150.0
        airspeed = result.column("airspeed_mps", uav)
        capture = result.metrics["capture_time_s"][uav]
        assert math.isfinite(capture), case
        assert distance[t >= capture].max() <= 2.0, case
        last = distance[t >= t[-1] - 100.0]
        assert abs(last.mean() - 1.0) <= 0.02 and np.abs(last - 1.0).max() <= 0.10, case
        assert finite(airspeed) and airspeed.min() >= 14.0 - 1e-9 and airspeed.max() <= 20.0 + 1e-9, case


def test_a_range_takes_the_loiter_deviation_from_a_quarter_of_r_d_to_none():
    """A 13 m/s target in loiter: at constant 20 m/s the circle is infeasible and the distance
    swings; flown at 14.4 m/s (13/0.9) it is held."""
    from fwguide.experiments.runs.track import fly_tracking

    constant = fly_tracking(_tracking("loiter", 13.0, (-300.0, -150.0, 0.0), 0.0, ranged_speed=False)).metrics
    ranged_run = fly_tracking(_tracking("loiter", 13.0, (-300.0, -150.0, 0.0), 0.0)).metrics
    assert constant["max_distance_deviation_fraction"] > 0.15
    assert ranged_run["max_distance_deviation_fraction"] < 0.01


def test_the_thesis_convoy_flies_its_constant_airspeed_pattern_at_cruise_with_a_range():
    from fwguide.experiments.runs.track import fly_tracking

    runs = []
    for ranged_speed in (True, False):
        scenario = _tracking("convoy", 12.0, (-300.0, -150.0, 0.0), 0.0, ranged_speed=ranged_speed, duration=300.0)
        tracking = scenario.tracking.model_copy(update={"convoy_pattern": "thesis"})
        runs.append(fly_tracking(scenario.model_copy(update={"tracking": tracking})).result)
    t, airspeed = runs[0].time_s, runs[0].column("airspeed_mps")
    np.testing.assert_allclose(airspeed[t >= 100.0], 20.0)  # cruise, once joined at top speed (= cruise here)
    np.testing.assert_allclose(runs[0].column("distance_m"), runs[1].column("distance_m"), rtol=0, atol=1e-6)


def test_the_mode_map_with_the_range_only_widens_what_can_be_flown():
    """`reproduce`'s mode map with Table 1's range (14–20 m/s): a cell that loiters at constant
    airspeed still loiters, none is left to 'none', and the loiter cells are exactly those of the
    derived condition at v_min, R_d ≥ (v_min + v_t)²/(g·tan φ_max) (every target here is slower
    than v_min)."""
    from fwguide.experiments.report.reproduce import mode_map_with_range
    from fwguide.tracking.choice import MODE_NAMES, choose_mode

    ratios, standoffs = (0.2, 0.4, 0.5, 0.6, 0.7, 0.8), (1.4, 2.0, 3.0, 4.0)
    r = 20.0**2 / (G * math.tan(BANK))
    for row in mode_map_with_range(ratios, standoffs):
        rho, choices = row[0], row[1:]
        for c, ranged in zip(standoffs, choices):
            constant = MODE_NAMES[choose_mode(rho, c, 0.2)[0]]
            assert ranged != "none"
            if constant == "loiter":
                assert ranged == "loiter", (rho, c)
            speed = rho * 20.0
            if speed < 14.0:
                assert (ranged == "loiter") == (c * r * G * math.tan(BANK) >= (14.0 + speed) ** 2), (rho, c)


@pytest.mark.parametrize("limits, message", [
    ({"min_airspeed_mps": 20.0, "max_airspeed_mps": 35.0}, r"\[uav\] min_airspeed_mps = 20.0: below J3Cub's envelope"),
    ({"min_airspeed_mps": 25.0, "max_airspeed_mps": 45.0}, r"\[uav\] max_airspeed_mps = 45.0: above J3Cub's envelope"),
])
def test_a_jsbsim_range_outside_the_envelope_is_a_scenario_error(limits, message):
    scenario = {
        "simulation": {"duration_s": 10.0, "dt_s": 1.0 / 120.0},
        "plant": {"type": "jsbsim", "aircraft": "J3Cub", "guidance_rate_hz": 20.0},
        "uav": {"airspeed_mps": 30.0, "bank_limit_deg": 30.0, "north_m": 0.0, "east_m": 0.0, "heading_deg": 0.0,
                "altitude_m": 300.0, **limits},
        "path": {"type": "line", "north_m": 0.0, "east_m": 100.0, "course_deg": 0.0},
        "guidance": {"law": "npfg"},
    }
    with pytest.raises(ScenarioError, match=message):
        scenario_from_mapping(scenario)
