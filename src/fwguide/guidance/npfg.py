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

from fwguide.compiled import (
    AIRSPEED,
    COS_HEADING,
    CROSS_TRACK,
    CURVATURE,
    GROUND_EAST,
    GROUND_NORTH,
    PATH_COURSE,
    SIN_HEADING,
    STILL_AIR,
    WIND_EAST,
    WIND_NORTH,
    njit,
    sin_cos,
)
from fwguide.guidance.base import (
    KernelParameters,
    StatelessLaw,
    bank_for_acceleration,
    ground_speed_squared_at,
    law_param,
    run_law,
)
from fwguide.messages import Kinematics, PathErrors

EPSILON = 1e-6
MIN_RADIUS_M = 0.5
AIRSPEED_BUFFER_MPS = 1.5
PERIOD_SAFETY_FACTOR = 1.5
MAX_GROUND_SPEED_DEMAND_MPS = 300.0
"""Upper bound of the ground-speed demands (the scenario's airspeed bound)."""
TRACK_KEEPING_RAMP = 0.5
"""PX4's inverse normalised track-error fraction: the track-keeping ground speed ramps in as 0.5·ê."""
PERIOD, DAMPING, ROLL_TIME_CONSTANT, NOMINAL_AIRSPEED, MAX_AIRSPEED, TRACK_KEEPING_SPEED, MIN_GROUND_SPEED = range(7)
"""The rows of NPFG's parameter block (NaN airspeeds: not set)."""


@njit
def sat01(x: float) -> float:
    return min(max(x, 0.0), 1.0)


@njit
def track_error_bound(ground_speed: float, time_constant: float) -> float:
    """e_b = v_g·T·ζ, or 0.5·T·ζ·(v_g² + 1) below 1 m/s."""
    return ground_speed * time_constant if ground_speed > 1.0 else 0.5 * time_constant * (ground_speed * ground_speed + 1.0)


@njit
def feasibility(wind_cross: float, wind_dot: float, airspeed: float, wind_speed: float) -> float:
    """f = sin²((π/2)·sat((v_a − |w × b|)/1.5 m/s)), |w| when the wind has a component against b."""
    effective = wind_speed if wind_dot < 0.0 else abs(wind_cross)
    margin = sat01((airspeed - effective) / AIRSPEED_BUFFER_MPS)
    if margin == 1.0:  # sin(π/2)² is 1 exactly: the usual case, the wind 1.5 m/s or more below the airspeed
        return 1.0
    root = sin_cos(0.5 * math.pi * margin)[0]
    return root * root


@njit
def feasible(wind_cross: float, wind_dot: float, wind_speed: float, airspeed: float) -> bool:
    return abs(wind_cross) < airspeed and (wind_dot > 0.0 or wind_speed < airspeed)


@njit
def triangle(b_n: float, b_e: float, wind_cross: float, airspeed: float) -> tuple[float, float]:
    """The air velocity of magnitude `airspeed` whose ground velocity lies along b."""
    # √(v²) is v exactly in IEEE arithmetic: no square root without a cross wind
    along = airspeed if wind_cross == 0.0 else math.sqrt(max(airspeed * airspeed - wind_cross * wind_cross, 0.0))
    return along * b_n - wind_cross * b_e, wind_cross * b_n + along * b_e


TRIANGLE, MITIGATION, INTO_WIND = 0.0, 1.0, 2.0
"""The reference air velocity's kinds (`reference_choice`)."""


@njit
def mitigation(b_n: float, b_e: float, wind_n: float, wind_e: float, wind_speed: float,
               airspeed: float) -> tuple[float, float]:
    """The run-away mitigation where the bearing is infeasible at `airspeed`: √(|w|² − v²)·b − w, scaled to v."""
    excess = math.sqrt(max(wind_speed * wind_speed - airspeed * airspeed, 0.0))
    mit_n, mit_e = excess * b_n - wind_n, excess * b_e - wind_e
    mit_norm = max(math.sqrt(mit_n * mit_n + mit_e * mit_e), EPSILON)
    return mit_n / mit_norm * airspeed, mit_e / mit_norm * airspeed


@njit
def reference_choice(nominal: float, ceiling: float, track_keeping_speed: float, min_speed: float, airspeed: float,
                     wind_cross: float, wind_dot: float, wind_speed: float, normalised: float,
                     feas_combined: float) -> tuple[float, float]:
    """(speed, kind) of the reference air velocity: the wind triangle onto b at `speed` (TRIANGLE),
    the run-away mitigation at it (MITIGATION) or −w (INTO_WIND). Without a range (NaN ceiling)
    the triangle at the airspeed flown where the bearing is feasible, else the mitigation; with one,
    PX4's wind-excess regulation (module docstring). Only arithmetic and comparisons (`feasible`
    inlined), no array loads and no calls: the law's loop over UAVs stays one vectorisable body,
    the choice made by selects."""
    if ceiling != ceiling:
        return airspeed, (TRIANGLE if feasible(wind_cross, wind_dot, wind_speed, airspeed) else MITIGATION)
    track_keeping = (1.0 - feas_combined) * track_keeping_speed * sat01(normalised * TRACK_KEEPING_RAMP)
    min_ground_speed = max(track_keeping, min_speed)
    if min_ground_speed > wind_dot and track_keeping_speed + min_speed > 0.0:
        # A forward ground speed is demanded that the wind would take away.
        shortfall = min_ground_speed - wind_dot
        needed = math.sqrt(shortfall * shortfall + wind_cross * wind_cross)
        if needed > ceiling:
            return ceiling, (TRIANGLE if feasible(wind_cross, wind_dot, wind_speed, ceiling) else MITIGATION)
        return min(max(needed, nominal), ceiling), TRIANGLE
    # Regulate the excess wind within v_nom … v_max.
    if feasible(wind_cross, wind_dot, wind_speed, nominal):
        return nominal, TRIANGLE
    if feasible(wind_cross, wind_dot, wind_speed, ceiling):
        # Into the wind: the air velocity −w, zero ground velocity (see the module docstring); else
        # the triangle at zero along b (its speed |w × b|).
        return (abs(wind_cross), INTO_WIND) if wind_dot <= 0.0 else (abs(wind_cross), TRIANGLE)
    return ceiling, MITIGATION


@njit
def adapted_period(p: np.ndarray, i: int, y: float, kappa: float, ground_speed: float, airspeed: float,
                   wind_speed: float, feas_on_track: float) -> float:
    """The period within PX4's lower and upper bounds (module docstring)."""
    zeta, tau = p[DAMPING, i], p[ROLL_TIME_CONSTANT, i]
    air_turn_rate = abs(kappa * airspeed)
    if wind_speed == 0.0:
        wind_factor = 0.0
    else:
        ratio = min(1.0, wind_speed / max(airspeed, EPSILON))
        wind_factor = 2.0 if wind_speed > airspeed else 2.0 * (1.0 - math.sqrt(1.0 - ratio))
    straight_lb = math.pi * tau / zeta
    if zeta >= 0.5 and air_turn_rate * wind_factor >= EPSILON:
        period_lb = 4.0 * math.pi * tau * zeta * feas_on_track + (1.0 - feas_on_track) * straight_lb
    else:
        period_lb = straight_lb
    period = max(period_lb * PERIOD_SAFETY_FACTOR, p[PERIOD, i])
    denominator = air_turn_rate * wind_factor * feas_on_track
    if not denominator > EPSILON:
        return period
    period_ub = 4.0 * math.pi * zeta / denominator
    if not period > period_ub:
        return period
    adapted = max(period_lb * PERIOD_SAFETY_FACTOR, period_ub)
    normalised = sat01(abs(y) / track_error_bound(ground_speed, period * zeta))
    root = sin_cos(0.5 * math.pi * (normalised - 1.0) * (normalised - 1.0))[0]
    proximity = root * root
    return adapted * proximity + (1.0 - proximity) * period


@njit
def npfg_command(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, i: int,
                 dt_s: float) -> tuple[float, float]:
    """(bank command, airspeed reference |v_ref| or NaN without regulation) of UAV i (module docstring)."""
    y, kappa = errors[CROSS_TRACK, i], errors[CURVATURE, i]
    vn, ve = kinematics[GROUND_NORTH, i], kinematics[GROUND_EAST, i]
    wn, we = kinematics[WIND_NORTH, i], kinematics[WIND_EAST, i]
    airspeed = kinematics[AIRSPEED, i]
    # In still air v_g² is v_a², whose square root is v_a exactly.
    ground_speed = airspeed if kinematics[STILL_AIR, i] > 0.0 else math.sqrt(ground_speed_squared_at(kinematics, i))
    air_n, air_e = airspeed * kinematics[COS_HEADING, i], airspeed * kinematics[SIN_HEADING, i]
    wind_speed = 0.0 if (wn == 0.0 and we == 0.0) else math.sqrt(wn * wn + we * we)
    t_e, t_n = sin_cos(errors[PATH_COURSE, i])
    wind_cross_t = wn * t_e - we * t_n
    wind_dot_t = wn * t_n + we * t_e
    feas_on_track = feasibility(wind_cross_t, wind_dot_t, airspeed, wind_speed)

    period = adapted_period(p, i, y, kappa, ground_speed, airspeed, wind_speed, feas_on_track)
    p_gain = 4.0 * math.pi * p[DAMPING, i] / period
    normalised = sat01(abs(y) / track_error_bound(ground_speed, period * p[DAMPING, i]))
    sin_la, cos_la = sin_cos(0.5 * math.pi * (normalised - 1.0) ** 2)
    # unit vector towards the path: −sgn(y)·(right-hand normal), normal = (−t_e, t_n)
    towards = 1.0 if y < 0.0 else -1.0
    b_n = cos_la * towards * (-t_e) + sin_la * t_n
    b_e = cos_la * towards * t_n + sin_la * t_e
    proximity = sin_la * sin_la
    wind_cross_b = wn * b_e - we * b_n
    wind_dot_b = wn * b_n + we * b_e
    feas = feasibility(wind_cross_b, wind_dot_b, airspeed, wind_speed)
    ceiling = p[MAX_AIRSPEED, i]
    regulates = not math.isnan(ceiling)
    speed, kind = reference_choice(p[NOMINAL_AIRSPEED, i], ceiling, p[TRACK_KEEPING_SPEED, i], p[MIN_GROUND_SPEED, i],
                                   airspeed, wind_cross_b, wind_dot_b, wind_speed, normalised, feas * feas_on_track)
    tri_n, tri_e = triangle(b_n, b_e, wind_cross_b, speed)
    mit_n, mit_e = mitigation(b_n, b_e, wn, we, wind_speed, speed)
    ref_n = -wn if kind == INTO_WIND else (mit_n if kind == MITIGATION else tri_n)
    ref_e = -we if kind == INTO_WIND else (mit_e if kind == MITIGATION else tri_e)
    ref_speed = max(math.sqrt(ref_n * ref_n + ref_e * ref_e), EPSILON)

    dot = air_n * ref_n + air_e * ref_e
    cross = air_n * ref_e - air_e * ref_n
    if dot < 0.0:
        lateral = p_gain * (-airspeed if cross < 0.0 else airspeed)
    else:
        lateral = p_gain * cross / ref_speed
    frame_curvature = kappa if kappa == 0.0 else kappa / max(1.0 - kappa * y, abs(kappa) * MIN_RADIUS_M + EPSILON)
    tangent_speed = max(vn * t_n + ve * t_e, 0.0)
    speed_ratio = 1.0 if wind_dot_t == 0.0 else 1.0 + wind_dot_t / max(
        math.sqrt(max(airspeed * airspeed - wind_cross_t * wind_cross_t, 0.0)), EPSILON)
    feed_forward = airspeed * speed_ratio * frame_curvature * tangent_speed
    acceleration = lateral + feas * feas_on_track * proximity * feed_forward
    return bank_for_acceleration(acceleration, kinematics, i), (ref_speed if regulates else math.nan)


@njit
def npfg_commands(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, dt_s: float,
                  bank_out: np.ndarray, airspeed_out: np.ndarray) -> None:
    for i in range(bank_out.size):
        bank_out[i], airspeed_out[i] = npfg_command(p, memory, errors, kinematics, i, dt_s)


@dataclass(frozen=True)
class NPFGLaw(StatelessLaw):
    name = "npfg"
    summary = "PX4 NPFG: track-error bound, look-ahead bearing, curvature feed-forward, wind feasibility"
    kernel = "npfg"
    kernel_loop = npfg_commands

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

    def kernel_parameters(self) -> KernelParameters:
        nan = math.nan
        return (self.period_s, self.damping, self.roll_time_constant_s or 0.0,
                nan if self.nominal_airspeed_mps is None else self.nominal_airspeed_mps,
                nan if self.max_airspeed_mps is None else self.max_airspeed_mps,
                self.track_keeping_ground_speed_mps, self.min_ground_speed_mps)

    def airspeed_command(self, errors: PathErrors, kinematics: Kinematics) -> np.ndarray | None:
        """|v_ref| (N,), the airspeed reference, with wind-excess regulation on; else None."""
        if not self.regulates_airspeed:
            return None
        return run_law(self, errors, kinematics, None, 0.0)[1]
