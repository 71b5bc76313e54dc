"""`fwguide geolocate`: telemetry CSV in, target coordinates out; bad input exits 2 and writes nothing."""

import csv
import math

import numpy as np
import pymap3d
import pytest
from typer.testing import CliRunner

from fwguide.cli import app
from fwguide.experiments.thesis.geolocation_error import REFERENCE_CAMERA, OrbitScenario, orbit_frames, to_geodetic
from fwguide.sensing.terrain import write_geotiff

runner = CliRunner()
CAMERA_ARGS = ["--focal-px", "1000", "--width", "1280", "--height", "720"]
COLUMNS = ["alt_m", "time_s", "lat_deg", "lon_deg", "roll_deg", "pitch_deg", "yaw_deg", "pan_deg", "tilt_deg",
           "pixel_u", "pixel_v", "extra"]  # any order, extra ignored


def r(value):
    return repr(float(value))


def write_telemetry(path, frames, undetected=()):
    a = frames.attitude
    with path.open("w", newline="") as handle:
        sink = csv.writer(handle)
        sink.writerow(COLUMNS)
        for k in range(len(frames)):
            lat, lon, alt = frames.position[k]
            pixel = ("", "") if k in undetected else (r(frames.pixel_u[k]), r(frames.pixel_v[k]))
            sink.writerow([r(alt), r(frames.time_s[k]), r(lat), r(lon),
                           *(r(math.degrees(getattr(a, n)[k])) for n in ("roll_rad", "pitch_rad", "yaw_rad", "pan_rad", "tilt_rad")),
                           *pixel, "x"])
    return path


def read_rows(path):
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def moving(tmp_path_factory):
    """A target at 10 m/s north-east with the UAV circling it, as geodetic telemetry."""
    scenario = OrbitScenario(radius_m=250.0, duration_s=40.0, target_north_mps=10 / math.sqrt(2),
                             target_east_mps=10 / math.sqrt(2))
    frames, target = orbit_frames(scenario, REFERENCE_CAMERA)
    geo, geo_target = to_geodetic(frames, target, REFERENCE_CAMERA)
    path = write_telemetry(tmp_path_factory.mktemp("tel") / "telemetry.csv", geo, undetected=set(range(200, 240)))
    return path, geo_target


def test_exact_telemetry_gives_exact_coordinates(moving, tmp_path):
    path, truth = moving
    out = tmp_path / "fixes.csv"
    result = runner.invoke(app, ["geolocate", str(path), *CAMERA_ARGS, "--terrain-height-m", "400", "--filter", "none",
                                 "--out", str(out)])
    assert result.exit_code == 0, result.output
    rows = read_rows(out)
    assert list(rows[0]) == ["time_s", "status", "target_lat_deg", "target_lon_deg", "target_alt_m",
                             "target_north_mps", "target_east_mps", "sigma_north_m", "sigma_east_m"]
    assert len(rows) == len(truth)
    errors = []
    for k, row in enumerate(rows):
        if 200 <= k < 240:
            assert row["status"] == "no-detection" and row["target_lat_deg"] == ""
            continue
        assert row["status"] == "measured" and row["target_north_mps"] == ""
        assert len(row["target_lat_deg"].split(".")[1]) >= 9
        lat, lon, alt = float(row["target_lat_deg"]), float(row["target_lon_deg"]), float(row["target_alt_m"])
        errors.append(np.linalg.norm(pymap3d.geodetic2ned(lat, lon, alt, *truth[k])))
        assert float(row["sigma_north_m"]) > 0
    assert max(errors) <= 1e-3


def test_kalman_gives_velocities_and_predicts_through_the_gap(moving, tmp_path):
    path, _ = moving
    out = tmp_path / "kalman.csv"
    result = runner.invoke(app, ["geolocate", str(path), *CAMERA_ARGS, "--terrain-height-m", "400", "--out", str(out)])
    assert result.exit_code == 0, result.output
    rows = read_rows(out)
    assert {rows[k]["status"] for k in range(200, 240)} == {"predicted"}
    late = [r for r in rows[400:]]
    speed_error = [math.hypot(float(r["target_north_mps"]) - 10 / math.sqrt(2), float(r["target_east_mps"]) - 10 / math.sqrt(2))
                   for r in late]
    assert max(speed_error) < 0.05  # exact data
    fd = tmp_path / "fd.csv"
    assert runner.invoke(app, ["geolocate", str(path), *CAMERA_ARGS, "--terrain-height-m", "400", "--filter", "fd",
                               "--out", str(fd)]).exit_code == 0
    fd_rows = read_rows(fd)
    assert fd_rows[0]["target_north_mps"] == "" and float(fd_rows[5]["target_north_mps"]) == pytest.approx(10 / math.sqrt(2), abs=1e-3)


def test_dem_option_matches_flat_ground(moving, tmp_path):
    path, truth = moving
    lat, lon = truth[0, 0], truth[0, 1]
    dem = write_geotiff(tmp_path / "dem.tif", np.full((120, 120), 400.0), lon - 0.03, lat + 0.03, 0.0005)
    out = tmp_path / "dem.csv"
    result = runner.invoke(app, ["geolocate", str(path), *CAMERA_ARGS, "--dem", str(dem), "--filter", "none", "--out", str(out)])
    assert result.exit_code == 0, result.output
    rows = read_rows(out)
    k = 10
    error = pymap3d.geodetic2ned(float(rows[k]["target_lat_deg"]), float(rows[k]["target_lon_deg"]),
                                 float(rows[k]["target_alt_m"]), *truth[k])
    assert np.linalg.norm(error) < 1e-3


def edit(source, target, line, column, value):
    rows = list(csv.reader(source.open()))
    rows[line - 1][COLUMNS.index(column)] = value
    with target.open("w", newline="") as handle:
        csv.writer(handle).writerows(rows)
    return target


@pytest.mark.parametrize("line,column,value,expected", [
    (5, "roll_deg", "abc", "line 5, column 'roll_deg'"),
    (7, "pitch_deg", "95", "line 7, column 'pitch_deg'"),
    (9, "tilt_deg", "-181", "line 9, column 'tilt_deg'"),
    (4, "time_s", "0.0", "line 4, column 'time_s'"),
    (6, "lat_deg", "", "line 6, column 'lat_deg'"),
    (8, "pixel_u", "5000", "line 8, column 'pixel_u'"),
    (3, "yaw_deg", "nan", "line 3, column 'yaw_deg'"),
])
def test_bad_cells_exit_2_naming_line_and_column(moving, tmp_path, line, column, value, expected):
    bad = edit(moving[0], tmp_path / "bad.csv", line, column, value)
    out = tmp_path / "out.csv"
    result = runner.invoke(app, ["geolocate", str(bad), *CAMERA_ARGS, "--terrain-height-m", "400", "--out", str(out)])
    assert result.exit_code == 2
    assert expected in result.output and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not out.exists()


def test_missing_column_and_terrain_options(moving, tmp_path):
    rows = list(csv.reader(moving[0].open()))
    drop = COLUMNS.index("pan_deg")
    missing = tmp_path / "missing.csv"
    with missing.open("w", newline="") as handle:
        csv.writer(handle).writerows([r[:drop] + r[drop + 1:] for r in rows])
    out = tmp_path / "out.csv"
    cases = [
        (["geolocate", str(missing), *CAMERA_ARGS, "--terrain-height-m", "0"], "missing column 'pan_deg'"),
        (["geolocate", str(moving[0]), *CAMERA_ARGS], "exactly one of --terrain-height-m and --dem"),
        (["geolocate", str(moving[0]), *CAMERA_ARGS, "--terrain-height-m", "0", "--dem", "x.tif"], "exactly one"),
        (["geolocate", str(moving[0]), *CAMERA_ARGS, "--terrain-height-m", "0", "--filter", "median"], "--filter"),
        (["geolocate", str(moving[0]), *CAMERA_ARGS, "--terrain-height-m", "0", "--model", "singer"], "--model"),
        (["geolocate", str(moving[0]), "--focal-px", "-3", "--width", "10", "--height", "10", "--terrain-height-m", "0"], "--focal-px"),
        (["geolocate", str(moving[0]), *CAMERA_ARGS, "--dem", str(tmp_path / "none.tif")], "--dem"),
        (["geolocate", str(tmp_path / "nope.csv"), *CAMERA_ARGS, "--terrain-height-m", "0"], "nope.csv"),
    ]
    for args, expected in cases:
        result = runner.invoke(app, [*args, "--out", str(out)])
        assert result.exit_code == 2, (args, result.output)
        assert expected in result.output and "Traceback" not in result.output, result.output
        assert not out.exists()


def test_geojson_beside_the_csv_matches_it(moving, tmp_path):
    """Issue 19: OUT.geojson (RFC 7946: [lon, lat, h]) holds a Point per located frame with σ and
    the estimate's track; coordinates equal the exact truth to 1e-9° (filter none)."""
    import json

    path, truth = moving
    out = tmp_path / "fixes.csv"
    result = runner.invoke(app, ["geolocate", str(path), *CAMERA_ARGS, "--terrain-height-m", "400", "--filter", "none",
                                 "--out", str(out)])
    assert result.exit_code == 0, result.output
    collection = json.loads(out.with_suffix(".geojson").read_text())
    points = [f for f in collection["features"] if f["geometry"]["type"] == "Point"]
    lines = [f for f in collection["features"] if f["geometry"]["type"] == "LineString"]
    assert len(points) == len(truth) - 40 and len(lines) == 1  # 40 frames without a detection
    located = [k for k in range(len(truth)) if not 200 <= k < 240]
    for feature, k in zip(points, located):
        lon, lat, _ = feature["geometry"]["coordinates"]
        assert abs(lat - truth[k][0]) < 1e-9 and abs(lon - truth[k][1]) < 1e-9
        assert feature["properties"]["status"] == "measured" and feature["properties"]["sigma_north_m"] > 0
    assert len(lines[0]["geometry"]["coordinates"]) == len(points)


def test_geojson_sibling_that_is_an_input_is_refused(moving, tmp_path):
    path, _ = moving
    telemetry = tmp_path / "t.geojson"
    telemetry.write_bytes(path.read_bytes())
    result = runner.invoke(app, ["geolocate", str(telemetry), *CAMERA_ARGS, "--terrain-height-m", "400",
                                 "--out", str(tmp_path / "t.csv")])
    assert result.exit_code == 2 and "would overwrite the input" in result.stderr
    assert not (tmp_path / "t.csv").exists()
