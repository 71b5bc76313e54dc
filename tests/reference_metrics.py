"""The reference check of issue 17: every metric of every example scenario and of `reproduce
--quick`, computed on the code before the restructuring, kept in tests/reference/metrics.json.

    .venv/bin/python tests/reference_metrics.py      # (re)writes tests/reference/metrics.json

Rebuild it only on purpose: a restructuring must match it (`compare`), and an intentional change
of a number is listed in the file's "exceptions" with its reason, not hidden by a rebuild.
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
REFERENCE = Path(__file__).resolve().parent / "reference" / "metrics.json"
RELATIVE, ABSOLUTE = 1e-9, 1e-9
"""|x − ref| ≤ RELATIVE·|ref| + ABSOLUTE, in the metric's unit."""
EVENT_KEYS = ("reach_time_s", "capture_time_s", "reacquisition_time_s")
"""Event times: within one guidance step of the reference."""


def example_metrics(path: Path) -> dict[str, Any]:
    """The metrics.json content `fwguide run` writes for one example, and its guidance step."""
    from fwguide.experiments.runs.single import fly
    from fwguide.experiments.runs.track import fly_tracking
    from fwguide.build import guidance_step_s
    from fwguide.scenario import load_scenario

    scenario = load_scenario(path)
    metrics = fly_tracking(scenario).metrics if scenario.is_tracking else fly(scenario).metrics
    return {"dt_s": guidance_step_s(scenario), "metrics": plain(metrics)}


def sweep_metrics(path: Path) -> dict[str, Any]:
    """Every run's metrics of a sweep example, in run order."""
    import pyarrow.parquet as pq

    from fwguide.experiments.batch.sweep import run_sweep
    from fwguide.experiments.batch.sweep_spec import load_sweep

    with tempfile.TemporaryDirectory() as tmp:
        outcome = run_sweep(load_sweep(path), Path(tmp) / "out", workers=1)
        table = pq.read_table(outcome.results).to_pydict()
    names = sorted(table)
    return {"runs": [plain({name: table[name][i] for name in names}) for i in range(len(table[names[0]]))]}


def reproduce_metrics() -> dict[str, Any]:
    """`reproduce --quick`'s claims (verdicts and evidence) by claim id."""
    from fwguide.experiments.report.reproduce import reproduce

    with tempfile.TemporaryDirectory() as tmp:
        _, claims = reproduce(Path(tmp), quick=True, fresh=True)
    return {c["id"]: plain({"verdict": c["verdict"], "evidence": c["evidence"]}) for c in claims}


def build() -> dict[str, Any]:
    from fwguide import __version__

    examples = {p.name: example_metrics(p) for p in sorted(EXAMPLES.glob("*.toml"))}
    sweeps = {p.name: sweep_metrics(p) for p in sorted((EXAMPLES / "sweeps").glob("*.toml"))}
    return {"built_with": __version__, "tolerance": {"relative": RELATIVE, "absolute": ABSOLUTE,
                                                      "events_within_one_dt": list(EVENT_KEYS)},
            "examples": examples, "sweeps": sweeps, "reproduce_quick": reproduce_metrics(), "exceptions": []}


def plain(value: Any) -> Any:
    """JSON-ready: numpy scalars to floats, non-finite numbers to their names."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if hasattr(value, "item") and callable(value.item):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    return value


def compare(reference: Any, value: Any, where: str = "", dt_s: float | None = None) -> list[str]:
    """Differences beyond the tolerance, one line each (empty: they match)."""
    if isinstance(reference, dict):
        if not isinstance(value, dict):
            return [f"{where}: {value!r} is not a table"]
        lines = [f"{where}.{k}: missing" for k in reference if k not in value]
        lines += [f"{where}.{k}: new" for k in value if k not in reference]
        step = reference.get("dt_s", dt_s) if isinstance(reference.get("dt_s"), float) else dt_s
        for key in reference:
            if key in value:
                lines += compare(reference[key], value[key], f"{where}.{key}", step)
        return lines
    if isinstance(reference, list):
        if not isinstance(value, list) or len(value) != len(reference):
            return [f"{where}: {len(value) if isinstance(value, list) else value!r} items against {len(reference)}"]
        return [line for i, (r, v) in enumerate(zip(reference, value)) for line in compare(r, v, f"{where}[{i}]", dt_s)]
    if isinstance(reference, (int, float)) and not isinstance(reference, bool) and \
            isinstance(value, (int, float)) and not isinstance(value, bool):
        allowed = RELATIVE * abs(reference) + ABSOLUTE
        if dt_s is not None and where.rsplit(".", 1)[-1] in EVENT_KEYS:
            allowed = max(allowed, dt_s * (1.0 + 1e-9))
        return [] if abs(value - reference) <= allowed else [f"{where}: {value!r} against {reference!r}"]
    return [] if value == reference else [f"{where}: {value!r} against {reference!r}"]


if __name__ == "__main__":
    # `python tests/reference_metrics.py NAME.toml ...` adds those examples: a new example whole,
    # and of one already recorded only its new keys (its recorded numbers stay as they were).
    if sys.argv[1:]:
        data = json.loads(REFERENCE.read_text(encoding="utf-8"))
        for name in sys.argv[1:]:
            fresh = example_metrics(EXAMPLES / name)
            old = data["examples"].get(name)
            if old is not None:
                fresh["metrics"] = {**fresh["metrics"], **old["metrics"]}
                fresh = {**fresh, **{k: v for k, v in old.items() if k != "metrics"}}
            data["examples"][name] = fresh
    else:
        data = build()
    REFERENCE.parent.mkdir(parents=True, exist_ok=True)
    temporary = REFERENCE.with_suffix(".json.tmp")
    temporary.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    temporary.replace(REFERENCE)
    print(f"wrote {REFERENCE.relative_to(ROOT)} ({len(data['examples'])} examples, "
          f"{sum(len(s['runs']) for s in data['sweeps'].values())} sweep runs, {len(data['reproduce_quick'])} claims)",
          file=sys.stderr)
