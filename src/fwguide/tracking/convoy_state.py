"""The tracking controller's per-UAV state and parameters as rows of float64 blocks, the convoy's
phases, and the transitions of that state that need nothing else (beginning the weave; a
rendezvous' course error).

The compiled step (`tracking.step`) reads and writes one (len(STATE_FIELDS), N) block per step; the
classes here are views of it for the provider and the run's metrics (`ControllerState.mode` is
the block's row, not a copy). Optional values are NaN rows: no smoothed velocity yet, no decision
estimate, no airspeed command (the plant's cruise), no loiter direction (the controller's own)."""

from __future__ import annotations

import math

import numpy as np

from fwguide.compiled import njit, wrap
from fwguide.paths.dubins import mod_two_pi
from fwguide.tracking import regulated

WEAVE, JOIN, FALL_BACK, SETTLE_OUT, SETTLE_IN, RENDEZVOUS = 0, 1, 2, 3, 4, 5
"""Convoy phases: flying the weave; capture by joining the capture line; by falling back past the
target first; by an S-turn out to a parallel line and back that loses a chosen gap; by the
quickest turn–straight–turn path onto the moving entry point (`tracking.rendezvous`); then the
gap-regulated pattern's (`tracking.regulated`): its weave, and its circle about a target slow
enough to be circled at R_d (a car at a junction: the weave's frame, the target's course, is lost
when it stops)."""
REGULATED, CIRCLING = regulated.WEAVING, regulated.CIRCLING

CONTROLLER_FIELDS = ("mode", "speed_estimate_mps", "candidate", "candidate_time_s", "switches", "outside_band_s",
                     "recaptures", "provisional", "smoothed_north_mps", "smoothed_east_mps", "decision_estimate_mps",
                     "airspeed_command_mps", "loiter_direction", "weave_key_ratio", "weave_key_standoff",
                     "weave_entry_gap", "weave_deviation")
"""The controller's rows: the mode, the target's speed estimate through the air, auto's wanted
mode and its hold clock, mode switches, the guard's out-of-band clock and recaptures, auto's
provisional mode before its first choice, the smoothed target velocity, auto's decision estimate,
the airspeed command, the loiter circle's sense; and the last ideal weave looked up (its rounded
ρ and R_d/r, entry gap g_e/r and predicted deviation), so a step asks `ideal_weave_summary` only
when the estimate has moved."""
CONVOY_FIELDS = ("active", "alpha_rad", "offset_m", "distance_integral", "period_time_s", "periods", "convoy_switches",
                 "course_rad", "error_sum_m", "phase", "side", "entry_gap_m", "settle_offset_m", "predicted_deviation",
                 "circulation", "plan_heading_rad", "plan_turn", "plan_final_turn", "plan_deadline_s",
                 "reference_course_rad", "speed_ratio", "gap_integral_ms")
"""The convoy's rows (`ConvoyState`)."""
STATE_FIELDS = CONTROLLER_FIELDS + CONVOY_FIELDS
(MODE, SPEED_ESTIMATE, CANDIDATE, CANDIDATE_TIME, SWITCHES, OUTSIDE_BAND, RECAPTURES, PROVISIONAL, SMOOTHED_NORTH,
 SMOOTHED_EAST, DECISION_ESTIMATE, AIRSPEED_COMMAND, LOITER_DIRECTION, KEY_RATIO, KEY_STANDOFF, KEY_ENTRY_GAP,
 KEY_DEVIATION, ACTIVE, ALPHA, OFFSET, DISTANCE_INTEGRAL, PERIOD_TIME, PERIODS, CONVOY_SWITCHES, COURSE, ERROR_SUM,
 PHASE, SIDE, ENTRY_GAP, SETTLE_OFFSET, PREDICTED_DEVIATION, CIRCULATION, PLAN_HEADING, PLAN_TURN, PLAN_FINAL_TURN,
 PLAN_DEADLINE, REFERENCE_COURSE, SPEED_RATIO, GAP_INTEGRAL) = range(len(STATE_FIELDS))

PARAMETER_FIELDS = ("standoff_m", "turn_radius_m", "airspeed_mps", "min_airspeed_mps", "max_airspeed_mps",
                    "bank_limit_rad", "allowed_error_fraction", "direction", "estimate_window_s", "velocity_smoothing_s",
                    "thesis_pattern", "mode", "adaptive_gain", "integral_gain", "switch_band_fraction",
                    "switch_band_min_m", "fastest_mps")
"""The controller's parameters per UAV (`TrackingController.parameter_block`): NaN airspeed limits
without a range; `thesis_pattern` 1.0 for the thesis's weave, 0.0 for the regulated one; `mode`
one of AUTO, LOITER_ONLY, CONVOY_ONLY."""
(P_STANDOFF, P_TURN_RADIUS, P_AIRSPEED, P_MIN_AIRSPEED, P_MAX_AIRSPEED, P_BANK_LIMIT, P_ALLOWED, P_DIRECTION, P_WINDOW,
 P_SMOOTHING, P_THESIS, P_MODE, P_ADAPTIVE_GAIN, P_INTEGRAL_GAIN, P_SWITCH_FRACTION, P_SWITCH_MIN,
 P_FASTEST) = range(len(PARAMETER_FIELDS))
AUTO, LOITER_ONLY, CONVOY_ONLY = 0, 1, 2
"""`TrackingController.mode` as a parameter row."""

TARGET_FIELDS = ("north_m", "east_m", "north_mps", "east_mps", "turn_rate_rps")
"""A TargetState's rows, as the step reads them."""
T_NORTH, T_EAST, T_NORTH_MPS, T_EAST_MPS, T_TURN_RATE = range(len(TARGET_FIELDS))

_CONVOY_ROW = {name: STATE_FIELDS.index(name) for name in CONVOY_FIELDS}


class ConvoyState:
    """Per UAV (N,), a view of a state block's convoy rows: active line (+1 right, −1 left; the
    regulated weave: the side its heading points to), chord angle α, offset q, the running
    distance integral and time of the current period, completed periods, switches, last course of
    the target through the air, the adaptive law's error sum; the phase (WEAVE, JOIN, FALL_BACK,
    SETTLE_OUT, SETTLE_IN, RENDEZVOUS, REGULATED, CIRCLING), the side of the target's track it
    captures on (±1), the weave's entry gap g_e (m), the S-turn's line spacing beyond the capture
    line (m), the ideal weave's deviation (a share of R_d), and the sense the fall-back circles the
    target in (+1 clockwise); a rendezvous' straight heading relative to û (rad), its first turn
    (±1; 0 once on the heading), its final turn (±1) and when it is abandoned (s; its clock is
    period_time_s, which capture restarts); the target's course through the air when the pattern
    was captured (the guard recaptures once the target has turned well away from it); ρ the
    weave's geometry (α, q, g_e, deviation) was built for (in the regulated phases the running
    speed estimate, updated every step); the regulated weave's distance-error integral
    (`regulated.next_integral_at`, m·s)."""

    active: np.ndarray
    alpha_rad: np.ndarray
    offset_m: np.ndarray
    distance_integral: np.ndarray
    period_time_s: np.ndarray
    periods: np.ndarray
    convoy_switches: np.ndarray
    course_rad: np.ndarray
    error_sum_m: np.ndarray
    phase: np.ndarray
    side: np.ndarray
    entry_gap_m: np.ndarray
    settle_offset_m: np.ndarray
    predicted_deviation: np.ndarray
    circulation: np.ndarray
    plan_heading_rad: np.ndarray
    plan_turn: np.ndarray
    plan_final_turn: np.ndarray
    plan_deadline_s: np.ndarray
    reference_course_rad: np.ndarray
    speed_ratio: np.ndarray
    gap_integral_ms: np.ndarray

    def __init__(self, block: np.ndarray) -> None:
        self.block = block

    def __getattr__(self, name: str) -> np.ndarray:
        row = _CONVOY_ROW.get(name)
        if row is None:
            raise AttributeError(name)
        return self.__dict__["block"][row]


class ControllerState:
    """The controller's state for N UAVs: a (len(STATE_FIELDS), N) block and the time flown. Its fields
    (CONTROLLER_FIELDS) are the block's rows; `convoy` views the convoy's."""

    def __init__(self, block: np.ndarray, time_s: float) -> None:
        self.block = block
        self.time_s = time_s

    @property
    def convoy(self) -> ConvoyState:
        return ConvoyState(self.block)

    @property
    def mode(self) -> np.ndarray:
        return self.block[MODE]

    @property
    def speed_estimate_mps(self) -> np.ndarray:
        return self.block[SPEED_ESTIMATE]

    @property
    def candidate(self) -> np.ndarray:
        return self.block[CANDIDATE]

    @property
    def switches(self) -> np.ndarray:
        return self.block[SWITCHES]

    @property
    def outside_band_s(self) -> np.ndarray:
        """How long each convoying UAV has been out of its capture band (the guard's clock)."""
        return self.block[OUTSIDE_BAND]

    @property
    def recaptures(self) -> np.ndarray:
        """How often the guard sent each UAV back to capture."""
        return self.block[RECAPTURES]

    @property
    def provisional(self) -> np.ndarray:
        """Auto, before its first choice: the mode the running estimate points to (a convoy target
        is approached with convoy's capture rather than on a circle)."""
        return self.block[PROVISIONAL]

    @property
    def smoothed_velocity_mps(self) -> np.ndarray | None:
        """(N, 2) the target's ground velocity, smoothed (`TrackingController.velocity_smoothing_s`)."""
        if np.isnan(self.block[SMOOTHED_NORTH]).all():
            return None
        return np.stack([self.block[SMOOTHED_NORTH], self.block[SMOOTHED_EAST]], axis=-1)

    @property
    def decision_estimate_mps(self) -> np.ndarray | None:
        """Auto: the speed estimate its re-choice is made on."""
        return None if np.isnan(self.block[DECISION_ESTIMATE]).all() else self.block[DECISION_ESTIMATE]

    @property
    def airspeed_command_mps(self) -> np.ndarray | None:
        """Per UAV, the airspeed the pattern asks of the plant (None: the plant's cruise). The
        tracking mode is the path provider: it returns this beside its errors."""
        return None if np.isnan(self.block[AIRSPEED_COMMAND]).all() else self.block[AIRSPEED_COMMAND]

    @property
    def loiter_direction(self) -> np.ndarray | None:
        """Per UAV, the loiter circle's sense (+1 clockwise) once auto has set one (NaN: the
        controller's own); None while no UAV has one."""
        return None if np.isnan(self.block[LOITER_DIRECTION]).all() else self.block[LOITER_DIRECTION]


@njit
def plan_course_error_at(off_track_rad: float, state: np.ndarray, i: int) -> float:
    """A rendezvous' course error: on its first turn, the turn still to go in the planned
    direction (held just inside π so a turn longer than half a circle keeps its direction); then
    the error to the straight's heading."""
    plan_turn, plan_heading = state[PLAN_TURN, i], state[PLAN_HEADING, i]
    remaining = mod_two_pi(plan_turn * (plan_heading - off_track_rad))
    # Past the heading (remaining just below 2π): the short way back, as on the straight.
    if plan_turn != 0.0 and remaining < 2.0 * math.pi - 0.5:
        return -plan_turn * min(remaining, math.pi - 0.05)
    return wrap(off_track_rad - plan_heading)


@njit
def begin_weave_at(state: np.ndarray, i: int, regulate: bool) -> None:
    """Hand UAV i (arriving on its line `side`, at the entry gap) to the weave and its adaptive law,
    from scratch: this arrival is then the weave's first (the update switches the line, and on the
    right-hand line the arrival ends the approach, as a first arrival does). With `regulate` it
    begins the regulated weave instead, heading for the track, its integral at 0."""
    if regulate:
        state[PHASE, i] = float(REGULATED)
        state[ACTIVE, i] = -state[SIDE, i]
        state[GAP_INTEGRAL, i] = 0.0
        return
    state[PHASE, i] = float(WEAVE)
    state[ACTIVE, i] = state[SIDE, i]
    state[PERIODS, i] = 0.0
    state[DISTANCE_INTEGRAL, i] = 0.0
    state[PERIOD_TIME, i] = 0.0
    state[ERROR_SUM, i] = 0.0
