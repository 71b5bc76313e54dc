"""Convoy's per-UAV state and phases (`tracking.convoy` flies them): plain data the controller
(`tracking.modes`) and the provider (`tracking.provider`) read, and the transitions of that state
that need nothing else (beginning the weave; a rendezvous' course error)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from fwguide.frames import wrap_angle
from fwguide.tracking import regulated
from fwguide.tracking.rendezvous import TWO_PI

WEAVE, JOIN, FALL_BACK, SETTLE_OUT, SETTLE_IN, RENDEZVOUS = 0, 1, 2, 3, 4, 5
"""Convoy phases: flying the weave; capture by joining the capture line; by falling back past the
target first; by an S-turn out to a parallel line and back that loses a chosen gap; by the
quickest turn–straight–turn path onto the moving entry point (`tracking.rendezvous`); then the
gap-regulated pattern's (`tracking.regulated`): its weave, and its circle about a target slow
enough to be circled at R_d (a car at a junction: the weave's frame, the target's course, is lost
when it stops)."""
REGULATED, CIRCLING = regulated.WEAVING, regulated.CIRCLING


@dataclass(frozen=True)
class ConvoyState:
    """Per UAV (N,): active line (+1 right, −1 left; the regulated weave: the side its heading points
    to), chord angle α, offset q, the running distance integral and time of the current period,
    completed periods, switches, last course of the target through the air, the adaptive law's
    error sum; the phase (WEAVE, JOIN, FALL_BACK, SETTLE_OUT, SETTLE_IN, RENDEZVOUS, REGULATED,
    CIRCLING), the side of the target's track it captures on (±1), the weave's entry gap g_e (m),
    the S-turn's line spacing beyond the capture line (m), the ideal weave's deviation (a share of
    R_d), and the sense the fall-back circles the target in (+1 clockwise);
    a rendezvous' straight heading relative to û (rad), its first turn (±1; 0 once on the
    heading), its final turn (±1) and when it is abandoned (s; its clock is period_time_s, which
    capture restarts)."""

    active: np.ndarray
    alpha_rad: np.ndarray
    offset_m: np.ndarray
    distance_integral: np.ndarray
    period_time_s: np.ndarray
    periods: np.ndarray
    switches: np.ndarray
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
    """The target's course through the air when the pattern was captured: the guard recaptures once
    the target has turned well away from it."""
    speed_ratio: np.ndarray
    """ρ the weave's geometry (α, q, g_e, deviation) was built for; in the regulated phases the
    running speed estimate, updated every step (`TrackingController.step`)."""
    gap_integral_ms: np.ndarray
    """The regulated weave's distance-error integral (`regulated.next_integral`, m·s)."""


CONVOY_FIELDS = tuple(ConvoyState.__dataclass_fields__)
"""ConvoyState's fields in order."""


def where_state(mask: np.ndarray, a: ConvoyState, b: ConvoyState) -> ConvoyState:
    """Per UAV: a where mask, else b."""
    return ConvoyState(*(np.where(mask, getattr(a, f), getattr(b, f)) for f in CONVOY_FIELDS))


def plan_course_error(off_track_rad: np.ndarray, state: ConvoyState) -> np.ndarray:
    """A rendezvous' course error: on its first turn, the turn still to go in the planned
    direction (held just inside π so a turn longer than half a circle keeps its direction); then
    the error to the straight's heading."""
    remaining = np.mod(state.plan_turn * (state.plan_heading_rad - off_track_rad), TWO_PI)
    forced = -state.plan_turn * np.minimum(remaining, math.pi - 0.05)
    # Past the heading (remaining just below 2π): the short way back, as on the straight.
    turning = (state.plan_turn != 0.0) & (remaining < TWO_PI - 0.5)
    return np.where(turning, forced, wrap_angle(off_track_rad - state.plan_heading_rad))


def begin_weave(state: ConvoyState, begin: np.ndarray, regulate: np.ndarray) -> ConvoyState:
    """Hand the UAVs in `begin` (arriving on their line `side`, at the entry gap) to the weave and
    its adaptive law, from scratch: this arrival is then the weave's first (update() switches the
    line, and on the right-hand line the arrival ends the approach, as a first arrival does). Those
    in `regulate` begin the regulated weave instead, heading for the track, its integral at 0."""
    if not np.any(begin):
        return state
    zeros = np.zeros_like(state.alpha_rad)
    if np.any(begin & regulate):
        state = replace(state, phase=np.where(begin & regulate, float(REGULATED), state.phase),
                        active=np.where(begin & regulate, -state.side, state.active),
                        gap_integral_ms=np.where(begin & regulate, zeros, state.gap_integral_ms))
        begin = begin & ~regulate
    return replace(state, phase=np.where(begin, float(WEAVE), state.phase),
                   active=np.where(begin, state.side, state.active),
                   periods=np.where(begin, zeros, state.periods),
                   distance_integral=np.where(begin, zeros, state.distance_integral),
                   period_time_s=np.where(begin, zeros, state.period_time_s),
                   error_sum_m=np.where(begin, zeros, state.error_sum_m))
