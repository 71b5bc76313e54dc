"""NPFG's airspeed reference (PX4's wind-excess regulation, issue 15): with an airspeed range the
law raises its airspeed against wind stronger than the nominal airspeed instead of running away,
and holds a demanded minimum ground speed; without one it is the constant-airspeed law."""

import math

import numpy as np
import pytest

from fwguide.guidance import make_law
from fwguide.guidance.npfg import INTO_WIND, MITIGATION, TRIANGLE, NPFGLaw, reference_choice
from fwguide.messages import PathErrors
from fwguide.paths.line import LinePath
from fwguide.plants import KinematicPlant
from fwguide.scenario import ScenarioError, scenario_from_mapping
from fwguide.sim.engine import simulate

BANK = math.radians(30.0)
NOMINAL, LOW, HIGH = 15.0, 12.0, 24.0


def _fly(wind_north, starts, law, ranged=True, duration=200.0):
    """Every start (east_m, heading_deg) on a northbound line through the origin; the wind blows
    towards north at `wind_north` (negative: a headwind)."""
    limits = dict(min_airspeed_mps=LOW, max_airspeed_mps=HIGH, airspeed_time_constant_s=2.0) if ranged else {}
    plant = KinematicPlant(NOMINAL, BANK, roll_time_constant_s=0.3, wind_north_mps=wind_north, **limits)
    east = np.array([s[0] for s in starts])
    state = plant.initial_state(np.zeros(east.size), east, np.radians([s[1] for s in starts]))
    return simulate(plant, LinePath(0.0, 0.0, 0.0), law, state, duration_s=duration, dt_s=0.05, record_every=20)


STARTS = [(-100.0, 0.0), (100.0, 0.0), (-100.0, 90.0), (60.0, 180.0), (0.0, 0.0)]


def _regulating(**extra):
    return NPFGLaw(roll_time_constant_s=0.3, nominal_airspeed_mps=NOMINAL, max_airspeed_mps=HIGH, **extra)


@pytest.mark.parametrize("headwind", [16.0, 17.0, 20.0])
def test_excess_headwind_is_regulated_not_run_away_from(headwind):
    regulated = _fly(-headwind, STARTS, _regulating())
    constant = _fly(-headwind, STARTS, NPFGLaw(roll_time_constant_s=0.3), ranged=False)
    trace, late = regulated.trace, regulated.trace.time_s > 100.0
    # On the line, held there: the airspeed rises to the wind's, the ground speed goes to zero.
    assert np.all(np.abs(trace["cross_track_m"][late]) < 1.0)
    assert np.all(np.abs(trace["airspeed_mps"][late] - headwind) < 0.1)
    assert np.all(trace["ground_speed_mps"][late] < 0.1)
    # Where it stops: near its start, but for the start heading downwind, which turns round
    # 157–205 m back (the turn is flown at up to v_max + |w| over the ground).
    final_north = trace["north_m"][-1]
    assert np.all(final_north[[0, 1, 2, 4]] > -40.0) and final_north[3] > -250.0
    # At the constant nominal airspeed the same starts are blown back at |w| − v_nom.
    assert np.all(constant.trace["north_m"][-1] < -(headwind - NOMINAL) * 150.0)
    assert np.all(np.isfinite(trace["airspeed_mps"]))


@pytest.mark.parametrize("headwind", [17.0, 21.0])
def test_without_track_keeping_the_into_wind_reference_stops_the_uav(headwind):
    """Track keeping and g_min off: the pure regulation branch, v_ref = −w (PX4's code has +w,
    which flew this case 4.8 km downwind). It regulates, it does not overcome: the UAV stops over
    the ground where the wind caught it, off the line if it was (regaining the line is track
    keeping's job, above)."""
    result = _fly(-headwind, STARTS, _regulating(track_keeping_ground_speed_mps=0.0))
    trace, late = result.trace, result.trace.time_s > 100.0
    assert np.all(trace["ground_speed_mps"][late] < 0.1)
    assert np.all(np.abs(trace["airspeed_mps"][late] - headwind) < 0.1)
    settled = trace.time_s >= 30.0
    for axis in ("north_m", "east_m"):
        assert np.all(np.ptp(trace[axis][settled], axis=0) < 1.0)  # held where it stopped
    assert np.all(np.hypot(trace["north_m"][-1], trace["east_m"][-1] - trace["east_m"][0]) < 320.0)


def test_regulation_needs_a_nominal_airspeed():
    with pytest.raises(ValueError, match="needs nominal_airspeed_mps"):
        NPFGLaw(max_airspeed_mps=HIGH)


def test_a_minimum_ground_speed_is_held_into_the_wind():
    result = _fly(-17.0, STARTS, _regulating(min_ground_speed_mps=3.0))
    trace, late = result.trace, result.trace.time_s > 100.0
    assert np.all(np.abs(trace["ground_speed_mps"][late] - 3.0) < 0.05)
    assert np.all(np.abs(trace["airspeed_mps"][late] - 20.0) < 0.05)


def test_wind_beyond_the_maximum_airspeed_is_mitigated_at_the_maximum():
    result = _fly(-27.0, STARTS, _regulating(), duration=120.0)
    speeds = result.trace["airspeed_mps"]
    assert np.all(np.isfinite(speeds)) and np.all(np.abs(speeds[-1] - HIGH) < 0.01)
    assert np.all(np.isfinite(result.trace["bank_cmd_rad"]))


@pytest.mark.parametrize("wind", [(0.0, 0.0), (-6.0, 0.0), (4.0, 5.0)])
def test_with_wind_below_the_nominal_airspeed_the_reference_is_the_nominal(wind):
    """The range changes nothing where the wind is not in excess: the law flies v_nom and its
    track is the constant-airspeed law's."""
    limits = dict(min_airspeed_mps=LOW, max_airspeed_mps=HIGH, airspeed_time_constant_s=2.0)
    runs = []
    for law, extra in ((_regulating(), limits), (NPFGLaw(roll_time_constant_s=0.3), {})):
        plant = KinematicPlant(NOMINAL, BANK, roll_time_constant_s=0.3, wind_north_mps=wind[0], wind_east_mps=wind[1],
                               **extra)
        east = np.array([s[0] for s in STARTS])
        state = plant.initial_state(np.zeros(east.size), east, np.radians([s[1] for s in STARTS]))
        runs.append(simulate(plant, LinePath(0.0, 0.0, 0.0), law, state, duration_s=120.0, dt_s=0.05, record_every=20))
    regulated, constant = runs
    np.testing.assert_allclose(regulated.trace["airspeed_mps"], NOMINAL, atol=1e-9)
    np.testing.assert_allclose(regulated.trace["cross_track_m"],
                               constant.trace["cross_track_m"], atol=1e-6)


def test_lateral_laws_leave_the_airspeed_to_the_plant():
    for name in ("smc-dubins", "l1", "vector-field"):
        result = _fly(-5.0, STARTS, make_law(name, roll_time_constant_s=0.3), duration=60.0)
        np.testing.assert_allclose(result.trace["airspeed_mps"], NOMINAL)


def test_singular_geometry_gives_finite_commands():
    """On the path, a pure headwind exactly at v_nom, at v_max, and a pure crosswind at v_max."""
    law = _regulating()
    for wind_n, wind_e in ((-NOMINAL, 0.0), (-HIGH, 0.0), (0.0, HIGH), (0.0, 0.0)):
        plant = KinematicPlant(NOMINAL, BANK, wind_north_mps=wind_n, wind_east_mps=wind_e, min_airspeed_mps=LOW,
                               max_airspeed_mps=HIGH)
        state = plant.initial_state(np.zeros(3), np.array([0.0, 1e-12, -5.0]), np.radians([0.0, 180.0, 90.0]))
        kinematics = plant.kinematics(state)
        errors = LinePath(0.0, 0.0, 0.0).errors(state.north_m, state.east_m, kinematics.ground_north_mps,
                                                 kinematics.ground_east_mps)
        assert isinstance(errors, PathErrors)
        bank = law.bank_command(errors, kinematics)
        speed = law.airspeed_command(errors, kinematics)
        assert speed is not None and np.all(np.isfinite(bank)) and np.all(np.isfinite(speed))
        assert np.all(speed <= HIGH + 1e-9)


def _scenario(uav_extra, guidance_extra):
    return {
        "simulation": {"duration_s": 10.0, "dt_s": 0.05},
        "uav": {"airspeed_mps": NOMINAL, "bank_limit_deg": 30.0, "north_m": 0.0, "east_m": -50.0, "heading_deg": 0.0,
                **uav_extra},
        "path": {"type": "line", "north_m": 0.0, "east_m": 0.0, "course_deg": 0.0},
        "guidance": {"law": "npfg", **guidance_extra},
    }


RANGE = {"min_airspeed_mps": LOW, "max_airspeed_mps": HIGH}


@pytest.mark.parametrize("uav_extra, guidance_extra, message", [
    ({}, {"max_airspeed_mps": 20.0}, r"\[guidance\] max_airspeed_mps = 20: .*set \[uav\] min_airspeed_mps"),
    (RANGE, {"max_airspeed_mps": 30.0}, r"max_airspeed_mps = 30 m/s is outside the \[uav\] airspeed range \[12, 24\]"),
    (RANGE, {"nominal_airspeed_mps": 20.0, "max_airspeed_mps": 18.0}, r"max_airspeed_mps = 18 is below the nominal"),
])
def test_bad_law_airspeeds_are_one_line_errors(uav_extra, guidance_extra, message):
    with pytest.raises(ScenarioError, match=message):
        scenario_from_mapping(_scenario(uav_extra, guidance_extra))


def test_the_scenario_law_takes_the_uav_range():
    from fwguide.build import build_setup

    setup = build_setup(scenario_from_mapping(_scenario(RANGE, {})))
    assert isinstance(setup.law, NPFGLaw)
    assert setup.law.nominal_airspeed_mps == NOMINAL and setup.law.max_airspeed_mps == HIGH
    constant = build_setup(scenario_from_mapping(_scenario({}, {})))
    assert isinstance(constant.law, NPFGLaw) and not constant.law.regulates_airspeed


# reference_choice(nominal, ceiling, g_tk, g_min, airspeed, w×b, w·b, |w|, ê, f): the cases of the
# module docstring, the wind along or across the bearing b; expected from the docstring's rules.
@pytest.mark.parametrize("ceiling, track_keeping, wind_cross, wind_dot, normalised, expected", [
    (math.nan, 0.0, 5.0, -10.0, 0.0, (16.0, TRIANGLE)),       # no range, feasible at the airspeed flown
    (math.nan, 0.0, 0.0, -20.0, 0.0, (16.0, MITIGATION)),     # no range, a headwind above it
    (26.0, 0.0, 0.0, 22.0, 0.0, (18.0, TRIANGLE)),            # tailwind: feasible at v_nom
    (26.0, 0.0, 0.0, -22.0, 0.0, (0.0, INTO_WIND)),           # headwind within v_nom … v_max: −w
    (26.0, 0.0, 21.0, 0.5, 0.0, (21.0, TRIANGLE)),            # crosswind within the range: |w × b|
    (26.0, 0.0, 0.0, -30.0, 0.0, (26.0, MITIGATION)),         # beyond v_max: run-away mitigation at it
    (26.0, 5.0, 0.0, -15.0, 2.0, (20.0, TRIANGLE)),           # g_tk = 5 against 15: √(20²) within range
    (26.0, 5.0, 0.0, -22.0, 2.0, (26.0, TRIANGLE)),           # 27 needed, above v_max: at v_max, feasible
    (26.0, 5.0, 0.0, -10.0, 2.0, (18.0, TRIANGLE)),           # 15 needed, below v_nom: at v_nom
])
def test_reference_choice_kinds(ceiling, track_keeping, wind_cross, wind_dot, normalised, expected):
    wind_speed = math.hypot(wind_cross, wind_dot)
    speed, kind = reference_choice(18.0, ceiling, track_keeping, 0.0, 16.0, wind_cross, wind_dot, wind_speed,
                                   normalised, 0.0)
    assert kind == expected[1]
    if kind != INTO_WIND:
        assert speed == pytest.approx(expected[0], rel=1e-15)
