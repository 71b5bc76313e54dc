"""The tracking engine: N UAVs following ground targets in lock-step.

Each step: target truth → what the UAV knows of it (the truth, or the camera pipeline's
filtered estimate) → mode controller (loiter/convoy errors) → the Dubins law → plant step.
Distance metrics always use the truth. Settled = the last half of the run.

Metrics per UAV: mode (final), mode_switches, mean_distance_m, mean_distance_error_fraction
((mean − R_d)/R_d), max_distance_deviation_fraction (max |R − mean R|/R_d, Table 1's measure),
distance_rms_error_m (RMS of R − R_d), all over the settled part; target_in_view_fraction with a
camera (NaN without).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fwguide.guidance.base import GuidanceLaw
from fwguide.guidance.smc import DubinsSMC, WeaveDubinsSMC
from fwguide.sim.capture_metrics import CaptureMeter
from fwguide.sim.sight_metrics import SightMeter
from fwguide.sim.engine import Plant, StateT
from fwguide.sim.heap import reserve_heap
from fwguide.targets import ConstantVelocityTargets, TargetTrack, velocity_through_air
from fwguide.tracking.convoy import CIRCLING
from fwguide.tracking.modes import TrackingController, air_frame_kinematics

if TYPE_CHECKING:
    from fwguide.tracking.camera_loop import CameraInTheLoop

TRACKING_TRACE = ("north_m", "east_m", "bank_rad", "target_north_m", "target_east_m", "estimate_north_m",
                  "estimate_east_m", "distance_m", "mode", "heading_rad",
                  "convoy_phase", "target_visible", "searching", "airspeed_mps")
SIGHT_METRICS = ("target_in_view_fraction", "target_in_view_fraction_after_capture", "reacquisition_time_s",
                 "reacquisitions_missed")
"""The camera's metrics (`sight_metrics`), NaN without a camera."""


def weave_law_of(law: GuidanceLaw) -> GuidanceLaw:
    """The convoy law for a Dubins law: the same parameters on the full-domain surface."""
    if isinstance(law, DubinsSMC) and not isinstance(law, WeaveDubinsSMC):
        from dataclasses import fields

        return WeaveDubinsSMC(**{f.name: getattr(law, f.name) for f in fields(law)})
    return law


@dataclass(frozen=True)
class TrackingResult:
    time_s: np.ndarray
    trace: dict[str, np.ndarray]  # (T, N) each
    metrics: dict[str, np.ndarray]  # (N,) each
    final_state: object
    controller_state: object

    def column(self, name: str, uav: int = 0) -> np.ndarray:
        return self.trace[name][:, uav]


def simulate_tracking(plant: Plant[StateT], law: GuidanceLaw, controller: TrackingController,
                      target: TargetTrack | ConstantVelocityTargets, initial_state: StateT, *, duration_s: float,
                      dt_s: float, record_every: int = 1, seed: int = 0, sensor: CameraInTheLoop | None = None,
                      convoy_law: GuidanceLaw | None = None) -> TrackingResult:
    """Fly every UAV of `initial_state` after `target` (a TargetTrack or a batch) with
    `controller` (TrackingController) and `law` (the Dubins law; in convoy mode `convoy_law`,
    default: the same law's full-domain weave surface). `sensor` (a CameraInTheLoop) replaces the
    truth the controller sees by its estimate."""
    if convoy_law is None:
        convoy_law = weave_law_of(law)
    reserve_heap()
    steps = max(1, int(round(duration_s / dt_s)))
    count = initial_state.count
    truth = target.state(0.0)
    kinematics = plant.kinematics(initial_state)
    plant_rng, sensor_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    sensor_state = sensor.initial(count, truth, sensor_rng) if sensor is not None else None
    # The controller starts from what the UAV knows: with a camera, the hand-off cue.
    known = sensor.estimate(sensor_state) if sensor is not None and sensor_state is not None else truth
    relative_n, relative_e = velocity_through_air(known, kinematics)
    speed0 = np.broadcast_to(np.hypot(relative_n, relative_e), (count,))
    course0 = np.broadcast_to(np.arctan2(relative_e, relative_n), (count,))
    control = controller.initial(count, speed0, course0)
    plan = controller.capture_plan(initial_state.north_m, initial_state.east_m, kinematics, truth)
    meter = CaptureMeter(controller.standoff_m, plan["band_fraction"], plan["period_s"], plan["convoy"],
                         np.hypot(initial_state.north_m - truth.north_m, initial_state.east_m - truth.east_m))
    memory = law.initial_memory(count)
    state = initial_state
    records = list(range(0, steps + 1, record_every))
    if records[-1] != steps:
        records.append(steps)
    trace = {name: np.full((len(records), count), np.nan) for name in TRACKING_TRACE}
    times = np.empty(len(records))
    settle_step = steps // 2
    settled = 0
    sum_r = np.zeros(count)
    sum_r2 = np.zeros(count)
    r_min = np.full(count, np.inf)
    r_max = np.full(count, -np.inf)
    sum_err2 = np.zeros(count)
    sight = SightMeter(steps, count, dt_s, sensor.hidden_intervals_s) if sensor is not None else None
    sample = 0
    for k in range(steps + 1):
        time_s = k * dt_s
        truth = target.state(time_s)
        kinematics = plant.kinematics(state)
        if sensor is not None:
            assert sensor_state is not None
            assert sight is not None
            seen, sensor_state, report = sensor.step(sensor_state, state, kinematics, truth, time_s, dt_s, sensor_rng)
            sight.update(k, report.visible, report.fixed, report.hidden,
                         np.hypot(seen.north_m - truth.north_m, seen.east_m - truth.east_m))
            visible, searching = report.visible.astype(float), report.searching.astype(float)
        else:
            seen = truth
            visible = searching = np.full(count, np.nan)
        errors, control = controller.step(control, state.north_m, state.east_m, kinematics, seen, dt_s)
        convoying = controller.convoying(control, seen, kinematics)
        law_kinematics = kinematics
        if np.any(convoying) and not kinematics.still_air:
            law_kinematics = air_frame_kinematics(kinematics, convoying)  # convoy errors are in the air mass
        weaving = controller.weaving(control, seen, kinematics)
        if np.any(weaving):
            weave_cmd, weave_memory = convoy_law.command(errors, law_kinematics, memory, dt_s)
            if np.all(weaving):
                bank_cmd, memory = weave_cmd, weave_memory
            else:
                other_cmd, other_memory = law.command(errors, law_kinematics, memory, dt_s)
                bank_cmd = np.where(weaving, weave_cmd, other_cmd)
                # np.asarray, as np.where does: a memoryless law's None memory becomes an object array
                # (which such a law ignores); numpy's stubs do not take None itself.
                memory = np.where(weaving, np.asarray(weave_memory), np.asarray(other_memory))
        else:
            bank_cmd, memory = law.command(errors, law_kinematics, memory, dt_s)
        offset_n, offset_e = state.north_m - truth.north_m, state.east_m - truth.east_m
        distance = np.hypot(offset_n, offset_e)
        u_n, u_e = velocity_through_air(truth, kinematics)
        # Ahead of the target does not count against a convoy capture that is circling it.
        ahead = (offset_n * u_n + offset_e * u_e > 0.0) & (control.convoy.phase != CIRCLING)
        meter.update(time_s, distance, ahead)
        if k >= settle_step:
            settled += 1
            sum_r += distance
            sum_r2 += distance * distance
            sum_err2 += (distance - controller.standoff_m) ** 2
            r_min = np.minimum(r_min, distance)
            r_max = np.maximum(r_max, distance)
        if sample < len(records) and records[sample] == k:
            times[sample] = time_s
            for name, values in (("north_m", state.north_m), ("east_m", state.east_m), ("bank_rad", state.bank_rad),
                                 ("target_north_m", truth.north_m), ("target_east_m", truth.east_m),
                                 ("estimate_north_m", seen.north_m), ("estimate_east_m", seen.east_m),
                                 ("distance_m", distance), ("mode", control.mode), ("heading_rad", state.heading_rad),
                                 ("convoy_phase", np.where(convoying, control.convoy.phase, np.nan)),
                                 ("target_visible", visible), ("searching", searching),
                                 ("airspeed_mps", kinematics.airspeed_mps)):
                trace[name][sample] = values
            sample += 1
        if k < steps:
            state = plant.step(state, bank_cmd, dt_s, plant_rng, airspeed_cmd_mps=control.airspeed_command_mps)
    mean = sum_r / settled
    capture = meter.metrics()
    standoff = controller.standoff_m
    metrics = {
        "mean_distance_m": mean,
        "mean_distance_error_fraction": (mean - standoff) / standoff,
        "max_distance_deviation_fraction": np.maximum(r_max - mean, mean - r_min) / standoff,
        "distance_rms_error_m": np.sqrt(sum_err2 / settled),
        "mode_switches": control.switches.astype(float),
        "mode_code": control.mode.astype(float),
        **capture,
        **(sight.metrics(capture["capture_time_s"]) if sight is not None else
           {name: np.full(count, np.nan) for name in SIGHT_METRICS}),
        "capture_time_bound_s": plan["bound_s"],
        "pattern_period_s": plan["period_s"],
        "capture_band_fraction": plan["band_fraction"],
        "recaptures": control.recaptures.astype(float),
    }
    return TrackingResult(times, trace, metrics, state, control)
