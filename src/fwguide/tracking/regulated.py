"""Convoy's gap-regulated weave: the thesis weave with its chord angle set at every step.

The weave of THESIS §9 (3.64)–(3.70) is a chain of circular arcs of radius r that turn 2α each,
alternating in direction; on it the UAV advances along the target's track (û, in the air mass) at
v_a·sin α/α on average, so sin α/α = ρ holds the gap (3.72). The thesis adapts α once per period
from the period's mean distance (3.76)–(3.88). Here the same arcs are flown as a heading command,
±α relative to û, the sign flipped each time the UAV crosses the target's track (so the extremes,
where the UAV runs parallel to û, are the thesis's lines ±q = r(1 − cos α), (3.68)), and α is set
at every step from the gap error:

    sin α/α = ρ_cmd = ρ̂ + (k_p·e + k_i·∫(R − R_d)·g/R dt)/v_a,
    e = g − g_ref + T·min(ġ, 0),   g_ref = √(R_d² − max(y², q²/2))

with g = −a the gap behind the target, y the lateral offset and ρ̂ the running speed estimate
(the feed-forward: the gap the ideal weave holds). e corrects a gap that is too long (speed up: a
straighter weave) or too short; T·min(ġ, 0) starts the weave before a closing UAV arrives.
g_ref puts the reference on the circle of radius R_d behind the target, so after the target turns
90° the UAV, now beside it, comes round on that circle. The integral holds the mean distance.
ρ_cmd is clamped to [sinc(α_max), sinc(α_min)]: a UAV ahead of the target flies back across its
path at α_max until it has passed; one far behind flies straight.

Why: the per-period law learns a rate-limited roll, camera noise and a turning target slowly
(docs/tracking.md, "The regulated weave" and "Manoeuvres: measured"); the gap error is measured
every step. Capture onto it is convoy's (`tracking.convoy`).
"""

from __future__ import annotations

import math

import numpy as np

WEAVING, CIRCLING = 6, 7
"""The regulated pattern's phases (convoy's phase codes go on from the thesis capture's 0–5)."""
MAX_WIDTH_FRACTION = 0.7
"""`fits`: the regulated weave is flown where its half-width q(ρ) is at most this share of R_d."""
CIRCLE_ENTRY_MARGIN = 0.05
APPROACH_LEAD_S = 3.0
GAP_GAIN_PER_S = 0.1
"""k_p: a 10 m gap error changes the along-track speed wanted by 1 m/s."""
GAP_INTEGRAL_GAIN_PER_S2 = 0.008
"""k_i: holds the mean distance at R_d (`next_integral`): removes the bias of turns flown slower
than the ideal arcs (roll lag, rate limit) and of a weave too wide for g_ref alone."""
INTEGRAL_LIMIT_FRACTION = 0.3
"""|k_i·∫e| ≤ this share of v_a (anti-windup)."""
FLIP_HYSTERESIS_M = 2.0
"""The heading's sign flips once the UAV is this far across the target's track."""
LATERAL_GAIN_PER_S = 0.15
"""Beyond the weave's half-width (plus LATERAL_MARGIN_M) the UAV closes on the track at least at
this rate per metre outside, up to sin(LATERAL_ANGLE_MAX_RAD)·v_a: the gap command alone could fly
it parallel to the track far to one side."""
LATERAL_MARGIN_M = 10.0
LATERAL_ANGLE_MAX_RAD = math.radians(60.0)
SHORT_TURN_RAD = math.radians(45.0)
"""A heading error within this is turned the short way; beyond it the turn goes through û itself
(relative heading 0), as the weave's arcs do — see `course_error`."""
HANDED_ERROR_MAX_RAD = math.radians(80.0)
REFERENCE_GAP_MIN_FRACTION = 0.2
"""g_ref ≥ this share of R_d (beside the target, |y| ≥ R_d)."""
ALPHA_MIN_RAD, ALPHA_MAX_RAD = 0.05, 2.2
"""The chord angle's range. Above 2.2 rad (126°) the weave flies backwards through the air; a UAV
ahead of the target (after a U-turn) would then fly on towards it and past, and need a half turn
at 34 m/s of opening speed afterwards (measured: 2.05·R_d). Held at 126° it flies back across the
target's path at an angle, the target passes beside it, and it falls in behind (1.29·R_d)."""

_ALPHA_TABLE = np.linspace(ALPHA_MIN_RAD, ALPHA_MAX_RAD, 4001)
_SINC_TABLE = np.sin(_ALPHA_TABLE) / _ALPHA_TABLE  # decreasing in α


def chord_angle_for_ratio(ratio: np.ndarray) -> np.ndarray:
    """α with sin α/α = ratio (vectorised; clamped to [α_min, α_max])."""
    return np.interp(-np.asarray(ratio, dtype=float), -_SINC_TABLE, _ALPHA_TABLE)


def half_width(speed_ratio: np.ndarray | float, radius_m: np.ndarray | float) -> np.ndarray:
    """q(ρ) = r(1 − cos α), sin α/α = ρ: the half-width of the weave that holds the gap (3.68)."""
    return np.asarray(radius_m, dtype=float) * (1.0 - np.cos(chord_angle_for_ratio(np.asarray(speed_ratio))))


def fits(speed_ratio: np.ndarray | float, radius_m: np.ndarray | float, standoff_m: np.ndarray | float) -> np.ndarray:
    """Whether the regulated weave has room: q(ρ) ≤ MAX_WIDTH_FRACTION·R_d. A weave nearly as wide
    as R_d passes the target at the middle of every crossing, and regulating its gap every step
    drove it ahead of the target (measured at ρ = 0.55, R_d = 1.4·r: the distance swung 0.02–2.5·R_d);
    there the thesis's weave, whose per-period α narrows it, is flown."""
    return np.asarray(half_width(np.asarray(speed_ratio, dtype=float), radius_m) <= MAX_WIDTH_FRACTION
                      * np.asarray(standoff_m, dtype=float))


def reference_gap(lateral_m: np.ndarray, standoff_m: np.ndarray | float,
                  half_width_m: np.ndarray | float = 0.0) -> np.ndarray:
    """g_ref = √(R_d² − max(y², q²/2)), at least REFERENCE_GAP_MIN_FRACTION·R_d: on the circle of
    radius R_d behind the target, except across the middle of the weave, where the reference is
    held at the weave's mean square offset q²/2 (a weave as wide as R_d would otherwise ask for
    the gap to swing faster than turns can change it, and dive at the target mid-weave)."""
    standoff = np.asarray(standoff_m, dtype=float)
    floor = REFERENCE_GAP_MIN_FRACTION * standoff
    offset2 = np.maximum(np.asarray(lateral_m, dtype=float) ** 2, 0.5 * np.asarray(half_width_m, dtype=float) ** 2)
    return np.sqrt(np.maximum(standoff**2 - offset2, floor**2))


def gap_error(along_m: np.ndarray, lateral_m: np.ndarray, standoff_m: np.ndarray | float,
              half_width_m: np.ndarray | float = 0.0) -> np.ndarray:
    """e = g − g_ref, g = −a: positive when the UAV is too far behind."""
    return -np.asarray(along_m, dtype=float) - reference_gap(lateral_m, standoff_m, half_width_m)


def anticipated_error(error_m: np.ndarray, relative_heading_rad: np.ndarray, speed_ratio: np.ndarray,
                      airspeed_mps: np.ndarray | float) -> np.ndarray:
    """e + T_lead·min(ġ, 0), ġ = v_a(ρ − cos φ) the gap's rate: a UAV closing on the target starts
    its weave APPROACH_LEAD_S early (turning onto the weave's heading takes seconds, during which
    it goes on closing)."""
    rate = np.asarray(airspeed_mps, dtype=float) * (speed_ratio - np.cos(relative_heading_rad))
    return error_m + APPROACH_LEAD_S * np.minimum(rate, 0.0)


def commanded_ratio(error_m: np.ndarray, error_integral_ms: np.ndarray, speed_ratio: np.ndarray,
                    airspeed_mps: np.ndarray | float) -> np.ndarray:
    """ρ_cmd = ρ + (k_p·e + k_i·∫e)/v_a, clamped to what the arcs can do."""
    airspeed = np.asarray(airspeed_mps, dtype=float)
    integral = np.clip(GAP_INTEGRAL_GAIN_PER_S2 * error_integral_ms, -INTEGRAL_LIMIT_FRACTION * airspeed,
                       INTEGRAL_LIMIT_FRACTION * airspeed)
    wanted = speed_ratio + (GAP_GAIN_PER_S * error_m + integral) / airspeed
    return np.clip(wanted, _SINC_TABLE[-1], _SINC_TABLE[0])


def relative_heading(error_m: np.ndarray, error_integral_ms: np.ndarray, speed_ratio: np.ndarray,
                     airspeed_mps: np.ndarray | float, sign: np.ndarray, lateral_m: np.ndarray,
                     half_width_m: np.ndarray | float) -> np.ndarray:
    """The heading wanted relative to û: sign·α, α from `commanded_ratio`, and at least the
    angle that closes on the track when the UAV is beyond the weave's half-width q(ρ)
    (`half_width`)."""
    airspeed = np.asarray(airspeed_mps, dtype=float)
    alpha = chord_angle_for_ratio(commanded_ratio(error_m, error_integral_ms, speed_ratio, airspeed))
    outside = np.maximum(np.abs(lateral_m) - half_width_m - LATERAL_MARGIN_M, 0.0)
    closing = np.minimum(LATERAL_GAIN_PER_S * outside / airspeed, math.sin(LATERAL_ANGLE_MAX_RAD))
    return sign * np.maximum(alpha, np.arcsin(closing))


def course_error(relative_heading_rad: np.ndarray, wanted_rad: np.ndarray) -> np.ndarray:
    """heading − wanted (both relative to û, in (−π, π]). The weave's arcs turn from +α to −α
    through 0, also for α > 90° (sin α/α = ρ counts that arc), so a large error is not wrapped:
    the turn never passes through the backward direction ±π, which for α > 90° would be the
    shorter way. Within SHORT_TURN_RAD, the short way (a UAV heading backward, ahead of the
    target, corrects by a few degrees rather than a loop). The error handed to the law is held
    within ±HANDED_ERROR_MAX_RAD in the chosen direction: the turn is at full rate either way, and
    the Dubins law decides and latches a turn direction of its own above 90° (its time-optimal
    capture of a path), which would fight the weave's choice."""
    error = np.asarray(relative_heading_rad, dtype=float) - wanted_rad
    wrapped = np.angle(np.exp(1j * error))
    chosen = np.where(np.abs(wrapped) <= SHORT_TURN_RAD, wrapped, error)
    return np.clip(chosen, -HANDED_ERROR_MAX_RAD, HANDED_ERROR_MAX_RAD)


def next_sign(sign: np.ndarray, lateral_m: np.ndarray) -> np.ndarray:
    """Flip towards the other side once FLIP_HYSTERESIS_M across the track (+1: heading right of û)."""
    sign = np.where((sign > 0) & (lateral_m >= FLIP_HYSTERESIS_M), -1.0, sign)
    return np.where((sign < 0) & (lateral_m <= -FLIP_HYSTERESIS_M), 1.0, sign)


def next_integral(error_integral_ms: np.ndarray, along_m: np.ndarray, lateral_m: np.ndarray,
                  standoff_m: np.ndarray | float, airspeed_mps: np.ndarray | float, dt_s: float) -> np.ndarray:
    """∫(R − R_d)·g/R dt: the distance error weighted by how the distance answers the gap
    (∂R/∂g = g/R), so the integral holds the *mean distance* at R_d where g_ref(y) alone cannot
    (a weave as wide as R_d). Held where k_i·∫ is at its limit (the weave starts at capture, so
    an approach does not wind it up)."""
    standoff = np.asarray(standoff_m, dtype=float)
    distance = np.maximum(np.hypot(along_m, lateral_m), 1e-9)
    weighted = (distance - standoff) * (-np.asarray(along_m, dtype=float)) / distance
    limit = INTEGRAL_LIMIT_FRACTION * np.asarray(airspeed_mps, dtype=float) / GAP_INTEGRAL_GAIN_PER_S2
    return np.clip(error_integral_ms + weighted * dt_s, -limit, limit)


def can_circle(speed_ratio: np.ndarray | float, standoff_m: np.ndarray | float,
               radius_m: np.ndarray | float) -> np.ndarray:
    """Whether the target is slow enough to be circled at R_d: R_d ≥ r(1 + ρ + CIRCLE_ENTRY_MARGIN)²
    (loiter's feasibility, 3.56, with a margin for the estimate)."""
    over = np.asarray(standoff_m, dtype=float) / np.asarray(radius_m, dtype=float)
    return np.asarray(over >= (1.0 + np.asarray(speed_ratio, dtype=float) + CIRCLE_ENTRY_MARGIN) ** 2)


def circling_sense(along_m: np.ndarray, lateral_m: np.ndarray, off_track_rad: np.ndarray,
                   speed_ratio: np.ndarray | float) -> np.ndarray:
    """The way the UAV is going round the target now, in the air mass: +1 (clockwise) when its
    angular rate about the target (relative velocity v_a(cos φ − ρ, sin φ)) is positive."""
    rate = along_m * np.sin(off_track_rad) - lateral_m * (np.cos(off_track_rad) - speed_ratio)
    return np.where(rate >= 0.0, 1.0, -1.0)


def next_phase(phase: np.ndarray, active: np.ndarray, circulation: np.ndarray, along_m: np.ndarray,
               lateral_m: np.ndarray, off_track_rad: np.ndarray, speed_ratio: np.ndarray,
               standoff_m: np.ndarray | float, radius_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(phase, heading sign, circulation) after this step's transitions between WEAVING and
    CIRCLING: a target slow enough to circle at R_d (R_d ≥ r(1 + ρ + CIRCLE_ENTRY_MARGIN)²) is
    circled, the way the UAV is going round it now; back to the weave, heading for the track, once
    R_d < r(1 + ρ)²."""
    over = np.asarray(standoff_m, dtype=float) / np.asarray(radius_m, dtype=float)
    to_circle = (phase == WEAVING) & can_circle(speed_ratio, standoff_m, radius_m)
    to_weave = (phase == CIRCLING) & (over < (1.0 + speed_ratio) ** 2)
    sense = circling_sense(along_m, lateral_m, off_track_rad, speed_ratio)
    new_phase = np.where(to_circle, float(CIRCLING), np.where(to_weave, float(WEAVING), phase))
    return new_phase, np.where(to_weave, np.where(lateral_m >= 0.0, -1.0, 1.0), active), \
        np.where(to_circle, sense, circulation)
