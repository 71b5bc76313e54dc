"""Runs on a map (issue 19): a scenario with a geographic origin writes WGS-84 columns, GeoJSON
(RFC 7946) and KML; both parse back to pymap3d's coordinates within 1e-9°."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pymap3d
import pytest
from typer.testing import CliRunner

from conftest import to_toml
from fwguide.cli import app
from test_scenario import LINE, with_changes

runner = CliRunner()
ROOT = Path(__file__).parents[1]
ORIGIN = {"origin_lat_deg": 46.5, "origin_lon_deg": 6.6, "origin_height_m": 420.0}


def fly(tmp_path, data):
    scenario = tmp_path / "s.toml"
    scenario.write_text(to_toml(data))
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(scenario), "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


def expected(table):
    lat, lon, h = pymap3d.ned2geodetic(table["north_m"], table["east_m"], -table["altitude_m"], 46.5, 6.6, 420.0)
    return np.asarray(lat), np.asarray(lon), np.asarray(h)


def test_path_run_with_origin_writes_columns_geojson_and_kml(tmp_path):
    out = fly(tmp_path, with_changes(LINE, "simulation", duration_s=20.0, **ORIGIN))
    table = pq.read_table(out / "trajectory.parquet").to_pydict()
    table = {k: np.asarray(v) for k, v in table.items() if k in ("north_m", "east_m", "altitude_m", "latitude_deg",
                                                                 "longitude_deg", "height_ellipsoid_m")}
    lat, lon, h = expected(table)
    assert np.max(np.abs(table["latitude_deg"] - lat)) < 1e-12 and np.max(np.abs(table["longitude_deg"] - lon)) < 1e-12
    assert np.allclose(table["height_ellipsoid_m"], h, atol=1e-6)
    assert abs(table["latitude_deg"][0] - 46.5) < 0.01 and abs(table["height_ellipsoid_m"][0] - 520.0) < 0.1

    collection = json.loads((out / "trajectory.geojson").read_text())
    assert collection["type"] == "FeatureCollection" and "crs" not in collection
    kinds = {f["properties"]["kind"]: f for f in collection["features"]}
    assert set(kinds) == {"uav", "path"}
    uav = np.asarray(kinds["uav"]["geometry"]["coordinates"])
    assert kinds["uav"]["geometry"]["type"] == "LineString"
    assert np.max(np.abs(uav[:, 0] - lon)) < 1e-9 and np.max(np.abs(uav[:, 1] - lat)) < 1e-9  # lon, lat order

    root = ElementTree.parse(out / "trajectory.kml").getroot()
    lines = [e for e in root.iter() if e.tag.endswith("LineString")]
    assert len(lines) == 2
    text = next(e for e in lines[0].iter() if e.tag.endswith("coordinates")).text
    points = np.array([[float(x) for x in p.split(",")] for p in text.split()])
    assert points.shape == uav.shape
    assert np.max(np.abs(points[:, 0] - lon)) < 1e-9 and np.max(np.abs(points[:, 1] - lat)) < 1e-9
    assert any(e.text == "absolute" for e in lines[0].iter() if e.tag.endswith("altitudeMode"))


def test_tracking_run_with_origin_has_the_target_track(tmp_path):
    data = {"simulation": {"duration_s": 20.0, "dt_s": 0.05, **ORIGIN},
            "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": -300.0, "east_m": 0.0,
                    "heading_deg": 0.0},
            "target": {"motion": "constant-velocity", "speed_mps": 5.0}, "tracking": {"standoff_m": 200.0}}
    out = fly(tmp_path, data)
    collection = json.loads((out / "trajectory.geojson").read_text())
    kinds = {f["properties"]["kind"]: f for f in collection["features"]}
    assert {"uav", "target"} <= set(kinds)
    table = pq.read_table(out / "trajectory.parquet").to_pydict()
    lat, lon, _ = pymap3d.ned2geodetic(np.asarray(table["target_north_m"]), np.asarray(table["target_east_m"]),
                                       0.0, 46.5, 6.6, 420.0)
    target = np.asarray(kinds["target"]["geometry"]["coordinates"])
    assert np.max(np.abs(target[:, 0] - lon)) < 1e-9 and np.max(np.abs(target[:, 1] - lat)) < 1e-9
    assert np.allclose(target[:, 2], 420.0, atol=1e-6)


def test_without_origin_no_map_and_no_columns(tmp_path):
    out = fly(tmp_path, with_changes(LINE, "simulation", duration_s=5.0))
    assert not (out / "trajectory.geojson").exists() and not (out / "trajectory.kml").exists()
    assert "latitude_deg" not in pq.read_table(out / "trajectory.parquet").column_names


@pytest.mark.parametrize("changes, words", [({"origin_lat_deg": 46.5}, "give both"),
                                             ({"origin_lat_deg": 95.0, "origin_lon_deg": 6.0}, "origin_lat_deg"),
                                             ({"origin_height_m": 10.0}, "needs origin_lat_deg")])
def test_origin_errors(tmp_path, changes, words):
    scenario = tmp_path / "s.toml"
    scenario.write_text(to_toml(with_changes(LINE, "simulation", duration_s=5.0, **changes)))
    result = runner.invoke(app, ["run", str(scenario), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and words in result.stderr and not (tmp_path / "o").exists()


def test_jsbsim_uses_the_origin_and_keeps_47_8_without_one():
    """Without an origin JSBSim keeps its (47°, 8°) (its measured results stay as they are); with
    one it starts the aircraft there."""
    from fwguide.build import build_plant
    from fwguide.scenario import parse_scenario_text

    base = (ROOT / "examples" / "jsbsim_c172x_line.toml").read_text()
    assert build_plant(parse_scenario_text(base)).origin_deg == (47.0, 8.0)
    placed = base.replace("[simulation]", "[simulation]\norigin_lat_deg = -33.9\norigin_lon_deg = 151.2", 1)
    plant = build_plant(parse_scenario_text(placed))
    assert plant.origin_deg == (-33.9, 151.2)
    state = plant.initial_state(np.array([100.0]), np.array([-50.0]), np.array([0.0]))
    # The state is read back from JSBSim's own geodetic position through the origin.
    assert abs(float(state.north_m[0]) - 100.0) < 0.01 and abs(float(state.east_m[0]) + 50.0) < 0.01
