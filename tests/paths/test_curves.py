"""Curved paths, waypoint missions and the Serret–Frenet frame (THESIS §6, claim C5)."""

import math

import numpy as np
import pytest

from fwguide.guidance import LAWS, make_law
from fwguide.paths import OrbitPath, shapes
from fwguide.paths.error_frames import SerretFrenetFrame
from fwguide.plants import KinematicPlant
from fwguide.sim import simulate

V, BANK = 20.0, math.radians(30.0)
R_MIN = V**2 / (9.80665 * math.tan(BANK))


def test_shapes_have_their_geometry():
    circle = shapes.varying_radius_loop(10.0, -5.0, 200.0, 0.0, 3)
    assert math.isclose(circle.length_m, 2 * math.pi * 200.0, rel_tol=1e-6)
    assert np.allclose(circle.curvature, 1 / 200.0, rtol=1e-6)
    ellipse = shapes.ellipse(0.0, 0.0, 300.0, 200.0)
    # Ramanujan's perimeter
    h = ((300 - 200) / (300 + 200)) ** 2
    assert math.isclose(ellipse.length_m, math.pi * 500 * (1 + 3 * h / (10 + math.sqrt(4 - 3 * h))), rel_tol=1e-6)
    assert math.isclose(ellipse.min_radius_m, 200.0**2 / 300.0, rel_tol=1e-4)  # b²/a at the ends of the major axis
    # the thesis-style loop of the issue: R0 = 4·r_min, a = 0.15, k = 3 → smallest radius ≈ 2.1·r_min
    loop = shapes.varying_radius_loop(0.0, 0.0, 4 * R_MIN, 0.15, 3)
    assert 2.0 < loop.min_radius_m / R_MIN < 2.2 and loop.curvature.min() < 0 < loop.curvature.max()
    tight = shapes.varying_radius_loop(0.0, 0.0, 3 * R_MIN, 0.3, 3)
    assert math.isclose(tight.min_radius_m / R_MIN, 0.73, abs_tol=0.01)
    ccw = shapes.ellipse(0.0, 0.0, 300.0, 200.0, cw=False)
    assert np.all(ccw.curvature < 0) and np.all(ellipse.curvature > 0)


def test_spline_passes_through_its_points_and_waypoint_fillets_are_tangent():
    points = [[0.0, 0.0], [300.0, 100.0], [200.0, 400.0], [-100.0, 300.0]]
    curve = shapes.spline(0.0, 0.0, points, closed=True)
    for n, e in points:
        assert np.min(np.hypot(curve.north - n, curve.east - e)) < 0.5
    mission = shapes.waypoints(0.0, 0.0, [[0.0, 0.0], [500.0, 0.0], [500.0, 500.0]], 100.0)
    assert set(np.round(np.abs(mission.curvature[mission.curvature != 0]), 9)) == {0.01}
    assert np.max(np.abs(np.diff(np.unwrap(mission.course)))) < 0.01  # no kink: tangent everywhere
    assert math.isclose(mission.length_m, 400 + 400 + math.pi / 2 * 100, rel_tol=1e-3)
    # a leg too short for its fillet: a Dubins turn instead, still tangent everywhere
    short = shapes.waypoints(0.0, 0.0, [[0.0, 0.0], [50.0, 0.0], [50.0, 500.0]], 100.0)
    assert np.max(np.abs(np.diff(np.unwrap(short.course)))) < 0.01
    assert short.length_m > 50 + 500 + 2 * math.pi * 100


def test_curve_projection_errors_match_an_orbit():
    circle = shapes.varying_radius_loop(0.0, 0.0, 150.0, 0.0, 1)
    orbit = OrbitPath(0.0, 0.0, 150.0, 1)
    rng = np.random.default_rng(0)
    n, e = rng.uniform(-300, 300, 50), rng.uniform(-300, 300, 50)
    keep = np.hypot(n, e) > 20
    n, e = n[keep], e[keep]
    vn, ve = 20 * np.cos(n), 20 * np.sin(n)
    a, b = circle.errors(n, e, vn, ve), orbit.errors(n, e, vn, ve)
    np.testing.assert_allclose(a.cross_track_m, b.cross_track_m, atol=1e-3)
    np.testing.assert_allclose(a.course_error_rad, b.course_error_rad, atol=1e-4)
    np.testing.assert_allclose(a.path_course_rate_rps, b.path_course_rate_rps, rtol=1e-3, atol=1e-6)


@pytest.mark.parametrize("frame", ["projection", "serret-frenet"])
def test_varying_loop_floors(frame):
    """Issue floors: R0 = 4·r_min, a = 0.15, k = 3; steady RMS ≤ 0.5 m (τ = 0), ≤ 2 m (τ = 0.5 s), ≤ 1 m in 0.3·v_a wind."""
    loop = shapes.varying_radius_loop(0.0, 0.0, 4 * R_MIN, 0.15, 3)
    path = loop if frame == "projection" else SerretFrenetFrame(loop)
    starts = (np.array([0.0, 300.0, -200.0]), np.array([0.0, 0.0, 250.0]), np.radians([30.0, 90.0, 200.0]))
    for tau, wind, floor in ((0.0, 0.0, 0.5), (0.5, 0.0, 2.0), (0.0, 0.3 * V, 1.0)):
        plant = KinematicPlant(V, BANK, roll_time_constant_s=tau, wind_east_mps=wind)
        m = simulate(plant, path, make_law("smc-dubins", roll_time_constant_s=tau), plant.initial_state(*starts),
                     duration_s=200.0, dt_s=0.01, record=False).metrics
        assert np.all(m["rms_cross_track_m"] <= floor), (tau, wind, m["rms_cross_track_m"])
        assert np.all(m["path_progress_m"] > 0.8 * V * 200.0 - 500.0)


def test_projection_fails_at_a_lemniscate_crossing_where_serret_frenet_does_not():
    lemniscate = shapes.lemniscate(0.0, 0.0, 600.0)
    plant = KinematicPlant(V, BANK)
    state = plant.initial_state([0.0, 30.0], [0.0, 0.0], [math.radians(135.0), math.radians(-45.0)])
    duration = 400.0
    runs = {}
    for frame, path in (("projection", lemniscate), ("serret-frenet", SerretFrenetFrame(lemniscate))):
        runs[frame] = simulate(plant, path, make_law("smc-dubins"), state, duration_s=duration, dt_s=0.01, record=False).metrics
    # Serret–Frenet flies the whole figure-eight: its progress is nearly the distance flown
    assert np.all(runs["serret-frenet"]["path_progress_m"] > 0.95 * V * duration - 300.0)
    # the projection jumps branch at the crossing and keeps looping one lobe
    assert np.all(runs["projection"]["path_progress_m"] < 0.5 * V * duration)


@pytest.mark.parametrize("name", sorted(LAWS))
def test_every_law_composes_with_serret_frenet_from_an_orbit_centre(name):
    plant = KinematicPlant(V, BANK)
    frame = SerretFrenetFrame(OrbitPath(0.0, 0.0, 200.0, -1))
    m = simulate(plant, frame, make_law(name), plant.initial_state(0.0, 0.0, 1.0), duration_s=150.0, dt_s=0.01,
                 record=False).metrics
    if name in ("carrot", "plos"):
        # no curvature feed-forward: the same steady offset as in the projection frame (7.7 m, 15 m)
        assert m["rms_cross_track_m"][0] < 20.0
    else:
        assert np.isfinite(m["reach_time_s"][0]), name
        assert m["rms_cross_track_m"][0] < 1.0


@pytest.mark.parametrize("curve", [shapes.lemniscate(0.0, 0.0, 600.0), shapes.varying_radius_loop(0.0, 0.0, 4 * R_MIN, 0.15, 3),
                                   shapes.ellipse(0.0, 0.0, 500.0, 300.0)], ids=lambda c: c.name)
def test_c5_along_track_error_settles_first_then_lateral_error_decreases(curve):
    """C5 with tolerances: |x_s| ≤ 1 m happens before |y_s| ≤ 1 m, and then |y_s| goes to below
    0.05 m without diverging (never above 1.25 × its value when x_s settled). The thesis's
    "monotonically" does not hold on every curve: on the varying-radius loop |y_s| grows from 38.6
    to 46.4 m after x_s settles (the lateral law is still in its reaching turn while the path bends
    away); the test records that verdict. The virtual point starts 150 m behind the UAV's projection (a point
    ahead must wait for the UAV, ṡ ≥ 0, and then x_s settles only as fast as the UAV closes in)."""
    plant = KinematicPlant(V, BANK)
    n0, e0, chi, _ = curve.at(np.array([40.0]))
    state = plant.initial_state(n0 - 80 * np.sin(chi), e0 + 80 * np.cos(chi), chi)
    result = simulate(plant, SerretFrenetFrame(curve, start_offset_m=-150.0), make_law("smc-dubins"), state,
                      duration_s=120.0, dt_s=0.01, record_every=10)
    t = result.trace.time_s
    x = np.abs(result.trace["along_track_error_m"][:, 0])
    y = np.abs(result.trace["cross_track_m"][:, 0])
    assert x[0] > 50.0 and y[0] > 50.0
    tx = t[np.nonzero(x > 1.0)[0][-1] + 1]
    ty = t[np.nonzero(y > 1.0)[0][-1] + 1]
    assert tx < ty
    after = y[t >= tx]
    assert np.max(after) <= 1.25 * after[0]
    assert after[-1] < 0.05
    rise = float(np.max(after - np.minimum.accumulate(after)))
    if curve.name == "varying-radius-loop":
        assert rise > 0.1 * after[0]  # the non-monotone part is real (documented in docs/paths.md)


@pytest.mark.parametrize("curve", [shapes.lemniscate(0.0, 0.0, 350.0), shapes.varying_radius_loop(10.0, -5.0, 200.0, 0.0, 3),
                                   shapes.spline(0.0, 0.0, [[0, 0], [300, 100], [100, 400]], closed=False)],
                         ids=["lemniscate", "circle", "open spline"])
def test_nearest_arc_by_windows_is_the_scan_of_every_sample(curve):
    from fwguide.paths.curve import nearest_arc_at

    table = curve.kernel_table
    rng = np.random.default_rng(3)
    north = np.concatenate([rng.uniform(-900, 900, 3000), table[1, ::97], table[1, :50] + 1e-9,
                            0.5 * (table[1, 1:40] + table[1, :39]),  # halfway between samples: ties
                            [0.0, 10.0, 1e9, -1e9, 0.0, math.nan, math.inf, 5.0, 1e200, 1e155, -3e154]])
    east = np.concatenate([rng.uniform(-900, 900, 3000), table[2, ::97], table[2, :50],
                           0.5 * (table[2, 1:40] + table[2, :39]),
                           [0.0, -5.0, 1e9, 0.0, -1e12, 0.0, 0.0, math.nan, 0.0, 1e155, 2e154]])  # d² overflows
    got = curve.nearest_arc(north, east)
    want = np.array([nearest_arc_at(table, n, e) for n, e in zip(north, east)])
    np.testing.assert_array_equal(got, want)
    # the lemniscate's crossing and the circle's centre (10, −5) are equidistant from many samples
    assert curve.nearest_arc(north[:7], east[:7]).shape == (7,)
