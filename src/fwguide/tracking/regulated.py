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
from numpy.typing import ArrayLike

from fwguide.compiled import clip, elementwise, maximum, njit
from fwguide.numerics import interp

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
_NEGATIVE_SINC_TABLE = -_SINC_TABLE  # increasing, as np.interp needs
SINC_MIN, SINC_MAX = float(_SINC_TABLE[-1]), float(_SINC_TABLE[0])
CLOSING_MAX = math.sin(LATERAL_ANGLE_MAX_RAD)

# Each rule below is a scalar kernel (`*_at`) that the compiled tracking step calls; the functions
# of arrays after them run the same kernels element by element (`compiled.elementwise`).


@njit
def chord_angle_for_ratio_at(ratio: float) -> float:
    """α with sin α/α = ratio, clamped to [α_min, α_max] (the table's np.interp)."""
    return interp(-ratio, _NEGATIVE_SINC_TABLE, _ALPHA_TABLE)


@njit
def half_width_at(speed_ratio: float, radius_m: float) -> float:
    """q(ρ) = r(1 − cos α), sin α/α = ρ: the half-width of the weave that holds the gap (3.68)."""
    return radius_m * (1.0 - math.cos(chord_angle_for_ratio_at(speed_ratio)))


@njit
def fits_at(speed_ratio: float, radius_m: float, standoff_m: float) -> bool:
    """Whether the regulated weave has room: q(ρ) ≤ MAX_WIDTH_FRACTION·R_d. A weave nearly as wide
    as R_d passes the target at the middle of every crossing, and regulating its gap every step
    drove it ahead of the target (measured at ρ = 0.55, R_d = 1.4·r: the distance swung 0.02–2.5·R_d);
    there the thesis's weave, whose per-period α narrows it, is flown."""
    return half_width_at(speed_ratio, radius_m) <= MAX_WIDTH_FRACTION * standoff_m


@njit
def reference_gap_at(lateral_m: float, standoff_m: float, half_width_m: float) -> float:
    """g_ref = √(R_d² − max(y², q²/2)), at least REFERENCE_GAP_MIN_FRACTION·R_d: on the circle of
    radius R_d behind the target, except across the middle of the weave, where the reference is
    held at the weave's mean square offset q²/2 (a weave as wide as R_d would otherwise ask for
    the gap to swing faster than turns can change it, and dive at the target mid-weave)."""
    floor = REFERENCE_GAP_MIN_FRACTION * standoff_m
    offset2 = maximum(lateral_m * lateral_m, 0.5 * (half_width_m * half_width_m))
    return math.sqrt(maximum(standoff_m * standoff_m - offset2, floor * floor))


@njit
def gap_error_at(along_m: float, lateral_m: float, standoff_m: float, half_width_m: float) -> float:
    """e = g − g_ref, g = −a: positive when the UAV is too far behind."""
    return -along_m - reference_gap_at(lateral_m, standoff_m, half_width_m)


@njit
def anticipated_error_at(error_m: float, relative_heading_rad: float, speed_ratio: float, airspeed_mps: float) -> float:
    """e + T_lead·min(ġ, 0), ġ = v_a(ρ − cos φ) the gap's rate: a UAV closing on the target starts
    its weave APPROACH_LEAD_S early (turning onto the weave's heading takes seconds, during which
    it goes on closing)."""
    rate = airspeed_mps * (speed_ratio - math.cos(relative_heading_rad))
    return error_m + APPROACH_LEAD_S * min(rate, 0.0)


@njit
def commanded_ratio_at(error_m: float, error_integral_ms: float, speed_ratio: float, airspeed_mps: float) -> float:
    """ρ_cmd = ρ + (k_p·e + k_i·∫e)/v_a, clamped to what the arcs can do."""
    integral = clip(GAP_INTEGRAL_GAIN_PER_S2 * error_integral_ms, -INTEGRAL_LIMIT_FRACTION * airspeed_mps,
                    INTEGRAL_LIMIT_FRACTION * airspeed_mps)
    wanted = speed_ratio + (GAP_GAIN_PER_S * error_m + integral) / airspeed_mps
    return clip(wanted, SINC_MIN, SINC_MAX)


@njit
def relative_heading_at(error_m: float, error_integral_ms: float, speed_ratio: float, airspeed_mps: float,
                        sign: float, lateral_m: float, half_width_m: float) -> float:
    """The heading wanted relative to û: sign·α, α from `commanded_ratio_at`, and at least the
    angle that closes on the track when the UAV is beyond the weave's half-width q(ρ)."""
    alpha = chord_angle_for_ratio_at(commanded_ratio_at(error_m, error_integral_ms, speed_ratio, airspeed_mps))
    outside = max(abs(lateral_m) - half_width_m - LATERAL_MARGIN_M, 0.0)
    closing = min(LATERAL_GAIN_PER_S * outside / airspeed_mps, CLOSING_MAX)
    return sign * maximum(alpha, math.asin(closing))


@njit
def course_error_at(relative_heading_rad: float, wanted_rad: float) -> float:
    """heading − wanted (both relative to û, in (−π, π]). The weave's arcs turn from +α to −α
    through 0, also for α > 90° (sin α/α = ρ counts that arc), so a large error is not wrapped:
    the turn never passes through the backward direction ±π, which for α > 90° would be the
    shorter way. Within SHORT_TURN_RAD, the short way (a UAV heading backward, ahead of the
    target, corrects by a few degrees rather than a loop). The error handed to the law is held
    within ±HANDED_ERROR_MAX_RAD in the chosen direction: the turn is at full rate either way, and
    the Dubins law decides and latches a turn direction of its own above 90° (its time-optimal
    capture of a path), which would fight the weave's choice."""
    error = relative_heading_rad - wanted_rad
    wrapped = math.atan2(math.sin(error), math.cos(error))  # np.angle(np.exp(1j·error))
    chosen = wrapped if abs(wrapped) <= SHORT_TURN_RAD else error
    return clip(chosen, -HANDED_ERROR_MAX_RAD, HANDED_ERROR_MAX_RAD)


@njit
def next_sign_at(sign: float, lateral_m: float) -> float:
    """Flip towards the other side once FLIP_HYSTERESIS_M across the track (+1: heading right of û)."""
    if sign > 0 and lateral_m >= FLIP_HYSTERESIS_M:
        sign = -1.0
    if sign < 0 and lateral_m <= -FLIP_HYSTERESIS_M:
        sign = 1.0
    return sign


@njit
def next_integral_at(error_integral_ms: float, along_m: float, lateral_m: float, standoff_m: float,
                     airspeed_mps: float, dt_s: float) -> float:
    """∫(R − R_d)·g/R dt: the distance error weighted by how the distance answers the gap
    (∂R/∂g = g/R), so the integral holds the *mean distance* at R_d where g_ref(y) alone cannot
    (a weave as wide as R_d). Held where k_i·∫ is at its limit (the weave starts at capture, so
    an approach does not wind it up)."""
    distance = maximum(math.hypot(along_m, lateral_m), 1e-9)
    weighted = (distance - standoff_m) * (-along_m) / distance
    limit = INTEGRAL_LIMIT_FRACTION * airspeed_mps / GAP_INTEGRAL_GAIN_PER_S2
    return clip(error_integral_ms + weighted * dt_s, -limit, limit)


@njit
def can_circle_at(speed_ratio: float, standoff_m: float, radius_m: float) -> bool:
    """Whether the target is slow enough to be circled at R_d: R_d ≥ r(1 + ρ + CIRCLE_ENTRY_MARGIN)²
    (loiter's feasibility, 3.56, with a margin for the estimate)."""
    widened = 1.0 + speed_ratio + CIRCLE_ENTRY_MARGIN
    return standoff_m / radius_m >= widened * widened


@njit
def circling_sense_at(along_m: float, lateral_m: float, off_track_rad: float, speed_ratio: float) -> float:
    """The way the UAV is going round the target now, in the air mass: +1 (clockwise) when its
    angular rate about the target (relative velocity v_a(cos φ − ρ, sin φ)) is positive."""
    rate = along_m * math.sin(off_track_rad) - lateral_m * (math.cos(off_track_rad) - speed_ratio)
    return 1.0 if rate >= 0.0 else -1.0


@njit
def next_phase_at(phase: float, active: float, circulation: float, along_m: float, lateral_m: float,
                  off_track_rad: float, speed_ratio: float, standoff_m: float,
                  radius_m: float) -> tuple[float, float, float]:
    """(phase, heading sign, circulation) after this step's transitions between WEAVING and
    CIRCLING: a target slow enough to circle at R_d (R_d ≥ r(1 + ρ + CIRCLE_ENTRY_MARGIN)²) is
    circled, the way the UAV is going round it now; back to the weave, heading for the track, once
    R_d < r(1 + ρ)²."""
    widened = 1.0 + speed_ratio
    if phase == WEAVING and can_circle_at(speed_ratio, standoff_m, radius_m):
        return float(CIRCLING), active, circling_sense_at(along_m, lateral_m, off_track_rad, speed_ratio)
    if phase == CIRCLING and standoff_m / radius_m < widened * widened:
        return float(WEAVING), (-1.0 if lateral_m >= 0.0 else 1.0), circulation
    return phase, active, circulation


def chord_angle_for_ratio(ratio: ArrayLike) -> np.ndarray:
    """`chord_angle_for_ratio_at` of each value."""
    return np.asarray(elementwise(chord_angle_for_ratio_at, ratio))


def fits(speed_ratio: ArrayLike, radius_m: ArrayLike, standoff_m: ArrayLike) -> np.ndarray:
    """`fits_at` of each value."""
    return np.asarray(elementwise(fits_at, speed_ratio, radius_m, standoff_m))


def reference_gap(lateral_m: ArrayLike, standoff_m: ArrayLike, half_width_m: ArrayLike = 0.0) -> np.ndarray:
    """`reference_gap_at` of each value."""
    return np.asarray(elementwise(reference_gap_at, lateral_m, standoff_m, half_width_m))


def anticipated_error(error_m: ArrayLike, relative_heading_rad: ArrayLike, speed_ratio: ArrayLike,
                      airspeed_mps: ArrayLike) -> np.ndarray:
    """`anticipated_error_at` of each value."""
    return np.asarray(elementwise(anticipated_error_at, error_m, relative_heading_rad, speed_ratio, airspeed_mps))


def commanded_ratio(error_m: ArrayLike, error_integral_ms: ArrayLike, speed_ratio: ArrayLike,
                    airspeed_mps: ArrayLike) -> np.ndarray:
    """`commanded_ratio_at` of each value."""
    return np.asarray(elementwise(commanded_ratio_at, error_m, error_integral_ms, speed_ratio, airspeed_mps))


def course_error(relative_heading_rad: ArrayLike, wanted_rad: ArrayLike) -> np.ndarray:
    """`course_error_at` of each value."""
    return np.asarray(elementwise(course_error_at, relative_heading_rad, wanted_rad))


def next_sign(sign: ArrayLike, lateral_m: ArrayLike) -> np.ndarray:
    """`next_sign_at` of each value."""
    return np.asarray(elementwise(next_sign_at, sign, lateral_m))


def next_integral(error_integral_ms: ArrayLike, along_m: ArrayLike, lateral_m: ArrayLike, standoff_m: ArrayLike,
                  airspeed_mps: ArrayLike, dt_s: float) -> np.ndarray:
    """`next_integral_at` of each value."""
    return np.asarray(elementwise(next_integral_at, error_integral_ms, along_m, lateral_m, standoff_m, airspeed_mps,
                                  dt_s))


def can_circle(speed_ratio: ArrayLike, standoff_m: ArrayLike, radius_m: ArrayLike) -> np.ndarray:
    """`can_circle_at` of each value."""
    return np.asarray(elementwise(can_circle_at, speed_ratio, standoff_m, radius_m))


def circling_sense(along_m: ArrayLike, lateral_m: ArrayLike, off_track_rad: ArrayLike,
                   speed_ratio: ArrayLike) -> np.ndarray:
    """`circling_sense_at` of each value."""
    return np.asarray(elementwise(circling_sense_at, along_m, lateral_m, off_track_rad, speed_ratio))


def next_phase(phase: ArrayLike, active: ArrayLike, circulation: ArrayLike, along_m: ArrayLike, lateral_m: ArrayLike,
               off_track_rad: ArrayLike, speed_ratio: ArrayLike, standoff_m: ArrayLike,
               radius_m: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`next_phase_at` of each value."""
    new_phase, sign, sense = elementwise(next_phase_at, phase, active, circulation, along_m, lateral_m, off_track_rad,
                                         speed_ratio, standoff_m, radius_m)
    return np.asarray(new_phase), np.asarray(sign), np.asarray(sense)
