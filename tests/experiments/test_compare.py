"""`fwguide compare` flies its laws as the UAVs of one engine call where the plant allows, with the
numbers each law gives flown alone."""

from __future__ import annotations

import math

import pytest

from fwguide.experiments.runs import compare as compare_module
from fwguide.experiments.runs.compare import compare
from fwguide.experiments.runs.single import fly, law_for
from fwguide.guidance import LAWS
from fwguide.scenario import scenario_from_mapping

BASE = {
    "simulation": {"duration_s": 60.0, "dt_s": 0.02},
    "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": -50.0, "east_m": 170.0, "heading_deg": 60.0},
    "wind": {"north_mps": 2.0, "east_mps": -3.0},
    "path": {"type": "orbit", "north_m": 0.0, "east_m": 0.0, "radius_m": 150.0, "direction": "cw"},
    "guidance": {"law": "l1", "period_s": 15.0},
}


def _close(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-9 * abs(b) + 1e-9
    return a == b


@pytest.mark.parametrize("path", [BASE["path"], {"type": "line", "north_m": 0.0, "east_m": 0.0, "course_deg": 30.0}])
def test_laws_side_by_side_fly_as_each_alone(monkeypatch, path):
    scenario = scenario_from_mapping({**BASE, "path": path})
    calls = []
    original = compare_module._fly_side_by_side
    monkeypatch.setattr(compare_module, "_fly_side_by_side", lambda s, laws: calls.append(len(laws)) or original(s, laws))
    runs = compare(scenario, list(LAWS))
    assert calls == [len(LAWS)]  # one engine call for the eleven laws
    assert [run.metrics["law"] for run in runs] == list(LAWS)
    for name, run in zip(LAWS, runs):
        alone = fly(scenario, law_for(scenario, name)).metrics
        different = [k for k in alone if not _close(run.metrics[k], alone[k])]
        assert different == [], (name, {k: (run.metrics[k], alone[k]) for k in different})
        assert run.result.trace is not None and run.result.trace.column("north_m", run.uav).size > 0


def test_with_gusts_each_law_flies_alone():
    scenario = scenario_from_mapping({**BASE, "wind": {"north_mps": 2.0, "east_mps": -3.0, "turbulence": "light"}})
    runs = compare(scenario, ["smc-dubins", "l1"])
    assert [run.uav for run in runs] == [0, 0]  # every law its own call (its own gust streams)
