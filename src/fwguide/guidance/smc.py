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

import abc
import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from fwguide.frames import wrap_angle
from fwguide.guidance.base import (
    GuidanceLaw,
    bank_for_course_rate,
    course_rate_of_bank,
    law_param,
    max_turn_rate,
    min_turn_radius_of,
)
from fwguide.messages import PathErrors
from fwguide.messages import Kinematics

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


def mirror_branch(cross_track_m: np.ndarray, radius_m: np.ndarray | float) -> np.ndarray:
    """χ_e = sgn(y_e)·arccos(1 − |y_e|/r) (|y_e| ≤ 2r): the states heading away from the path
    from which one full-rate turn of 2π − |χ_e| towards it ends on the path with χ_e = 0."""
    return np.sign(cross_track_m) * np.arccos(np.clip(1.0 - np.abs(cross_track_m) / radius_m, -1.0, 1.0))


def dubins_surface_time(cross_track_m: np.ndarray, radius_m: np.ndarray | float,
                        speed_mps: np.ndarray | float) -> np.ndarray:
    """Time to ride the Dubins surface of radius r from y_e to the path, THESIS (3.64):
    r·arccos(1 − |y|/r)/v inside r, plus the straight (|y| − r)/v and a quarter circle outside."""
    y = np.abs(cross_track_m)
    inside = radius_m * np.arccos(1.0 - np.minimum(y, radius_m) / radius_m)
    return (inside + np.maximum(y - radius_m, 0.0)) / speed_mps


def _rows(kinematics: Kinematics, index: np.ndarray) -> Kinematics:
    """The kinematics of UAVs `index` as (M, 1) columns, to broadcast against (M, grid) arrays
    (per-UAV airspeeds or bank limits, as a sweep batch has)."""
    from dataclasses import fields, replace

    return replace(kinematics, **{f.name: np.asarray(getattr(kinematics, f.name))[index][:, None]
                                  for f in fields(kinematics) if np.ndim(getattr(kinematics, f.name)) >= 1})


@dataclass(frozen=True)
class SlidingModeLaw(GuidanceLaw):
    """Shared machinery of the four surfaces; subclasses give δ(y_e) and δ'(y_e)."""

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

    @abc.abstractmethod
    def surface(self, cross_track_m: np.ndarray, kinematics: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        """(δ(y_e), δ'(y_e)) — the course error the surface asks for, and its slope, rad/m."""

    def initial_memory(self, count: int) -> np.ndarray:
        return np.zeros(count)

    def command(self, errors: PathErrors, kinematics: Kinematics, memory: np.ndarray | None,
                dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        assert memory is not None, "SlidingModeLaw.command needs the memory of initial_memory()"
        y = errors.cross_track_m
        omega_max = max_turn_rate(kinematics)
        offset, slope = self.surface(y, kinematics)
        s = wrap_angle(errors.course_error_rad - offset)
        memory = self._turn_direction(s, y, errors.course_error_rad, offset, kinematics, memory)
        reach = self.reaching_fraction * omega_max
        feed_forward = np.minimum(np.maximum(slope * errors.cross_track_rate_mps, -omega_max), omega_max)
        if memory.any():
            latched = np.abs(memory) == 1.0
            # The latched direction d asks for χ̇ with sign d, i.e. s of sign −d: go the other way round.
            against = latched & (np.sign(s) == memory)
            s = np.where(against, s - 2.0 * math.pi * memory, s)
        equivalent = errors.path_course_rate_rps + feed_forward
        if self.roll_time_constant_s:
            # The bank lags the command by τ: act on s predicted τ ahead from the turn rate the
            # aircraft has now, ṡ ≈ χ̇ − χ̇_eq (a lead that cancels the lag's phase).
            s = s + self.roll_time_constant_s * (course_rate_of_bank(kinematics) - equivalent)
        course_rate = equivalent - np.minimum(np.maximum(self.course_gain_per_s * s, -reach), reach)
        if memory.any() and (np.abs(memory) == 2.0).any():
            # Turning away onto the mirror branch: full rate, no surface terms.
            course_rate = np.where(np.abs(memory) == 2.0, np.sign(memory) * reach, course_rate)
        return bank_for_course_rate(course_rate, kinematics), memory

    def _turn_direction(self, s: np.ndarray, y: np.ndarray, course_error: np.ndarray, offset: np.ndarray,
                        kinematics: Kinematics, memory: np.ndarray) -> np.ndarray:
        """Latch, release and decide the turn of UAVs with a large surface error.

        memory per UAV: 0 free; ±1 turn right/left the long way if need be, until |s| < 45°;
        ±2 turn right/left (away from the path) until the mirror branch
        χ_e = sgn(y_e)·arccos(1 − |y_e|/r_min) is met, then ∓1 (a full-rate turn of more than
        180° that ends on the path: the last arc of the time-optimal capture).
        """
        abs_memory = np.abs(memory)
        away = abs_memory == 2.0
        if away.any():
            radius_all = np.broadcast_to(min_turn_radius_of(kinematics), y.shape)
            branch = mirror_branch(y, radius_all)
            met = away & (np.sign(memory) * (course_error - branch) >= 0.0) | (away & (np.abs(y) > 2.0 * radius_all))
            memory = np.where(met, -np.sign(memory), memory)
            abs_memory = np.abs(memory)
        abs_s = np.abs(s)
        release = (abs_s < RELEASE_BELOW_RAD) & (abs_memory == 1.0)
        if release.any():
            memory = np.where(release, 0.0, memory)
        undecided = (abs_s > DECIDE_ABOVE_RAD) & (memory == 0.0)
        if not undecided.any():
            return memory
        radius_all = np.broadcast_to(min_turn_radius_of(kinematics), y.shape)
        index = np.nonzero(undecided)[0]
        radius = radius_all[index]
        speed = np.broadcast_to(kinematics.airspeed_mps, y.shape)[index]
        dubins_r = self.direction_radius(radius)
        y0, chi0 = y[index][:, None], course_error[index][:, None]
        rows_kinematics = _rows(kinematics, index)
        theta = TURN_GRID[None, :]
        rows = np.arange(index.size)
        best_time = np.full(index.size, np.inf)
        best_choice = np.zeros(index.size)
        for direction in (1.0, -1.0):
            # 1) turn now, until the surface is met, then ride it
            s_start = s[index]
            s_start = np.where(np.sign(s_start) == direction, s_start - 2.0 * math.pi * direction, s_start)
            y_arc = y0 + direction * radius[:, None] * (np.cos(chi0) - np.cos(chi0 + direction * theta))
            offset_arc, _ = self.surface(y_arc, rows_kinematics)
            s_arc = s_start[:, None] + direction * theta - (offset_arc - offset[index][:, None])
            met = direction * s_arc >= 0.0
            first = np.where(met.any(axis=1), met.argmax(axis=1), TURN_GRID.size - 1)
            time = TURN_GRID[first] * radius / speed + dubins_surface_time(y_arc[rows, first], dubins_r, speed)
            better = time < best_time
            best_choice = np.where(better, direction, best_choice)
            best_time = np.where(better, time, best_time)
            # 2) turn away (this direction) onto the mirror branch, then the long full-rate turn back
            final = -direction
            chi_arc = chi0 + direction * theta
            branch = mirror_branch(y_arc, radius[:, None])
            reachable = (np.abs(y_arc) <= 2.0 * radius[:, None]) & (np.sign(y_arc) == final)
            on_branch = reachable & (direction * (wrap_angle(chi_arc) - branch) >= 0.0)
            on_branch &= (np.sign(y0) == final) & (final * chi0 > final * mirror_branch(y0, radius[:, None]))
            found = on_branch.any(axis=1)
            first = on_branch.argmax(axis=1)
            final_turn = 2.0 * math.pi - np.abs(branch[rows, first])
            time = (TURN_GRID[first] + final_turn) * radius / speed
            better = found & (time < best_time)
            best_choice = np.where(better, 2.0 * direction, best_choice)
            best_time = np.where(better, time, best_time)
        memory = memory.copy()
        memory[index] = best_choice
        return memory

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

    def surface(self, cross_track_m: np.ndarray, kinematics: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        lam = self.surface_gain / min_turn_radius_of(kinematics)
        raw = lam * cross_track_m
        inside = np.abs(raw) < 0.5 * math.pi
        return -np.clip(raw, -0.5 * math.pi, 0.5 * math.pi), np.where(inside, -lam, 0.0)


@dataclass(frozen=True)
class MixedSMC(SlidingModeLaw):
    """Mixed linear surface s = sin χ_e + sat(λ·y_e/v_a): ẏ_e + λ·y_e = 0 on it (THESIS §4, [open])."""

    name = "smc-mixed"
    summary = "sliding mode, mixed surface s = ẏ_e/v + λ·y_e/v, saturated (THESIS §4)"

    surface_gain: float = law_param(
        SURFACE_TURN_FRACTION, key="surface_gain", gt=0.0,
        doc="λ/ω_max: decay rate of y_e on the surface relative to the maximum turn rate",
    )

    def surface(self, cross_track_m: np.ndarray, kinematics: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        lam = self.surface_gain * max_turn_rate(kinematics)
        ratio = np.clip(lam * cross_track_m / kinematics.airspeed_mps, -1.0, 1.0)
        root = np.sqrt(np.maximum(1.0 - ratio * ratio, 1e-12))
        slope = np.where(np.abs(ratio) < 1.0, -(lam / kinematics.airspeed_mps) / root, 0.0)
        return -np.arcsin(ratio), slope


@dataclass(frozen=True)
class ArctanSMC(SlidingModeLaw):
    """Nonlinear arctan surface s = χ_e + α·atan(β·y_e), THESIS (2.50)–(2.59)."""

    name = "smc-arctan"
    summary = "sliding mode, arctan surface s = χ_e + α·atan(β·y_e) (THESIS 2.50–2.59)"

    far_field_fraction: float = law_param(
        1.0, key="alpha", gt=0.0, le=1.0,
        doc="α: far-field course error is α·90°",
    )
    surface_gain: float = law_param(
        SURFACE_TURN_FRACTION / ARCTAN_RATE_PEAK, key="surface_gain", gt=0.0,
        doc="β·r_min: slope of the arctan relative to the minimum turn radius",
    )

    def surface(self, cross_track_m: np.ndarray, kinematics: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        beta = self.surface_gain / min_turn_radius_of(kinematics)
        scaled = beta * cross_track_m
        alpha = self.far_field_fraction
        return -alpha * np.arctan(scaled), -alpha * beta / (1.0 + scaled * scaled)


@dataclass(frozen=True)
class DubinsSMC(SlidingModeLaw):
    """Dubins sliding surface s = e₂ + sgn(e₁)·arccos(1 − |e₁|/r), THESIS (2.63)–(2.71), Lemma 1."""

    name = "smc-dubins"
    summary = "sliding mode, Dubins surface s = e₂ + sgn(e₁)·arccos(1−|e₁|/r) (THESIS 2.63–2.71)"

    dubins_radius_m: float | None = law_param(
        None, key="dubins_radius_m", gt=0.0,
        doc=f"r: radius of the Dubins circles, m; default r_min/{SURFACE_TURN_FRACTION} (= 1.11·r_min)",
    )

    def radius(self, kinematics: Kinematics) -> np.ndarray | float:
        return self.direction_radius(min_turn_radius_of(kinematics))

    def direction_radius(self, min_radius_m: np.ndarray | float) -> np.ndarray | float:
        if self.dubins_radius_m is not None:
            return self.dubins_radius_m
        return super().direction_radius(min_radius_m)

    def weave_law(self) -> GuidanceLaw | None:
        """The same parameters on the full-domain surface (`WeaveDubinsSMC`)."""
        if isinstance(self, WeaveDubinsSMC):
            return self
        return WeaveDubinsSMC(**{f.name: getattr(self, f.name) for f in dataclasses.fields(self)})

    def surface(self, cross_track_m: np.ndarray, kinematics: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        r = self.radius(kinematics)
        band = CHORD_BAND_FRACTION * r
        y = np.asarray(cross_track_m, dtype=float)
        abs_y = np.abs(y)
        e1 = np.minimum(abs_y, r)
        # δ = −sgn(e₁)·arccos(1 − |e₁|/r); copysign is sgn without its extra pass (δ(0) = ∓0).
        offset = np.copysign(np.arccos(1.0 - e1 / r), -y)
        # δ' = −1/sqrt(|e₁|(2r − |e₁|)) inside r, 0 outside (the floor keeps it finite at 0).
        slope = -1.0 / np.sqrt(np.maximum(e1 * (2.0 * r - e1), 1e-18 * r * r))
        if np.ndim(slope):
            slope *= abs_y < r
        elif abs_y >= r:
            slope = 0.0 * slope
        # Inside the chord band: δ = −y_e·arccos(1 − b/r)/b, a finite slope through 0.
        chord_slope = -np.arccos(1.0 - CHORD_BAND_FRACTION) / band
        near = abs_y < band
        if np.ndim(near) == 0:
            return (chord_slope * y, chord_slope + 0.0 * slope) if near else (offset, slope)
        if near.any():
            offset = np.where(near, chord_slope * y, offset)
            slope = np.where(near, chord_slope, slope)
        return offset, slope


@dataclass(frozen=True)
class WeaveDubinsSMC(DubinsSMC):
    """The Dubins surface over its whole domain |e₁| ≤ 2r, THESIS (2.68) taken literally:
    δ = −sgn(e₁)·arccos(1 − |e₁|/r) reaches ±π at |e₁| = 2r (the final arc of radius r flown
    from the far side), instead of turning perpendicular beyond r. Convoy mode uses it so a
    switch between its lines at 2q = 2r(1 − cos α) apart is the two arcs of chord angle α the
    thesis's geometry (3.66)–(3.68) assumes, also for α > 90° (v_t/v_u ≲ 0.64). Beyond 2r it is
    held at ±π. Not a path-following law of its own (it would fly away from a far path)."""

    name = "smc-dubins-weave"

    def surface(self, cross_track_m: np.ndarray, kinematics: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        r = self.radius(kinematics)
        band = CHORD_BAND_FRACTION * r
        e1 = np.minimum(np.abs(cross_track_m), 2.0 * r)
        sign = np.sign(cross_track_m)
        inside = np.abs(cross_track_m) < 2.0 * r
        root = np.sqrt(np.maximum(e1 * (2.0 * r - e1), 1e-18 * r * r))
        offset = -sign * np.arccos(np.clip(1.0 - e1 / r, -1.0, 1.0))
        slope = np.where(inside, -1.0 / np.maximum(root, 1e-6 * r), 0.0)
        chord_slope = -np.arccos(1.0 - CHORD_BAND_FRACTION) / band
        near = e1 < band
        offset = np.where(near, chord_slope * cross_track_m, offset)
        slope = np.where(near, chord_slope, slope)
        return offset, slope
