"""`fwguide run`: fly one UAV through a scenario and report its metrics."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from fwguide.frames import min_turn_radius
from fwguide.scenario import Scenario, build_setup
from fwguide.sim.engine import SimulationResult, simulate
from fwguide.sim.results import metrics_of, write_run


@dataclass(frozen=True)
class SingleRun:
    metrics: dict
    result: SimulationResult
    path: object
    warnings: tuple[str, ...]


def fly(scenario: Scenario) -> SingleRun:
    setup = build_setup(scenario, count=1)
    result = simulate(
        setup.plant, setup.path, setup.law, setup.initial_state,
        duration_s=setup.duration_s, dt_s=setup.dt_s, record_every=setup.record_every,
        reach_band_m=setup.reach_band_m,
    )
    metrics = {
        "law": setup.law.name,
        "path_type": scenario.path.type,
        "min_turn_radius_m": float(min_turn_radius(setup.plant.airspeed_mps, setup.plant.bank_limit_rad)),
        "reach_band_m": setup.reach_band_m,
        "duration_s": result.steps * setup.dt_s,
        "dt_s": setup.dt_s,
        **metrics_of(result),
        "warnings": list(setup.warnings),
    }
    return SingleRun(metrics, result, setup.path, setup.warnings)


def run_to(scenario: Scenario, out_dir: Path) -> tuple[SingleRun, list[Path]]:
    run = fly(scenario)
    title = f"{run.metrics['law']} on {run.metrics['path_type']}"
    return run, write_run(out_dir, run.metrics, run.result, run.path, title)
