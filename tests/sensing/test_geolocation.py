"""Camera model, geolocation (thesis construction and general ray), terrain, gimbal."""

import math

import numpy as np
import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwguide.rotations import body_to_ned, camera_to_body
from fwguide.sensing.camera import CameraAttitude, PinholeCamera, pixel_ray_ned, project
from fwguide.sensing.geolocation import (CameraFrames, FixStatus, Geolocator, intersect_local,
                                         thesis_geolocate_flat)
from fwguide.sensing.gimbal import Gimbal
from fwguide.sensing.terrain import FlatTerrain, GeoTiffTerrain, GridTerrain, write_geotiff

CAMERA = PinholeCamera(1000.0, 1280, 720)
D = math.radians


def attitude(roll=0.0, pitch=0.0, yaw=0.0, pan=0.0, tilt=-math.pi / 2, count=1):
    return CameraAttitude(*(np.full(count, float(a)) for a in (roll, pitch, yaw, pan, tilt)))


def random_poses(rng, count):
    att = CameraAttitude(rng.uniform(-0.6, 0.6, count), rng.uniform(-0.4, 0.4, count), rng.uniform(-3.1, 3.1, count),
                         rng.uniform(-3.1, 3.1, count), rng.uniform(-1.55, -0.25, count))
    uav = np.stack([rng.uniform(-800, 800, count), rng.uniform(-800, 800, count), rng.uniform(-400, -60, count)], -1)
    return att, uav, rng.uniform(0, 1280, count), rng.uniform(0, 720, count)


def test_conventions_straight_down_image_top_forward():
    r_nc = body_to_ned(0.0, 0.0, 0.0) @ camera_to_body(0.0, -math.pi / 2)
    np.testing.assert_allclose(r_nc[:, 0], [0, 0, 1], atol=1e-15)  # optical axis down
    np.testing.assert_allclose(r_nc[:, 2], [-1, 0, 0], atol=1e-15)  # image down = backwards, top = nose
    np.testing.assert_allclose(r_nc[:, 1], [0, 1, 0], atol=1e-15)  # image right = right wing
    # pan +90° with level tilt looks along the right wing; tilt +30° looks up.
    axis = camera_to_body(math.pi / 2, D(30.0))[:, 0]
    np.testing.assert_allclose(axis, [0, math.cos(D(30)), -math.sin(D(30))], atol=1e-15)
    # Heading east, roll right 10°: the right wing (body y) points south and partly down.
    r_nb = body_to_ned(D(10.0), 0.0, D(90.0))
    np.testing.assert_allclose(r_nb[:, 1], [-math.cos(D(10)), 0.0, math.sin(D(10))], atol=1e-15)


def test_projection_of_a_point_ahead_and_below():
    # Level UAV heading north, camera pointing 45° down ahead; a point 100 m north, 100 m below
    # is on the optical axis; one a bit east lands right of centre.
    att = attitude(tilt=-math.pi / 4)
    u, v, in_view = project(CAMERA, att, np.array([[100.0, 0.0, 100.0]]))
    assert (u[0], v[0], in_view[0]) == pytest.approx((640.0, 360.0, True))
    u, v, _ = project(CAMERA, att, np.array([[100.0, 10.0, 100.0]]))
    assert u[0] > 640.0 and v[0] == pytest.approx(360.0)
    u, v, in_view = project(CAMERA, att, np.array([[-100.0, 0.0, -100.0]]))  # behind
    assert not in_view[0] and np.isnan(u[0])


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_thesis_construction_and_general_ray_agree(seed):
    att, uav, u, v = random_poses(np.random.default_rng(seed), 64)
    thesis = thesis_geolocate_flat(CAMERA, att, uav, u, v, 12.0)
    frames = CameraFrames(np.arange(64.0), uav, att, u, v)
    ray = Geolocator(CAMERA, FlatTerrain(12.0), max_range_m=1e12).locate(frames)
    np.testing.assert_array_equal(thesis.status, ray.status)
    ok = ray.ok
    scale = np.maximum(1.0, np.linalg.norm(ray.points - uav, axis=1))
    assert np.all(np.abs(thesis.points - ray.points)[ok].max(axis=1) <= 1e-11 * scale[ok])
    # and both invert the forward model
    uu, vv, in_view = project(CAMERA, att, ray.points - uav)
    assert np.abs(uu - u)[ok].max(initial=0) < 1e-7 and np.abs(vv - v)[ok].max(initial=0) < 1e-7
    assert np.isfinite(thesis.points).all() and np.isfinite(ray.points).all()


def test_off_axis_pixel_uses_the_expanded_frame():
    # Without step 3 (on-axis only) an off-centre pixel would be placed at the axis point.
    att = attitude(tilt=-math.pi / 3)
    uav = np.array([[0.0, 0.0, -100.0]])
    centre = thesis_geolocate_flat(CAMERA, att, uav, np.array([640.0]), np.array([360.0]), 0.0).points
    corner = thesis_geolocate_flat(CAMERA, att, uav, np.array([1200.0]), np.array([700.0]), 0.0).points
    assert np.linalg.norm(corner - centre) > 20.0
    uu, vv, _ = project(CAMERA, att, corner - uav)
    assert (uu[0], vv[0]) == pytest.approx((1200.0, 700.0), abs=1e-9)


def test_singular_geometry_is_a_status_not_nan():
    uav = np.zeros((4, 3)) + [0.0, 0.0, -100.0]
    att = CameraAttitude(np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4),
                         np.array([-math.pi / 2, 0.0, D(10.0), -math.pi / 2]))
    u = np.array([640.0, 640.0, 640.0, np.nan])
    v = np.array([360.0, 360.0, 360.0, np.nan])
    for fixes in (thesis_geolocate_flat(CAMERA, att, uav, u, v, 0.0),
                  Geolocator(CAMERA, FlatTerrain(0.0)).locate(CameraFrames(np.arange(4.0), uav, att, u, v))):
        assert list(fixes.status) == [FixStatus.OK, FixStatus.NO_INTERSECTION, FixStatus.NO_INTERSECTION,
                                      FixStatus.NO_DETECTION]
        np.testing.assert_allclose(fixes.points[0], [0.0, 0.0, 0.0], atol=1e-12)  # straight below
        assert np.isfinite(fixes.points).all()
    # UAV below the ground: no intersection either.
    under = thesis_geolocate_flat(CAMERA, attitude(), np.array([[0.0, 0.0, 5.0]]), [640.0], [360.0], 0.0)
    assert under.status[0] == FixStatus.NO_INTERSECTION


def test_grid_terrain_first_hit_is_on_the_surface_and_reprojects():
    rng = np.random.default_rng(4)
    rows = np.arange(120)[:, None]
    cols = np.arange(120)[None, :]
    heights = 40.0 * np.sin(rows / 9.0) * np.cos(cols / 13.0) + 0.3 * rows
    terrain = GridTerrain(heights, north_origin_m=-1800.0, east_origin_m=-1800.0, spacing_m=30.0)
    att, uav, u, v = random_poses(rng, 400)
    uav[:, 2] -= 150.0
    fixes = Geolocator(CAMERA, terrain).locate(CameraFrames(np.arange(400.0), uav, att, u, v))
    ok = fixes.ok
    assert ok.mean() > 0.8
    height, inside = terrain.height_local(fixes.points[:, 0], fixes.points[:, 1])
    assert inside[ok].all()
    assert np.abs(-fixes.points[ok, 2] - height[ok]).max() < 1e-6
    uu, vv, _ = project(CAMERA, att, fixes.points - uav)
    assert np.abs(uu - u)[ok].max() < 1e-6
    # First hit: no sample of the ray between the UAV and the fix is below the terrain.
    rays = pixel_ray_ned(CAMERA, att, u, v)
    distance = np.linalg.norm(fixes.points - uav, axis=1)
    for fraction in np.linspace(0.0, 0.999, 200):
        point = uav + (fraction * distance)[:, None] * rays
        h, ins = terrain.height_local(point[:, 0], point[:, 1])
        assert np.all((-point[ok, 2] >= h[ok] - 1e-6) | ~ins[ok])


def test_wall_occludes_the_ground_behind_it():
    heights = np.zeros((50, 50))
    heights[30:32, :] = 80.0  # an east–west ridge 900–930 m north
    terrain = GridTerrain(heights, spacing_m=30.0)
    uav = np.array([[300.0, 600.0, -100.0]])
    att = attitude(tilt=-math.atan2(100.0, 1000.0))  # looking north at the ground 1 km ahead
    fixes = Geolocator(CAMERA, terrain).locate(CameraFrames(np.zeros(1), uav, att, [640.0], [360.0]))
    assert fixes.ok[0] and 870.0 < fixes.points[0, 0] < 931.0 and -fixes.points[0, 2] > 10.0


def test_ray_leaving_the_terrain_is_no_intersection():
    terrain = GridTerrain(np.zeros((10, 10)), spacing_m=10.0)  # 90 m × 90 m
    uav = np.array([[45.0, 45.0, -100.0], [45.0, 45.0, -100.0]])
    att = CameraAttitude(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), np.array([-math.pi / 2, -D(10.0)]))
    fixes = intersect_local(uav, pixel_ray_ned(CAMERA, att, [640.0] * 2, [360.0] * 2), terrain, [640.0] * 2, [360.0] * 2)
    assert list(fixes.status) == [FixStatus.OK, FixStatus.NO_INTERSECTION]
    assert np.isfinite(fixes.points).all()


def test_geotiff_dem_matches_flat_ground_and_follows_slopes(tmp_path):
    lat0, lon0, h0 = 46.5, 7.5, 800.0
    rng = np.random.default_rng(7)
    att, uav_ned, u, v = random_poses(rng, 200)
    uav = np.stack(pymap3d.ned2geodetic(*uav_ned.T, lat0, lon0, h0), axis=-1)
    cell = 0.0005  # ≈ 55 m × 38 m
    flat = write_geotiff(tmp_path / "flat.tif", np.full((200, 200), h0 - 30.0), lon0 - 0.05, lat0 + 0.05, cell)
    frames = CameraFrames(np.arange(200.0), uav, att, u, v, geodetic=True)
    flat_dem = GeoTiffTerrain.open(flat)
    dem_fixes = Geolocator(CAMERA, flat_dem).locate(frames)
    flat_fixes = Geolocator(CAMERA, FlatTerrain(h0 - 30.0)).locate(frames)
    _, on_dem = flat_dem.height_geodetic(flat_fixes.points[:, 0], flat_fixes.points[:, 1])
    np.testing.assert_array_equal(dem_fixes.ok, flat_fixes.ok & on_dem)  # off the DEM: no intersection
    ok = dem_fixes.ok
    assert ok.mean() > 0.8
    offset = np.stack(pymap3d.geodetic2ned(*dem_fixes.points[ok].T, *flat_fixes.points[ok].T), -1)
    assert np.abs(offset).max() < 1e-3
    assert np.abs(flat_fixes.points[ok, 2] - (h0 - 30.0)).max() < 1e-6

    lats = lat0 + 0.05 - cell * np.arange(200)
    sloped = (h0 - 60.0) + 4000.0 * (lats[:, None] - lat0) + np.zeros((200, 200))
    sloped[:5, :5] = -9999.0
    dem = GeoTiffTerrain.open(write_geotiff(tmp_path / "slope.tif", sloped, lon0 - 0.05, lat0 + 0.05, cell, nodata=-9999.0))
    fixes = Geolocator(CAMERA, dem).locate(frames)
    ok = fixes.ok
    height, inside = dem.height_geodetic(fixes.points[ok, 0], fixes.points[ok, 1])
    assert inside.all() and np.abs(fixes.points[ok, 2] - height).max() < 1e-4
    los = np.stack(pymap3d.geodetic2ned(*fixes.points[ok].T, *uav[ok].T), -1)
    uu, vv, _ = project(CAMERA, CameraAttitude(*(getattr(att, n)[ok] for n in
                                                ("roll_rad", "pitch_rad", "yaw_rad", "pan_rad", "tilt_rad"))), los)
    assert np.abs(uu - u[ok]).max() < 1e-3 and np.abs(vv - v[ok]).max() < 1e-3


def test_unreadable_dem_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.tif"
    bad.write_text("not a tiff")
    with pytest.raises(ValueError, match="bad.tif"):
        GeoTiffTerrain.open(bad)


def test_gimbal_points_at_the_target_within_its_limits():
    gimbal = Gimbal(rate_limit_rps=D(60.0))
    roll, pitch, yaw = np.array([D(20.0)]), np.array([D(3.0)]), np.array([D(40.0)])
    los = np.array([[120.0, -80.0, 90.0]])
    pan, tilt = gimbal.ideal_angles(roll, pitch, yaw, los, np.zeros(1))
    u, v, in_view = project(CAMERA, CameraAttitude(roll, pitch, yaw, pan, tilt), los)
    assert (u[0], v[0]) == pytest.approx((640.0, 360.0), abs=1e-9) and in_view[0]
    # Rate limit: from (0, 0) one 0.1 s step moves at most 6° in each axis.
    step = gimbal.step(CAMERA, roll, pitch, yaw, los, np.zeros(1), np.zeros(1), 0.1)
    assert abs(step.pan_rad[0]) <= D(6.0) + 1e-12 and abs(step.tilt_rad[0]) <= D(6.0) + 1e-12
    assert step.limited[0]
    state = (np.zeros(1), np.zeros(1))
    for _ in range(60):
        step = gimbal.step(CAMERA, roll, pitch, yaw, los, *state, 0.1)
        state = (step.pan_rad, step.tilt_rad)
    assert step.pointing_error_rad[0] < 1e-9 and step.in_view[0] and not step.limited[0]
    # Straight below: pan is held, tilt −90°.
    pan, tilt = gimbal.ideal_angles(np.zeros(1), np.zeros(1), np.zeros(1), np.array([[0.0, 0.0, 50.0]]), np.array([0.7]))
    assert pan[0] == 0.7 and tilt[0] == pytest.approx(-math.pi / 2)
    # A target above the tilt limit cannot be kept in view; a pan range that excludes it neither.
    step = gimbal.step(CAMERA, np.zeros(1), np.zeros(1), np.zeros(1), np.array([[10.0, 0.0, -100.0]]),
                       np.zeros(1), np.zeros(1), 10.0)
    assert step.limited[0] and not step.in_view[0]
    narrow = Gimbal(pan_min_rad=-D(30.0), pan_max_rad=D(30.0))
    step = narrow.step(CAMERA, np.zeros(1), np.zeros(1), np.zeros(1), np.array([[-100.0, 0.0, 50.0]]),
                       np.zeros(1), np.full(1, -0.5), 10.0)
    assert step.limited[0] and not step.in_view[0] and abs(step.pan_rad[0]) <= D(30.0) + 1e-12


def test_full_circle_pan_turns_the_short_way():
    gimbal = Gimbal(rate_limit_rps=D(10.0))
    pan0 = np.array([D(170.0)])
    los = np.array([[-10.0, -1.0, 5.0]])  # pan ≈ −174°: 16° the short way across ±180°
    step = gimbal.step(CAMERA, np.zeros(1), np.zeros(1), np.zeros(1), los, pan0, np.full(1, -0.4), 1.0)
    assert math.degrees(step.pan_rad[0]) == pytest.approx(180.0, abs=1e-9) or \
        math.degrees(step.pan_rad[0]) == pytest.approx(-180.0, abs=1e-9)


def test_camera_rejects_bad_parameters():
    with pytest.raises(ValueError, match="focal_px"):
        PinholeCamera(0.0, 640, 480)
    with pytest.raises(ValueError, match="principal_u_px"):
        PinholeCamera(500.0, 640, 480, principal_u_px=700.0)
