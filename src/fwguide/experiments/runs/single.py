"""`fwguide run`: fly one UAV through a scenario and report its metrics (also the building block
of `fwguide compare`)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from fwguide.frames import min_turn_radius
from fwguide.guidance import GuidanceLaw, make_law
from fwguide.guidance.law_set import LawSet
from fwguide.paths import LinePath, OrbitPath
from fwguide.paths.curve import SampledCurve
from fwguide.paths.route import RoutePath
from fwguide.paths.error_frames import SerretFrenetFrame
from fwguide.build import FlightSetup, build_law, build_setup, fly_setup, inner_loop_time_constant, law_airspeeds
from fwguide.scenario import Scenario, scenario_origin
from fwguide.sim.engine import Plant, SimulationResult
from fwguide.sim.limit import limit_metrics
from fwguide.sim.results import metrics_of, write_run


@dataclass(frozen=True)
class SingleRun:
    metrics: dict
    result: SimulationResult
    path: LinePath | OrbitPath | SampledCurve | RoutePath | SerretFrenetFrame  # a path, or a frame around one
    warnings: tuple[str, ...]
    uav: int = 0
    """Which UAV of `result` this run is (`compare` flies its laws as the UAVs of one call)."""


def limit_applies(scenario: Scenario) -> bool:
    """The time-optimal limit is defined for line paths in still air."""
    assert scenario.path is not None  # a path-following scenario (tracking scenarios have no [path])
    wind = scenario.wind
    return scenario.path.type == "line" and wind.north_mps == 0.0 and wind.east_mps == 0.0 and wind.turbulence == "none"


def _at(value: ArrayLike, uav: int) -> float:
    array = np.atleast_1d(np.asarray(value, dtype=float))
    return float(array[uav] if array.size > 1 else array[0])


def run_metrics(scenario: Scenario, setup: FlightSetup, result: SimulationResult, uav: int = 0) -> dict:
    """The flat metrics object of UAV `uav` of a run; `setup` may be a batch of several
    scenarios (`sweep`), `scenario` is that UAV's own."""
    assert scenario.guidance is not None and scenario.path is not None  # a path-following scenario
    speed, bank_limit = _at(setup.plant.airspeed_mps, uav), _at(setup.plant.bank_limit_rad, uav)
    metrics: dict[str, Any] = {
        "law": (setup.law.law_of(uav) if isinstance(setup.law, LawSet) else setup.law).name,
        "plant": scenario.plant.type if scenario.plant.type == "kinematic" else f"jsbsim/{scenario.plant.aircraft}",
        "frame": scenario.guidance.frame,
        "path_type": scenario.path.type if scenario.path.type != "curve" else f"curve/{scenario.path.shape}",
        "min_turn_radius_m": float(min_turn_radius(speed, bank_limit)),
        "reach_band_m": setup.reach_band_m,
        "duration_s": result.steps * setup.dt_s,
        "dt_s": setup.dt_s,
        **metrics_of(result, uav),
    }
    applicable = limit_applies(scenario)
    start = setup.initial_state
    plant: Plant[Any] = setup.plant  # kinematic or JSBSim; `start` is of the state type it made
    kinematics = plant.kinematics(start)
    followed = setup.followed_path
    path = followed.path if isinstance(followed, SerretFrenetFrame) else followed  # the path inside a frame
    errors = path.errors(start.north_m, start.east_m, kinematics.ground_north_mps, kinematics.ground_east_mps)
    limits = limit_metrics(
        errors.cross_track_m[uav : uav + 1], errors.course_error_rad[uav : uav + 1],
        result.metrics["reach_time_s"][uav : uav + 1], speed_mps=speed,
        bank_limit_rad=bank_limit, reach_band_m=setup.reach_band_m, applicable=applicable,
    )
    metrics.update({name: float(values[0]) for name, values in limits.items()})
    if "mission_completed" in metrics:
        metrics["mission_completed"] = bool(metrics["mission_completed"])
    metrics["warnings"] = list(setup.warnings)
    return metrics


def with_frame(scenario: Scenario, frame: str) -> Scenario:
    """The scenario with [guidance] frame replaced."""
    assert scenario.guidance is not None  # a path-following scenario ([guidance] is required with [path])
    guidance = scenario.guidance.model_copy(update={"frame": frame})
    return scenario.model_copy(update={"guidance": guidance})


PLANTS = ("kinematic", "jsbsim")


def with_plant(scenario: Scenario, plant: str) -> Scenario:
    """The scenario on another plant. "kinematic" of a JSBSim scenario is the kinematic
    prediction: the bank loop's identified τ_φ, the law at the guidance rate. "jsbsim" needs a
    scenario that names its aircraft ([plant] type = "jsbsim")."""
    if plant not in PLANTS:
        raise ValueError(f"plant {plant!r}: allowed: {', '.join(PLANTS)}")
    if plant == scenario.plant.type:
        return scenario
    if plant == "jsbsim":
        raise ValueError("plant 'jsbsim' needs a scenario with [plant] type = \"jsbsim\" and its aircraft")
    from fwguide.build import guidance_step_s, inner_loop_time_constant
    from fwguide.scenario import PlantConfig

    uav = scenario.uav.model_copy(update={"roll_time_constant_s": inner_loop_time_constant(scenario)})
    simulation = scenario.simulation.model_copy(update={"dt_s": guidance_step_s(scenario)})
    return scenario.model_copy(update={"plant": PlantConfig(), "uav": uav, "simulation": simulation})


def law_for(scenario: Scenario, name: str) -> GuidanceLaw:
    """The scenario's own law (with its keys) if it is `name`, else `name` with its defaults
    (and the plant's τ_φ where the law models the inner loop)."""
    assert scenario.guidance is not None  # a path-following scenario ([guidance] is required with [path])
    tau = inner_loop_time_constant(scenario)
    if scenario.guidance.law == name:
        return build_law(scenario.guidance, tau, scenario.uav)
    return make_law(name, roll_time_constant_s=tau, airspeed_range_mps=law_airspeeds(scenario.uav))


def fly(scenario: Scenario, law: GuidanceLaw | None = None) -> SingleRun:
    setup = build_setup(scenario, count=1)
    if law is not None:
        setup = replace(setup, law=law)
    result = fly_setup(setup)
    return SingleRun(run_metrics(scenario, setup, result), result, setup.followed_path, setup.warnings)


def run_to(scenario: Scenario, out_dir: Path) -> tuple[SingleRun, list[Path]]:
    """Fly the scenario and write its outputs (on a route also legs.csv, the legs flown)."""
    run = fly(scenario)
    title = f"{run.metrics['law']} on {run.metrics['path_type']}"
    written = write_run(out_dir, run.metrics, run.result, run.path, title, scenario_origin(scenario))
    record = run.result.route_record
    if record is not None:
        from fwguide.experiments.runs.legs import write_legs

        written.append(write_legs(out_dir / "legs.csv", record.route.pieces, record.flown(run.uav)))
    return run, written
