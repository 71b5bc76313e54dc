"""Choosing and running the tracking mode, THESIS §10.

`choose_mode(ρ, R_d/r, allowed)`: loiter when the circle is flyable (`loiter.feasible_exact`,
the condition the simulations support — docs/tracking.md), else convoy when its predicted
deviation (the ideal weave, `convoy.predicted_convoy_deviation`) is within the allowed error
fraction, else neither — with the reason. `TrackingController` runs a mode per UAV: "loiter" and
"convoy" are the operator's choice (with a warning and the expected error when infeasible);
"auto" approaches the target on the loiter geometry while it averages the target's speed over
`estimate_window_s`, then chooses, and re-chooses when the running estimate (time constant
`estimate_window_s`) moves the choice for longer than a window. When neither mode is feasible
the UAV keeps convoying (loiter if the target is faster than the UAV) and the mode is "none".
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fwguide.tracking.convoy import ConvoyGeometry, ConvoyState, predicted_convoy_deviation
from fwguide.tracking.loiter import LoiterGeometry, feasible_exact

NONE, LOITER, CONVOY, APPROACH = 0, 1, 2, 3
MODE_NAMES = {NONE: "none", LOITER: "loiter", CONVOY: "convoy", APPROACH: "approach"}


def choose_mode(speed_ratio: float, standoff_over_r: float, allowed_error_fraction: float) -> tuple[int, str]:
    """(mode, reason) for a target at ρ = v_t/v_a and a standoff R_d/r."""
    rho = float(speed_ratio)
    if feasible_exact(rho, 1.0, standoff_over_r, 1.0):
        return LOITER, f"loiter feasible: R_d/r = {standoff_over_r:.3g} ≥ (1 + ρ)² = {(1 + rho) ** 2:.3g}"
    if not 0.0 < rho < 1.0:
        return NONE, (f"neither feasible: the target ({rho:.3g}·v_a) is not slower than the UAV, so it can "
                      "neither circle nor follow it")
    deviation = predicted_convoy_deviation(rho, standoff_over_r)
    if deviation <= allowed_error_fraction:
        return CONVOY, (f"loiter infeasible (R_d/r = {standoff_over_r:.3g} < (1 + ρ)² = {(1 + rho) ** 2:.3g}); "
                        f"convoy deviation {deviation:.3g}·R_d within the allowed {allowed_error_fraction:.3g}")
    return NONE, (f"neither feasible: loiter needs R_d/r ≥ (1 + ρ)² = {(1 + rho) ** 2:.3g} (have "
                  f"{standoff_over_r:.3g}); convoy's expected deviation {deviation:.3g}·R_d exceeds the allowed "
                  f"{allowed_error_fraction:.3g}")


def expected_error(mode: str, speed_ratio: float, standoff_over_r: float) -> tuple[bool, str]:
    """(feasible, message) for an operator's choice."""
    rho = float(speed_ratio)
    if mode == "loiter":
        ok = bool(feasible_exact(rho, 1.0, standoff_over_r, 1.0))
        if ok:
            return True, "loiter feasible"
        return False, (f"loiter infeasible for ρ = {rho:.3g}: R_d/r = {standoff_over_r:.3g} < (1 + ρ)² = "
                       f"{(1 + rho) ** 2:.3g}; the distance will not hold (it widens where the UAV flies against "
                       "the target)")
    if not 0.0 < rho < 1.0:
        return False, f"convoy infeasible: the target ({rho:.3g}·v_a) is not slower than the UAV"
    deviation = predicted_convoy_deviation(rho, standoff_over_r)
    return True, f"convoy: expect a distance deviation of about {deviation:.3g}·R_d"


@dataclass(frozen=True)
class ControllerState:
    mode: np.ndarray
    convoy: ConvoyState
    speed_estimate_mps: np.ndarray
    candidate: np.ndarray
    candidate_time_s: np.ndarray
    switches: np.ndarray
    time_s: float


@dataclass(frozen=True)
class TrackingController:
    """Per-UAV mode logic and the errors the Dubins law flies. `mode`: auto, loiter or convoy."""

    mode: str
    standoff_m: float
    turn_radius_m: float
    airspeed_mps: float
    allowed_error_fraction: float = 0.2
    direction: int = 1
    estimate_window_s: float = 10.0

    def __post_init__(self) -> None:
        if self.mode not in ("auto", "loiter", "convoy"):
            raise ValueError(f"mode = {self.mode!r}: allowed: auto, loiter, convoy")

    @property
    def loiter(self) -> LoiterGeometry:
        return LoiterGeometry(self.standoff_m, self.direction)

    @property
    def convoy(self) -> ConvoyGeometry:
        return ConvoyGeometry(self.standoff_m, self.turn_radius_m)

    def _decide(self, speed_mps: np.ndarray) -> np.ndarray:
        ratio = np.asarray(speed_mps, dtype=float) / self.airspeed_mps
        out = np.empty(ratio.shape)
        for i, rho in enumerate(ratio):
            out[i] = choose_mode(rho, self.standoff_m / self.turn_radius_m, self.allowed_error_fraction)[0]
        return out

    def initial(self, count: int, target_speed_mps, target_course_rad) -> ControllerState:
        fixed = {"loiter": LOITER, "convoy": CONVOY, "auto": APPROACH}[self.mode]
        speed = np.broadcast_to(np.asarray(target_speed_mps, dtype=float), (count,)).copy()
        convoy = self.convoy.start(count, np.clip(speed / self.airspeed_mps, 1e-3, 0.999), target_course_rad)
        zeros = np.zeros(count)
        return ControllerState(np.full(count, float(fixed)), convoy, speed if self.mode != "auto" else zeros,
                               np.full(count, float(fixed)), zeros.copy(), zeros.copy(), 0.0)

    def convoying(self, state: ControllerState, seen) -> np.ndarray:
        """UAVs flying the convoy weave now."""
        return (state.mode == CONVOY) | ((state.mode == NONE) & (seen.speed_mps < self.airspeed_mps))

    def step(self, state: ControllerState, north_m, east_m, kinematics, seen, dt_s: float):
        """(PathErrors for the law, new state) for UAVs seeing the target estimate `seen`."""
        time_s = state.time_s + dt_s
        speed_seen = seen.speed_mps
        estimate = state.speed_estimate_mps
        mode, candidate, since, switches = state.mode, state.candidate, state.candidate_time_s, state.switches
        if self.mode == "auto":
            weight = min(dt_s / max(time_s, dt_s), 1.0) if time_s <= self.estimate_window_s else \
                dt_s / self.estimate_window_s
            estimate = estimate + weight * (speed_seen - estimate)
            if time_s >= self.estimate_window_s:
                wanted = self._decide(estimate)
                first = mode == APPROACH
                mode = np.where(first, wanted, mode)
                candidate = np.where(first | (wanted == mode), wanted, candidate)
                changed = (wanted != mode) & (wanted == candidate)
                since = np.where(changed, since + dt_s, 0.0)
                candidate = np.where(wanted != mode, wanted, candidate)
                commit = since >= self.estimate_window_s
                switches = switches + commit
                mode = np.where(commit, candidate, mode)
                since = np.where(commit, 0.0, since)
        ground_n, ground_e = kinematics.ground_north_mps, kinematics.ground_east_mps
        wind_n, wind_e = kinematics.wind_north_mps, kinematics.wind_east_mps
        loiter_errors = self.loiter.errors(north_m, east_m, ground_n, ground_e, seen, kinematics.airspeed_mps,
                                           wind_n, wind_e)
        convoying = (mode == CONVOY) | ((mode == NONE) & (speed_seen < self.airspeed_mps))
        was = (state.mode == CONVOY) | ((state.mode == NONE) & (speed_seen < self.airspeed_mps))
        convoy_state = state.convoy
        entering = convoying & ~was
        if np.any(entering):  # start the weave from the exact chord angle of the speed now estimated
            fresh = self.convoy.start(entering.size, np.clip(estimate / self.airspeed_mps, 1e-3, 0.999),
                                      np.arctan2(seen.east_mps, seen.north_mps))
            convoy_state = _where_state(entering, fresh, convoy_state)
        errors = loiter_errors
        if np.any(convoying):
            convoy_errors, convoy_state = self.convoy.errors(north_m, east_m, ground_n, ground_e, seen, convoy_state)
            distance = np.hypot(north_m - seen.north_m, east_m - seen.east_m)
            ratio = np.clip(speed_seen / self.airspeed_mps, 1e-3, 0.999)
            updated = self.convoy.update(convoy_state, convoy_errors, distance, ratio, dt_s)
            convoy_state = _where_state(convoying, updated, convoy_state)
            errors = _select(convoying, convoy_errors, loiter_errors)
        return errors, replace(state, mode=mode, convoy=convoy_state, speed_estimate_mps=estimate, candidate=candidate,
                               candidate_time_s=since, switches=switches, time_s=time_s)


def _where_state(mask, a: ConvoyState, b: ConvoyState) -> ConvoyState:
    return ConvoyState(*(np.where(mask, np.broadcast_to(getattr(a, f), mask.shape), getattr(b, f))
                         for f in ConvoyState.__dataclass_fields__))


def _select(mask, a, b):
    """PathErrors taking a's fields where mask, else b's."""
    fields = ("cross_track_m", "cross_track_rate_mps", "along_path_speed_mps", "course_error_rad", "path_course_rad",
              "curvature_1pm", "path_course_rate_rps", "along_track_m")
    values = {name: np.where(mask, getattr(a, name), getattr(b, name)) for name in fields}
    return type(a)(**values)
