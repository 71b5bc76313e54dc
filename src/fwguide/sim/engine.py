"""The engine: N UAVs stepped in lock-step with NumPy, for every kind of run.

Each step: plant kinematics → (navigation solution) → path errors → guidance law → plant step.
What gives the errors is one of three kinds:
- a path the UAVs are projected on (`ProjectedPath`: line, orbit, sampled curve);
- a moving frame whose reference point has its own law (`MovingFrame`: Serret–Frenet);
- a path provider (`PathProvider`: a tracking mode, `tracking.provider`), which moves with the
  target estimate, keeps its own state, may command an airspeed, asks for its law's weave variant
  on convoy's weave, and supplies its own metrics and trace fields.
Metrics accumulate at every step; the trace is recorded every `record_every` steps (and always at
the last one).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, TypeVar, cast

import numpy as np

from fwguide.guidance.base import GuidanceLaw
from fwguide.messages import Kinematics, PathErrors, UAVState
from fwguide.paths.line import LinePath
from fwguide.paths.orbit import OrbitPath
from fwguide.paths.route import RoutePath
from fwguide.plants.kinematic import KinematicPlant
from fwguide.sim import loop
from fwguide.sim.heap import reserve_heap
from fwguide.sim.metrics import MetricsAccumulator, ProgressAccumulator
from fwguide.sim.noise import RunNoise
from fwguide.sim.route_record import RouteRecord

if TYPE_CHECKING:
    from fwguide.sensing.navigation import NavigationNoise
    from fwguide.tracking.provider import ProvidedErrors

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


class ProviderSession(Protocol):
    """One run of a path provider (`tracking.provider.TrackingSession`)."""

    def step(self, k: int, time_s: float, state: UAVState, kinematics: Kinematics, seen_north_m: np.ndarray,
             seen_east_m: np.ndarray, seen_kinematics: Kinematics) -> ProvidedErrors: ...

    def trace_values(self) -> dict[str, np.ndarray]: ...

    @property
    def weave_law(self) -> GuidanceLaw:
        """What flies the provider's pattern where it asks for it (`ProvidedErrors.weaving`)."""

    def metrics(self) -> dict[str, np.ndarray]: ...

    @property
    def final_state(self) -> object: ...


class PathProvider(Protocol):
    """A path that moves with what the UAVs know and has its own state (a tracking mode)."""

    def begin(self, law: GuidanceLaw, initial_state: UAVState, kinematics: Kinematics, steps: int, dt_s: float,
              rng: np.random.Generator) -> ProviderSession: ...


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
    provider_state: object = None
    """A path provider's final state (the tracking controller's); None for a path."""
    route_record: RouteRecord | None = None
    """A route's per-piece record (`sim.route_record`), on a RoutePath (or a frame around one)."""


def step_count(duration_s: float, dt_s: float) -> int:
    """Number of fixed steps that cover the duration (rounded, at least 1)."""
    return max(1, int(round(duration_s / dt_s)))


def simulate(
    plant: Plant[StateT],
    path: ProjectedPath | MovingFrame | PathProvider,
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
    compiled: bool = True,
) -> SimulationResult:
    """Fly every UAV of `initial_state` along `path` (a path, a moving frame or a path provider)
    with `law` on `plant`.

    The path and law are shared by all N UAVs; their parameters may be (N,) arrays. Every
    random element (turbulence, navigation noise, a provider's camera) draws from its own stream
    derived from `seed`. With `navigation` (a NavigationNoise) the law (and a provider) sees noisy
    positions and course; metrics use the truth. A provider's run returns its own metrics (and the
    plant's), its trace fields beside TRACE_FIELDS, and its final state as `provider_state`.
    With `compiled` (the default) a run the compiled loops cover (`sim.loop.supports`,
    `sim.tracking_loop.supports`) is flown in calls of them; False steps it here, one NumPy call per kernel and step (the same kernels).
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
    state = initial_state
    # Stream 0: the plant; 1: navigation on a path, a provider's own (its camera) on a provider;
    # 2: navigation on a provider. (SeedSequence children depend only on their index.)
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)]
    plant_rng = streams[0]
    providing = hasattr(path, "begin")
    navigation_rng = streams[2] if providing else streams[1]
    session = cast(PathProvider, path).begin(law, initial_state, plant.kinematics(initial_state), steps, dt_s,
                                             streams[1]) if providing else None
    buffers = {name: np.full((samples, count), np.nan) for name in TRACE_FIELDS}
    times = np.empty(samples)
    memory = law.initial_memory(count)
    weave_law = session.weave_law if session is not None else law
    # A weave law of the law's own kind shares its memory (`command_with_weave`); another keeps its own.
    weave_memory = None if isinstance(weave_law, type(law)) else weave_law.initial_memory(count)
    fresh_weave_memory = weave_memory
    was_weaving = np.zeros(count, dtype=bool)
    noisy = navigation is not None and navigation.active
    nav_errors = navigation.initial_state(count, navigation_rng) if noisy and navigation is not None else None
    moving_frame = not providing and hasattr(path, "frame_errors")
    # Typed views of `path` for the kinds, told apart by the duck tests above.
    frame = cast(MovingFrame, path)
    projected = cast(ProjectedPath, path)
    progress = ProgressAccumulator(getattr(path, "period_m", None))
    route = route_of(path)
    route_record = RouteRecord(route, count, reach_band_m) if route is not None else None
    sample = 0
    run_noise = None
    if compiled and type(plant) is KinematicPlant:
        kinematic = cast(KinematicPlant, plant)
        run_noise = RunNoise.of(count, dt_s, initial_state.gust if kinematic.turbulence is not None else None,
                                kinematic.gust_parameters(dt_s), plant_rng, navigation if noisy else None, nav_errors,
                                navigation_rng)
    if run_noise is not None and not providing and loop.supports(plant, path, law):
        # The whole run in compiled calls (sim/loop.py), of the same kernels as the steps below.
        final, recorded, frame_recorded = loop.run(cast(KinematicPlant, plant), cast(LinePath | OrbitPath, path), law,
                                                   initial_state, steps, dt_s, metrics, progress, record_every,
                                                   samples, run_noise, route_record)
        for row, name in enumerate(loop.LOOP_TRACE):
            buffers[name] = recorded[row]
        for row, name in enumerate(loop.FRAME_TRACE):
            buffers[name] = frame_recorded[row]
        times[:] = np.asarray(record_steps[:samples], dtype=float) * dt_s
        result = metrics.result()
        result["path_progress_m"] = progress.total
        if route_record is not None:
            result.update(route_record.metrics())
        return SimulationResult(Trace(times, buffers) if record else None, result, cast(StateT, final), steps,
                                route_record=route_record)
    if run_noise is not None and session is not None:
        from fwguide.sim import tracking_loop  # here: a path run need not import tracking

        if tracking_loop.supports(plant, path, law):
            # The whole tracking run in compiled calls (sim/tracking_loop.py), of the same kernels.
            from fwguide.tracking.provider import TrackingProvider, TrackingSession

            final, recorded, provider_trace = tracking_loop.run(
                cast(KinematicPlant, plant), cast(TrackingProvider, path), cast(TrackingSession, session), law,
                initial_state, steps, dt_s, record_every, samples, run_noise)
            for row, name in enumerate(loop.LOOP_TRACE):
                buffers[name] = recorded[row]
            for row, name in enumerate(tracking_loop.TRACKING_TRACE):
                buffers[name] = provider_trace[row]
            times[:] = np.asarray(record_steps[:samples], dtype=float) * dt_s
            return SimulationResult(Trace(times, buffers) if record else None, session.metrics(), cast(StateT, final),
                                    steps, provider_state=session.final_state)
    frame_arc = frame.initial_frame_memory(initial_state) if moving_frame else None  # the compiled loop finds its own
    airspeed_cmd: np.ndarray | None = None
    k = 0
    while k <= steps:
        time_s = k * dt_s
        kinematics = plant.kinematics(state)
        weaving = None
        if session is not None:
            seen_north, seen_east, seen_kinematics = state.north_m, state.east_m, kinematics
            if noisy:
                assert navigation is not None and nav_errors is not None
                seen_north, seen_east, seen_kinematics = navigation.observe(state.north_m, state.east_m, kinematics,
                                                                            nav_errors)
                nav_errors = navigation.step(nav_errors, navigation_rng, dt_s)
            provided = session.step(k, time_s, state, kinematics, seen_north, seen_east, seen_kinematics)
            errors = law_errors = provided.errors
            law_kinematics, weaving = provided.law_kinematics, provided.weaving
            airspeed_cmd = provided.airspeed_command_mps
        elif moving_frame:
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
            # The memory goes on from where the frame put its point (a route re-projects it).
            frame_arc = seen_errors.along_track_m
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
        if weave_memory is not None and fresh_weave_memory is not None:
            # A weave law of its own memory (a turn-direction latch) starts afresh each time a UAV
            # comes back to the pattern's turns: a latch left from its last weave is stale.
            now = np.zeros(count, dtype=bool) if weaving is None else weaving
            if np.any(now & ~was_weaving):
                weave_memory = np.where(now & ~was_weaving, fresh_weave_memory, weave_memory)
            was_weaving = now
        bank_cmd, memory, weave_memory = command_with_weave(law, weave_law, weaving, law_errors, law_kinematics,
                                                            memory, weave_memory, dt_s)
        # A law with an airspeed part commands it where the plant flies a range (unless a provider
        # or a mission's speed changes do); else the cruise.
        if airspeed_cmd is None and plant.variable_airspeed and route is not None:
            airspeed_cmd = route.airspeed_command(law_errors.along_track_m)
        if airspeed_cmd is None and plant.variable_airspeed:
            airspeed_cmd = law.airspeed_command(law_errors, law_kinematics)
        if session is None:
            progress.update(errors.along_track_m)
            metrics.update(time_s, errors.cross_track_m, state.bank_rad, bank_cmd, last=k == steps)
            if route_record is not None:
                route_record.update(time_s, errors, state.bank_rad)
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
            if session is not None:
                for name, values in session.trace_values().items():
                    if name not in buffers:
                        buffers[name] = np.full((samples, count), np.nan)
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
        airspeed_cmd = None
        k += 1
    trace = Trace(times, buffers) if record else None
    if session is not None:
        result = session.metrics()
    else:
        result = metrics.result()
        result["path_progress_m"] = progress.total
        if route_record is not None:
            result.update(route_record.metrics())
    if hasattr(plant, "plant_metrics"):  # figures only a 6-DOF plant has (altitude hold, sideslip)
        result.update(plant.plant_metrics(state))
    return SimulationResult(trace, result, state, steps,
                            provider_state=session.final_state if session is not None else None,
                            route_record=route_record)


def route_of(path: object) -> RoutePath | None:
    """The RoutePath a run flies: the path itself, or the path inside a frame; else None."""
    inner = getattr(path, "path", None)
    return path if isinstance(path, RoutePath) else inner if isinstance(inner, RoutePath) else None


def command_with_weave(law: GuidanceLaw, weave_law: GuidanceLaw, weaving: np.ndarray | None, errors: PathErrors,
                       kinematics: Kinematics, memory: np.ndarray | None, weave_memory: np.ndarray | None,
                       dt_s: float) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(bank_cmd, memory, weave memory): `law`, with `weave_law` for the UAVs in `weaving` (None:
    none). A weave law of the law's own kind (the Dubins law's full-domain surface) shares its
    memory; another keeps its own, and each memory moves only for the UAVs its law flies."""
    if weaving is None or weave_law is law:
        bank, memory = law.command(errors, kinematics, memory, dt_s)
        return bank, memory, weave_memory
    shared = isinstance(weave_law, type(law))
    weave_cmd, weave_next = weave_law.command(errors, kinematics, memory if shared else weave_memory, dt_s)
    if np.all(weaving):
        return (weave_cmd, weave_next, weave_memory) if shared else (weave_cmd, memory, weave_next)
    other_cmd, other_next = law.command(errors, kinematics, memory, dt_s)
    bank = np.where(weaving, weave_cmd, other_cmd)
    if shared:
        # np.asarray, as np.where does: a memoryless law's None memory becomes an object array
        # (which such a law ignores); numpy's stubs do not take None itself.
        return bank, np.where(weaving, np.asarray(weave_next), np.asarray(other_next)), weave_memory
    kept = other_next if memory is None else np.where(weaving, memory, np.asarray(other_next))
    weave_kept = weave_next if weave_memory is None else np.where(weaving, np.asarray(weave_next), weave_memory)
    return bank, kept, weave_kept
