"""Issue 17's reference check: every example (and the sweep example) flown now matches the metrics
recorded on the code before the restructuring (tests/reference/metrics.json, built by
tests/reference_metrics.py), within 1e-9 relative + 1e-9 absolute and event times within one
guidance step; `reproduce --quick` is checked in test_reproduce.py."""

from __future__ import annotations

import json

import pytest

from reference_metrics import EXAMPLES, REFERENCE, compare, example_metrics, sweep_metrics

DATA = json.loads(REFERENCE.read_text(encoding="utf-8"))


def test_the_reference_covers_every_example():
    assert sorted(DATA["examples"]) == sorted(p.name for p in EXAMPLES.glob("*.toml"))
    assert sorted(DATA["sweeps"]) == sorted(p.name for p in (EXAMPLES / "sweeps").glob("*.toml"))
    assert DATA["reproduce_quick"] and all(isinstance(e["reason"], str) and e["reason"] for e in DATA["exceptions"])


@pytest.mark.parametrize("name", sorted(DATA["examples"]))
def test_example_matches_the_reference(name):
    assert compare(DATA["examples"][name], example_metrics(EXAMPLES / name), name) == []


@pytest.mark.parametrize("name", sorted(DATA["sweeps"]))
def test_sweep_example_matches_the_reference(name):
    assert compare(DATA["sweeps"][name], sweep_metrics(EXAMPLES / "sweeps" / name), name) == []


def test_the_comparison_sees_a_change_beyond_the_tolerance():
    reference = {"dt_s": 0.05, "reach_time_s": 10.0, "rms_cross_track_m": 2.0, "law": "l1", "warnings": ["a"]}
    same = dict(reference, reach_time_s=10.05, rms_cross_track_m=2.0 + 2e-9)
    assert compare(reference, same) == []
    assert compare(reference, dict(reference, reach_time_s=10.11)) == [".reach_time_s: 10.11 against 10.0"]
    assert compare(reference, dict(reference, rms_cross_track_m=2.00001)) != []
    assert compare(reference, dict(reference, law="npfg")) != []
    assert compare(reference, dict(reference, warnings=[])) != []
    assert compare(reference, {k: v for k, v in reference.items() if k != "law"}) == [".law: missing"]
