"""The scenarios `fwguide reproduce` flies, kept once as package data (examples/ links to them).

`load(name)` reads one by file name, validated like any scenario file.
"""

from __future__ import annotations

from importlib.resources import files
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fwguide.scenario import Scenario


def load(name: str) -> Scenario:
    """The packaged scenario `name` (e.g. "track_auto_convoy.toml")."""
    from fwguide.scenario import parse_scenario_text

    return parse_scenario_text((files(__name__) / name).read_text(encoding="utf-8"), f"fwguide/scenarios/{name}")
