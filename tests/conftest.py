import math

import numpy as np
import pytest

from fwguide.plants import KinematicPlant

G = 9.80665


@pytest.fixture
def plant():
    return KinematicPlant(airspeed_mps=20.0, bank_limit_rad=math.radians(30.0))


def to_toml(tables: dict) -> str:
    """A tiny TOML writer for tests (tables of scalars, strings and lists; top-level scalars too)."""

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int):
            return str(v)
        if isinstance(v, float):
            if math.isnan(v):
                return "nan"
            if math.isinf(v):
                return "inf" if v > 0 else "-inf"
            return repr(v)
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise TypeError(v)

    lines = [f'"{k}" = {value(v)}' for k, v in tables.items() if not isinstance(v, dict)]
    for name, table in tables.items():
        if isinstance(table, dict):
            lines.append(f'["{name}"]')
            lines.extend(f'"{k}" = {value(v)}' for k, v in table.items())
    return "\n".join(lines) + "\n"


def finite(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)
