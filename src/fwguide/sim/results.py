"""Results of one run: the flat metrics object, the trajectory table and the run's plot."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from fwguide.atomic import write_atomic, write_json_atomic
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
    """Ground track with the path; cross-track and bank against time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    trace = _recorded(result)
    time_s = trace.time_s
    north, east = trace.column("north_m", 0), trace.column("east_m", 0)
    fig = plt.figure(figsize=(11, 6.5))
    # Fixed margins: the constrained layout took half of the plot's 0.5 s (`fwguide run`'s start).
    grid = fig.add_gridspec(2, 2, width_ratios=[1.1, 1.0], left=0.07, right=0.93, bottom=0.08, top=0.95, wspace=0.22,
                            hspace=0.18)
    track = fig.add_subplot(grid[:, 0])
    path_north, path_east = path.sample(north, east)
    track.plot(path_east, path_north, "k--", lw=1, label="path")
    track.plot(east, north, "C0", lw=1.5, label="UAV")
    track.plot(east[0], north[0], "C0o", label="start")
    reference_north = trace.column("reference_north_m", 0)
    if np.any(np.isfinite(reference_north)):
        reference_east = trace.column("reference_east_m", 0)
        track.plot(reference_east, reference_north, color="C3", lw=0.8, alpha=0.6, label="reference point")
        track.plot(reference_east[-1], reference_north[-1], "C3s", ms=5)
    track.set_xlabel("east [m]")
    track.set_ylabel("north [m]")
    track.set_aspect("equal", adjustable="datalim")
    track.legend(loc="best")
    track.set_title(title)
    cross = fig.add_subplot(grid[0, 1])
    cross.plot(time_s, trace.column("cross_track_m", 0), "C0")
    cross.axhline(0.0, color="k", lw=0.5)
    cross.set_ylabel("cross-track [m]")
    cross.grid(alpha=0.3)
    bank = fig.add_subplot(grid[1, 1], sharex=cross)
    bank.plot(time_s, np.degrees(trace.column("bank_cmd_rad", 0)), "C1", lw=1, label="command")
    bank.plot(time_s, np.degrees(trace.column("bank_rad", 0)), "C0", lw=1, label="bank")
    bank.set_xlabel("time [s]")
    bank.set_ylabel("bank [deg]")
    bank.legend(loc="best")
    bank.grid(alpha=0.3)
    plot_airspeed_if_varying(bank, time_s, trace.column("airspeed_mps", 0))
    fig.savefig(target, format="png", dpi=110)
    plt.close(fig)


def plot_airspeed_if_varying(axes: Any, time_s: np.ndarray, airspeed_mps: np.ndarray) -> None:
    """The airspeed on a second y-axis of `axes`, when it varies (an airspeed range is flown)."""
    finite = airspeed_mps[np.isfinite(airspeed_mps)]
    if finite.size == 0 or float(np.ptp(finite)) <= 1e-9:
        return
    speed = axes.twinx()
    speed.plot(time_s, airspeed_mps, "C2", lw=1)
    speed.set_ylabel("airspeed [m/s]", color="C2")
