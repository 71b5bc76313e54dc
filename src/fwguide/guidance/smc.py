"""Sliding-mode path following, THESIS §4 (chapter 2): linear (2.34), mixed, arctan (2.50)–(2.59)
and Dubins (2.63)–(2.71) surfaces.

Common form. Each surface is written as the course error it asks for, δ(y_e), so that
s = wrap(χ_e − δ(y_e)) and s = 0 is the sliding manifold. On the manifold χ_e = δ(y_e), hence the
equivalent control (ṡ = 0) is the course rate

    χ̇_eq = χ̇_p + δ'(y_e)·ẏ_e,        ẏ_e = v_g·sin χ_e,

and the commanded course rate is χ̇_c = χ̇_eq − K·sat(s/Φ), turned into bank with the wind and
crab feed-forward of THESIS (1.21) (`bank_for_course_rate`).

Chattering-free reaching law (the thesis writes sgn(s)): a boundary layer, sat(s/Φ), with
K = `reaching_fraction`·ω_max (ω_max = g·tan φ_max/v_a) and K/Φ = `course_gain_per_s`. Outside
the layer the reaching phase is the thesis's (full turn rate towards the surface); inside it s
decays exponentially with rate K/Φ instead of reaching 0 in finite time. The cost: a capture
that would end in finite time ends with an exponential tail; with the default K/Φ = 2 s⁻¹ the
tail to a 1 m band is a few tenths of a second (benchmarks/pathfollow.py measures it as the
reach ratio against the time-optimal path).

Inner-loop lag: a bank that follows its command with time constant τ makes the boundary-layer
loop ring (from half the grid starts the Dubins surface never settled with τ = 0.5 s). The law
is told τ (`roll_time_constant_s`, by default the plant's) and applies the reaching law to s
predicted τ ahead, s + τ·(χ̇ − χ̇_eq), χ̇ the turn rate of the current bank: a lead that cancels
the lag's phase.

No per-case tuning: every default is relative to the aircraft's own limits (r_min, ω_max), so the
same defaults serve any airspeed and bank limit. Each surface's gain is the largest for which
riding the surface needs at most `SURFACE_TURN_FRACTION` of ω_max:
  linear  δ = −sat(λ·y_e, π/2),             rate on the surface ≤ λ·v        → λ = f/r_min
  mixed   δ = −arcsin(sat(λ·y_e/v_a, 1)),   s = 0 is ẏ_e = −λ·y_e            → λ = f·ω_max
          (its rate on the surface grows without bound as |λ·y_e/v_a| → 1: there the
          feed-forward is clipped at ω_max and the surface is followed only approximately)
  arctan  δ = −α·atan(β·y_e), α = 1,        rate ≤ 0.385·αβ·v                 → β = f/(0.385·r_min)
  dubins  δ = −sgn(e₁)·arccos(1 − |e₁|/r), e₁ = sat(y_e, r), rate on it v/r   → r = r_min/f

Turn direction. Wrapping s alone turns by the smaller angle, which from some starts (large
course error close to the path) is the slower way, or overshoots the path by up to 2·r_min. When
|s| > 90° each UAV predicts, on a 48-point grid of turn angles, (1) for both directions a
full-rate turn until it meets the surface plus the time to ride the Dubins surface from there,
and (2) a turn away from the path until it meets the mirror branch χ_e = sgn(y_e)·arccos(1 −
|y_e|/r_min), followed by the full-rate turn of more than 180° that lands on the path — the last
arc of the time-optimal capture from such starts (paths/dubins.py). It picks the fastest and
keeps the choice in the law's memory until |s| < 45°.

Finite everywhere: the Dubins slope is infinite at y_e = 0 (within 0.01·r the surface is replaced
by its chord, see CHORD_BAND_FRACTION) and the mixed surface's at its edge; the feed-forward term is clipped to ±ω_max, and the command
to ±φ_max.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fwguide.compiled import (
    AIRSPEED,
    COURSE_ERROR,
    CROSS_TRACK,
    CROSS_TRACK_RATE,
    GRAVITY,
    PATH_COURSE_RATE,
    TAN_BANK_LIMIT,
    TWO_PI,
    atan,
    njit,
    sign,
    wrap,
)
from fwguide.guidance.base import (
    GuidanceLaw,
    KernelParameters,
    bank_for_rate,
    course_rate_of_bank_at,
    law_param,
)

SURFACE_TURN_FRACTION = 0.9
"""f: the share of the maximum turn rate that riding each surface's default may need."""
ARCTAN_RATE_PEAK = 0.3849
"""max over u of u/(1+u²)^{3/2}: the peak course rate on the arctan surface (α = 1) is this × βv."""
TURN_GRID = np.linspace(0.0, 2.0 * math.pi, 49)[1:]
CHORD_BAND_FRACTION = 0.01
"""Within |y_e| < this × r the Dubins surface is replaced by its chord through the origin. The
true surface has infinite slope at y_e = 0: in discrete time the UAV then overshoots by about
(v·dt)²/r and the feed-forward flips between ±ω_max every step (full-bank chattering at the
millimetre scale). The chord keeps δ continuous and its slope finite; the capture inside the band
becomes exponential (rate v·arccos(0.99)/(0.01·r) ≈ 14·v/r)."""
DECIDE_ABOVE_RAD = 0.5 * math.pi
RELEASE_BELOW_RAD = 0.25 * math.pi


LINEAR_SURFACE, MIXED_SURFACE, ARCTAN_SURFACE, DUBINS_SURFACE, WEAVE_SURFACE = range(5)
"""The surfaces' kinds, the kernel's first parameter."""
CHORD_ANGLE = math.acos(1.0 - CHORD_BAND_FRACTION)
"""arccos(1 − b/r) of the Dubins surface's chord band."""


@njit
def mirror_branch(cross_track_m: float, radius_m: float) -> float:
    """χ_e = sgn(y_e)·arccos(1 − |y_e|/r) (|y_e| ≤ 2r): the states heading away from the path
    from which one full-rate turn of 2π − |χ_e| towards it ends on the path with χ_e = 0."""
    return sign(cross_track_m) * math.acos(min(max(1.0 - abs(cross_track_m) / radius_m, -1.0), 1.0))


@njit
def dubins_surface_time(cross_track_m: float, radius_m: float, speed_mps: float) -> float:
    """Time to ride the Dubins surface of radius r from y_e to the path, THESIS (3.64):
    r·arccos(1 − |y|/r)/v inside r, plus the straight (|y| − r)/v and a quarter circle outside."""
    y = abs(cross_track_m)
    return (radius_m * math.acos(1.0 - min(y, radius_m) / radius_m) + max(y - radius_m, 0.0)) / speed_mps


@njit
def surface(kind: float, gain: float, alpha: float, dubins_radius_m: float, cross_track_m: float,
            min_radius_m: float, max_turn_rate_rps: float, airspeed_mps: float) -> tuple[float, float]:
    """(δ(y_e), δ'(y_e)): the course error the surface of `kind` asks for, and its slope, rad/m.

    linear  δ = −sat(λ·y_e, π/2), λ = gain/r_min (THESIS (2.34));
    mixed   δ = −arcsin(sat(λ·y_e/v_a, 1)), λ = gain·ω_max;
    arctan  δ = −α·atan(β·y_e), β = gain/r_min (THESIS (2.50)–(2.59));
    dubins  δ = −sgn(e₁)·arccos(1 − |e₁|/r), e₁ = sat(y_e, r) (THESIS (2.63)–(2.71)), its chord
            within CHORD_BAND_FRACTION·r;
    weave   the Dubins surface over |e₁| ≤ 2r, held at ±π beyond (`WeaveDubinsSMC`).
    """
    y = cross_track_m
    if kind == LINEAR_SURFACE:
        lam = gain / min_radius_m
        raw = lam * y
        return -min(max(raw, -0.5 * math.pi), 0.5 * math.pi), (-lam if abs(raw) < 0.5 * math.pi else 0.0)
    if kind == MIXED_SURFACE:
        lam = gain * max_turn_rate_rps
        ratio = min(max(lam * y / airspeed_mps, -1.0), 1.0)
        root = math.sqrt(max(1.0 - ratio * ratio, 1e-12))
        return -math.asin(ratio), (-(lam / airspeed_mps) / root if abs(ratio) < 1.0 else 0.0)
    if kind == ARCTAN_SURFACE:
        beta = gain / min_radius_m
        scaled = beta * y
        return -alpha * atan(scaled), -alpha * beta / (1.0 + scaled * scaled)
    r = dubins_radius_m if dubins_radius_m > 0.0 else min_radius_m / SURFACE_TURN_FRACTION
    band = CHORD_BAND_FRACTION * r
    abs_y = abs(y)
    chord = -CHORD_ANGLE / band
    if kind == DUBINS_SURFACE:
        if abs_y < band:  # the chord: a finite slope through 0 (where a settled UAV always is)
            return chord * y, chord
        e1 = min(abs_y, r)
        offset = math.copysign(math.acos(1.0 - e1 / r), -y)
        slope = -1.0 / math.sqrt(max(e1 * (2.0 * r - e1), 1e-18 * r * r))
        return offset, (slope if abs_y < r else 0.0)
    e1 = min(abs_y, 2.0 * r)
    if e1 < band:
        return chord * y, chord
    root = math.sqrt(max(e1 * (2.0 * r - e1), 1e-18 * r * r))
    offset = -sign(y) * math.acos(min(max(1.0 - e1 / r, -1.0), 1.0))
    return offset, (-1.0 / max(root, 1e-6 * r) if abs_y < 2.0 * r else 0.0)


@njit
def decide_turn(p: np.ndarray, i: int, s: float, cross_track_m: float, course_error_rad: float, offset: float,
                min_radius_m: float, max_turn_rate_rps: float, airspeed_mps: float) -> float:
    """The turn of a UAV with |s| > 90° and no latch: on TURN_GRID's turn angles θ, (1) for both
    directions a full-rate turn until the surface is met plus the ride on the Dubins surface from
    there, and (2) a turn away onto the mirror branch followed by the long full-rate turn back;
    the fastest wins. ±1: that direction the long way if need be; ±2: away first."""
    kind, gain, alpha, dubins_r = p[KIND, i], p[SURFACE_GAIN, i], p[ALPHA, i], p[DUBINS_RADIUS, i]
    radius, speed = min_radius_m, airspeed_mps
    ride_radius = dubins_r if kind >= DUBINS_SURFACE and dubins_r > 0.0 else radius / SURFACE_TURN_FRACTION
    y0, chi0 = cross_track_m, course_error_rad
    best_time, best = np.inf, 0.0
    n = TURN_GRID.size
    for direction in (1.0, -1.0):
        s_start = s - TWO_PI * direction if sign(s) == direction else s
        first = n - 1
        for j in range(n):
            y_arc = y0 + direction * radius * (math.cos(chi0) - math.cos(chi0 + direction * TURN_GRID[j]))
            offset_arc = surface(kind, gain, alpha, dubins_r, y_arc, radius, max_turn_rate_rps, speed)[0]
            if direction * (s_start + direction * TURN_GRID[j] - (offset_arc - offset)) >= 0.0:
                first = j
                break
        y_first = y0 + direction * radius * (math.cos(chi0) - math.cos(chi0 + direction * TURN_GRID[first]))
        time = TURN_GRID[first] * radius / speed + dubins_surface_time(y_first, ride_radius, speed)
        if time < best_time:
            best, best_time = direction, time
        final = -direction
        if sign(y0) == final and final * chi0 > final * mirror_branch(y0, radius):
            for j in range(n):
                y_arc = y0 + direction * radius * (math.cos(chi0) - math.cos(chi0 + direction * TURN_GRID[j]))
                if abs(y_arc) <= 2.0 * radius and sign(y_arc) == final:
                    branch = mirror_branch(y_arc, radius)
                    if direction * (wrap(chi0 + direction * TURN_GRID[j]) - branch) >= 0.0:
                        time = (TURN_GRID[j] + TWO_PI - abs(branch)) * radius / speed
                        if time < best_time:
                            best, best_time = 2.0 * direction, time
                        break
    return best


KIND, COURSE_GAIN, REACHING_FRACTION, ROLL_TIME_CONSTANT, SURFACE_GAIN, ALPHA, DUBINS_RADIUS = range(7)
"""The rows of a sliding-mode law's parameter block."""


@njit
def sliding_mode_command(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, i: int,
                         dt_s: float) -> tuple[float, float]:
    """(bank command, no airspeed command) of UAV i: s = wrap(χ_e − δ(y_e)), χ̇_c = χ̇_p + δ'·ẏ_e − K·sat(s/Φ)
    with the lead s + τ·(χ̇ − χ̇_eq) and the turn-direction latch (module docstring).

    memory[0, i]: 0 free; ±1 turn right/left the long way if need be, until |s| < 45°; ±2 turn
    right/left (away from the path) until the mirror branch χ_e = sgn(y_e)·arccos(1 − |y_e|/r_min)
    is met, then ∓1 (a full-rate turn of more than 180° that ends on the path).
    """
    y, course_error = errors[CROSS_TRACK, i], errors[COURSE_ERROR, i]
    airspeed, gravity = kinematics[AIRSPEED, i], kinematics[GRAVITY, i]
    tan_limit = kinematics[TAN_BANK_LIMIT, i]
    omega_max = gravity * tan_limit / airspeed  # `max_turn_rate_at`
    # r_min = v²/(g·tan φ_max) as `frames.min_turn_radius` writes it (v/ω_max differs in the last
    # bit, which decides exact ties of the turn-direction choice, e.g. on the path reversed).
    min_radius = airspeed * airspeed / (gravity * tan_limit)
    offset, slope = surface(p[KIND, i], p[SURFACE_GAIN, i], p[ALPHA, i], p[DUBINS_RADIUS, i], y, min_radius,
                            omega_max, airspeed)
    s = wrap(course_error - offset)
    latch = memory[0, i]
    if abs(latch) == 2.0:
        branch = mirror_branch(y, min_radius)
        if sign(latch) * (course_error - branch) >= 0.0 or abs(y) > 2.0 * min_radius:
            latch = -sign(latch)
    if abs(s) < RELEASE_BELOW_RAD and abs(latch) == 1.0:
        latch = 0.0
    if abs(s) > DECIDE_ABOVE_RAD and latch == 0.0:
        latch = decide_turn(p, i, s, y, course_error, offset, min_radius, omega_max, airspeed)
    memory[0, i] = latch
    reach = p[REACHING_FRACTION, i] * omega_max
    feed_forward = min(max(slope * errors[CROSS_TRACK_RATE, i], -omega_max), omega_max)
    # The latched direction d asks for χ̇ with sign d, i.e. s of sign −d: go the other way round.
    if abs(latch) == 1.0 and sign(s) == latch:
        s = s - TWO_PI * latch
    equivalent = errors[PATH_COURSE_RATE, i] + feed_forward
    tau = p[ROLL_TIME_CONSTANT, i]
    if tau > 0.0:
        # The bank lags the command by τ: act on s predicted τ ahead from the turn rate the
        # aircraft has now, ṡ ≈ χ̇ − χ̇_eq (a lead that cancels the lag's phase).
        s = s + tau * (course_rate_of_bank_at(kinematics, i) - equivalent)
    course_rate = equivalent - min(max(p[COURSE_GAIN, i] * s, -reach), reach)
    if abs(latch) == 2.0:
        # Turning away onto the mirror branch: full rate, no surface terms.
        course_rate = sign(latch) * reach
    return bank_for_rate(course_rate, kinematics, i), math.nan


@njit
def sliding_mode_commands(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, dt_s: float,
                          bank_out: np.ndarray, airspeed_out: np.ndarray) -> None:
    for i in range(bank_out.size):
        bank_out[i], airspeed_out[i] = sliding_mode_command(p, memory, errors, kinematics, i, dt_s)


@dataclass(frozen=True)
class SlidingModeLaw(GuidanceLaw):
    """Shared machinery of the four surfaces (`sliding_mode_command`); subclasses name the surface
    and its parameters."""

    course_gain_per_s: float = law_param(
        4.0, key="course_gain_per_s", gt=0.0,
        doc="K/Φ: the reaching law's gain inside its boundary layer, 1/s",
    )
    reaching_fraction: float = law_param(
        2.0, key="reaching_fraction", gt=0.0, le=4.0,
        doc="K/ω_max: reaching-law amplitude as a share of the maximum turn rate",
    )
    roll_time_constant_s: float | None = law_param(
        None, key="roll_time_constant_s", ge=0.0,
        doc="τ of the inner (bank) loop as the designer knows it, s; default: the plant's τ_φ. The reaching "
            "law acts on s predicted τ ahead",
    )

    kernel = "sliding_mode"
    kernel_loop = sliding_mode_commands
    memory_rows = 1
    surface_kind: ClassVar[int] = LINEAR_SURFACE

    def surface_parameters(self) -> tuple[float | np.ndarray, float | np.ndarray, float | np.ndarray]:
        """(gain, α, Dubins r or 0 for derived) of the surface."""
        return 0.0, 0.0, 0.0

    def kernel_parameters(self) -> KernelParameters:
        gain, alpha, radius = self.surface_parameters()
        return (float(self.surface_kind), self.course_gain_per_s, self.reaching_fraction,
                self.roll_time_constant_s or 0.0, gain, alpha, radius)

    def initial_memory(self, count: int) -> np.ndarray:
        return np.zeros(count)

    def direction_radius(self, min_radius_m: np.ndarray | float) -> np.ndarray | float:
        """Radius of the Dubins surface used to estimate ride times for the turn-direction rule."""
        return min_radius_m / SURFACE_TURN_FRACTION


@dataclass(frozen=True)
class LinearSMC(SlidingModeLaw):
    """Linear surface with distance error s = χ_e + λ·y_e, THESIS (2.34), bounded at ±90°."""

    name = "smc-linear"
    summary = "sliding mode, linear surface s = χ_e + λ·y_e (THESIS 2.34), bounded at ±90°"

    surface_gain: float = law_param(
        SURFACE_TURN_FRACTION, key="surface_gain", gt=0.0,
        doc="λ·r_min: slope of the surface relative to the minimum turn radius",
    )

    def surface_parameters(self) -> tuple[float | np.ndarray, float | np.ndarray, float | np.ndarray]:
        return self.surface_gain, 0.0, 0.0


@dataclass(frozen=True)
class MixedSMC(SlidingModeLaw):
    """Mixed linear surface s = sin χ_e + sat(λ·y_e/v_a): ẏ_e + λ·y_e = 0 on it (THESIS §4, [open])."""

    name = "smc-mixed"
    summary = "sliding mode, mixed surface s = ẏ_e/v + λ·y_e/v, saturated (THESIS §4)"
    surface_kind = MIXED_SURFACE

    surface_gain: float = law_param(
        SURFACE_TURN_FRACTION, key="surface_gain", gt=0.0,
        doc="λ/ω_max: decay rate of y_e on the surface relative to the maximum turn rate",
    )

    def surface_parameters(self) -> tuple[float | np.ndarray, float | np.ndarray, float | np.ndarray]:
        return self.surface_gain, 0.0, 0.0


@dataclass(frozen=True)
class ArctanSMC(SlidingModeLaw):
    """Nonlinear arctan surface s = χ_e + α·atan(β·y_e), THESIS (2.50)–(2.59)."""

    name = "smc-arctan"
    summary = "sliding mode, arctan surface s = χ_e + α·atan(β·y_e) (THESIS 2.50–2.59)"
    surface_kind = ARCTAN_SURFACE

    far_field_fraction: float = law_param(
        1.0, key="alpha", gt=0.0, le=1.0,
        doc="α: far-field course error is α·90°",
    )
    surface_gain: float = law_param(
        SURFACE_TURN_FRACTION / ARCTAN_RATE_PEAK, key="surface_gain", gt=0.0,
        doc="β·r_min: slope of the arctan relative to the minimum turn radius",
    )

    def surface_parameters(self) -> tuple[float | np.ndarray, float | np.ndarray, float | np.ndarray]:
        return self.surface_gain, self.far_field_fraction, 0.0


@dataclass(frozen=True)
class DubinsSMC(SlidingModeLaw):
    """Dubins sliding surface s = e₂ + sgn(e₁)·arccos(1 − |e₁|/r), THESIS (2.63)–(2.71), Lemma 1."""

    name = "smc-dubins"
    summary = "sliding mode, Dubins surface s = e₂ + sgn(e₁)·arccos(1−|e₁|/r) (THESIS 2.63–2.71)"
    surface_kind = DUBINS_SURFACE

    dubins_radius_m: float | None = law_param(
        None, key="dubins_radius_m", gt=0.0,
        doc=f"r: radius of the Dubins circles, m; default r_min/{SURFACE_TURN_FRACTION} (= 1.11·r_min)",
    )

    def surface_parameters(self) -> tuple[float | np.ndarray, float | np.ndarray, float | np.ndarray]:
        return 0.0, 0.0, 0.0 if self.dubins_radius_m is None else self.dubins_radius_m

    def direction_radius(self, min_radius_m: np.ndarray | float) -> np.ndarray | float:
        if self.dubins_radius_m is not None:
            return self.dubins_radius_m
        return super().direction_radius(min_radius_m)

    def weave_law(self) -> GuidanceLaw | None:
        """The same parameters on the full-domain surface (`WeaveDubinsSMC`)."""
        if isinstance(self, WeaveDubinsSMC):
            return self
        return WeaveDubinsSMC(**{f.name: getattr(self, f.name) for f in dataclasses.fields(self)})


@dataclass(frozen=True)
class WeaveDubinsSMC(DubinsSMC):
    """The Dubins surface over its whole domain |e₁| ≤ 2r, THESIS (2.68) taken literally:
    δ = −sgn(e₁)·arccos(1 − |e₁|/r) reaches ±π at |e₁| = 2r (the final arc of radius r flown
    from the far side), instead of turning perpendicular beyond r. Convoy mode uses it so a
    switch between its lines at 2q = 2r(1 − cos α) apart is the two arcs of chord angle α the
    thesis's geometry (3.66)–(3.68) assumes, also for α > 90° (v_t/v_u ≲ 0.64). Beyond 2r it is
    held at ±π. Not a path-following law of its own (it would fly away from a far path)."""

    name = "smc-dubins-weave"
    surface_kind = WEAVE_SURFACE
