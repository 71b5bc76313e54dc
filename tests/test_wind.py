import math

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from fwguide.wind import (
    airspeed_from_ground,
    crab_angle,
    crab_angle_magnitude,
    ground_speed,
    ground_velocity,
    heading_for_course,
    wind_speed_from_triangle,
)

speeds = st.floats(min_value=5.0, max_value=80.0)
winds = st.floats(min_value=0.0, max_value=40.0)
angles = st.floats(min_value=-math.pi, max_value=math.pi)


@given(speeds, angles, winds, angles)
def test_triangle_round_trip(airspeed, heading, wind_speed, wind_dir):
    vn, ve = ground_velocity(airspeed, heading, wind_speed * math.cos(wind_dir), wind_speed * math.sin(wind_dir))
    vg = math.hypot(vn, ve)
    assume(vg > 1e-3)
    course = math.atan2(ve, vn)
    # (1.4) against the vector sum, then (1.5) and (1.6) recover the other two sides
    assert math.isclose(ground_speed(airspeed, heading, wind_speed, wind_dir), vg, rel_tol=1e-9, abs_tol=1e-9)
    assert math.isclose(airspeed_from_ground(vg, course, wind_speed, wind_dir), airspeed, rel_tol=1e-7, abs_tol=1e-6)
    assert math.isclose(wind_speed_from_triangle(vg, airspeed, course, heading), wind_speed, rel_tol=1e-6, abs_tol=1e-5)
    # (1.8) gives |N| = |χ − ψ|
    n_signed = crab_angle(course, heading)
    assert math.isclose(float(crab_angle_magnitude(vg, airspeed, wind_speed)), abs(n_signed), abs_tol=2e-5)


@given(speeds, angles, st.floats(min_value=0.0, max_value=0.95), angles)
def test_heading_for_course_flies_the_course(airspeed, course, wind_ratio, wind_dir):
    wind_speed = wind_ratio * airspeed
    wn, we = wind_speed * math.cos(wind_dir), wind_speed * math.sin(wind_dir)
    heading, feasible = heading_for_course(course, airspeed, wn, we)
    assert feasible  # wind below airspeed: every course is flyable
    vn, ve = ground_velocity(airspeed, heading, wn, we)
    flown = math.atan2(ve, vn)
    assert abs(math.remainder(flown - course, 2 * math.pi)) < 1e-9


def test_heading_for_course_infeasible_when_wind_exceeds_airspeed():
    # 30 m/s wind towards east, 20 m/s airspeed: a course due west cannot be flown
    heading, feasible = heading_for_course(-math.pi / 2, 20.0, 0.0, 30.0)
    assert not feasible and np.isfinite(heading)


def test_crab_sign():
    # wind from the left (blowing towards east) on a northbound course: the nose points left of the track
    heading, _ = heading_for_course(0.0, 20.0, 0.0, 5.0)
    assert heading < 0.0
    assert crab_angle(0.0, heading) > 0.0
