"""Paths and the errors of a UAV to them (THESIS §3).

Every path answers `errors(north, east, ground_north, ground_east) -> PathErrors` (`fwguide.messages`)
on arrays (N,),
`sample()` for plots, and `min_radius_m` for feasibility checks.
"""

from fwguide.paths.line import LinePath
from fwguide.paths.orbit import OrbitPath

__all__ = ["LinePath", "OrbitPath"]
