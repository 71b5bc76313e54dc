"""Mission files (fwguide.missions): .plan and WPL are read item by item, the items become the
route the ground station means (loiters, RTL, takeoff, DO_JUMP, DO_CHANGE_SPEED, skipped items),
anything malformed is one line naming the item, and a route exported as .plan reads back to its
waypoints within 1e-6 m."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from fwguide.maps import GeoOrigin
from fwguide.missions.export import plan_document
from fwguide.missions.files import MissionFileError, parse_mission, read_mission
from fwguide.missions.route import mission_route
from fwguide.paths.route_plan import RouteOrbit, RoutePoint

HOME = GeoOrigin(47.397742, 8.545594, 488.0)
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "missions" / "survey.plan"


def _latlon(north: float, east: float) -> tuple[float, float]:
    lat, lon = HOME.from_local([north], [east])
    return float(lat[0]), float(lon[0])


def _item(command: int, params: list, jump_id: int) -> dict:
    return {"type": "SimpleItem", "command": command, "params": params, "frame": 3, "doJumpId": jump_id,
            "autoContinue": True}


def _plan(items: list[dict], home: list | None = None, **changes) -> str:
    mission = {"version": 2, "firmwareType": 12, "vehicleType": 1, "items": items,
               "plannedHomePosition": home if home is not None else [HOME.lat_deg, HOME.lon_deg, HOME.height_m]}
    document = {"fileType": "Plan", "version": 1, "groundStation": "test", "mission": mission}
    document.update(changes)
    return json.dumps(document)


def _waypoint(north: float, east: float, jump_id: int, command: int = 16, p1: float = 0.0, p3: float = 0.0) -> dict:
    return _item(command, [p1, 0, p3, None, *_latlon(north, east), 50.0], jump_id)


def _route(text: str, speed_range=None, radius: float = 80.0):
    return mission_route(parse_mission(text, "m.plan"), None, radius, 20.0, speed_range)


def test_the_example_plan_reads_through_its_survey_and_reports_what_it_skips():
    mission = read_mission(EXAMPLE)
    assert mission.kind == "plan" and mission.home == (47.397742, 8.545594, 488.0)
    route = mission_route(mission, None, 90.0, 20.0, (14.0, 26.0))
    kinds = [type(n).__name__ for n in route.nodes]
    # takeoff point, a waypoint, 12 lane ends, the loiter, home
    assert kinds == ["RoutePoint"] * 14 + ["RouteOrbit", "RoutePoint"]
    assert (route.nodes[-1].north_m, route.nodes[-1].east_m) == pytest.approx((0.0, 0.0), abs=1e-6)
    assert route.speed_changes == ((13, 16.0),)
    assert any("DO_SET_CAM_TRIGG_DIST" in w for w in route.warnings)
    orbit = route.nodes[14]
    assert (orbit.radius_m, orbit.direction, orbit.turns) == (160.0, -1, 2.0)


def test_loiters_rtl_takeoff_and_speed_changes():
    items = [_item(22, [0, 0, 0, None, 0, 0, 30], 1), _waypoint(500, 0, 2),
             _item(178, [0, 18, -1, 0, 0, 0, 0], 3),
             _waypoint(800, 400, 4, command=19, p1=60.0, p3=-120.0),  # 60 s: 60·20/(2π·120) turns, ccw
             _waypoint(0, 800, 5), _item(20, [0] * 7, 6), _waypoint(5, 5, 7)]
    route = _route(_plan(items), speed_range=(15.0, 25.0))
    assert isinstance(route.nodes[0], RoutePoint) and (route.nodes[0].north_m, route.nodes[0].east_m) == \
        pytest.approx((0.0, 0.0), abs=1e-6)  # a takeoff without a position is at home
    orbit = route.nodes[2]
    assert isinstance(orbit, RouteOrbit) and orbit.direction == -1
    assert orbit.turns == pytest.approx(60.0 * 20.0 / (2 * math.pi * 120.0))
    assert route.speed_changes == ((1, 18.0),)
    assert len(route.nodes) == 5  # RTL ends it; the waypoint after is not flown
    assert any("not flown" in w for w in route.warnings)
    # without an airspeed range the speed change is skipped, with a warning
    plain = _route(_plan(items))
    assert plain.speed_changes == () and any("no airspeed range" in w for w in plain.warnings)


def test_a_loiter_tighter_than_the_turn_radius_is_flown_at_it_and_loiter_unlim_ends_the_mission():
    items = [_waypoint(0, 0, 1), _waypoint(500, 0, 2, command=17, p3=30.0), _waypoint(900, 0, 3)]
    route = _route(_plan(items), radius=80.0)
    assert len(route.nodes) == 2 and route.nodes[1].radius_m == 80.0 and route.nodes[1].turns == 1.0
    assert any("tighter" in w for w in route.warnings) and any("for ever" in w for w in route.warnings)


@pytest.mark.parametrize("repeat, passes", [(0, 1), (2, 3), (-1, 1)])
def test_do_jump_is_followed_its_repeat_count(repeat, passes):
    items = [_waypoint(0, 0, 1), _waypoint(400, 0, 2), _waypoint(400, 400, 3), _item(177, [2, repeat, 0, 0, 0, 0, 0], 4),
             _waypoint(0, 400, 5)]
    route = _route(_plan(items))
    points = [(round(n.north_m), round(n.east_m)) for n in route.nodes]
    loop = [(400, 0), (400, 400)]
    expected = [(0, 0)] + loop * passes + ([(0, 400)] if repeat != -1 else [])
    assert points == expected


def test_complex_items_without_simple_items_are_skipped_with_a_warning():
    landing = {"type": "ComplexItem", "complexItemType": "fwLandingPattern", "version": 2}
    route = _route(_plan([_waypoint(0, 0, 1), _waypoint(500, 0, 2), landing]))
    assert len(route.nodes) == 2 and any("3 (ComplexItem 'fwLandingPattern')" in w for w in route.warnings)


def test_nested_jumps_keep_their_counts_for_the_whole_mission():
    # 1, 2, 3, jump→2 once, 5, jump→1 once, 7: an autopilot flies 1 2 3 2 3 5 1 2 3 5 7
    points = {1: (0, 0), 2: (300, 0), 3: (300, 300), 5: (0, 300), 7: (-300, 300)}
    items = [_waypoint(*points[1], 1), _waypoint(*points[2], 2), _waypoint(*points[3], 3),
             _item(177, [2, 1, 0, 0, 0, 0, 0], 4), _waypoint(*points[5], 5), _item(177, [1, 1, 0, 0, 0, 0, 0], 6),
             _waypoint(*points[7], 7)]
    route = _route(_plan(items))
    flown = [(round(n.north_m), round(n.east_m)) for n in route.nodes]
    assert flown == [points[k] for k in (1, 2, 3, 2, 3, 5, 1, 2, 3, 5, 7)]


def test_a_takeoff_without_position_is_at_home_not_at_the_origin():
    lat, lon = _latlon(1000.0, 500.0)
    items = [_item(22, [0, 0, 0, None, 0, 0, 30], 1), _waypoint(300, 0, 2), _item(20, [0] * 7, 3)]
    text = _plan(items, home=[lat, lon, 488.0])
    route = mission_route(parse_mission(text, "m.plan"), HOME, 80.0, 20.0, None)
    first, last = route.nodes[0], route.nodes[-1]
    assert (first.north_m, first.east_m) == pytest.approx((1000.0, 500.0), abs=1e-3)
    assert (last.north_m, last.east_m) == pytest.approx((1000.0, 500.0), abs=1e-3)


def test_wpl_files_read_like_plans():
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{HOME.lat_deg}\t{HOME.lon_deg}\t{HOME.height_m}\t1"]
    for k, (n, e) in enumerate([(0.0, 0.0), (600.0, 0.0), (600.0, 600.0)], start=1):
        lat, lon = _latlon(n, e)
        lines.append(f"{k}\t0\t3\t16\t0\t0\t0\t0\t{lat!r}\t{lon!r}\t50\t1")
    lines.append("4 0 3 206 25 0 1 0 0 0 0 1")  # spaces work too
    mission = parse_mission("\n".join(lines) + "\n", "m.waypoints")
    assert mission.kind == "wpl" and mission.home == (HOME.lat_deg, HOME.lon_deg, HOME.height_m)
    route = mission_route(mission, None, 80.0, 20.0, None)
    got = np.array([(n.north_m, n.east_m) for n in route.nodes])
    np.testing.assert_allclose(got, [(0, 0), (600, 0), (600, 600)], atol=1e-6)
    assert any("4 (DO_SET_CAM_TRIGG_DIST)" in w for w in route.warnings)


@pytest.mark.parametrize("text, fragment", [
    ("{", "not valid JSON"),
    ('{"fileType": "Plan", "version": 2, "mission": {}}', "unknown plan version 2"),
    (_plan([]).replace('"version": 2', '"version": 3'), "unknown mission version 3"),
    ('{"fileType": "Fence"}', "not a QGroundControl plan"),
    (_plan([_item(16, [0, 0, 0, None, None, None, 50], 1)]), "item 1 (NAV_WAYPOINT): has no coordinates"),
    (_plan([_item(16, [0, 0, 0], 1)]), "item 1: 'params' must be a list of 7"),
    (_plan([{"type": "ComplexItem", "complexItemType": "survey"}]), "fewer than 2 waypoints"),
    (_plan([_waypoint(0, 0, 1), _item(177, [9, 1, 0, 0, 0, 0, 0], 2)]), "item 2 (DO_JUMP): jump target 9.0"),
    (_plan([_waypoint(0, 0, 1)]), "fewer than 2 waypoints"),
    (_plan([_waypoint(0, 0, 1), _item(16, [0, 0, 0, None, 95.0, 8.0, 5], 2)]), "outside [-90, 90]"),
    (_plan([_waypoint(0, 0, 1), _waypoint(9, 9, 2)], home=[]), "plannedHomePosition must be"),
    ("QGC WPL 120\n", "unknown waypoint file version 'QGC WPL 120'"),
    ("QGC WPL 110\n1 0 3 16 0 0 0\n", "line 2: 7 fields"),
    ("QGC WPL 110\n1 0 3 16 0 0 0 0 x 8 50 1\n", "line 2: not numbers"),
    ("hello", "neither a QGroundControl .plan"),
])
def test_malformed_missions_are_one_line_naming_the_item(text, fragment):
    with pytest.raises(MissionFileError) as info:
        _route(text)
    message = str(info.value)
    assert fragment in message and "\n" not in message and message.startswith("m.plan: ")


@pytest.mark.parametrize("home", [None, [0.0, 0.0, 0.0]], ids=["no-home", "home-0-0"])
def test_a_mission_without_home_takes_its_first_position_as_home(home):
    mission = {"version": 2, "items": [_waypoint(100, 0, 1), _waypoint(400, 0, 2), _item(20, [0] * 7, 3)]}
    if home is not None:
        mission["plannedHomePosition"] = home
    text = json.dumps({"fileType": "Plan", "version": 1, "mission": mission})
    route = _route(text)
    assert any("taken as home" in w for w in route.warnings)
    assert (route.origin.lat_deg, route.origin.lon_deg) == pytest.approx(_latlon(100, 0), abs=1e-12)
    assert route.nodes[-1] == route.nodes[0]  # RTL: back to that home
    # with the scenario's origin the positions are about it
    about = mission_route(parse_mission(text, "m.plan"), HOME, 80.0, 20.0, None)
    assert about.nodes[1].north_m == pytest.approx(400.0, abs=1e-6)


def test_positions_far_from_the_origin_and_huge_loiters_are_errors():
    far = _plan([_waypoint(0, 0, 1), _item(16, [0, 0, 0, None, 37.0, 8.5, 50], 2)])  # ~1150 km south
    with pytest.raises(MissionFileError, match="km from the origin"):
        _route(far)
    huge = _plan([_waypoint(0, 0, 1), _waypoint(500, 0, 2, command=18, p1=1.0, p3=1e9)])
    with pytest.raises(MissionFileError, match="loiter radius 1e\\+09 m; at most"):
        _route(huge)
    negative = _plan([_waypoint(0, 0, 1), _waypoint(500, 0, 2, command=18, p1=-2.0)])
    with pytest.raises(MissionFileError, match="loiter turns -2; allowed"):
        _route(negative)


def test_a_waypoint_at_0_0_is_the_current_position_and_repeated_warnings_come_once():
    items = [_waypoint(0, 0, 1), _item(16, [0, 0, 0, None, 0.0, 0.0, 50], 2), _waypoint(500, 0, 3),
             _item(18, [1, 0, 90, 0, 0.0, 0.0, 50], 4), _item(178, [0, 15, -1, 0, 0, 0, 0], 5),
             _item(177, [5, 3, 0, 0, 0, 0, 0], 6)]
    route = _route(_plan(items))
    assert len(route.nodes) == 3 and isinstance(route.nodes[2], RouteOrbit)
    assert (route.nodes[2].north_m, route.nodes[2].east_m) == pytest.approx((500.0, 0.0), abs=1e-6)
    assert any("no position" in w for w in route.warnings)
    speed = [w for w in route.warnings if "no airspeed range" in w]
    assert len(speed) == 1 and speed[0].endswith("(×4)")


@given(st.lists(st.tuples(st.floats(-30000.0, 30000.0), st.floats(-30000.0, 30000.0)), min_size=2, max_size=20),
       st.floats(-60.0, 60.0), st.floats(-179.0, 179.0))
@settings(max_examples=40, deadline=None)
def test_a_route_exported_as_plan_reads_back_to_its_waypoints_within_a_micrometre(points, lat, lon):
    assume(not (lat == 0.0 and lon == 0.0))  # a home at 0, 0 is an autopilot's "not set"
    origin = GeoOrigin(lat, lon, 120.0)
    nodes = [RoutePoint(n, e) for n, e in points]
    nodes.insert(1, RouteOrbit(points[0][0] + 500.0, points[0][1], 150.0, -1, 2.5))
    text = json.dumps(plan_document(nodes, origin, 80.0, 20.0, ((0, 18.0),)))
    route = mission_route(parse_mission(text, "x.plan"), None, 100.0, 20.0, (15.0, 25.0))
    assert route.origin == origin
    back = np.array([(n.north_m, n.east_m) for n in route.nodes])
    sent = np.array([(n.north_m, n.east_m) for n in nodes])
    same_place = np.hypot(*np.diff(sent, axis=0).T) < 1e-6
    sent = sent[np.concatenate([[True], ~same_place])]  # consecutive repeats read back as one
    assert back.shape == sent.shape and np.max(np.abs(back - sent)) < 1e-6
    assert isinstance(route.nodes[1], RouteOrbit) and route.nodes[1].turns == 2.5
    assert route.speed_changes == ((0, 18.0),)


@given(st.text(max_size=400))
@settings(max_examples=150, deadline=None)
def test_any_text_is_a_mission_or_a_mission_file_error(text):
    try:
        _route(text)
    except MissionFileError as exc:
        assert "\n" not in str(exc)
