"""Routes (paths.route_plan, paths.dubins_turns, paths.route): Dubins paths reach their poses and
match the closed forms; every planned route is continuous in position and course with no turn
tighter than its radius, whatever the waypoints; fillets are used where they fit, Dubins turns
where not; the windowed projection follows a route that retraces itself."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwguide.messages import UAVState
from fwguide.paths.dubins_turns import Pose, shortest_dubins
from fwguide.paths.route import RoutePath
from fwguide.paths.route_plan import RouteOrbit, RoutePoint, plan_route


def _angle_gap(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2.0 * math.pi))


@given(st.tuples(*[st.floats(-500.0, 500.0)] * 2, st.floats(-4.0, 4.0)),
       st.tuples(*[st.floats(-500.0, 500.0)] * 2, st.floats(-4.0, 4.0)), st.floats(5.0, 200.0))
@settings(max_examples=300, deadline=None)
def test_the_shortest_dubins_path_ends_on_the_pose_it_was_planned_for(start, end, radius):
    path = shortest_dubins(Pose(*start), Pose(*end), radius)
    reached = path.end()
    assert math.hypot(reached.north_m - end[0], reached.east_m - end[1]) < 1e-6
    assert _angle_gap(reached.course_rad, end[2]) < 1e-9
    # never shorter than the straight line between the points
    assert path.length_m >= math.hypot(end[0] - start[0], end[1] - start[1]) - 1e-9


@pytest.mark.parametrize("start, end, length_r, turning", [
    (Pose(0, 0, 0), Pose(300, 0, 0), None, []),  # straight ahead: the straight alone
    (Pose(0, 0, 0), Pose(0, 200, math.pi), math.pi, [1]),  # a half turn to the right onto the reverse
    (Pose(0, 0, 0), Pose(0, -200, math.pi), math.pi, [-1]),
    (Pose(0, 0, 0), Pose(100, 100, 0.5 * math.pi), 0.5 * math.pi, [1]),  # a quarter turn
])
def test_dubins_paths_match_their_closed_forms(start, end, length_r, turning):
    path = shortest_dubins(start, end, 100.0)
    expected = 300.0 if length_r is None else 100.0 * length_r
    assert path.length_m == pytest.approx(expected, abs=1e-9)
    # words of equal length are the same path: compare the arcs actually flown
    assert [s.direction for s in path.segments if s.direction and s.amount > 1e-9] == turning


def _check_route(route, radius):
    curve = route.curve
    step = np.hypot(np.diff(curve.north), np.diff(curve.east))
    assert np.max(step) <= 0.5 + 1e-6  # no gap
    # tangent everywhere: the course moves at most one sample's worth of the tightest turn
    assert np.max(np.abs(np.diff(curve.course))) <= 0.5 / radius * 1.01 + 1e-9
    assert np.max(np.abs(curve.curvature)) <= 1.0 / radius * (1 + 1e-9)
    pieces = route.pieces
    assert pieces[0].start_arc_m == 0.0 and pieces[-1].end_arc_m == pytest.approx(curve.arc_m[-1])
    for a, b in zip(pieces, pieces[1:]):
        assert a.end_arc_m == b.start_arc_m
    # what each piece says it is long is what is sampled (chords of 0.5 m: ~1e-5 relative)
    for piece in pieces:
        assert piece.end_arc_m - piece.start_arc_m == pytest.approx(piece.length_m, rel=1e-4, abs=0.6)


waypoint = st.tuples(st.floats(-2000.0, 2000.0), st.floats(-2000.0, 2000.0))


@given(st.lists(waypoint, min_size=2, max_size=8), st.floats(20.0, 300.0), st.booleans())
@settings(max_examples=60, deadline=None)
def test_every_route_is_continuous_tangent_and_no_tighter_than_its_radius(points, radius, loop):
    nodes = [RoutePoint(n, e) for n, e in points]
    if any(math.hypot(a.north_m - b.north_m, a.east_m - b.east_m) < 1.0
           for a, b in zip(nodes, nodes[1:] + (nodes[:1] if loop else []))):
        return
    _check_route(plan_route(nodes, radius, loop), radius)


@given(st.lists(waypoint, min_size=1, max_size=5), st.floats(50.0, 300.0), st.floats(0.0, 3.0), st.booleans())
@settings(max_examples=40, deadline=None)
def test_routes_with_loiters_are_continuous_and_tangent(points, radius, turns, ccw):
    nodes: list = [RoutePoint(n, e) for n, e in points]
    nodes.insert(1, RouteOrbit(300.0, 300.0, radius * 1.5, -1 if ccw else 1, turns))
    if any(isinstance(a, RoutePoint) and isinstance(b, RoutePoint) and
           math.hypot(a.north_m - b.north_m, a.east_m - b.east_m) < 1.0 for a, b in zip(nodes, nodes[1:])):
        return
    route = plan_route(nodes, radius)
    _check_route(route, radius)
    loiter = next(p for p in route.pieces if p.kind == "loiter")
    assert loiter.length_m >= 2.0 * math.pi * radius * 1.5 * turns - 1e-6


def test_fillets_where_they_fit_and_dubins_turns_where_not():
    r = 100.0
    roomy = plan_route([RoutePoint(0, 0), RoutePoint(1000, 0), RoutePoint(1000, 1000)], r)
    turn = next(p for p in roomy.pieces if p.kind == "turn")
    assert (turn.planned_turn, turn.fillet_fits) == ("fillet", True)
    assert turn.extra_length_m == pytest.approx(r * math.pi / 2 - 2 * r, rel=1e-12)  # it cuts the corner
    # 150° between 100 m legs: the fillet would start 373 m before the corner
    tight = plan_route([RoutePoint(0, 0), RoutePoint(100, 0), RoutePoint(100 + 100 * math.cos(2.618),
                                                                          100 * math.sin(2.618))], r)
    turn = next(p for p in tight.pieces if p.kind == "turn")
    assert turn.fillet_fits is False and turn.planned_turn.startswith("dubins")
    assert turn.extra_length_m == pytest.approx(turn.length_m)
    assert math.degrees(turn.turn_angle_rad) == pytest.approx(150.0, abs=0.01)
    # the turn comes back to the waypoint: the route passes (100, 0) on both courses
    curve = tight.curve
    near = np.hypot(curve.north - 100.0, curve.east) < 0.3
    assert {round(float(np.degrees(c)) % 360) for c in curve.course[near]} >= {0, 150}


def test_survey_lanes_closer_than_two_radii_turn_lane_to_lane():
    r = 100.0
    nodes = []
    for k in range(4):
        ends = [(0.0, 50.0 * k), (600.0, 50.0 * k)]
        nodes += [RoutePoint(*p) for p in (ends if k % 2 == 0 else ends[::-1])]
    route = plan_route(nodes, r)
    turns = [p for p in route.pieces if p.kind == "turn"]
    legs = [p for p in route.pieces if p.kind == "leg"]
    assert len(turns) == 3 and all(not t.fillet_fits for t in turns)
    assert len(legs) == 4 and all(leg.length_m == pytest.approx(600.0) for leg in legs)  # the lanes, whole
    for t in turns:
        assert abs(math.degrees(t.turn_angle_rad)) == pytest.approx(180.0)
        assert t.extra_length_m == pytest.approx(t.length_m - 50.0)  # less the 50 m leg it goes past
    # every waypoint is passed
    for node in nodes:
        assert np.min(np.hypot(route.curve.north - node.north_m, route.curve.east - node.east_m)) < 0.3


def test_the_windowed_projection_follows_a_route_that_retraces_itself():
    # out 1 km and back along the same line (a return to home): the global projection would
    # flip between the passes; the route's stays on the pass being flown
    route = RoutePath(plan_route([RoutePoint(0, 0), RoutePoint(1000, 0), RoutePoint(0, 0)], 80.0))
    state = UAVState(np.array([0.0]), np.array([0.0]), np.array([0.0]), np.array([0.0]), np.array([100.0]))
    arc = route.initial_frame_memory(state)
    assert arc[0] == pytest.approx(0.0, abs=1.0)
    total = route.length_m
    courses = []
    while arc[0] < total - 1.0:
        # fly the route's own reference points at 20 m/s, 0.05 s a step
        n, e, chi, _ = route.at(arc)
        errors, rate = route.frame_errors(n, e, 20 * np.cos(chi), 20 * np.sin(chi), arc)
        courses.append(float(errors.course_error_rad[0]))
        arc = errors.along_track_m + rate * 0.05
    assert max(abs(c) for c in courses) < 1e-6


def test_a_uav_far_off_the_route_starts_at_its_nearest_point_from_the_start():
    route = RoutePath(plan_route([RoutePoint(0, 0), RoutePoint(1000, 0), RoutePoint(1000, 1000)], 80.0))
    state = UAVState(np.array([500.0]), np.array([-300.0]), np.array([0.0]), np.array([0.0]), np.array([100.0]))
    assert route.initial_frame_memory(state)[0] == pytest.approx(500.0, abs=1.0)
