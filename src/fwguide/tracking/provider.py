"""A tracking mode as the engine's path provider, THESIS §10.

The engine (`sim/engine.simulate`) flies a provider as it flies a path: each step it asks the
provider for the errors its law flies. A provider moves with what the UAV knows of the target
(the truth, or the camera pipeline's filtered estimate), keeps its own state (the mode, the
convoy's capture and weave, the camera's filter), may ask the plant for an airspeed, and adds its
own metrics. `TrackingProvider.begin` starts one run and returns its `TrackingSession`, which the
engine steps:

    session.step(...)  -> ProvidedErrors   errors and kinematics for the law; the UAVs on the
                                           pattern's turns (`session.weave_law` flies them); the
                                           airspeed command (None: the plant's cruise)
    session.trace_values() -> {name: (N,)} the provider's own trace (TRACKING_TRACE)
    session.metrics() -> {name: (N,)}      at the end of the run

Metrics per UAV: mode_code (final), mode_switches, mean_distance_m, mean_distance_error_fraction
((mean − R_d)/R_d), max_distance_deviation_fraction (max |R − mean R|/R_d, Table 1's measure),
distance_rms_error_m (RMS of R − R_d), all over the settled part (the last half of the run); the
capture metrics (`tracking.capture_metrics`); the camera's (`tracking.sight_metrics`, NaN without
a camera). Distances always use the truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from fwguide.guidance.base import GuidanceLaw
from fwguide.guidance.smc import WeaveDubinsSMC
from fwguide.messages import PathErrors
from fwguide.messages import Kinematics, UAVState
from fwguide.messages import TargetState
from fwguide.targets import ConstantVelocityTargets, TargetTrack, velocity_through_air
from fwguide.compiled import (AIRSPEED, COS_HEADING, GROUND_EAST, GROUND_NORTH, SIN_HEADING, STILL_AIR, WIND_EAST,
                              WIND_NORTH, block_of, column, kinematics_block, maximum, minimum, njit)
from fwguide.tracking.capture_metrics import CaptureMeter, meter_update_at
from fwguide.tracking.convoy_state import CIRCLING, JOIN, MODE, P_FASTEST, P_STANDOFF, PHASE, PROVISIONAL
from fwguide.tracking.modes import ControllerState, TrackingController
from fwguide.tracking.sight_metrics import SightMeter
from fwguide.tracking.step import flies_convoy, on_pattern

if TYPE_CHECKING:
    from fwguide.tracking.camera_loop import CameraInTheLoop

TRACKING_TRACE = ("target_north_m", "target_east_m", "estimate_north_m", "estimate_east_m", "distance_m", "mode",
                  "convoy_phase", "target_visible", "searching")
"""The provider's trace fields, recorded beside the engine's (`sim.engine.TRACE_FIELDS`)."""
SIGHT_METRICS = ("target_in_view_fraction", "target_in_view_fraction_after_capture", "reacquisition_time_s",
                 "reacquisitions_missed")
"""The camera's metrics (`sight_metrics`), NaN without a camera."""


TARGET_POSITION_VELOCITY = ("north_m", "east_m", "north_mps", "east_mps")
WIND_FIELDS = ("wind_north_mps", "wind_east_mps")
"""The rows of a TargetState and of Kinematics the session's updates read."""
SETTLED_FIELDS = ("sum_m", "sum_error2_m2", "min_m", "max_m")
"""A session's sums of the distance R over the settled part of the run (its last half)."""
SETTLED_SUM, SETTLED_ERROR2, SETTLED_MIN, SETTLED_MAX = range(len(SETTLED_FIELDS))


@njit
def to_air_mass_at(kinematics: np.ndarray, i: int) -> None:
    """Column i of a KINEMATIC_ROWS block as seen from the air mass (ground velocity = air
    velocity, no wind), for the convoy, whose errors are in that frame; unchanged in still air
    (where they already are)."""
    if kinematics[STILL_AIR, i] == 0.0:
        airspeed = kinematics[AIRSPEED, i]
        kinematics[GROUND_NORTH, i] = airspeed * kinematics[COS_HEADING, i]
        kinematics[GROUND_EAST, i] = airspeed * kinematics[SIN_HEADING, i]
        kinematics[WIND_NORTH, i] = 0.0
        kinematics[WIND_EAST, i] = 0.0


@njit
def _to_air_mass(kinematics: np.ndarray, mask: np.ndarray) -> None:
    for i in range(mask.size):
        if mask[i]:
            to_air_mass_at(kinematics, i)


def in_air_mass(kinematics: Kinematics, mask: np.ndarray) -> Kinematics:
    """The kinematics of the UAVs in `mask` as seen from the air mass (`to_air_mass_at`)."""
    count = mask.size
    block = kinematics_block(kinematics, count)
    _to_air_mass(block, column(mask, count, bool))
    return replace(kinematics, ground_north_mps=block[GROUND_NORTH], ground_east_mps=block[GROUND_EAST],
                   wind_north_mps=block[WIND_NORTH], wind_east_mps=block[WIND_EAST])


@njit
def pattern_flags_at(P: np.ndarray, S: np.ndarray, i: int, seen_north_mps: float, seen_east_mps: float,
                     wind_north_mps: float, wind_east_mps: float, own_weave: bool) -> tuple[bool, bool]:
    """(convoying, on the pattern's turns) of UAV i after its controller step, for the target's
    velocity as seen: the pattern's turns are the weave's (and, for a law without a weave law of
    its own, joining the capture line too: its geometry assumes the pattern's full-rate turn;
    measured at ρ = 0.3, R_d = 1.6·r: flown by smc-linear, vector-field, nlgl or plos themselves,
    5 of 8 starts never captured, cycling between fall-back and join; handed over, all 8 captured)."""
    slower = math.hypot(seen_north_mps - wind_north_mps, seen_east_mps - wind_east_mps) < P[P_FASTEST, i]
    convoying = flies_convoy(S[MODE, i], S[PROVISIONAL, i], slower)
    weaving = convoying and on_pattern(S[PHASE, i])
    if not own_weave:
        weaving = weaving or (convoying and S[PHASE, i] == JOIN)
    return convoying, weaving


@njit
def session_update_at(P: np.ndarray, S: np.ndarray, meter: np.ndarray, settled: np.ndarray, i: int,
                      time_s: float, is_settled: bool, north_m: float, east_m: float, target_north_m: float,
                      target_east_m: float, target_north_mps: float, target_east_mps: float, wind_north_mps: float,
                      wind_east_mps: float) -> float:
    """The distance R of UAV i to the target (the truth), fed to the capture meter (ahead of the
    target does not count against a convoy capture that is circling it) and, once `is_settled`,
    to the settled sums."""
    offset_n, offset_e = north_m - target_north_m, east_m - target_east_m
    distance = math.hypot(offset_n, offset_e)
    ahead = offset_n * (target_north_mps - wind_north_mps) + offset_e * (target_east_mps - wind_east_mps) > 0.0 \
        and S[PHASE, i] != CIRCLING
    meter_update_at(meter, i, time_s, distance, ahead)
    if is_settled:
        error = distance - P[P_STANDOFF, i]
        settled[SETTLED_SUM, i] = settled[SETTLED_SUM, i] + distance
        settled[SETTLED_ERROR2, i] = settled[SETTLED_ERROR2, i] + error * error
        settled[SETTLED_MIN, i] = minimum(settled[SETTLED_MIN, i], distance)
        settled[SETTLED_MAX, i] = maximum(settled[SETTLED_MAX, i], distance)
    return distance


@njit
def _session_updates(P: np.ndarray, S: np.ndarray, meter: np.ndarray, settled: np.ndarray, time_s: float,
                     is_settled: bool, north_m: np.ndarray, east_m: np.ndarray, truth: np.ndarray, seen: np.ndarray,
                     wind: np.ndarray, seen_wind: np.ndarray, own_weave: bool, flags: np.ndarray,
                     distance: np.ndarray) -> None:
    """`pattern_flags_at` and `session_update_at` of every UAV: flags (2, N) convoying and
    weaving; truth and seen (2 + 2, N) target positions and velocities; wind and seen_wind (2, N)."""
    for i in range(S.shape[1]):
        convoying, weaving = pattern_flags_at(P, S, i, seen[2, i], seen[3, i], seen_wind[0, i], seen_wind[1, i],
                                              own_weave)
        flags[0, i], flags[1, i] = convoying, weaving
        distance[i] = session_update_at(P, S, meter, settled, i, time_s, is_settled, north_m[i], east_m[i],
                                        truth[0, i], truth[1, i], truth[2, i], truth[3, i], wind[0, i], wind[1, i])


@dataclass(frozen=True)
class ProvidedErrors:
    """What a provider hands the engine at one step, for N UAVs."""

    errors: PathErrors
    """The errors the law flies."""
    law_kinematics: Kinematics
    """The kinematics the law sees (convoy's errors are in the air mass: there, air-frame kinematics)."""
    weaving: np.ndarray | None
    """(N,) bool: UAVs on convoy's weave, flown by their law's `weave_law()`; None: none are."""
    airspeed_command_mps: np.ndarray | None
    """(N,) the airspeed the pattern asks of the plant; None: the plant's cruise (or the law's)."""


@dataclass(frozen=True)
class TrackingProvider:
    """Tracking as a path provider: `controller` (TrackingController) after `target` (a
    TargetTrack or a batch), seen through `sensor` (a CameraInTheLoop) or as the truth."""

    controller: TrackingController
    target: TargetTrack | ConstantVelocityTargets
    sensor: CameraInTheLoop | None = None
    roll_time_constant_s: float = 0.0
    """τ_φ of the plant's bank loop, for the weave's own surface (`weave_law`)."""

    def begin(self, law: GuidanceLaw, initial_state: UAVState, kinematics: Kinematics, steps: int, dt_s: float,
              rng: np.random.Generator) -> TrackingSession:
        """A run of `law` for `steps` steps from `initial_state`; `rng` is the camera's stream."""
        return TrackingSession(self, law, initial_state, kinematics, steps, dt_s, rng)


class TrackingSession:
    """One run of a TrackingProvider (mutable: it accumulates the run's metrics)."""

    def __init__(self, provider: TrackingProvider, law: GuidanceLaw, initial_state: UAVState, kinematics: Kinematics,
                 steps: int, dt_s: float, rng: np.random.Generator) -> None:
        controller, sensor = provider.controller, provider.sensor
        self.provider, self.rng, self.dt_s = provider, rng, dt_s
        own = law.weave_law()
        self.own_weave = own is not None
        self.weave_law: GuidanceLaw = own if own is not None else WeaveDubinsSMC(
            dubins_radius_m=controller.turn_radius_m, roll_time_constant_s=provider.roll_time_constant_s)
        """What flies the pattern's turns (`ProvidedErrors.weaving`): the law's own `weave_law()`,
        else the pattern's arcs, the full-domain Dubins surface at the pattern's turn radius r."""
        count = initial_state.count
        truth = provider.target.state(0.0)
        self.sensor_state = sensor.initial(count, truth, rng) if sensor is not None else None
        # The controller starts from what the UAV knows: with a camera, the hand-off cue.
        known = sensor.estimate(self.sensor_state) if sensor is not None and self.sensor_state is not None else truth
        relative_n, relative_e = velocity_through_air(known, kinematics)
        speed0 = np.broadcast_to(np.hypot(relative_n, relative_e), (count,))
        course0 = np.broadcast_to(np.arctan2(relative_e, relative_n), (count,))
        self.control: ControllerState = controller.initial(count, speed0, course0)
        plan = controller.capture_plan(initial_state.north_m, initial_state.east_m, kinematics, truth)
        self.plan = plan
        self.meter = CaptureMeter(controller.standoff_m, plan["band_fraction"], plan["period_s"], plan["convoy"],
                                  np.hypot(initial_state.north_m - truth.north_m, initial_state.east_m - truth.east_m))
        self.sight = SightMeter(steps, count, dt_s, sensor.hidden_intervals_s) if sensor is not None else None
        self.settle_step = steps // 2
        self.settled = 0
        self.sums = np.zeros((len(SETTLED_FIELDS), count))
        self.sums[SETTLED_MIN], self.sums[SETTLED_MAX] = np.inf, -np.inf
        self._trace: dict[str, np.ndarray] = {}

    def step(self, k: int, time_s: float, state: UAVState, kinematics: Kinematics, seen_north_m: np.ndarray,
             seen_east_m: np.ndarray, seen_kinematics: Kinematics) -> ProvidedErrors:
        """The errors at step `k`: `state`/`kinematics` the truth (distances, the camera's pose),
        `seen_*` the navigation solution the controller flies on (the truth without navigation noise)."""
        provider, dt_s = self.provider, self.dt_s
        controller, sensor = provider.controller, provider.sensor
        truth = provider.target.state(time_s)
        count = state.count
        seen: TargetState
        if sensor is not None:
            assert self.sensor_state is not None and self.sight is not None
            seen, self.sensor_state, report = sensor.step(self.sensor_state, state, kinematics, truth, time_s, dt_s,
                                                          self.rng)
            self.sight.update(k, report.visible, report.fixed, report.hidden,
                              np.hypot(seen.north_m - truth.north_m, seen.east_m - truth.east_m))
            visible, searching = report.visible.astype(float), report.searching.astype(float)
        else:
            seen = truth
            visible = searching = np.full(count, np.nan)
        errors, control = controller.step(self.control, seen_north_m, seen_east_m, seen_kinematics, seen, dt_s)
        self.control = control
        settled = k >= self.settle_step
        self.settled += settled
        flags, distance = np.empty((2, count), dtype=bool), np.empty(count)
        _session_updates(controller.parameter_block(count), control.block, self.meter.block, self.sums, float(time_s),
                         settled, column(state.north_m, count), column(state.east_m, count),
                         block_of(truth, TARGET_POSITION_VELOCITY, count), block_of(seen, TARGET_POSITION_VELOCITY, count),
                         block_of(kinematics, WIND_FIELDS, count), block_of(seen_kinematics, WIND_FIELDS, count),
                         self.own_weave, flags, distance)
        convoying, weaving = flags
        law_kinematics = seen_kinematics
        if np.any(convoying) and not seen_kinematics.still_air:
            law_kinematics = in_air_mass(seen_kinematics, convoying)  # convoy errors are in the air mass
        self._trace = {"target_north_m": truth.north_m, "target_east_m": truth.east_m,
                       "estimate_north_m": seen.north_m, "estimate_east_m": seen.east_m, "distance_m": distance,
                       "mode": control.mode, "convoy_phase": np.where(convoying, control.convoy.phase, np.nan),
                       "target_visible": visible, "searching": searching}
        return ProvidedErrors(errors, law_kinematics, weaving if np.any(weaving) else None,
                              control.airspeed_command_mps)

    def trace_values(self) -> dict[str, np.ndarray]:
        """The provider's trace fields at the last step."""
        return self._trace

    @property
    def final_state(self) -> ControllerState:
        return self.control

    def metrics(self) -> dict[str, np.ndarray]:
        """The run's metrics (the module docstring lists them)."""
        count = self.sums.shape[1]
        standoff = self.provider.controller.standoff_m
        mean = self.sums[SETTLED_SUM] / self.settled
        capture = self.meter.metrics()
        plan, control = self.plan, self.control
        return {
            "mean_distance_m": mean,
            "mean_distance_error_fraction": (mean - standoff) / standoff,
            "max_distance_deviation_fraction": np.maximum(self.sums[SETTLED_MAX] - mean,
                                                          mean - self.sums[SETTLED_MIN]) / standoff,
            "distance_rms_error_m": np.sqrt(self.sums[SETTLED_ERROR2] / self.settled),
            "mode_switches": control.switches.astype(float),
            "mode_code": control.mode.astype(float),
            **capture,
            **(self.sight.metrics(capture["capture_time_s"]) if self.sight is not None else
               {name: np.full(count, np.nan) for name in SIGHT_METRICS}),
            "capture_time_bound_s": plan["bound_s"],
            "pattern_period_s": plan["period_s"],
            "capture_band_fraction": plan["band_fraction"],
            "recaptures": control.recaptures.astype(float),
        }

