"""The engine: N UAVs stepped in lock-step with NumPy.

Each step: plant kinematics → path errors → guidance law → plant step. Metrics accumulate at
every step; the trace is recorded every `record_every` steps (and always at the last one).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, TypeVar, cast

import numpy as np
from numpy.typing import ArrayLike

from fwguide.guidance.base import GuidanceLaw
from fwguide.guidance.smc import DubinsSMC
from fwguide.paths.base import PathErrors
from fwguide.paths.line import LinePath
from fwguide.plants.kinematic import KinematicPlant, Kinematics, UAVState
from fwguide.sim import fused
from fwguide.sim.heap import reserve_heap
from fwguide.sim.metrics import MetricsAccumulator

if TYPE_CHECKING:
    from fwguide.sensing.navigation import NavigationNoise

TRACE_FIELDS = (
    "north_m",
    "east_m",
    "heading_rad",
    "course_rad",
    "bank_rad",
    "bank_cmd_rad",
    "cross_track_m",
    "course_error_rad",
    "ground_speed_mps",
    "airspeed_mps",
    "altitude_m",
    "reference_north_m",
    "reference_east_m",
    "along_track_error_m",
)

StateT = TypeVar("StateT", bound=UAVState)


class Plant(Protocol[StateT]):
    """What the engines need of a plant (KinematicPlant, JSBSimPlant), with its state type."""

    def kinematics(self, state: StateT) -> Kinematics: ...

    @property
    def variable_airspeed(self) -> bool: ...

    def step(self, state: StateT, bank_cmd_rad: np.ndarray, dt_s: float,
             rng: np.random.Generator | None = None, airspeed_cmd_mps: np.ndarray | None = None) -> StateT: ...


class ProjectedPath(Protocol):
    """A path the engine flies on its errors at each UAV's projection (LinePath, OrbitPath, SampledCurve)."""

    def errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
               ground_east_mps: np.ndarray) -> PathErrors: ...


class MovingFrame(Protocol):
    """A frame whose reference point moves along a path by its own law (SerretFrenetFrame): the
    engine keeps each UAV's arc length as the frame's memory."""

    def initial_frame_memory(self, state: UAVState) -> np.ndarray: ...

    def frame_errors(self, north_m: np.ndarray, east_m: np.ndarray, ground_north_mps: np.ndarray,
                     ground_east_mps: np.ndarray, arc_m: np.ndarray) -> tuple[PathErrors, np.ndarray]: ...


@dataclass(frozen=True)
class Trace:
    """Recorded samples: `time_s` (T,), and every TRACE_FIELDS entry as an array (T, N)."""

    time_s: np.ndarray
    fields: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]

    def column(self, name: str, uav: int) -> np.ndarray:
        return self.fields[name][:, uav]


@dataclass(frozen=True)
class SimulationResult:
    trace: Trace | None
    metrics: dict[str, np.ndarray]
    final_state: object
    steps: int


def step_count(duration_s: float, dt_s: float) -> int:
    """Number of fixed steps that cover the duration (rounded, at least 1)."""
    return max(1, int(round(duration_s / dt_s)))


def simulate(
    plant: Plant[StateT],
    path: ProjectedPath | MovingFrame,
    law: GuidanceLaw,
    initial_state: StateT,
    *,
    duration_s: float,
    dt_s: float,
    record_every: int = 1,
    reach_band_m: float = 1.0,
    record: bool = True,
    seed: int = 0,
    navigation: NavigationNoise | None = None,
) -> SimulationResult:
    """Fly every UAV of `initial_state` along `path` with `law` on `plant`.

    The path and law are shared by all N UAVs; their parameters may be (N,) arrays. Every
    random element (turbulence, navigation noise) draws from streams derived from `seed`. With
    `navigation` (a NavigationNoise) the law sees noisy positions and course; metrics use the truth.
    """
    if record_every < 1:
        raise ValueError(f"record_every must be ≥ 1, got {record_every}")
    reserve_heap()
    steps = step_count(duration_s, dt_s)
    count = initial_state.count
    metrics = MetricsAccumulator(count, steps * dt_s, dt_s, reach_band_m)
    record_steps = list(range(0, steps + 1, record_every))
    if record_steps[-1] != steps:
        record_steps.append(steps)
    samples = len(record_steps) if record else 0
    buffers = {name: np.full((samples, count), np.nan) for name in TRACE_FIELDS}
    times = np.empty(samples)
    memory = law.initial_memory(count)
    state = initial_state
    plant_rng, navigation_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    noisy = navigation is not None and navigation.active
    nav_errors = navigation.initial_state(count, navigation_rng) if noisy and navigation is not None else None
    moving_frame = hasattr(path, "frame_errors")
    # Typed views of `path` for the two kinds, told apart by the duck test above.
    frame = cast(MovingFrame, path)
    projected = cast(ProjectedPath, path)
    frame_arc = frame.initial_frame_memory(initial_state) if moving_frame else None
    progress = ProgressAccumulator(getattr(path, "period_m", None))
    sample = 0
    # The fused loop (sim/fused.py) runs the steps between recorded ones where it applies; the
    # first step, the last and every recorded step run here, on the NumPy reference code.
    fused_path = not moving_frame and not noisy and fused.supports(plant, path, law, navigation)
    k = 0
    while k <= steps:
        if fused_path and 0 < k < steps and not (record and sample < samples and record_steps[sample] == k):
            stop = min(record_steps[sample], steps) if record and sample < samples else steps
            # fused.supports checked the exact types: KinematicPlant (state UAVState), LinePath, DubinsSMC.
            assert memory is not None
            state = cast(StateT, fused.run_steps(cast(KinematicPlant, plant), cast(LinePath, path),
                                                 cast(DubinsSMC, law), state, memory, metrics, progress, k, stop,
                                                 dt_s))
            k = stop
            continue
        time_s = k * dt_s
        kinematics = plant.kinematics(state)
        if moving_frame:
            # The virtual point is where the law looks; it moves on the navigation solution.
            frame_north, frame_east, frame_kin = state.north_m, state.east_m, kinematics
            assert frame_arc is not None
            if noisy:
                assert navigation is not None and nav_errors is not None
                frame_north, frame_east, frame_kin = navigation.observe(state.north_m, state.east_m, kinematics, nav_errors)
            seen_errors, point_speed = frame.frame_errors(frame_north, frame_east, frame_kin.ground_north_mps,
                                                          frame_kin.ground_east_mps, frame_arc)
            errors = seen_errors if not noisy else frame.frame_errors(
                state.north_m, state.east_m, kinematics.ground_north_mps, kinematics.ground_east_mps, frame_arc)[0]
            law_errors, law_kinematics = seen_errors, frame_kin
            if noisy:
                assert navigation is not None and nav_errors is not None
                nav_errors = navigation.step(nav_errors, navigation_rng, dt_s)
        else:
            errors = projected.errors(
                state.north_m, state.east_m, kinematics.ground_north_mps, kinematics.ground_east_mps
            )
            if noisy:
                assert navigation is not None and nav_errors is not None
                seen_north, seen_east, seen = navigation.observe(state.north_m, state.east_m, kinematics, nav_errors)
                law_errors = projected.errors(seen_north, seen_east, seen.ground_north_mps, seen.ground_east_mps)
                law_kinematics = seen
                nav_errors = navigation.step(nav_errors, navigation_rng, dt_s)
            else:
                law_errors, law_kinematics = errors, kinematics
        bank_cmd, memory = law.command(law_errors, law_kinematics, memory, dt_s)
        # A law with an airspeed part commands it where the plant flies a range; else the cruise.
        airspeed_cmd = law.airspeed_command(law_errors, law_kinematics) if plant.variable_airspeed else None
        progress.update(errors.along_track_m)
        metrics.update(time_s, errors.cross_track_m, state.bank_rad, bank_cmd, last=k == steps)
        if record and sample < samples and record_steps[sample] == k:
            times[sample] = time_s
            for name, values in (
                ("north_m", state.north_m),
                ("east_m", state.east_m),
                ("heading_rad", state.heading_rad),
                ("course_rad", kinematics.course_rad),
                ("bank_rad", state.bank_rad),
                ("bank_cmd_rad", bank_cmd),
                ("cross_track_m", errors.cross_track_m),
                ("course_error_rad", errors.course_error_rad),
                ("ground_speed_mps", kinematics.ground_speed_mps),
                ("airspeed_mps", kinematics.airspeed_mps),
                ("altitude_m", state.altitude_m),
            ):
                buffers[name][sample] = values
            sample += 1
        if record and errors.reference_north_m is not None and sample > 0 and record_steps[sample - 1] == k:
            buffers["reference_north_m"][sample - 1] = errors.reference_north_m
            buffers["reference_east_m"][sample - 1] = errors.reference_east_m
            buffers["along_track_error_m"][sample - 1] = errors.along_track_error_m
        if k < steps:
            state = plant.step(state, bank_cmd, dt_s, plant_rng, airspeed_cmd_mps=airspeed_cmd)
            if moving_frame:
                assert frame_arc is not None
                frame_arc = frame_arc + point_speed * dt_s
        k += 1
    trace = Trace(times, buffers) if record else None
    result = metrics.result()
    assert isinstance(progress.total, np.ndarray)  # updated at step 0 at the latest
    result["path_progress_m"] = progress.total
    if hasattr(plant, "plant_metrics"):  # figures only a 6-DOF plant has (altitude hold, sideslip)
        result.update(plant.plant_metrics(state))
    return SimulationResult(trace, result, state, steps)


class ProgressAccumulator:
    """Arc length travelled by each UAV's reference point, unwrapped on closed paths."""

    def __init__(self, period_m: float | None) -> None:
        self.period_m = period_m
        self.previous: np.ndarray | None = None
        self.total: np.ndarray | float = 0.0
        """(N,) once `update` has run."""

    def update(self, along_track_m: ArrayLike) -> None:
        along = np.asarray(along_track_m, dtype=float)
        if self.previous is not None:
            step = along - self.previous
            if self.period_m:
                step = step - self.period_m * np.round(step / self.period_m)
            self.total = self.total + step
        else:
            self.total = np.zeros_like(along)
        self.previous = along
