"""The ranges a scenario's numbers must fit (issue 16): wide enough for any fixed-wing UAV and
ground target, narrow enough that nothing overflows, allocates without bound or runs for hours.
README's scenario table lists them; anything outside is a one-line error naming the key."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field


class ScenarioError(ValueError):
    """A scenario that cannot be flown; the message is one line, fit for a CLI."""


def one_line(message: str) -> str:
    """`message` on one line (whitespace runs, newlines included, become one space)."""
    return " ".join(message.split())


class Table(BaseModel):
    """A scenario table: unknown keys refused, values strict (a string is never a number) and finite."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


MAX_POSITION_M = 1e7
"""|north|, |east| of any position: 10 000 km (beyond it the flat-earth frame means nothing)."""
MAX_AIRSPEED_MPS = 300.0
MAX_SPEED_MPS = 300.0
"""A ground target's speed."""
MAX_WIND_MPS = 100.0
MIN_RADIUS_M = 1.0
MIN_BANK_LIMIT_DEG, MAX_BANK_LIMIT_DEG = 1.0, 80.0
MAX_LEG_M = 1e6
"""A spline, waypoint or route leg: 1000 km."""

Position = Annotated[float, Field(ge=-MAX_POSITION_M, le=MAX_POSITION_M)]
Radius = Annotated[float, Field(ge=MIN_RADIUS_M, le=MAX_POSITION_M)]
Speed = Annotated[float, Field(ge=0.0, le=MAX_SPEED_MPS)]
WindComponent = Annotated[float, Field(ge=-MAX_WIND_MPS, le=MAX_WIND_MPS)]
Point = Annotated[list[Position], Field(min_length=2, max_length=2)]


def check_legs(points: Sequence[Sequence[float]], closed: bool, what: str) -> None:
    """Every leg between consecutive points (and the closing one) at most MAX_LEG_M (coincident
    points are the path constructions' own error)."""
    pairs = list(zip(points, points[1:])) + ([(points[-1], points[0])] if closed and len(points) > 2 else [])
    for index, (a, b) in enumerate(pairs):
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        if length > MAX_LEG_M:
            raise ValueError(f"{what}: leg {index + 1} is {length:.4g} m long; at most {MAX_LEG_M:g} m allowed")


def check_wind(north_mps: float, east_mps: float) -> None:
    speed = math.hypot(north_mps, east_mps)
    if speed > MAX_WIND_MPS:
        raise ValueError(f"wind speed {speed:.4g} m/s; at most {MAX_WIND_MPS:g} m/s allowed")
