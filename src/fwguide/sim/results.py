"""Results of one run: the flat metrics object, the trajectory table and the run's plot."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from fwguide.atomic import write_atomic, write_json_atomic
from fwguide.figures import draw
from fwguide.sim.engine import SimulationResult, Trace

if TYPE_CHECKING:
    from fwguide.maps import GeoOrigin

ANGLE_FIELDS = {"heading_rad": "heading_deg", "course_rad": "course_deg", "bank_rad": "bank_deg",
                "bank_cmd_rad": "bank_cmd_deg", "course_error_rad": "course_error_deg"}
TRAJECTORY_COLUMNS = ("time_s", "north_m", "east_m", "altitude_m", "heading_deg", "course_deg", "bank_deg",
                      "bank_cmd_deg", "cross_track_m", "course_error_deg", "ground_speed_mps", "airspeed_mps")


class PlottablePath(Protocol):
    """A path the run's plot and maps can draw: points of it near the UAV's positions."""

    def sample(self, north_m: np.ndarray, east_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


def _recorded(result: SimulationResult) -> Trace:
    if result.trace is None:
        raise ValueError("the run has no recorded trace (simulate(..., record=False))")
    return result.trace


def trajectory_table(result: SimulationResult, uav: int = 0, origin: GeoOrigin | None = None) -> pa.Table:
    """One UAV's recorded trace, degrees at this edge; with a GeoOrigin also latitude_deg,
    longitude_deg and height_ellipsoid_m (WGS-84, `maps.GeoOrigin.geodetic`)."""
    trace = _recorded(result)
    columns: dict[str, np.ndarray] = {"time_s": trace.time_s}
    for name, values in trace.fields.items():
        column = values[:, uav]
        if name in ANGLE_FIELDS:
            columns[ANGLE_FIELDS[name]] = np.degrees(column)
        else:
            columns[name] = column
    table = {name: columns[name] for name in TRAJECTORY_COLUMNS}
    if origin is not None:
        table["latitude_deg"], table["longitude_deg"], table["height_ellipsoid_m"] = origin.geodetic(
            columns["north_m"], columns["east_m"], columns["altitude_m"])
    return pa.table(table)


def metrics_of(result: SimulationResult, uav: int = 0) -> dict[str, float | None]:
    return {name: float(values[uav]) for name, values in result.metrics.items()}


def write_run(out_dir: Path, metrics: dict[str, Any], result: SimulationResult, path: PlottablePath, title: str,
              origin: GeoOrigin | None = None) -> list[Path]:
    """metrics.json, trajectory.parquet and trajectory.png, each written atomically; with a
    GeoOrigin also trajectory.geojson and trajectory.kml (the UAV's track and the path)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [
        write_json_atomic(out_dir / "metrics.json", metrics),
        write_atomic(out_dir / "trajectory.parquet", lambda tmp: pq.write_table(trajectory_table(result, 0, origin),
                                                                                tmp)),
        write_atomic(out_dir / "trajectory.png", lambda tmp: plot_run(result, path, title, tmp)),
    ]
    if origin is not None:
        from fwguide.maps import Track, write_maps

        trace = _recorded(result)
        north, east = trace.column("north_m", 0), trace.column("east_m", 0)
        altitude = trace.column("altitude_m", 0)
        path_north, path_east = path.sample(north, east)
        tracks = [Track("UAV", "uav", north, east, altitude),
                  Track("path", "path", path_north, path_east, np.full(np.shape(path_north), float(altitude[0])))]
        written += write_maps(out_dir, origin, tracks, title)
    return written


def plot_run(result: SimulationResult, path: PlottablePath, title: str, target: Path) -> None:
    """Ground track with the path; cross-track and bank against time (`figures.run_figure`, drawn
    by the command's figure helper if it started one)."""
    trace = _recorded(result)
    north, east = trace.column("north_m", 0), trace.column("east_m", 0)
    path_north, path_east = path.sample(north, east)
    draw("run", {"title": title, "time_s": trace.time_s, "north_m": north, "east_m": east, "path_north_m": path_north,
                 "path_east_m": path_east, "reference_north_m": trace.column("reference_north_m", 0),
                 "reference_east_m": trace.column("reference_east_m", 0),
                 "cross_track_m": trace.column("cross_track_m", 0),
                 "bank_cmd_deg": np.degrees(trace.column("bank_cmd_rad", 0)),
                 "bank_deg": np.degrees(trace.column("bank_rad", 0)), "airspeed_mps": trace.column("airspeed_mps", 0)},
         target)
