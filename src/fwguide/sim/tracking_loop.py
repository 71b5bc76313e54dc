"""The engine's compiled loop for tracking: a whole run of a tracking mode in one numba call.

Each step of each UAV composes the kernels each layer defines once, as the NumPy engine loop
(`sim.engine.simulate`) and the provider's session (`tracking.provider.TrackingSession.step`) call
them: the plant's kinematics (`plants.kinematic.kinematics_at`), the target (`targets.track_state_at`
or `constant_velocity_at`), the controller's step (`tracking.step.controller_step_at`), the
session's flags, capture meter and settled sums (`tracking.provider.pattern_flags_at`,
`session_update_at`), the law or its weave law (`guidance.dispatch.law_command`, in the air mass
for a convoying UAV), the trace, and the plant step (`plants.kinematic.step_at`). UAVs are
independent: blocks of them run on every core (`prange`).

`simulate` uses it for a tracking provider, with or without its camera, on the kinematic plant
(Dryden gusts and navigation noise included, `sim.noise`), a target track or a batch of
constant-velocity targets, and laws with kernels. With a camera, each UAV's step begins with the
camera's (`tracking.camera_loop.camera_step_at`) and the controller flies on its estimate. The run
is flown in stretches of steps, between which each random element's normals (the camera's, the
gusts', the navigation errors') are drawn from its own stream, in the NumPy loop's order.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np

from fwguide.compiled import BANK, ERROR_ROWS, HEADING, KINEMATIC_ROWS, WIND_EAST, WIND_NORTH, column, njit_parallel
from fwguide.guidance.base import MEMORY_ROWS, GuidanceLaw, compiled_law, memory_block
from fwguide.guidance.dispatch import kernel_id, law_command
from fwguide.guidance.law_set import LawSet
from fwguide.messages import UAVState
from fwguide.plants.kinematic import EAST, NORTH, STATE_HEADING, KinematicPlant, kinematics_at, step_at, step_decays
from fwguide.sensing.navigation import navigation_step_at
from fwguide.sim.loop import BLOCK, LOOP_TRACE, record_at, sample_index
from fwguide.sim.noise import RunNoise, observed_at
from fwguide.turbulence import gust_ned_at, gust_step_at
from fwguide.targets import ConstantVelocityTargets, TargetTrack, constant_velocity_at, track_state_at
from fwguide.tracking.convoy_state import AIRSPEED_COMMAND, MODE, PHASE, T_EAST, T_EAST_MPS, T_NORTH, T_NORTH_MPS, \
    T_TURN_RATE, TARGET_FIELDS, ControllerState
from fwguide.tracking.provider import TRACKING_TRACE, pattern_flags_at, session_update_at, to_air_mass_at
from fwguide.tracking.camera_loop import SensorState, camera_step_at, hidden_at, step_normals
from fwguide.tracking.sight_metrics import reacquired_at
from fwguide.tracking.step import controller_step_at
from fwguide.tracking.weave import MEMO, MEMO_LOCK

if TYPE_CHECKING:
    from fwguide.tracking.provider import TrackingProvider, TrackingSession

(TARGET_NORTH, TARGET_EAST, ESTIMATE_NORTH, ESTIMATE_EAST, DISTANCE, TRACE_MODE, TRACE_PHASE, VISIBLE,
 SEARCHING) = (TRACKING_TRACE.index(name) for name in ("target_north_m", "target_east_m", "estimate_north_m",
                                                       "estimate_east_m", "distance_m", "mode", "convoy_phase",
                                                       "target_visible", "searching"))
TRACK, BATCH = 0, 1
"""Target kinds: one TargetTrack for every UAV (its segment block), or a batch of constant-velocity
targets, one per UAV (its target block)."""


@njit_parallel
def fly_tracking(kernel: int, law_parameters: np.ndarray, memory: np.ndarray, weave_kernel: int,
                 weave_parameters: np.ndarray, weave_memory: np.ndarray, fresh_weave_memory: np.ndarray,
                 shared_memory: bool, own_weave: bool, was_weaving: np.ndarray, target_kind: int, target: np.ndarray,
                 controller: np.ndarray, control: np.ndarray, memo: np.ndarray, meter: np.ndarray, settled: np.ndarray,
                 settle_step: int, has_camera: bool, camera: np.ndarray, sensor: np.ndarray, normals: np.ndarray,
                 hidden_starts: np.ndarray, hidden_ends: np.ndarray, sight_visible: np.ndarray,
                 sight_reacquired: np.ndarray, sight_hidden: np.ndarray, plant_parameters: np.ndarray,
                 plant_scalars: np.ndarray, state: np.ndarray, altitude_m: np.ndarray, gust_parameters: np.ndarray,
                 gust: np.ndarray, plant_normals: np.ndarray, navigation_parameters: np.ndarray,
                 navigation: np.ndarray, navigation_normals: np.ndarray, first_step: int, end_step: int,
                 clock_s: float, steps: int, dt_s: float, record_every: int, trace: np.ndarray,
                 provider_trace: np.ndarray) -> None:
    """Steps `first_step` … `end_step` − 1 of a run of steps 0 … `steps` of every UAV, as the NumPy
    engine loop runs a TrackingProvider: the target, the camera's step (`has_camera`: the sensor
    block `sensor`, this stretch's `normals` (one row per step), the sight meter's records), the
    controller's step on what the UAV knows (its navigation solution, a non-empty `navigation`
    block, and the target as seen), the session's updates, the law (the weave law on the pattern's
    turns, its memory `memory` itself when `shared_memory`, else its own, fresh each time a UAV
    comes back to the turns), the trace (every `record_every` steps and at the last) and the plant
    step (not after the last), with the gust (a non-empty `gust` block) and the filters' steps as
    `sim.loop.fly` has them. `clock_s` is the controller's clock at `first_step`. `state`, the
    memories, `was_weaving`, `control`, `sensor`, `meter`, `settled`, `gust` and `navigation` move
    on in place."""
    count = state.shape[1]
    has_gust, noisy = gust.shape[1] > 0, navigation.shape[1] > 0
    errors = np.empty((len(ERROR_ROWS), count))
    kinematics = np.empty((len(KINEMATIC_ROWS), count))
    law_kinematics = np.empty((len(KINEMATIC_ROWS), count))
    seen = np.empty((len(TARGET_FIELDS), count))
    samples = trace.shape[1]
    decays = step_decays(plant_scalars, dt_s)
    for b in numba.prange((count + BLOCK - 1) // BLOCK):
        lo, hi = b * BLOCK, min(b * BLOCK + BLOCK, count)
        thread_memo = memo[numba.get_thread_id()]  # this thread's memo of ideal weaves (`weave.MEMO`)
        previous_time = clock_s  # the controller's clock: dt added once per step, as ControllerState.time_s
        for k in range(first_step, end_step):
            time_s = k * dt_s
            last = k == steps
            sample = sample_index(k, steps, record_every, samples)
            hidden = has_camera and hidden_at(hidden_starts, hidden_ends, time_s)
            if has_camera and lo == 0:
                sight_hidden[k] = hidden
            row = k - first_step
            for i in range(lo, hi):
                gust_n = gust_e = 0.0
                if has_gust:
                    gust_n, gust_e = gust_ned_at(gust_parameters, gust, i, state[STATE_HEADING, i])
                kinematics_at(plant_parameters, plant_scalars, state, i, gust_n, gust_e, kinematics)
                if target_kind == TRACK:
                    t_n, t_e, t_vn, t_ve, t_rate = track_state_at(target, time_s)
                else:
                    t_n, t_e, t_vn, t_ve, t_rate = constant_velocity_at(target, i, time_s)
                north, east = state[NORTH, i], state[EAST, i]
                visible = searching = math.nan
                if has_camera:
                    s_n, s_e, s_vn, s_ve, in_view, fixed, looking = camera_step_at(
                        camera, sensor, i, normals[row], north, east, altitude_m[i], kinematics[BANK, i],
                        kinematics[HEADING, i], t_n, t_e, time_s, dt_s, hidden)
                    sight_visible[k, i] = in_view
                    sight_reacquired[k, i] = reacquired_at(fixed, math.hypot(s_n - t_n, s_e - t_e))
                    visible, searching = 1.0 if in_view else 0.0, 1.0 if looking else 0.0
                    seen[T_NORTH, i], seen[T_EAST, i], seen[T_NORTH_MPS, i] = s_n, s_e, s_vn
                    seen[T_EAST_MPS, i], seen[T_TURN_RATE, i] = s_ve, 0.0
                else:
                    seen[T_NORTH, i], seen[T_EAST, i], seen[T_NORTH_MPS, i] = t_n, t_e, t_vn
                    seen[T_EAST_MPS, i], seen[T_TURN_RATE, i] = t_ve, t_rate
                # What the UAV knows of itself (the law's kinematics, in the air mass once convoying).
                if noisy:
                    seen_n, seen_e = observed_at(kinematics, law_kinematics, navigation, i, north, east)
                    navigation_step_at(navigation_parameters, navigation, i, navigation_normals[row, i],
                                       navigation_normals[row, count + i], navigation_normals[row, 2 * count + i])
                else:
                    seen_n, seen_e = north, east
                    for r in range(len(KINEMATIC_ROWS)):
                        law_kinematics[r, i] = kinematics[r, i]
                # The session's flags read the target's velocity as seen, not as the controller's
                # step leaves it in `seen` (smoothed, with a camera).
                estimate_n, estimate_e = seen[T_NORTH, i], seen[T_EAST, i]
                seen_vn, seen_ve = seen[T_NORTH_MPS, i], seen[T_EAST_MPS, i]
                controller_step_at(controller, law_kinematics, seen, control, thread_memo, errors, i, seen_n,
                                   seen_e, dt_s, previous_time)
                wind_n, wind_e = kinematics[WIND_NORTH, i], kinematics[WIND_EAST, i]
                convoying, weaving = pattern_flags_at(controller, control, i, seen_vn, seen_ve, wind_n, wind_e,
                                                      own_weave)
                distance = session_update_at(controller, control, meter, settled, i, time_s, k >= settle_step, north,
                                             east, t_n, t_e, t_vn, t_ve, wind_n, wind_e)
                if convoying:  # convoy's errors are in the air mass
                    to_air_mass_at(law_kinematics, i)
                if weaving:
                    if not shared_memory and not was_weaving[i]:
                        for r in range(MEMORY_ROWS):
                            weave_memory[r, i] = fresh_weave_memory[r, i]
                    own = memory if shared_memory else weave_memory
                    bank_cmd = law_command(weave_kernel, weave_parameters, own, errors, law_kinematics, i, dt_s)[0]
                else:
                    bank_cmd = law_command(kernel, law_parameters, memory, errors, law_kinematics, i, dt_s)[0]
                was_weaving[i] = weaving
                if sample >= 0:
                    record_at(trace, sample, i, state, kinematics, errors, i, bank_cmd, altitude_m[i])
                    provider_trace[TARGET_NORTH, sample, i] = t_n
                    provider_trace[TARGET_EAST, sample, i] = t_e
                    provider_trace[ESTIMATE_NORTH, sample, i] = estimate_n
                    provider_trace[ESTIMATE_EAST, sample, i] = estimate_e
                    provider_trace[VISIBLE, sample, i] = visible
                    provider_trace[SEARCHING, sample, i] = searching
                    provider_trace[DISTANCE, sample, i] = distance
                    provider_trace[TRACE_MODE, sample, i] = control[MODE, i]
                    provider_trace[TRACE_PHASE, sample, i] = control[PHASE, i] if convoying else math.nan
                if not last:
                    step_at(plant_parameters, plant_scalars, state, i, bank_cmd, control[AIRSPEED_COMMAND, i], gust_n,
                            gust_e, dt_s, decays)
                    if has_gust:
                        gust_step_at(gust_parameters, gust, i, plant_normals[row, i], plant_normals[row, count + i],
                                     plant_normals[row, 2 * count + i])
            previous_time = previous_time + dt_s


def supports(plant: object, provider: object, law: GuidanceLaw) -> bool:
    """Whether `fly_tracking` runs this combination: a TrackingProvider (with or without its camera)
    after a TargetTrack or constant-velocity targets, on the kinematic plant (turbulence and
    navigation noise included), whose airspeed is commanded by the controller's range alone, with
    a law that has a kernel (not a set of them) and a weave law that has one."""
    from fwguide.tracking.provider import TrackingProvider

    if type(plant) is not KinematicPlant or not isinstance(provider, TrackingProvider):
        return False
    if not isinstance(provider.target, (TargetTrack, ConstantVelocityTargets)):
        return False
    if plant.variable_airspeed != (provider.controller.speed_range is not None):
        return False
    return not isinstance(law, LawSet) and compiled_law(law)


def run(plant: KinematicPlant, provider: TrackingProvider, session: TrackingSession, law: GuidanceLaw,
        initial_state: UAVState, steps: int, dt_s: float, record_every: int, samples: int,
        noise: RunNoise) -> tuple[UAVState, np.ndarray, np.ndarray]:
    """Fly a run through `fly_tracking`: (final state, trace (LOOP_TRACE, samples, N), provider
    trace (TRACKING_TRACE, samples, N)). The session (fresh from `provider.begin`) holds the run's
    controller state, capture meter and settled sums afterwards, as the NumPy loop leaves them."""
    count = initial_state.count
    if session.control.time_s != 0.0:
        raise ValueError("the compiled tracking loop flies a session from its start (provider.begin)")
    weave_law = session.weave_law
    if not compiled_law(weave_law):
        raise TypeError(f"the weave law {type(weave_law).__name__} has no kernel")
    shared = isinstance(weave_law, type(law))
    memory = memory_block(law.initial_memory(count), law.memory_rows, count)
    weave_memory = memory if shared else memory_block(weave_law.initial_memory(count), weave_law.memory_rows, count)
    fresh = weave_memory.copy()
    if isinstance(provider.target, TargetTrack):
        kind, target = TRACK, provider.target.segment_block
    else:
        kind, target = BATCH, provider.target.target_block
        if target.shape[1] != count:
            raise ValueError(f"{target.shape[1]} targets for {count} UAVs")
    controller = provider.controller.parameter_block(count)
    control = session.control.block.copy()
    state = plant.state_block(initial_state)
    altitude = column(initial_state.altitude_m, count)
    trace = np.full((len(LOOP_TRACE), samples, count), np.nan)
    provider_trace = np.full((len(TRACKING_TRACE), samples, count), np.nan)
    sensor, sight = provider.sensor, session.sight
    was_weaving = np.zeros(count, dtype=np.bool_)
    if sensor is not None:
        assert session.sensor_state is not None and sight is not None
        camera, sensor_block = sensor.parameters, session.sensor_state.block.copy()
        starts, ends = sensor.hidden_starts, sensor.hidden_ends
        visible, reacquired, hidden = sight.visible, sight.reacquired, sight.hidden
        # The camera's normals, drawn from its stream stretch by stretch as the NumPy loop draws
        # them step by step (the same numbers), at most noise.NORMALS_PER_STRETCH at a time.
        stretch = noise.stretch(count, steps, step_normals(count))
    else:
        camera, sensor_block = np.empty(0), np.empty((0, count))
        starts = ends = np.empty(0)
        visible = reacquired = np.empty((0, count), dtype=np.bool_)
        hidden = np.empty(0, dtype=np.bool_)
        stretch = noise.stretch(count, steps)
    no_normals = np.empty((0, step_normals(count)))
    parameters, weave_parameters = law.parameter_block(count), weave_law.parameter_block(count)
    plant_parameters = plant.parameter_block(count)
    first, clock = 0, 0.0
    while first <= steps:
        end = min(first + stretch, steps + 1)
        normals = session.rng.standard_normal((end - first, step_normals(count))) if sensor is not None \
            else no_normals
        plant_normals, navigation_normals = noise.draw(first, end, steps, count)
        with MEMO_LOCK:
            fly_tracking(kernel_id(law), parameters, memory, kernel_id(weave_law), weave_parameters, weave_memory,
                         fresh, shared, session.own_weave, was_weaving, kind, target, controller, control, MEMO,
                         session.meter.block, session.sums, int(session.settle_step), sensor is not None, camera,
                         sensor_block, normals, starts, ends, visible, reacquired, hidden, plant_parameters,
                         plant.scalar_parameters, state, altitude, noise.gust_parameters, noise.gust, plant_normals,
                         noise.navigation_parameters, noise.navigation, navigation_normals, first, end, clock,
                         int(steps), float(dt_s), int(record_every), trace, provider_trace)
        for _ in range(first, end):
            clock += dt_s
        first = end
    session.control = ControllerState(control, clock)
    session.settled = max(0, steps + 1 - session.settle_step)
    if sensor is not None:
        session.sensor_state = SensorState(sensor_block)
    return plant.state_of(state, initial_state.altitude_m, noise.final_gust), trace, provider_trace
