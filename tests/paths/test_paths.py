import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fwguide.paths import LinePath, OrbitPath

from conftest import finite


def errors_at(path, north, east, course=0.0, speed=20.0):
    n, e = np.atleast_1d(float(north)), np.atleast_1d(float(east))
    vn, ve = speed * np.cos([course]), speed * np.sin([course])
    return path.errors(n, e, vn, ve)


@pytest.mark.parametrize("course_deg", [0.0, 90.0, 180.0, -90.0, 37.0, -143.0])
@pytest.mark.parametrize("ahead", [1.0, -1.0])
@pytest.mark.parametrize("right", [1.0, -1.0])
def test_line_signs_in_all_quadrants(course_deg, ahead, right):
    chi = math.radians(course_deg)
    path = LinePath(10.0, -20.0, chi)
    # a point `ahead` along the path direction and `right` across it (right = direction + 90°)
    north = 10.0 + 30.0 * ahead * math.cos(chi) + 12.0 * right * math.cos(chi + math.pi / 2)
    east = -20.0 + 30.0 * ahead * math.sin(chi) + 12.0 * right * math.sin(chi + math.pi / 2)
    err = errors_at(path, north, east, course=chi + math.radians(25.0))
    assert math.isclose(err.cross_track_m[0], 12.0 * right, abs_tol=1e-9)
    assert math.isclose(err.along_track_m[0], 30.0 * ahead, abs_tol=1e-9)
    assert math.isclose(err.course_error_rad[0], math.radians(25.0), abs_tol=1e-12)


def test_line_course_error_wraps_to_pi():
    path = LinePath(0.0, 0.0, 0.0)
    err = errors_at(path, 0.0, 0.0, course=math.pi)
    assert err.course_error_rad[0] == math.pi
    err = errors_at(path, 0.0, 0.0, course=-math.pi)
    assert err.course_error_rad[0] == math.pi


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("bearing_deg", [0.0, 90.0, 180.0, -90.0, 45.0, -135.0])
@pytest.mark.parametrize("inside", [True, False])
def test_orbit_signs(direction, bearing_deg, inside):
    radius = 100.0
    path = OrbitPath(5.0, 7.0, radius, direction)
    distance = 60.0 if inside else 160.0
    gamma = math.radians(bearing_deg)
    north, east = 5.0 + distance * math.cos(gamma), 7.0 + distance * math.sin(gamma)
    tangent = gamma + direction * math.pi / 2
    err = errors_at(path, north, east, course=tangent + math.radians(10.0))
    # clockwise: the centre is on the right, so inside is right (positive); counter-clockwise: left
    expected = direction * (radius - distance)
    assert math.isclose(err.cross_track_m[0], expected, abs_tol=1e-9)
    assert (err.cross_track_m[0] > 0) == (inside == (direction == 1))
    assert math.isclose(math.remainder(err.path_course_rad[0] - tangent, 2 * math.pi), 0.0, abs_tol=1e-12)
    assert math.isclose(err.course_error_rad[0], math.radians(10.0), abs_tol=1e-12)
    assert err.curvature_1pm == direction / radius


def test_orbit_direction_at_north_point():
    cw = errors_at(OrbitPath(0.0, 0.0, 100.0, 1), 100.0, 0.0)
    ccw = errors_at(OrbitPath(0.0, 0.0, 100.0, -1), 100.0, 0.0)
    assert math.isclose(cw.path_course_rad[0], math.pi / 2)  # east
    assert math.isclose(ccw.path_course_rad[0], -math.pi / 2)  # west


@pytest.mark.parametrize("direction", [1, -1])
def test_orbit_centre_is_finite_and_defined(direction):
    err = errors_at(OrbitPath(0.0, 0.0, 150.0, direction), 0.0, 0.0, course=1.0)
    assert finite(err.cross_track_m, err.course_error_rad, err.path_course_rad, err.path_course_rate_rps,
                  err.cross_track_rate_mps, err.along_track_m)
    assert err.cross_track_m[0] == direction * 150.0


@given(st.floats(-400, 400), st.floats(-400, 400), st.floats(-math.pi, math.pi), st.sampled_from([1, -1]))
def test_orbit_rates_match_finite_differences(north, east, course, direction):
    path = OrbitPath(0.0, 0.0, 120.0, direction)
    if math.hypot(north, east) < 20.0:
        return
    speed, h = 20.0, 1e-4
    vn, ve = speed * math.cos(course), speed * math.sin(course)
    e0 = errors_at(path, north, east, course, speed)
    ahead = errors_at(path, north + vn * h, east + ve * h, course, speed)
    behind = errors_at(path, north - vn * h, east - ve * h, course, speed)
    dy = (ahead.cross_track_m[0] - behind.cross_track_m[0]) / (2 * h)
    assert math.isclose(dy, e0.cross_track_rate_mps[0], abs_tol=1e-5)
    dchi = math.remainder(ahead.path_course_rad[0] - behind.path_course_rad[0], 2 * math.pi) / (2 * h)
    assert math.isclose(dchi, e0.path_course_rate_rps[0], abs_tol=1e-5)
    # the thesis's ẏ_e = v·sin χ_e
    assert math.isclose(e0.cross_track_rate_mps[0], speed * math.sin(e0.course_error_rad[0]), abs_tol=1e-9)


@given(st.floats(-1e5, 1e5), st.floats(-1e5, 1e5), st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi))
def test_line_rate_is_v_sin_course_error(north, east, course, path_course):
    err = errors_at(LinePath(0.0, 0.0, path_course), north, east, course, 17.0)
    assert math.isclose(err.cross_track_rate_mps[0], 17.0 * math.sin(err.course_error_rad[0]), abs_tol=1e-9)
    assert -math.pi < err.course_error_rad[0] <= math.pi


def test_invalid_orbit():
    with pytest.raises(ValueError, match="radius"):
        OrbitPath(0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="direction"):
        OrbitPath(0.0, 0.0, 10.0, 0)
