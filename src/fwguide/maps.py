"""Runs on a map: local NED metres to WGS-84 through a scenario's geographic origin, and the
GeoJSON (RFC 7946) and KML files a GIS or Google Earth opens (issue 19).

Heights are ellipsoidal (WGS-84), as pymap3d and the DEM code use them: a UAV at `altitude_m`
above the origin is at origin_height_m + altitude_m on the ellipsoid's normal through the origin's
tangent plane (exactly: pymap3d.ned2geodetic of (north, east, −altitude)). GeoJSON: a
FeatureCollection of LineStrings with [longitude, latitude, height] positions (RFC 7946 order, no
"crs" member; WGS-84 is implied). KML: simplekml — maintained, pure Python, no GDAL/lxml
dependency, and it writes the <LineString> with absolute altitude that Google Earth draws in the
air (fastkml needs lxml/pygeoif and is built for reading as much as for writing).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class GeoOrigin:
    """The geodetic point of the local frame's origin (degrees; height on the WGS-84 ellipsoid, m)."""

    lat_deg: float
    lon_deg: float
    height_m: float = 0.0

    def geodetic(self, north_m: ArrayLike, east_m: ArrayLike,
                 up_m: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(latitude_deg, longitude_deg, height_ellipsoid_m) of local points."""
        import pymap3d

        lat, lon, height = pymap3d.ned2geodetic(np.asarray(north_m, dtype=float), np.asarray(east_m, dtype=float),
                                                -np.asarray(up_m, dtype=float), self.lat_deg, self.lon_deg,
                                                self.height_m)
        return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float), np.asarray(height, dtype=float)

    def local(self, lat_deg: ArrayLike, lon_deg: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(north_m, east_m) of geodetic points taken at the origin's height: the horizontal
        position of a mission's waypoints, whatever their altitude."""
        import pymap3d

        north, east, _ = pymap3d.geodetic2ned(np.asarray(lat_deg, dtype=float), np.asarray(lon_deg, dtype=float),
                                              self.height_m, self.lat_deg, self.lon_deg, self.height_m)
        return np.asarray(north, dtype=float), np.asarray(east, dtype=float)

    def from_local(self, north_m: ArrayLike, east_m: ArrayLike, iterations: int = 16) -> tuple[np.ndarray, np.ndarray]:
        """(lat_deg, lon_deg) whose `local` is (north_m, east_m), to rounding: the tangent plane's
        point dropped to the origin's height (ned2geodetic's point lies above it, by up to metres
        at tens of km), refined by fixed-point iteration on the residual in metres (16 iterations:
        within 1e-9 m to 1000 km from the origin, measured)."""
        import pymap3d

        target_n, target_e = np.asarray(north_m, dtype=float), np.asarray(east_m, dtype=float)
        guess_n, guess_e = target_n.copy(), target_e.copy()
        lat = lon = np.zeros_like(target_n)
        for _ in range(iterations):
            lat, lon, _ = pymap3d.ned2geodetic(guess_n, guess_e, 0.0, self.lat_deg, self.lon_deg, self.height_m)
            got_n, got_e = self.local(lat, lon)
            guess_n, guess_e = guess_n + (target_n - got_n), guess_e + (target_e - got_e)
        return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)


@dataclass(frozen=True)
class Track:
    """A named polyline in local metres (north, east, up)."""

    name: str
    kind: str  # "uav", "path", "target", "estimate"
    north_m: np.ndarray
    east_m: np.ndarray
    up_m: np.ndarray


def _finite_positions(origin: GeoOrigin, track: Track) -> list[list[float]]:
    north, east, up = (np.broadcast_to(np.asarray(v, dtype=float), np.shape(track.north_m))
                       for v in (track.north_m, track.east_m, track.up_m))
    keep = np.isfinite(north) & np.isfinite(east) & np.isfinite(up)
    lat, lon, height = origin.geodetic(north[keep], east[keep], up[keep])
    return [[float(a), float(b), float(c)] for a, b, c in zip(np.atleast_1d(lon), np.atleast_1d(lat),
                                                               np.atleast_1d(height))]


def geodetic_lines(origin: GeoOrigin, tracks: list[Track]) -> list[tuple[Track, list[list[float]]]]:
    """Each track with its [lon, lat, h] positions, converted once for both files; tracks of
    fewer than 2 finite points are left out (a LineString needs two positions)."""
    lines = [(track, _finite_positions(origin, track)) for track in tracks]
    return [(track, positions) for track, positions in lines if len(positions) >= 2]


def geojson(lines: list[tuple[Track, list[list[float]]]]) -> dict[str, Any]:
    """A FeatureCollection with one LineString per track of `geodetic_lines`."""
    features = [{"type": "Feature", "geometry": {"type": "LineString", "coordinates": positions},
                 "properties": {"name": track.name, "kind": track.kind}} for track, positions in lines]
    return {"type": "FeatureCollection", "features": features}


def write_geojson(target: Path, lines: list[tuple[Track, list[list[float]]]]) -> None:
    target.write_text(json.dumps(geojson(lines), allow_nan=False) + "\n", encoding="utf-8")


def write_kml(target: Path, lines: list[tuple[Track, list[list[float]]]], title: str) -> None:
    import simplekml

    colours = {"uav": simplekml.Color.red, "path": simplekml.Color.white, "target": simplekml.Color.yellow,
               "estimate": simplekml.Color.cyan}
    document = simplekml.Kml(name=title)
    for track, positions in lines:
        line = document.newlinestring(name=track.name, coords=[tuple(p) for p in positions])
        line.altitudemode = simplekml.AltitudeMode.absolute
        line.style.linestyle.color = colours.get(track.kind, simplekml.Color.red)
        line.style.linestyle.width = 3
    document.save(str(target))


def write_maps(out_dir: Path, origin: GeoOrigin, tracks: list[Track], title: str) -> list[Path]:
    """trajectory.geojson and trajectory.kml in `out_dir`, each atomically (the KML needs the
    `maps` extra, simplekml; without it only the GeoJSON is written)."""
    import importlib.util

    from fwguide.atomic import write_atomic

    lines = geodetic_lines(origin, tracks)
    written = [write_atomic(out_dir / "trajectory.geojson", lambda tmp: write_geojson(tmp, lines))]
    if importlib.util.find_spec("simplekml") is not None:
        written.append(write_atomic(out_dir / "trajectory.kml", lambda tmp: write_kml(tmp, lines, title)))
    return written
