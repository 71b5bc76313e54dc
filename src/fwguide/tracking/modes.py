"""Running the tracking mode, THESIS §10 (the choice itself: `tracking.choice`).

`TrackingController` runs a mode per UAV: "loiter" and
"convoy" are the operator's choice (with a warning and the expected error when infeasible);
"auto" approaches the target while it averages the target's speed over `estimate_window_s` —
with convoy's capture when the running estimate points to convoy, else on a loiter circle that
can be flown at that speed — then chooses, and re-chooses when a lightly smoothed estimate has
pointed to the other pattern for 1.5 windows net (docs/tracking.md, "Auto mode's re-choice").
Where neither mode meets the allowed error, auto convoys (the run warns); for a target that is not
slower than the UAV its mode is "none", and it chases on the loiter circle.
Capture and the guard: `TrackingController` (docs/tracking.md, "Capture and the guard").
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import ERROR_ROWS, block_of, column, kinematics_block
from fwguide.frames import min_turn_radius
from fwguide.messages import Kinematics, PathErrors, TargetState
from fwguide.paths.base import errors_from_block
from fwguide.tracking import regulated
from fwguide.tracking.capture import capture_band_fraction, capture_time_bounds_s
from fwguide.tracking.choice import APPROACH, CONVOY, LOITER
from fwguide.tracking.convoy import ConvoyGeometry
from fwguide.tracking.convoy_state import (AUTO, CANDIDATE, CANDIDATE_TIME, CONVOY_ONLY, LOITER_ONLY, MODE,
                                           OUTSIDE_BAND, P_STANDOFF, PARAMETER_FIELDS, PROVISIONAL, RECAPTURES,
                                           SPEED_ESTIMATE, STATE_FIELDS, SWITCHES, TARGET_FIELDS, ControllerState,
                                           ConvoyState)
from fwguide.tracking.loiter import relative_period_s
from fwguide.tracking.step import controller_start, controller_steps, mode_choices, pattern_airspeeds
from fwguide.tracking.weave import MEMO, MEMO_LOCK, predicted_convoy_deviation, weave_period_s

__all__ = ["ControllerState", "ConvoyState", "TrackingController"]


@dataclass(frozen=True)
class TrackingController:
    """Per-UAV mode logic and the errors the Dubins law flies. `mode`: auto, loiter or convoy.

    Capture and guard (docs/tracking.md, "Capture"): loiter's vector field captures the circle
    from anywhere by itself. A convoying UAV starts in capture (`ConvoyGeometry`: join a line from
    behind, or fall back first when ahead) and hands over to the weave at its entry phase. The
    guard sends a UAV on the thesis's weave back to capture when it is ahead of the target, or out
    of the band R_d·(1 ± b) for longer than one weave period (b = `capture.capture_band_fraction`).
    The regulated weave and its circle (phases REGULATED, CIRCLING) have no guard: they follow the
    target from wherever they are."""

    mode: str
    standoff_m: float | np.ndarray
    turn_radius_m: float
    airspeed_mps: float
    allowed_error_fraction: float = 0.2
    direction: int = 1
    estimate_window_s: float = 10.0
    velocity_smoothing_s: float = 0.0
    """With a camera: the patterns fly on the estimate's velocity smoothed with this time constant
    (a filtered velocity is noisy from frame to frame; the weave's lines are laid along it)."""
    convoy_pattern: str = "regulated"
    """Convoy's pattern (`tracking.convoy.PATTERNS`): the gap-regulated weave (where it fits) or the
    thesis's."""
    min_airspeed_mps: float | None = None
    """With `max_airspeed_mps`: the airspeed range the patterns may command (`tracking.speed_range`;
    `airspeed_mps` is then the cruise). None: every pattern at `airspeed_mps`."""
    max_airspeed_mps: float | None = None
    bank_limit_rad: float | None = None
    """φ_max, for loiter's feasibility with an airspeed range (needed with one)."""

    def __post_init__(self) -> None:
        if self.mode not in ("auto", "loiter", "convoy"):
            raise ValueError(f"mode = {self.mode!r}: allowed: auto, loiter, convoy")
        if (self.min_airspeed_mps is None) != (self.max_airspeed_mps is None) or \
                (self.min_airspeed_mps is not None and self.bank_limit_rad is None):
            raise ValueError("an airspeed range needs min_airspeed_mps, max_airspeed_mps and bank_limit_rad")

    @property
    def _fastest_mps(self) -> float:
        return float(self.airspeed_mps if self.max_airspeed_mps is None else self.max_airspeed_mps)

    @property
    def speed_range(self) -> tuple[float, float] | None:
        if self.min_airspeed_mps is None or self.max_airspeed_mps is None:
            return None
        return self.min_airspeed_mps, self.max_airspeed_mps

    @functools.cached_property
    def convoy(self) -> ConvoyGeometry:
        return ConvoyGeometry(self.standoff_m, self.turn_radius_m, pattern=self.convoy_pattern)

    @functools.cached_property
    def _parameter_blocks(self) -> dict[int, np.ndarray]:
        return {}

    def parameter_block(self, count: int) -> np.ndarray:
        """The (PARAMETER_FIELDS, N) block of this controller's parameters for N UAVs (built once per N)."""
        block = self._parameter_blocks.get(count)
        if block is None:
            convoy = self.convoy
            nan = float("nan")
            values = {
                "standoff_m": self.standoff_m, "turn_radius_m": self.turn_radius_m, "airspeed_mps": self.airspeed_mps,
                "min_airspeed_mps": nan if self.min_airspeed_mps is None else self.min_airspeed_mps,
                "max_airspeed_mps": nan if self.max_airspeed_mps is None else self.max_airspeed_mps,
                "bank_limit_rad": nan if self.bank_limit_rad is None else self.bank_limit_rad,
                "allowed_error_fraction": self.allowed_error_fraction, "direction": self.direction,
                "estimate_window_s": self.estimate_window_s, "velocity_smoothing_s": self.velocity_smoothing_s,
                "thesis_pattern": float(self.convoy_pattern == "thesis"),
                "mode": {"auto": AUTO, "loiter": LOITER_ONLY, "convoy": CONVOY_ONLY}[self.mode],
                "adaptive_gain": convoy.adaptive_gain, "integral_gain": convoy.integral_gain,
                "switch_band_fraction": convoy.switch_band_fraction, "switch_band_min_m": convoy.switch_band_min_m,
                "fastest_mps": self._fastest_mps}
            block = np.empty((len(PARAMETER_FIELDS), count))
            for row, name in enumerate(PARAMETER_FIELDS):
                block[row] = values[name]
            self._parameter_blocks[count] = block
        return block

    def pattern_airspeed(self, target_speed_mps: ArrayLike, convoy: ArrayLike) -> np.ndarray:
        """The airspeed each UAV's pattern flies for a target at |u| through the air: loiter's or
        convoy's (`step.pattern_airspeed_for`); the cruise without a range."""
        speed, flags = np.broadcast_arrays(np.asarray(target_speed_mps, dtype=float), np.asarray(convoy, dtype=bool))
        out = np.empty(speed.size)
        pattern_airspeeds(self.parameter_block(speed.size), np.ascontiguousarray(speed.ravel()),
                          np.ascontiguousarray(flags.ravel()), out)
        return out.reshape(speed.shape)

    def _choices(self, speed_mps: ArrayLike, decide: bool) -> np.ndarray:
        shape = np.broadcast_shapes(np.shape(speed_mps), np.shape(self.standoff_m))
        speed = np.broadcast_to(np.asarray(speed_mps, dtype=float), shape).ravel()
        parameters = self.parameter_block(speed.size)
        # One ideal weave per distinct (speed, R_d): a batch repeats them for every start.
        _, first, inverse = np.unique(np.stack([speed, parameters[P_STANDOFF]], axis=1), axis=0, return_index=True,
                                      return_inverse=True)
        scratch = np.full((len(STATE_FIELDS), first.size), np.nan)  # no ideal weave remembered yet
        out = np.empty(first.size)
        with MEMO_LOCK:
            mode_choices(np.ascontiguousarray(parameters[:, first]), scratch, MEMO[0],
                         np.ascontiguousarray(speed[first]), decide, out)
        return out[inverse.ravel()].reshape(shape)

    def mode_choice(self, speed_mps: ArrayLike) -> np.ndarray:
        """The mode choice (`tracking.choice`) for a target at |u| through the air (LOITER, CONVOY or NONE), with the
        airspeed range where one is set: loiter's exact condition with the range, convoy's ratio
        at the airspeed its pattern flies (`step.mode_choice_at`)."""
        return self._choices(speed_mps, decide=False)

    def _decide(self, speed_mps: ArrayLike) -> np.ndarray:
        """Auto's choice: the pattern it flies (`step.decide_at`)."""
        return self._choices(speed_mps, decide=True)

    def initial(self, count: int, target_speed_mps: ArrayLike, target_course_rad: ArrayLike) -> ControllerState:
        """`target_speed_mps`: the target's speed through the air, |v_t − w|."""
        fixed = {"loiter": LOITER, "convoy": CONVOY, "auto": APPROACH}[self.mode]
        speed = np.broadcast_to(np.asarray(target_speed_mps, dtype=float), (count,)).copy()
        block = np.full((len(STATE_FIELDS), count), np.nan)  # NaN: no value yet (convoy_state)
        block[[CANDIDATE_TIME, SWITCHES, OUTSIDE_BAND, RECAPTURES]] = 0.0
        block[MODE] = block[CANDIDATE] = block[PROVISIONAL] = float(fixed)
        block[SPEED_ESTIMATE] = speed if self.mode != "auto" else 0.0
        course = column(target_course_rad, count)
        parameters = self.parameter_block(count)
        ratio = np.clip(speed / self.airspeed_mps, 1e-3, 0.999)
        # Each UAV's ideal weave comes from the memo (a batch shares a few: one per distinct ρ and
        # R_d/r), not one solve per UAV.
        with MEMO_LOCK:
            controller_start(parameters, block, MEMO[0], ratio, course)
        return ControllerState(block, 0.0)

    def capture_plan(self, north_m: np.ndarray, east_m: np.ndarray, kinematics: Kinematics,
                     target: TargetState) -> dict[str, np.ndarray]:
        """Before flying, per UAV: the pattern it will fly (convoy's weave or not: a target slow
        enough for the regulated pattern's circle is judged as loiter), the capture band b,
        the pattern period and the capture-time lower bound (`capture.capture_time_bound_s`),
        for the target's velocity now. Auto mode is judged by the mode it would choose."""
        count = np.shape(north_m)[0]
        wind_n = np.broadcast_to(np.asarray(kinematics.wind_north_mps, dtype=float), (count,))
        wind_e = np.broadcast_to(np.asarray(kinematics.wind_east_mps, dtype=float), (count,))
        target_n = np.broadcast_to(target.north_mps, (count,))
        target_e = np.broadcast_to(target.east_mps, (count,))
        speed = np.hypot(target_n - wind_n, target_e - wind_e)
        standoff = np.broadcast_to(np.asarray(self.standoff_m, dtype=float), (count,))
        radius = np.broadcast_to(np.asarray(self.turn_radius_m, dtype=float), (count,))
        if self.mode == "auto":
            convoy = self._decide(speed) == CONVOY
        else:
            convoy = np.full(count, self.mode == "convoy")
        flown = self.pattern_airspeed(speed, convoy)
        ratio = speed / flown
        if self.convoy_pattern == "regulated":
            # Convoy's capture circles a target slow enough to circle: that is loiter's pattern,
            # judged by loiter's band, period and bound.
            convoy = convoy & ~regulated.can_circle(ratio, standoff, radius)
        feasible = ratio < 1.0
        clipped = np.clip(ratio, 1e-3, 0.999)
        deviation = np.array([predicted_convoy_deviation(rho, c) if is_convoy else 0.0
                              for rho, c, is_convoy in zip(clipped, standoff / radius, convoy)])
        band = cast(np.ndarray, capture_band_fraction(self.allowed_error_fraction, deviation))  # deviation is (N,)
        period = np.where(convoy, weave_period_s(clipped, radius, flown),
                          [relative_period_s(rho, s, v) if ok else np.inf
                           for rho, s, v, ok in zip(clipped, standoff, flown, feasible)])
        # The bound holds for the fastest the UAV may fly and, with a range, its tightest turn (at
        # v_min: measured, a UAV turning round at 14 m/s beat the bound taken with r at 20 m/s), so
        # it stays a lower bound on the capture time.
        bound_radius = radius
        if self.speed_range is not None:
            assert self.bank_limit_rad is not None  # __post_init__: a range comes with the bank limit
            bound_radius = np.minimum(radius, min_turn_radius(self.speed_range[0], self.bank_limit_rad,
                                                              kinematics.gravity_mps2))
        bound = capture_time_bounds_s(north_m - target.north_m, east_m - target.east_m, kinematics.heading_rad,
                                      target_n, target_e, self._fastest_mps, bound_radius, standoff, band,
                                      wind_north_mps=wind_n, wind_east_mps=wind_e, convoy=convoy)
        return {"convoy": convoy, "band_fraction": band, "period_s": period, "bound_s": bound}

    def step(self, state: ControllerState, north_m: np.ndarray, east_m: np.ndarray, kinematics: Kinematics,
             seen: TargetState, dt_s: float) -> tuple[PathErrors, ControllerState]:
        """(PathErrors for the law, new state) for UAVs seeing the target estimate `seen`
        (`step.controller_step_at` per UAV)."""
        count = state.block.shape[1]
        block = state.block.copy()
        errors = np.empty((len(ERROR_ROWS), count))
        with MEMO_LOCK:
            controller_steps(self.parameter_block(count), kinematics_block(kinematics, count),
                             block_of(seen, TARGET_FIELDS, count), block, MEMO[0], errors,
                             column(north_m, count), column(east_m, count), float(dt_s), float(state.time_s))
        return errors_from_block(errors, (count,)), ControllerState(block, state.time_s + dt_s)
