import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwguide.guidance import LAWS, VectorFieldLaw
from fwguide.paths import LinePath, OrbitPath
from fwguide.plants import KinematicPlant
from fwguide.sim import simulate

from conftest import G, finite

BANK_LIMIT = math.radians(30.0)


def grid_state(plant, offsets, headings):
    north, east, heading = np.meshgrid([0.0], offsets, np.radians(headings), indexing="ij")
    return plant.initial_state(north.ravel(), east.ravel(), heading.ravel())


@pytest.mark.parametrize("tau", [0.0, 0.5])
def test_vector_field_converges_on_line_from_grid(tau):
    plant = KinematicPlant(20.0, BANK_LIMIT, roll_time_constant_s=tau)
    state = grid_state(plant, [-500.0, -100.0, -10.0, 0.0, 10.0, 100.0, 500.0], range(-180, 180, 30))
    result = simulate(plant, LinePath(0.0, 0.0, 0.0), VectorFieldLaw(), state, duration_s=200.0, dt_s=0.01,
                      record=False)
    assert np.all(np.isfinite(result.metrics["reach_time_s"]))
    assert np.max(result.metrics["rms_cross_track_m"]) < 0.05


@pytest.mark.parametrize("direction", [1, -1])
def test_vector_field_converges_on_orbits(direction):
    plant = KinematicPlant(20.0, BANK_LIMIT, roll_time_constant_s=0.2, wind_east_mps=3.0)
    # starts inside, at the centre, on the circle and outside, every heading
    north = np.repeat([0.0, 0.0, 150.0, 600.0, -300.0], 8)
    heading = np.tile(np.radians(np.arange(-180, 180, 45)), 5)
    state = plant.initial_state(north, 0.0 * north, heading)
    result = simulate(plant, OrbitPath(0.0, 0.0, 150.0, direction), VectorFieldLaw(), state, duration_s=240.0,
                      dt_s=0.01, record=False)
    assert np.all(np.isfinite(result.metrics["reach_time_s"]))
    assert np.max(result.metrics["rms_cross_track_m"]) < 0.5


def kinematics_for(plant, north, east, heading):
    return plant.kinematics(plant.initial_state(north, east, heading))


def test_steady_orbit_bank_is_the_physical_one():
    v, radius = 20.0, 150.0
    plant = KinematicPlant(v, BANK_LIMIT)
    for direction in (1, -1):
        path = OrbitPath(0.0, 0.0, radius, direction)
        heading = direction * math.pi / 2  # at the north point, cw flies east, ccw west
        kin = kinematics_for(plant, radius, 0.0, heading)
        err = path.errors(np.array([radius]), np.array([0.0]), kin.ground_north_mps, kin.ground_east_mps)
        bank = VectorFieldLaw().bank_command(err, kin)
        assert math.isclose(bank[0], direction * math.atan(v**2 / (G * radius)), rel_tol=1e-9)


def test_on_line_in_crosswind_commands_zero_bank():
    from fwguide.wind import heading_for_course

    plant = KinematicPlant(20.0, BANK_LIMIT, wind_east_mps=7.0)
    heading, _ = heading_for_course(0.0, 20.0, 0.0, 7.0)
    kin = kinematics_for(plant, 50.0, 0.0, heading)
    err = LinePath(0.0, 0.0, 0.0).errors(np.array([50.0]), np.array([0.0]), kin.ground_north_mps,
                                         kin.ground_east_mps)
    assert abs(VectorFieldLaw().bank_command(err, kin)[0]) < 1e-12


@pytest.mark.parametrize("name", sorted(LAWS))
@settings(max_examples=200, deadline=None)
@given(north=st.floats(-2000, 2000), east=st.floats(-2000, 2000), heading=st.floats(-math.pi, math.pi),
       wind=st.floats(0.0, 40.0), wind_dir=st.floats(-math.pi, math.pi), orbit=st.booleans())
def test_every_law_is_finite_and_within_bank_limit(name, north, east, heading, wind, wind_dir, orbit):
    law = LAWS[name]()
    plant = KinematicPlant(20.0, BANK_LIMIT, wind_north_mps=wind * math.cos(wind_dir), wind_east_mps=wind * math.sin(wind_dir))
    path = OrbitPath(0.0, 0.0, 150.0, -1) if orbit else LinePath(0.0, 0.0, 0.3)
    kin = kinematics_for(plant, north, east, heading)
    err = path.errors(np.array([north]), np.array([east]), kin.ground_north_mps, kin.ground_east_mps)
    bank, _ = law.command(err, kin, law.initial_memory(1), 0.01)
    assert finite(bank) and np.all(np.abs(bank) <= BANK_LIMIT)


@pytest.mark.parametrize("name", sorted(LAWS))
def test_singular_geometry(name):
    """On the path with course error exactly 180°, and exactly at an orbit's centre."""
    law = LAWS[name]()
    plant = KinematicPlant(20.0, BANK_LIMIT)
    for path, north, east, heading in ((LinePath(0.0, 0.0, 0.0), 0.0, 0.0, math.pi),
                                       (OrbitPath(0.0, 0.0, 150.0, 1), 0.0, 0.0, 0.0),
                                       (OrbitPath(0.0, 0.0, 150.0, -1), 150.0, 0.0, math.pi / 2)):
        kin = kinematics_for(plant, north, east, heading)
        err = path.errors(np.array([north]), np.array([east]), kin.ground_north_mps, kin.ground_east_mps)
        bank, _ = law.command(err, kin, law.initial_memory(1), 0.01)
        assert finite(bank) and abs(bank[0]) <= BANK_LIMIT


def test_reversed_course_on_line_turns_and_recovers():
    plant = KinematicPlant(20.0, BANK_LIMIT)
    state = plant.initial_state(0.0, 0.0, math.pi)
    result = simulate(plant, LinePath(0.0, 0.0, 0.0), VectorFieldLaw(), state, duration_s=120.0, dt_s=0.01)
    assert result.trace["bank_cmd_rad"][0, 0] != 0.0  # it does not sit on the 180° singularity
    assert result.metrics["rms_cross_track_m"][0] < 0.01


def test_law_parameters_from_scenario_units():
    law = VectorFieldLaw.from_scenario_values({"entry_angle_deg": 45.0, "line_gain_per_m": 0.05})
    assert math.isclose(law.entry_angle_rad, math.pi / 4)
    assert law.line_gain_per_m == 0.05
    keys = {spec.key for spec in VectorFieldLaw.parameter_specs()}
    assert keys == {"entry_angle_deg", "line_gain_per_m", "orbit_gain", "course_gain_per_s"}
