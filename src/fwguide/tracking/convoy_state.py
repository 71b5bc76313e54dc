"""Convoy's per-UAV state and phases (`tracking.convoy` flies them): plain data the controller
(`tracking.modes`) and the provider (`tracking.provider`) read."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwguide.tracking import regulated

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


def where_state(mask: np.ndarray, a: ConvoyState, b: ConvoyState) -> ConvoyState:
    """Per UAV: a where mask, else b."""
    return ConvoyState(*(np.where(mask, np.broadcast_to(getattr(a, f), mask.shape), getattr(b, f))
                         for f in ConvoyState.__dataclass_fields__))
