"""The engine's compiled loop: a whole path-following run in one numba call.

Each step of each UAV is the composition of the kernels every layer defines once — the plant's
kinematics (`plants.kinematic.kinematics_at`), the path's errors (`paths.line.line_errors_at`,
`paths.orbit.orbit_errors_at`), the law (`guidance.dispatch.law_command`), the metrics
(`sim.metrics.metrics_update_at`, `progress_update_at`), the trace, and the plant step
(`plants.kinematic.step_at`) — the same functions the NumPy API (`path.errors`, `law.command`,
`plant.step`, `MetricsAccumulator.update`) runs over its arrays, so a run gives the same numbers
either way. UAVs are independent: blocks of them run on every core (`prange`), and inside a
block the UAVs step together (step-major), so the CPU overlaps one UAV's long chain of dependent
operations with the others'. A block flies a stretch of steps on copies of its columns of the
per-UAV blocks (`block_columns`): on the (rows, N) blocks themselves LLVM needed more run-time
checks that their rows do not overlap than it will make, and kept the passes scalar.

`simulate` uses it for a projected line, orbit or sampled curve, or a sampled curve in the
Serret–Frenet frame, on the kinematic plant (Dryden gusts and navigation noise included: their
normals are drawn between stretches of steps, `sim.noise`), for every law (a `LawSet` too);
everything else runs the NumPy engine loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np

from fwguide.compiled import (
    AIRSPEED,
    ALONG_TRACK,
    ALONG_TRACK_ERROR,
    COURSE_ERROR,
    CROSS_TRACK,
    ERROR_ROWS,
    GROUND_EAST,
    GROUND_NORTH,
    KINEMATIC_ROWS,
    atan2,
    column,
    njit,
    njit_inline,
    njit_whole_step,
    unsigned,
)
from fwguide.guidance.base import MEMORY_ROWS, GuidanceLaw, compiled_law, ground_speed_squared_at, memory_block
from fwguide.guidance.dispatch import kernel_id, law_command, law_command_inline
from fwguide.guidance.law_set import LawSet
from fwguide.messages import UAVState
from fwguide.paths.curve import SampledCurve, curve_at_near, curve_errors_at
from fwguide.paths.error_frames import SerretFrenetFrame, frame_errors_at
from fwguide.paths.line import LinePath, line_at, line_errors_at
from fwguide.paths.orbit import OrbitPath, orbit_at, orbit_errors_at
from fwguide.paths.route import RoutePath, route_errors_at, scheduled_airspeed_at
from fwguide.plants.kinematic import EAST, NORTH, STATE_BANK, STATE_HEADING, KinematicPlant, kinematics_at, \
    advance_at, renew_if_due_at, step_decays
from fwguide.sensing.navigation import navigation_step_at
from fwguide.sim.noise import RunNoise, observed_at
from fwguide.sim.route_record import RouteRecord, route_record_at
from fwguide.turbulence import gust_ned_at, gust_step_at
from fwguide.sim.metrics import MetricsAccumulator, ProgressAccumulator, is_steady, metrics_update_at, \
    progress_update_at

LINE, ORBIT, CURVE_FRAME, CURVE, ROUTE, LINE_FRAME, ORBIT_FRAME = 0, 1, 2, 3, 4, 5, 6
"""The path kinds of `path_errors_at`: a line or orbit by projection, a SampledCurve (or a route's
curve) in the Serret–Frenet frame (its virtual point's arc length is each UAV's frame memory), a
SampledCurve by projection, a RoutePath (its windowed projection's arc length is the memory), a
line or orbit in the Serret–Frenet frame."""


@njit
def has_memory(kind: int) -> bool:
    """Whether the path kind keeps each UAV's arc length (a frame's point, a route's projection)."""
    return kind == CURVE_FRAME or kind >= ROUTE


@njit
def is_frame(kind: int) -> bool:
    """Whether the path kind is a Serret–Frenet frame (its point moves on its own law)."""
    return kind == CURVE_FRAME or kind >= LINE_FRAME
FRAME_TRACE = ("reference_north_m", "reference_east_m", "along_track_error_m")
"""The trace rows a moving frame adds (its reference point, and the along-track error to it)."""
LOOP_TRACE = ("north_m", "east_m", "heading_rad", "course_rad", "bank_rad", "bank_cmd_rad", "cross_track_m",
              "course_error_rad", "ground_speed_mps", "airspeed_mps", "altitude_m")
"""The trace rows the loop records (a curve's reference point and along-track error: FRAME_TRACE)."""
BLOCK = 32
"""UAVs stepped together in one thread."""


@njit_inline
def frame_point_at(kind: int, path: np.ndarray, table: np.ndarray, arc: np.ndarray, interval: np.ndarray,
                   i: int) -> tuple[float, float, float, float]:
    """(north, east, course χ_p, curvature κ) of UAV i's Serret–Frenet point at its arc length
    `arc[i]` on the path of frame `kind` (`path_errors_at`'s parameters). On a curve `interval[i]`
    is the table interval the point was last in, where the lookup starts (the point moves less
    than a sample per step), and moves on with it."""
    if kind == LINE_FRAME:
        return line_at(path, arc[i])
    if kind == ORBIT_FRAME:
        return orbit_at(path, arc[i])
    n, e, chi, kappa, interval[i] = curve_at_near(table, path, arc[i], interval[i])
    return n, e, chi, kappa


@njit_inline
def path_errors_at(kind: int, path: np.ndarray, table: np.ndarray, north_m: float, east_m: float,
                   ground_north_mps: float, ground_east_mps: float, arc: np.ndarray, points: np.ndarray,
                   errors: np.ndarray, i: int, column: int) -> tuple[float, float, float]:
    """Column i of the errors block on the path of `kind` with parameters `path` (a curve: its
    table too, and `path` = its kernel parameters and the frame's gain): (the frame's point speed
    ṡ, its reference north and east; 0 and NaN for a projection). In the frame, the point is
    column `column` of `points`, (north, east, χ_p, κ) × the block's UAVs (`frame_point_at`)."""
    if kind == LINE:
        line_errors_at(path, north_m, east_m, ground_north_mps, ground_east_mps, errors, i)
    elif kind == ORBIT:
        orbit_errors_at(path, north_m, east_m, ground_north_mps, ground_east_mps, errors, i)
    elif kind == CURVE:
        n, e = curve_errors_at(table, path, north_m, east_m, ground_north_mps, ground_east_mps, errors, i)
        return 0.0, n, e
    elif kind == ROUTE:
        return route_errors_at(table, path, north_m, east_m, ground_north_mps, ground_east_mps, arc[i], errors, i)
    else:  # a Serret–Frenet frame: `path` ends with its gain
        n, e, chi, kappa = points[0, column], points[1, column], points[2, column], points[3, column]
        rate = frame_errors_at(arc[i], n, e, chi, kappa, north_m, east_m, ground_north_mps, ground_east_mps,
                               path[path.shape[0] - 1], errors, i)
        return rate, n, e
    return 0.0, math.nan, math.nan


@njit
def block_columns(source: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """Columns lo … hi − 1 of a (rows, N) block, copied into a (rows, BLOCK) block of their own.
    Called, not inlined by numba: inlined at its and `put_columns`'s thirteen call sites they made
    a flight's compile 1.6–2.7× as long; called, the passes vectorise as they did (as many AVX-512
    instructions in the flight, less the copies') and run as fast."""
    own = np.empty((source.shape[0], BLOCK))
    for r in range(source.shape[0]):
        for j in range(hi - lo):
            own[r, j] = source[r, lo + j]
    return own


@njit
def put_columns(own: np.ndarray, target: np.ndarray, lo: int, hi: int) -> None:
    """`block_columns` back: columns lo … hi − 1 of `target` from `own`."""
    for r in range(target.shape[0]):
        for j in range(hi - lo):
            target[r, lo + j] = own[r, j]


@njit
def sample_index(k: int, steps: int, record_every: int, samples: int) -> int:
    """The trace sample step k records: every `record_every` steps and the last; −1 for none."""
    if samples > 0:
        if k % record_every == 0:
            return k // record_every
        if k == steps:
            return samples - 1
    return -1


@njit
def record_at(trace: np.ndarray, sample: int, i: int, state: np.ndarray, kinematics: np.ndarray, errors: np.ndarray,
              j: int, bank_cmd_rad: float, altitude_m: float) -> None:
    """Sample `sample` of UAV i in the (LOOP_TRACE, T, N) trace, from column j of its state,
    kinematics and errors blocks."""
    trace[0, sample, i] = state[NORTH, j]
    trace[1, sample, i] = state[EAST, j]
    trace[2, sample, i] = state[STATE_HEADING, j]
    trace[3, sample, i] = atan2(kinematics[GROUND_EAST, j], kinematics[GROUND_NORTH, j])
    trace[4, sample, i] = state[STATE_BANK, j]
    trace[5, sample, i] = bank_cmd_rad
    trace[6, sample, i] = errors[CROSS_TRACK, j]
    trace[7, sample, i] = errors[COURSE_ERROR, j]
    trace[8, sample, i] = math.sqrt(ground_speed_squared_at(kinematics, j))
    trace[9, sample, i] = kinematics[AIRSPEED, j]
    trace[10, sample, i] = altitude_m


def _flight(kernel: int, path_kind: int, gusty: bool, noisy: bool, routed: bool) -> Callable[..., None]:
    """`fly` for one law kernel (−1: a LawSet) and one path kind, with or without gusts,
    navigation noise and a route's record, held as the closure's constants: numba keeps only the
    branches they take (`law_command_inline` and `path_errors_at` are inlined), so a run compiles
    only its own law, path and noise, not all of them (the general loop took 23 s to compile from a
    cold cache). numba's cache tells the closures apart by those constants."""

    @njit_whole_step
    def fly(kernels: np.ndarray, law_parameters: np.ndarray, memory: np.ndarray, path: np.ndarray,
            table: np.ndarray, arc: np.ndarray, interval: np.ndarray, plant_parameters: np.ndarray,
            plant_scalars: np.ndarray, state: np.ndarray, altitude_m: np.ndarray, gust_parameters: np.ndarray,
            gust: np.ndarray, plant_normals: np.ndarray, navigation_parameters: np.ndarray, navigation: np.ndarray,
            navigation_normals: np.ndarray, sums: np.ndarray, progress: np.ndarray, period_m: float,
            reach_band_m: float, steady_start_s: float, schedule: np.ndarray, record: np.ndarray,
            entered: np.ndarray, max_cross: np.ndarray, max_course: np.ndarray, max_bank: np.ndarray,
            piece_starts: np.ndarray, end_arc_m: float, first_step: int, end_step: int, steps: int, dt_s: float,
            record_every: int, trace: np.ndarray, frame_trace: np.ndarray) -> None:
        """Steps `first_step` … `end_step` − 1 of a run of steps 0 … `steps` of every UAV, as
        `sim.engine.simulate` runs them: the gust (`gusty`) in the kinematics, the errors, the law on
        what the navigation solution reports (`noisy`: the errors again from the reported position
        and velocity, and the errors' step), the metrics and (every `record_every` steps, and at the
        last) the trace at each step, then the plant step (not after the last; a frame's point moves
        on by ṡ·dt with it) and the gust filters' step. The normals are this stretch's, one row per
        step (`sim.noise.RunNoise.draw`). `routed` (a route, or a frame on one): its airspeed
        `schedule` (2, M) and its record (`sim.route_record.route_record_at`: the block `record`,
        the per-piece figures, the pieces' start arcs and the route's end). `state`, `memory`,
        `sums`, `progress`, the frame memory `arc` and its table `interval`, `gust`, `navigation` and
        the route's record move on in place; the blocks of what a flight has not are empty.
        An empty trace (0 samples) records nothing. The law kernel, the path kind, `gusty`, `noisy`
        and `routed` are the flight's constants (`flight`); a LawSet (kernel −1): UAV i flies
        `kernels[i]`."""
        count = state.shape[1]
        samples = trace.shape[1]
        decays = step_decays(plant_scalars, dt_s)
        for b in numba.prange((count + BLOCK - 1) // BLOCK):
            lo, hi = b * BLOCK, min(b * BLOCK + BLOCK, count)
            # The block's columns of every per-UAV block the passes read and write, copied into
            # blocks of its own for the stretch (and the changed ones back after it): on the (rows,
            # N) blocks LLVM needed more run-time checks that their rows do not overlap than it
            # will make ("too many memory checks needed"), and kept the plant's step and the
            # metrics scalar; on the copies it vectorises them. Column j of a block-local array is UAV
            # lo + j; `i` = lo + j indexes what stays shared (the gusts and their normals, the
            # navigation normals, the trace, the route's record, the altitude, a LawSet's kernels).
            own_state, own_plant = block_columns(state, lo, hi), block_columns(plant_parameters, lo, hi)
            own_law, own_memory = block_columns(law_parameters, lo, hi), block_columns(memory, lo, hi)
            own_sums, own_progress = block_columns(sums, lo, hi), block_columns(progress, lo, hi)
            own_navigation = block_columns(navigation, lo, hi) if noisy else navigation  # (empty without noise)
            own_arc, own_interval = arc[lo:hi].copy(), interval[lo:hi].copy()
            errors, kinematics = np.empty((len(ERROR_ROWS), BLOCK)), np.empty((len(KINEMATIC_ROWS), BLOCK))
            law_errors, law_kinematics = np.empty((len(ERROR_ROWS), BLOCK)), np.empty((len(KINEMATIC_ROWS), BLOCK))
            # What the law flies on: the errors from the navigation solution, or the truth without noise.
            seen_errors = law_errors if noisy else errors
            seen_kinematics = law_kinematics if noisy else kinematics
            # A step of the block is passes over its UAVs (kinematics and errors, the law, the
            # metrics, the plant step, the renewal of its carried values; a frame's points before
            # them), the commands, gusts, frame rates and points between them held per block: within
            # a pass the UAVs' chains are short and independent, so the CPU runs several at once.
            # The index is unsigned (`compiled.unsigned`). Each cut ≈ 10 % of a line's step.
            commands, gusts, rates = np.empty((2, BLOCK)), np.empty((2, BLOCK)), np.empty(BLOCK)
            points = np.empty((4, BLOCK))  # (north, east, χ_p, κ) of a frame's point; a projection's north, east
            for k in range(first_step, end_step):
                time_s = k * dt_s
                first, last = k == 0, k == steps
                steady = time_s >= steady_start_s - 1e-9 * dt_s
                sample = sample_index(k, steps, record_every, samples)
                row = k - first_step
                if is_frame(path_kind):
                    # The frame's points in a pass of their own: a curve's lookup (a search, loads
                    # from a table larger than L2) is short enough there for several UAVs' to be in
                    # flight at once, which the long errors pass behind it did not allow.
                    for jj in range(hi - lo):
                        j = unsigned(jj)
                        points[0, j], points[1, j], points[2, j], points[3, j] = \
                            frame_point_at(path_kind, path, table, own_arc, own_interval, j)
                for jj in range(hi - lo):
                    j, i = unsigned(jj), unsigned(lo + jj)
                    north, east = own_state[NORTH, j], own_state[EAST, j]
                    gust_n = gust_e = 0.0
                    if gusty:  # (without gusts `gusts` is not read: a store fewer in a pass that vectorises)
                        gust_n, gust_e = gust_ned_at(gust_parameters, gust, i, own_state[STATE_HEADING, j])
                        gusts[0, j], gusts[1, j] = gust_n, gust_e
                    kinematics_at(own_plant, plant_scalars, own_state, j, gust_n, gust_e, kinematics)
                    rate, reference_n, reference_e = path_errors_at(
                        path_kind, path, table, north, east, kinematics[GROUND_NORTH, j], kinematics[GROUND_EAST, j],
                        own_arc, points, errors, j, j)
                    if noisy:
                        seen_n, seen_e = observed_at(kinematics, law_kinematics, own_navigation, j, north, east)
                        # The frame's point moves on what the UAV knows.
                        rate = path_errors_at(path_kind, path, table, seen_n, seen_e, law_kinematics[GROUND_NORTH, j],
                                              law_kinematics[GROUND_EAST, j], own_arc, points, law_errors, j, j)[0]
                        navigation_step_at(navigation_parameters, own_navigation, j, navigation_normals[row, i],
                                           navigation_normals[row, count + i], navigation_normals[row, 2 * count + i])
                    rates[j] = rate
                    # The reference point for the frame trace, which the metrics pass records: a frame's
                    # is in `points` already.
                    if path_kind == CURVE or path_kind == ROUTE:
                        points[0, j], points[1, j] = reference_n, reference_e
                for jj in range(hi - lo):
                    j = unsigned(jj)
                    if kernel >= 0:
                        bank_cmd, airspeed_cmd = law_command_inline(kernel, own_law, own_memory, seen_errors,
                                                                    seen_kinematics, j, dt_s)
                    else:
                        bank_cmd, airspeed_cmd = law_command(kernels[lo + jj], own_law, own_memory, seen_errors,
                                                             seen_kinematics, j, dt_s)
                    commands[0, j], commands[1, j] = bank_cmd, airspeed_cmd
                for jj in range(hi - lo):
                    j, i = unsigned(jj), unsigned(lo + jj)
                    bank_cmd, airspeed_cmd = commands[0, j], commands[1, j]
                    along_seen = seen_errors[ALONG_TRACK, j]
                    if routed:
                        if schedule.shape[1] > 0:  # a mission's speed changes command the airspeed
                            airspeed_cmd = scheduled_airspeed_at(schedule, path, along_seen)
                        route_record_at(record, entered, max_cross, max_course, max_bank, piece_starts, path, end_arc_m,
                                        reach_band_m, i, time_s, first, errors[ALONG_TRACK, j], errors[CROSS_TRACK, j],
                                        errors[COURSE_ERROR, j], own_state[STATE_BANK, j])
                    progress_update_at(own_progress, j, errors[ALONG_TRACK, j], first, period_m)
                    metrics_update_at(own_sums, j, time_s, errors[CROSS_TRACK, j], own_state[STATE_BANK, j], bank_cmd,
                                      first, last, steady, reach_band_m)
                    if sample >= 0:
                        record_at(trace, sample, i, own_state, kinematics, errors, j, bank_cmd, altitude_m[i])
                        if path_kind >= CURVE_FRAME:
                            frame_trace[0, sample, i] = points[0, j]
                            frame_trace[1, sample, i] = points[1, j]
                            frame_trace[2, sample, i] = errors[ALONG_TRACK_ERROR, j]
                    if has_memory(path_kind):  # the memory goes on from where the frame put its point
                        own_arc[j] = along_seen
                    commands[1, j] = airspeed_cmd
                if not last:
                    for jj in range(hi - lo):
                        j = unsigned(jj)
                        gust_n, gust_e = (gusts[0, j], gusts[1, j]) if gusty else (0.0, 0.0)
                        advance_at(own_plant, plant_scalars, own_state, j, commands[0, j], commands[1, j], gust_n,
                                   gust_e, dt_s, decays)
                        if has_memory(path_kind):
                            own_arc[j] = own_arc[j] + rates[j] * dt_s
                    # `step_at`'s renewal, in a pass of its own: its branch and calls (taken once in
                    # RENEW_STEPS steps) kept the step's pass from vectorising.
                    for jj in range(hi - lo):
                        renew_if_due_at(own_state, unsigned(jj))
                    if gusty:
                        for jj in range(hi - lo):
                            i = unsigned(lo + jj)
                            gust_step_at(gust_parameters, gust, i, plant_normals[row, i], plant_normals[row, count + i],
                                         plant_normals[row, 2 * count + i])
            put_columns(own_state, state, lo, hi)
            put_columns(own_memory, memory, lo, hi)
            put_columns(own_sums, sums, lo, hi)
            put_columns(own_progress, progress, lo, hi)
            if noisy:
                put_columns(own_navigation, navigation, lo, hi)
            arc[lo:hi] = own_arc
            interval[lo:hi] = own_interval

    return fly


_FLIGHTS: dict[tuple[int, int, bool, bool, bool], Callable[..., None]] = {}


def flight(kernel: int, path_kind: int, gusty: bool = False, noisy: bool = False,
           routed: bool = False) -> Callable[..., None]:
    """The compiled loop for law kernel `kernel` (−1: a LawSet) on path kind `path_kind`, with
    gusts, navigation noise, a route's record or none of them, made on first use (and compiled on
    its first call, or loaded from numba's cache)."""
    key = (int(kernel), int(path_kind), bool(gusty), bool(noisy), bool(routed))
    if key not in _FLIGHTS:
        _FLIGHTS[key] = _flight(*key)
    return _FLIGHTS[key]


def limit_threads(count: int) -> None:
    """Threads of the compiled loop in this process (a sweep worker already has a core of its own)."""
    available = int(getattr(numba.config, "NUMBA_NUM_THREADS"))
    numba.set_num_threads(max(1, min(int(count), available)))


def supports(plant: object, path: object, law: GuidanceLaw) -> bool:
    """Whether `fly` runs this combination: a projected line, orbit, sampled curve or route
    (waypoints, a mission), or any of them in the Serret–Frenet frame, on the kinematic plant
    (turbulence and navigation noise included), a law with a kernel (or a set of them)."""
    if type(plant) is not KinematicPlant:
        return False
    curve_frame = type(path) is SerretFrenetFrame and type(path.path) in (SampledCurve, RoutePath, LinePath, OrbitPath)
    if type(path) not in (LinePath, OrbitPath, SampledCurve, RoutePath) and not curve_frame:
        return False
    return law.compiled if isinstance(law, LawSet) else compiled_law(law)


def run(plant: KinematicPlant, path: LinePath | OrbitPath | SampledCurve | SerretFrenetFrame | RoutePath,
        law: GuidanceLaw, initial_state: UAVState, steps: int, dt_s: float, metrics: MetricsAccumulator,
        progress: ProgressAccumulator, record_every: int, samples: int, noise: RunNoise,
        route_record: RouteRecord | None = None) -> tuple[UAVState, np.ndarray, np.ndarray]:
    """Fly a run through `fly`, stretch by stretch (`noise` draws between them): (final state,
    trace (LOOP_TRACE, samples, N), frame trace (FRAME_TRACE, samples, N), NaN without a frame).
    `metrics`, `progress` and a route's `route_record` (fresh) hold the run's figures afterwards,
    as the NumPy loop leaves them."""
    count = initial_state.count
    if isinstance(law, LawSet):
        kernels, kernel = law.kernel_ids, -1
        memory = np.ascontiguousarray(law.initial_memory(count))
    else:
        kernel = kernel_id(law)
        kernels = np.full(count, kernel, dtype=np.int64)
        memory = memory_block(law.initial_memory(count), law.memory_rows, count)
    assert memory.shape == (MEMORY_ROWS, count)
    table, arc = np.zeros((5, 1)), np.zeros(count)
    if isinstance(path, SerretFrenetFrame):
        inner = path.path
        if isinstance(inner, (LinePath, OrbitPath)):
            kind = LINE_FRAME if isinstance(inner, LinePath) else ORBIT_FRAME
            parameters = np.append(inner.kernel_parameters, path.gain_per_s)
        else:
            curve = inner.curve if isinstance(inner, RoutePath) else inner
            kind, parameters, table = CURVE_FRAME, np.append(curve.kernel_parameters, path.gain_per_s), \
                curve.kernel_table
        arc = np.array(np.broadcast_to(path.initial_frame_memory(initial_state), (count,)), dtype=float)  # a copy it moves
    elif isinstance(path, SampledCurve):
        kind, parameters, table = CURVE, path.kernel_parameters, path.kernel_table
    elif isinstance(path, RoutePath):
        kind, parameters, table = ROUTE, path.kernel_parameters, path.curve.kernel_table
        arc = np.array(np.broadcast_to(path.initial_frame_memory(initial_state), (count,)), dtype=float)
    else:
        kind, parameters = (LINE if isinstance(path, LinePath) else ORBIT), path.kernel_parameters
    interval = np.full(count, -2, dtype=np.int64)  # no table interval yet
    state = plant.state_block(initial_state)
    altitude = column(initial_state.altitude_m, count)
    progress.block = np.zeros((2, count))
    trace = np.full((len(LOOP_TRACE), samples, count), np.nan)
    frame_trace = np.full((len(FRAME_TRACE), samples, count), np.nan)
    law_parameters, plant_parameters = law.parameter_block(count), plant.parameter_block(count)
    if route_record is not None:
        record = route_record
        schedule, end_arc = record.route.schedule_block, record.end_arc_m
        record_block, entered, max_cross, max_course, max_bank, starts = (
            record.block, record.entered, record.max_cross, record.max_course, record.max_bank, record.starts)
    else:
        schedule, end_arc = np.zeros((2, 0)), 0.0
        record_block, starts = np.zeros((4, count)), np.zeros(0)
        entered = max_cross = max_course = max_bank = np.zeros((count, 0))
    stretch = noise.stretch(count, steps)
    fly = flight(kernel, kind, noise.gust.shape[1] > 0, noise.navigation.shape[1] > 0, route_record is not None)
    first = 0
    while first <= steps:
        end = min(first + stretch, steps + 1)
        plant_normals, navigation_normals = noise.draw(first, end, steps, count)
        fly(kernels, law_parameters, memory, parameters, table, arc, interval, plant_parameters,
            plant.scalar_parameters, state, altitude, noise.gust_parameters, noise.gust, plant_normals,
            noise.navigation_parameters, noise.navigation, navigation_normals, metrics.sums, progress.block,
            float(path.period_m or 0.0), float(metrics.reach_band_m), float(metrics.steady_start_s), schedule,
            record_block, entered, max_cross, max_course, max_bank, starts, float(end_arc), first, end, int(steps),
            float(dt_s), int(record_every), trace, frame_trace)
        first = end
    if route_record is not None:
        route_record.updated = True
    metrics.steady_samples = int(np.count_nonzero(is_steady(np.arange(steps + 1) * dt_s, metrics.steady_start_s, dt_s)))
    metrics.steps = steps + 1
    metrics.final_time_s = steps * dt_s
    return plant.state_of(state, initial_state.altitude_m, noise.final_gust), trace, frame_trace
