"""PX4's nonlinear path following guidance, NPFG (src/lib/npfg; Stastny & Siegwart, IROS 2019;
Stastny, ETH thesis 2020), re-derived on the path errors; with an airspeed range it also commands
the airspeed (below).

Track-error bound e_b = v_g·T·ζ (ground speeds below 1 m/s use 0.5·T·ζ·(v_g² + 1)); normalised
error ê = sat(|y_e|/e_b, 0, 1); look-ahead angle θ = (π/2)(ê − 1)²; bearing
b = cos θ·(unit vector towards the path) + sin θ·(path tangent). Bearing feasibility
f = sin²((π/2)·sat((v_a − |w × b|)/1.5 m/s, 0, 1)) (|w| when the wind has a component against
b). The reference air velocity solves the wind triangle onto b at the airspeed (feasible), or,
when the wind is too strong, points the nose to limit the run-away: √(|w|² − v_a²)·b − w,
scaled to v_a. Lateral acceleration: p·(v_a × v_ref)/|v_ref| (±p·v_a beyond 90° of heading
error) with p = 4πζ/T, plus the curvature feed-forward v_a·(1 + w·t/√(v_a² − (w×t)²))·κ_e·v_t,
κ_e = κ/max(1 − κ·y_e, |κ|·0.5 m), ramped in by sin²θ and by the feasibilities.

Period adaptation, as PX4 with both bounds on: the lower bound π·τ/ζ (straight, calm) or
4π·τ·ζ (curved in wind, blended by feasibility), times 1.5; the upper bound 4πζ/(|κ|·v_a·w_f·f)
with w_f = 2(1 − √(1 − min(1, |w|/v_a))), ramped in by track proximity. PX4 evaluates the bound
with the previous call's time constant; this stateless version uses the current one.

Airspeed reference (PX4's wind-excess regulation), on when `max_airspeed_mps` is set (from the
[uav] airspeed range): the reference air velocity is solved at the nominal airspeed v_nom while
the bearing is feasible there; beyond, up to v_max: into the wind (w·b ≤ 0) the reference is the
wind itself (regulate the excess, ground speed → 0), else the air velocity at right angles to the
bearing (the least airspeed that holds it); beyond v_max the run-away mitigation at v_max. (PX4's
code sets the into-wind reference to +w, a ground velocity of 2w, against its own comment "a zero
ground velocity configuration"; this is −w, what the comment describes.) A
minimum forward ground speed g_min = max(track keeping, `min_ground_speed_mps`) along the bearing,
track keeping (1 − f)·g_tk·sat(ê/2) (PX4 NPFG_GSP_MAX_TK), raises the reference to the airspeed
√((g_min − w·b)² + (w×b)²) that gives it, within v_nom … v_max. The airspeed command is |v_ref|;
the lateral acceleration p·(v_a × v_ref)/|v_ref| is then at the airspeed flown. Without a range
the reference is solved at the airspeed flown and the command is the plant's (constant) airspeed:
NPFG with wind-excess regulation disabled.
Bank: φ = atan(a/g), clipped to ±φ_max.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fwguide.frames import sin_cos
from fwguide.guidance.base import StatelessLaw, law_param
from fwguide.messages import PathErrors
from fwguide.messages import Kinematics

EPSILON = 1e-6
MIN_RADIUS_M = 0.5
AIRSPEED_BUFFER_MPS = 1.5
PERIOD_SAFETY_FACTOR = 1.5
MAX_GROUND_SPEED_DEMAND_MPS = 300.0
"""Upper bound of the ground-speed demands (the scenario's airspeed bound)."""
TRACK_KEEPING_RAMP = 0.5
"""PX4's inverse normalised track-error fraction: the track-keeping ground speed ramps in as 0.5·ê."""


def _sat01(x: np.ndarray | float) -> np.ndarray | float:
    return np.clip(x, 0.0, 1.0)


@dataclass(frozen=True)
class _Bearing:
    """The bearing b (N,) and the wind's components across (w × b) and along (w·b) it."""

    b_n: np.ndarray
    b_e: np.ndarray
    wind_cross: np.ndarray
    wind_dot: np.ndarray
    wind_n: np.ndarray | float
    wind_e: np.ndarray | float
    wind_speed: np.ndarray | float

    def feasible(self, airspeed: np.ndarray | float) -> np.ndarray:
        return np.asarray((np.abs(self.wind_cross) < airspeed) & ((self.wind_dot > 0.0) | (self.wind_speed < airspeed)))

    def triangle(self, airspeed: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """The air velocity of magnitude `airspeed` whose ground velocity lies along b."""
        along = np.sqrt(np.maximum(airspeed * airspeed - self.wind_cross * self.wind_cross, 0.0))
        return along * self.b_n - self.wind_cross * self.b_e, self.wind_cross * self.b_n + along * self.b_e

    def reference_at(self, airspeed: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """The wind triangle onto b where the bearing is feasible at `airspeed`; else the run-away
        mitigation √(|w|² − v²)·b − w, scaled to v."""
        feasible = self.feasible(airspeed)
        ref_n, ref_e = self.triangle(airspeed)
        excess = np.sqrt(np.maximum(self.wind_speed * self.wind_speed - airspeed * airspeed, 0.0))
        mit_n, mit_e = excess * self.b_n - self.wind_n, excess * self.b_e - self.wind_e
        mit_norm = np.maximum(np.sqrt(mit_n * mit_n + mit_e * mit_e), EPSILON)
        return (np.where(feasible, ref_n, mit_n / mit_norm * airspeed),
                np.where(feasible, ref_e, mit_e / mit_norm * airspeed))


@dataclass(frozen=True)
class NPFGLaw(StatelessLaw):
    name = "npfg"
    summary = "PX4 NPFG: track-error bound, look-ahead bearing, curvature feed-forward, wind feasibility"

    period_s: float = law_param(10.0, key="period_s", gt=0.0, doc="T: nominal period (PX4 NPFG_PERIOD), s")
    damping: float = law_param(0.7071, key="damping", gt=0.0, le=1.0, doc="ζ: damping (NPFG_DAMPING)")
    roll_time_constant_s: float | None = law_param(
        None, key="roll_time_constant_s", ge=0.0,
        doc="τ assumed for the period's lower bound (NPFG_ROLL_TC), s; default: the plant's τ_φ",
    )
    nominal_airspeed_mps: float | None = law_param(
        None, key="nominal_airspeed_mps", gt=0.0,
        doc="v_nom: the airspeed reference without excess wind (FW_AIRSPD_TRIM), m/s; default: [uav] airspeed_mps",
    )
    max_airspeed_mps: float | None = law_param(
        None, key="max_airspeed_mps", gt=0.0,
        doc="v_max: the airspeed reference's ceiling against excess wind (FW_AIRSPD_MAX), m/s; default: [uav] "
            "max_airspeed_mps; without one, wind-excess regulation is off",
    )
    track_keeping_ground_speed_mps: float = law_param(
        5.0, key="track_keeping_ground_speed_mps", ge=0.0, le=MAX_GROUND_SPEED_DEMAND_MPS,
        doc="g_tk: largest ground speed demanded to regain the track in excess wind (NPFG_GSP_MAX_TK), m/s",
    )
    min_ground_speed_mps: float = law_param(
        0.0, key="min_ground_speed_mps", ge=0.0, le=MAX_GROUND_SPEED_DEMAND_MPS,
        doc="g_min: forward ground speed always demanded along the bearing, with a range (FW_GND_SPD_MIN), m/s",
    )

    def __post_init__(self) -> None:
        if self.max_airspeed_mps is not None and self.nominal_airspeed_mps is None:
            # Without v_nom the reference would follow the airspeed flown and never come back down.
            raise ValueError(f"max_airspeed_mps = {self.max_airspeed_mps!r} needs nominal_airspeed_mps (v_nom)")
        if self.max_airspeed_mps is not None and self.nominal_airspeed_mps is not None \
                and np.any(np.asarray(self.max_airspeed_mps) < np.asarray(self.nominal_airspeed_mps)):
            raise ValueError(f"max_airspeed_mps = {self.max_airspeed_mps!r} is below nominal_airspeed_mps = "
                             f"{self.nominal_airspeed_mps!r}; allowed: max ≥ nominal")

    @property
    def regulates_airspeed(self) -> bool:
        return self.max_airspeed_mps is not None

    def _track_error_bound(self, ground_speed: np.ndarray, time_constant: np.ndarray) -> np.ndarray:
        return np.where(ground_speed > 1.0, ground_speed * time_constant, 0.5 * time_constant * (ground_speed * ground_speed + 1.0))

    @staticmethod
    def _feasibility(wind_cross: np.ndarray | float, wind_dot: np.ndarray | float, airspeed: np.ndarray | float,
                     wind_speed: np.ndarray | float) -> np.ndarray | float:
        effective = np.where(wind_dot < 0.0, wind_speed, np.abs(wind_cross))
        return np.sin(0.5 * math.pi * _sat01((airspeed - effective) / AIRSPEED_BUFFER_MPS)) ** 2

    def bank_command(self, errors: PathErrors, kinematics: Kinematics) -> np.ndarray:
        acceleration, _ = self._guidance(errors, kinematics)
        limit = kinematics.bank_limit_rad
        return np.clip(np.arctan(acceleration / kinematics.gravity_mps2), -limit, limit)

    def airspeed_command(self, errors: PathErrors, kinematics: Kinematics) -> np.ndarray | None:
        """|v_ref| (N,), the airspeed reference, with wind-excess regulation on; else None."""
        if not self.regulates_airspeed:
            return None
        return self._guidance(errors, kinematics)[1]

    def _guidance(self, errors: PathErrors, kinematics: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        """(lateral acceleration (N,), airspeed reference |v_ref| (N,))."""
        y = errors.cross_track_m
        kappa = errors.curvature_1pm
        vn, ve = kinematics.ground_north_mps, kinematics.ground_east_mps
        wn, we = kinematics.wind_north_mps, kinematics.wind_east_mps
        ground_speed = kinematics.ground_speed_mps
        airspeed = kinematics.airspeed_mps
        air_n, air_e = airspeed * kinematics.cos_heading, airspeed * kinematics.sin_heading
        wind_speed = np.sqrt(wn * wn + we * we)
        t_e, t_n = sin_cos(errors.path_course_rad)
        wind_cross_t = wn * t_e - we * t_n
        wind_dot_t = wn * t_n + we * t_e
        feas_on_track = self._feasibility(wind_cross_t, wind_dot_t, airspeed, wind_speed)

        period = self._adapted_period(y, kappa, ground_speed, airspeed, wind_speed, feas_on_track)
        p_gain = 4.0 * math.pi * self.damping / period
        time_constant = period * self.damping
        bound = self._track_error_bound(ground_speed, time_constant)
        normalised = _sat01(np.abs(y) / bound)
        look_ahead = 0.5 * math.pi * (normalised - 1.0) ** 2
        sin_la, cos_la = sin_cos(look_ahead)
        # unit vector towards the path: −sgn(y)·(right-hand normal), normal = (−t_e, t_n)
        towards = -np.where(y < 0.0, -1.0, 1.0)
        b_n = cos_la * towards * (-t_e) + sin_la * t_n
        b_e = cos_la * towards * t_n + sin_la * t_e
        proximity = sin_la * sin_la
        wind_cross_b = wn * b_e - we * b_n
        wind_dot_b = wn * b_n + we * b_e
        feas = self._feasibility(wind_cross_b, wind_dot_b, airspeed, wind_speed)
        bearing = _Bearing(b_n, b_e, wind_cross_b, wind_dot_b, wn, we, wind_speed)
        if self.regulates_airspeed:
            ref_n, ref_e = self._regulated_reference(bearing, normalised, feas * feas_on_track)
        else:
            ref_n, ref_e = bearing.reference_at(airspeed)
        ref_speed = np.maximum(np.sqrt(ref_n * ref_n + ref_e * ref_e), EPSILON)

        dot = air_n * ref_n + air_e * ref_e
        cross = air_n * ref_e - air_e * ref_n
        lateral = np.where(dot < 0.0, p_gain * np.where(cross < 0.0, -airspeed, airspeed), p_gain * cross / ref_speed)

        frame_curvature = kappa / np.maximum(1.0 - kappa * y, np.abs(kappa) * MIN_RADIUS_M + EPSILON)
        tangent_speed = np.maximum(vn * t_n + ve * t_e, 0.0)
        speed_ratio = 1.0 + wind_dot_t / np.maximum(np.sqrt(np.maximum(airspeed * airspeed - wind_cross_t * wind_cross_t, 0.0)), EPSILON)
        feed_forward = airspeed * speed_ratio * frame_curvature * tangent_speed
        return lateral + feas * feas_on_track * proximity * feed_forward, ref_speed

    def _regulated_reference(self, bearing: _Bearing, normalised: np.ndarray | float,
                             feas_combined: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """PX4's reference air velocity with wind-excess regulation (module docstring)."""
        nominal, ceiling = self.nominal_airspeed_mps, self.max_airspeed_mps
        assert nominal is not None and ceiling is not None  # regulates_airspeed; __post_init__
        wind_cross_b, wind_dot_b = bearing.wind_cross, bearing.wind_dot
        track_keeping = (1.0 - feas_combined) * self.track_keeping_ground_speed_mps * _sat01(normalised * TRACK_KEEPING_RAMP)
        min_ground_speed = np.maximum(track_keeping, self.min_ground_speed_mps)
        # Branch 1: a forward ground speed is demanded that the wind would take away.
        needed = np.sqrt((min_ground_speed - wind_dot_b) ** 2 + wind_cross_b * wind_cross_b)
        at_max_n, at_max_e = bearing.reference_at(ceiling)
        speed_n, speed_e = bearing.triangle(np.clip(needed, nominal, ceiling))
        demand_n = np.where(needed > ceiling, at_max_n, speed_n)
        demand_e = np.where(needed > ceiling, at_max_e, speed_e)
        # Branch 2: regulate the excess wind within v_nom … v_max.
        nominal_n, nominal_e = bearing.triangle(nominal)
        beside_n, beside_e = -wind_cross_b * bearing.b_e, wind_cross_b * bearing.b_n  # the triangle at zero along b
        into = wind_dot_b <= 0.0
        # Into the wind: the air velocity −w, zero ground velocity (see the module docstring).
        excess_n = np.where(into, -bearing.wind_n, beside_n)
        excess_e = np.where(into, -bearing.wind_e, beside_e)
        feasible_nominal = bearing.feasible(nominal)
        feasible_max = bearing.feasible(ceiling)
        regulate_n = np.where(feasible_nominal, nominal_n, np.where(feasible_max, excess_n, at_max_n))
        regulate_e = np.where(feasible_nominal, nominal_e, np.where(feasible_max, excess_e, at_max_e))
        demanding = (min_ground_speed > wind_dot_b) & (self.track_keeping_ground_speed_mps + self.min_ground_speed_mps > 0.0)
        return np.where(demanding, demand_n, regulate_n), np.where(demanding, demand_e, regulate_e)

    def _adapted_period(self, y: np.ndarray, kappa: np.ndarray | float, ground_speed: np.ndarray,
                        airspeed: np.ndarray | float, wind_speed: np.ndarray | float, feas_on_track: np.ndarray | float) -> np.ndarray:
        zeta, tau = self.damping, self.roll_time_constant_s or 0.0
        air_turn_rate = np.abs(kappa * airspeed)
        ratio = np.minimum(1.0, wind_speed / np.maximum(airspeed, EPSILON))
        wind_factor = np.where(wind_speed > airspeed, 2.0, 2.0 * (1.0 - np.sqrt(1.0 - ratio)))
        straight_lb = math.pi * tau / zeta
        curved = air_turn_rate * wind_factor >= EPSILON
        if zeta < 0.5:
            period_lb = np.zeros_like(air_turn_rate * wind_factor) + straight_lb
        else:
            period_lb = np.where(curved, 4.0 * math.pi * tau * zeta * feas_on_track + (1.0 - feas_on_track) * straight_lb, straight_lb)
        period = np.maximum(period_lb * PERIOD_SAFETY_FACTOR, self.period_s)
        denominator = air_turn_rate * wind_factor * feas_on_track
        period_ub = np.where(denominator > EPSILON, 4.0 * math.pi * zeta / np.maximum(denominator, EPSILON), np.inf)
        shorten = np.isfinite(period_ub) & (period > period_ub)
        if not np.any(shorten):
            return period
        adapted = np.maximum(period_lb * PERIOD_SAFETY_FACTOR, period_ub)
        bound = self._track_error_bound(ground_speed, period * zeta)
        normalised = _sat01(np.abs(y) / bound)
        proximity = np.sin(0.5 * math.pi * (normalised - 1.0) ** 2) ** 2
        return np.where(shorten, adapted * proximity + (1.0 - proximity) * period, period)
