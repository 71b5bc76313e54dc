"""Kinematic constant-altitude plant, THESIS §1 (1.19)–(1.21), at constant or commanded airspeed.

State per UAV: north, east, heading ψ, bank φ (altitude constant), and, with an airspeed range,
the airspeed v_a. Heading rate ψ̇ = (g/v_a)·tan φ; ground velocity = v_a·[cos ψ, sin ψ] + w. The
inner loop makes φ follow the bank command either ideally or as a first-order lag with time
constant τ_φ, optionally rate-limited; the command is first clipped to ±φ_max. With
`min_airspeed_mps`/`max_airspeed_mps` the plant flies an airspeed command (clipped to the range;
without a command, the cruise `airspeed_mps`) through a first-order lag of time constant τ_v
(`airspeed_time_constant_s`; 0: at once): v₁ = v_c + (v₀ − v_c)·e^(−dt/τ_v). Over the step the
turn rate and the chord use the exact mean airspeed of that lag, v̄ = v_c + (v₀ − v_c)(τ_v/dt)(1 − e^(−dt/τ_v)).

Integration (fixed step dt): the bank is advanced exactly (ideal: φ₁ = φ_c; lag:
φ₁ = φ_c + (φ₀ − φ_c)·e^(−dt/τ); then the rate limit clips φ₁ − φ₀ to ±φ̇_max·dt). The heading
advances by (g/v_a)·dt·tan φ₁ (ideal) or by the trapezoid (g/v_a)·dt·(tan φ₀ + tan φ₁)/2, and the
position by the exact chord of a constant-rate arc, v_a·dt·sinc(Δψ/2) along ψ₀ + Δψ/2, plus
w·dt. A constant-bank turn is therefore exact to rounding, and the wind drift is exactly w·dt.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import (
    AIRSPEED,
    BANK,
    BANK_LIMIT,
    COS_HEADING,
    GRAVITY,
    GROUND_EAST,
    GROUND_NORTH,
    HEADING,
    KINEMATIC_ROWS,
    SIN_HEADING,
    STILL_AIR,
    TAN_BANK,
    TAN_BANK_LIMIT,
    WIND_EAST,
    WIND_NORTH,
    column,
    njit,
    sin_cos,
    wrap_by_selects,
)
from fwguide.frames import GRAVITY_MPS2, min_turn_radius, wrap_angle
from fwguide.messages import Kinematics, UAVState
from fwguide.turbulence import GUST_FIELDS, DrydenTurbulence, gust_ned_all

STATE_ROWS = ("north_m", "east_m", "heading_rad", "bank_rad", "airspeed_mps", "sin_heading", "cos_heading",
              "tan_bank", "carried_steps")
"""The rows of the plant's state block (the airspeed row: the cruise at constant airspeed; the last
four: `UAVState.carried`)."""
NORTH, EAST, STATE_HEADING, STATE_BANK, STATE_AIRSPEED, STATE_SIN, STATE_COS, STATE_TAN, CARRIED_STEPS = \
    range(len(STATE_ROWS))
RENEW_STEPS = 256
"""sin ψ, cos ψ and tan φ are computed afresh from ψ and φ every this many steps, so carrying them
step by step (the step's two rotations by `half_turn`'s angle, `tan_after`) cannot build up rounding."""
CRUISE, PLANT_BANK_LIMIT, PLANT_WIND_NORTH, PLANT_WIND_EAST, PLANT_TAN_BANK_LIMIT = range(5)
"""The rows of the plant's per-UAV parameter block."""
(SCALAR_GRAVITY, ROLL_TIME_CONSTANT, BANK_RATE_LIMIT, MIN_AIRSPEED, MAX_AIRSPEED, AIRSPEED_TIME_CONSTANT,
 VARIABLE_AIRSPEED, SCALAR_STILL_AIR) = range(8)
"""The plant's scalar parameters (a bank-rate limit ≤ 0: none)."""


# The step carries sin ψ, cos ψ and tan φ from step to step by the addition formulas, the small
# angle's functions by series: libm's sin, cos and tan were the longest links of the step's chain
# (`benchmarks/engine.py`; the series are exact to rounding where they are used). Beyond the
# series' bound the package's own sin and cos (`compiled.sin_cos`, no call into libm) give them,
# chosen by selects: the step has no call and no branch that differs between UAVs, so the
# compiled loop's plant pass vectorises (`sim.loop`; it did not with libm's calls in the rare
# branches).
SERIES_BOUND_SQ = 2.5e-3
"""Below this square of the angle (|angle| < 0.05 rad) the series are exact to rounding."""


@njit
def half_turn(angle: float) -> tuple[float, float, float]:
    """(sin a, cos a, sin a / a) of the half step's heading change a: the chord's sinc and both
    rotations of the step from one evaluation; by series (Estrin's scheme: fewer dependent steps
    than nested Horner) below SERIES_BOUND_SQ, by `sin_cos` beyond."""
    a2 = angle * angle
    a4 = a2 * a2
    a8 = a4 * a4
    sinc = (1.0 - a2 * (1.0 / 6.0)) + a4 * ((1.0 / 120.0) - a2 * (1.0 / 5040.0)) + a8 * (1.0 / 362880.0)
    cos_a = (1.0 - a2 * 0.5) + a4 * ((1.0 / 24.0) - a2 * (1.0 / 720.0)) \
        + a8 * ((1.0 / 40320.0) - a2 * (1.0 / 3628800.0))
    sin_far, cos_far = sin_cos(angle)
    if a2 < SERIES_BOUND_SQ:  # (a select: both sides are computed)
        return angle * sinc, cos_a, sinc
    return sin_far, cos_far, sin_far / angle


@njit
def rotated(sin_x: float, cos_x: float, sin_a: float, cos_a: float) -> tuple[float, float]:
    """(sin, cos) of x + a from those of x and a (the addition formulas)."""
    return sin_x * cos_a + cos_x * sin_a, cos_x * cos_a - sin_x * sin_a


@njit
def tan_after(tan_before: float, change: float, angle: float) -> float:
    """tan(φ + δ) from tan φ: (tan φ + tan δ)/(1 − tan φ·tan δ), tan δ by its series (to δ¹¹) below
    SERIES_BOUND_SQ; sin/cos of `angle` = φ + δ (`sin_cos`) beyond."""
    d2 = change * change
    d4 = d2 * d2
    d8 = d4 * d4
    tan_change = change * ((1.0 + d2 * (1.0 / 3.0)) + d4 * ((2.0 / 15.0) + d2 * (17.0 / 315.0))
                           + d8 * ((62.0 / 2835.0) + d2 * (1382.0 / 155925.0)))
    sin_far, cos_far = sin_cos(angle)
    small = d2 < SERIES_BOUND_SQ
    return (tan_before + tan_change if small else sin_far) / (1.0 - tan_before * tan_change if small else cos_far)


@njit
def renew_at(state: np.ndarray, i: int) -> None:
    """sin ψ, cos ψ, tan φ of column i computed from ψ and φ."""
    state[STATE_SIN, i], state[STATE_COS, i] = sin_cos(state[STATE_HEADING, i])
    state[STATE_TAN, i] = math.tan(state[STATE_BANK, i])
    state[CARRIED_STEPS, i] = 0.0


@njit
def renew_if_due_at(state: np.ndarray, i: int) -> None:
    """`renew_at` once column i has carried its values RENEW_STEPS steps."""
    if state[CARRIED_STEPS, i] >= RENEW_STEPS:
        renew_at(state, i)


@njit
def renew_all(state: np.ndarray) -> None:
    for i in range(state.shape[1]):
        renew_at(state, i)


@njit
def kinematics_at(parameters: np.ndarray, scalars: np.ndarray, state: np.ndarray, i: int, gust_north_mps: float,
                  gust_east_mps: float, kinematics: np.ndarray) -> None:
    """Column i of a KINEMATIC_ROWS block: ground velocity v_a·(cos ψ, sin ψ) + w (+ the gust)."""
    heading, airspeed = state[STATE_HEADING, i], state[STATE_AIRSPEED, i]
    sin_heading, cos_heading = state[STATE_SIN, i], state[STATE_COS, i]
    wind_north, wind_east = parameters[PLANT_WIND_NORTH, i], parameters[PLANT_WIND_EAST, i]
    kinematics[GROUND_NORTH, i] = airspeed * cos_heading + wind_north + gust_north_mps
    kinematics[GROUND_EAST, i] = airspeed * sin_heading + wind_east + gust_east_mps
    kinematics[HEADING, i] = heading
    kinematics[COS_HEADING, i] = cos_heading
    kinematics[SIN_HEADING, i] = sin_heading
    kinematics[BANK, i] = state[STATE_BANK, i]
    kinematics[AIRSPEED, i] = airspeed
    kinematics[BANK_LIMIT, i] = parameters[PLANT_BANK_LIMIT, i]
    kinematics[GRAVITY, i] = scalars[SCALAR_GRAVITY]
    kinematics[WIND_NORTH, i] = wind_north
    kinematics[WIND_EAST, i] = wind_east
    kinematics[STILL_AIR, i] = scalars[SCALAR_STILL_AIR]
    kinematics[TAN_BANK_LIMIT, i] = parameters[PLANT_TAN_BANK_LIMIT, i]
    kinematics[TAN_BANK, i] = state[STATE_TAN, i]


@njit
def step_decays(scalars: np.ndarray, dt_s: float) -> tuple[float, float]:
    """(e^(−dt/τ_φ), e^(−dt/τ_v)), the bank's and the airspeed's lag over one step (0 without the
    lag): the same for every UAV and step, so a loop takes them once (`step_at`), not an exp per step."""
    tau, tau_v = scalars[ROLL_TIME_CONSTANT], scalars[AIRSPEED_TIME_CONSTANT]
    return (math.exp(-dt_s / tau) if tau > 0.0 else 0.0), (math.exp(-dt_s / tau_v) if tau_v > 0.0 else 0.0)


@njit
def step_at(parameters: np.ndarray, scalars: np.ndarray, state: np.ndarray, i: int, bank_cmd_rad: float,
            airspeed_cmd_mps: float, gust_north_mps: float, gust_east_mps: float, dt_s: float,
            decays: tuple[float, float]) -> None:
    """Advance column i of the state block by dt (module docstring): the bank exactly (lag, rate
    limit), the airspeed through its lag (NaN command: the cruise), the heading by the trapezoid
    of tan φ, the position by the exact chord plus (wind + gust)·dt. `decays`: `step_decays(scalars, dt_s)`.
    `advance_at`, then `renew_if_due_at`: a loop that keeps the two in passes of their own
    (`sim.loop`) gives the same numbers."""
    advance_at(parameters, scalars, state, i, bank_cmd_rad, airspeed_cmd_mps, gust_north_mps, gust_east_mps, dt_s,
               decays)
    renew_if_due_at(state, i)


@njit
def advance_at(parameters: np.ndarray, scalars: np.ndarray, state: np.ndarray, i: int, bank_cmd_rad: float,
               airspeed_cmd_mps: float, gust_north_mps: float, gust_east_mps: float, dt_s: float,
               decays: tuple[float, float]) -> None:
    """`step_at` but the renewal of the carried sin ψ, cos ψ, tan φ (it counts the step): no
    call, and no branch that differs between UAVs (those on the scalar parameters are the same
    for all), every per-UAV choice a select, so a loop of it over UAVs vectorises."""
    bank, heading = state[STATE_BANK, i], state[STATE_HEADING, i]
    airspeed = state[STATE_AIRSPEED, i]
    airspeed_next = airspeed
    if scalars[VARIABLE_AIRSPEED] > 0.0:
        wanted = parameters[CRUISE, i] if math.isnan(airspeed_cmd_mps) else airspeed_cmd_mps
        command = min(max(wanted, scalars[MIN_AIRSPEED]), scalars[MAX_AIRSPEED])
        tau_v = scalars[AIRSPEED_TIME_CONSTANT]
        if tau_v <= 0.0:
            airspeed = airspeed_next = command
        else:
            decay_v = decays[1]
            airspeed, airspeed_next = (command + (airspeed - command) * (tau_v / dt_s) * (1.0 - decay_v),
                                       command + (airspeed - command) * decay_v)
    limit = parameters[PLANT_BANK_LIMIT, i]
    target = min(max(bank_cmd_rad, -limit), limit)
    tau = scalars[ROLL_TIME_CONSTANT]
    lagged = tau > 0.0
    bank_next = target + (bank - target) * decays[0] if lagged else target
    rate_limit = scalars[BANK_RATE_LIMIT]
    if rate_limit > 0.0:
        max_change = rate_limit * dt_s
        bank_next = bank + min(max(bank_next - bank, -max_change), max_change)
        lagged = True
    turn_per_tan = scalars[SCALAR_GRAVITY] / airspeed * dt_s
    tan_next = tan_after(state[STATE_TAN, i], bank_next - bank, bank_next)
    if lagged:
        heading_change = turn_per_tan * 0.5 * (state[STATE_TAN, i] + tan_next)
    else:
        heading_change = turn_per_tan * tan_next
    sin_half, cos_half, sinc_half = half_turn(0.5 * heading_change)
    chord = (airspeed * dt_s) * sinc_half
    sin_heading, cos_heading = state[STATE_SIN, i], state[STATE_COS, i]
    # ψ₀ + Δψ/2, then ψ₀ + Δψ: two rotations by the same half angle
    sin_mid, cos_mid = rotated(sin_heading, cos_heading, sin_half, cos_half)
    state[NORTH, i] += chord * cos_mid + (parameters[PLANT_WIND_NORTH, i] + gust_north_mps) * dt_s
    state[EAST, i] += chord * sin_mid + (parameters[PLANT_WIND_EAST, i] + gust_east_mps) * dt_s
    state[STATE_HEADING, i] = wrap_by_selects(heading + heading_change)
    state[STATE_BANK, i] = bank_next
    state[STATE_AIRSPEED, i] = airspeed_next
    state[STATE_TAN, i] = tan_next
    state[STATE_SIN, i], state[STATE_COS, i] = rotated(sin_mid, cos_mid, sin_half, cos_half)
    state[CARRIED_STEPS, i] += 1.0


@njit
def kinematics_all(parameters: np.ndarray, scalars: np.ndarray, state: np.ndarray, gust_north_mps: np.ndarray,
                   gust_east_mps: np.ndarray, kinematics: np.ndarray) -> None:
    for i in range(state.shape[1]):
        kinematics_at(parameters, scalars, state, i, gust_north_mps[i], gust_east_mps[i], kinematics)


@njit
def step_all(parameters: np.ndarray, scalars: np.ndarray, state: np.ndarray, bank_cmd_rad: np.ndarray,
             airspeed_cmd_mps: np.ndarray, gust_north_mps: np.ndarray, gust_east_mps: np.ndarray, dt_s: float) -> None:
    decays = step_decays(scalars, dt_s)
    for i in range(state.shape[1]):
        step_at(parameters, scalars, state, i, bank_cmd_rad[i], airspeed_cmd_mps[i], gust_north_mps[i],
                gust_east_mps[i], dt_s, decays)



@dataclass(frozen=True)
class KinematicPlant:
    """Kinematic fixed-wing model, THESIS §1. Parameters may be scalars or arrays of shape (N,)
    (one value per UAV, e.g. for sweeps)."""

    airspeed_mps: float | np.ndarray
    bank_limit_rad: float | np.ndarray
    roll_time_constant_s: float = 0.0
    bank_rate_limit_rps: float | None = None
    wind_north_mps: float | np.ndarray = 0.0
    wind_east_mps: float | np.ndarray = 0.0
    gravity_mps2: float = GRAVITY_MPS2
    turbulence: DrydenTurbulence | None = None
    """Gusts on top of the steady wind. The laws are told the steady wind only (what a wind
    estimator reports); the aircraft flies in steady wind plus gust."""
    min_airspeed_mps: float | None = None
    """With `max_airspeed_mps`: the range an airspeed command is flown in (None: constant
    `airspeed_mps`, which is then the cruise, the start and the default command)."""
    max_airspeed_mps: float | None = None
    airspeed_time_constant_s: float = 0.0
    """τ_v of the airspeed response (a TECS-like airspeed loop); 0: the command at once."""

    def __post_init__(self) -> None:
        if np.any(np.asarray(self.airspeed_mps) <= 0.0):
            raise ValueError(f"airspeed_mps must be > 0, got {self.airspeed_mps!r}")
        limit = np.asarray(self.bank_limit_rad)
        if np.any((limit <= 0.0) | (limit >= math.radians(89.0))):
            raise ValueError(f"bank_limit_rad must be in (0, 89°), got {self.bank_limit_rad!r}")
        if self.roll_time_constant_s < 0.0:
            raise ValueError(f"roll_time_constant_s must be ≥ 0, got {self.roll_time_constant_s!r}")
        if self.bank_rate_limit_rps is not None and self.bank_rate_limit_rps <= 0.0:
            raise ValueError(f"bank_rate_limit_rps must be > 0, got {self.bank_rate_limit_rps!r}")
        check_airspeed_range(self.airspeed_mps, self.min_airspeed_mps, self.max_airspeed_mps,
                             self.airspeed_time_constant_s)

    @property
    def variable_airspeed(self) -> bool:
        """Whether the plant flies an airspeed command (an airspeed range is set)."""
        return self.min_airspeed_mps is not None

    @property
    def airspeed_range_mps(self) -> tuple[float, float] | None:
        """(v_min, v_max), or None at constant airspeed."""
        if self.min_airspeed_mps is None or self.max_airspeed_mps is None:
            return None
        return self.min_airspeed_mps, self.max_airspeed_mps

    @property
    def min_turn_radius_m(self) -> np.ndarray:
        """r_min = v_a²/(g·tan φ_max), THESIS (1.19)."""
        return min_turn_radius(self.airspeed_mps, self.bank_limit_rad, self.gravity_mps2)

    def initial_state(self, north_m: ArrayLike, east_m: ArrayLike, heading_rad: ArrayLike, altitude_m: ArrayLike = 100.0,
                      bank_rad: ArrayLike = 0.0, rng: np.random.Generator | None = None) -> UAVState:
        """A state of N UAVs from (N,) arrays or scalars (broadcast to the longest). With
        turbulence, the gust filters start from their stationary distribution drawn from `rng`."""
        arrays = np.broadcast_arrays(
            *(np.atleast_1d(np.asarray(a, dtype=float)) for a in (north_m, east_m, heading_rad, altitude_m, bank_rad))
        )
        north, east, heading, altitude, bank = (np.array(a, dtype=float) for a in arrays)
        if not all(np.all(np.isfinite(a)) for a in (north, east, heading, altitude, bank)):
            raise ValueError("initial state must be finite")
        bank = np.clip(bank, -self.bank_limit_rad, self.bank_limit_rad)
        gust = None
        if self.turbulence is not None:
            gust = self.turbulence.initial_state(north.size, rng if rng is not None else np.random.default_rng(0), 0.01)
        airspeed = np.broadcast_to(np.asarray(self.airspeed_mps, dtype=float), north.shape).copy() \
            if self.variable_airspeed else None
        return self.state_of(self.state_block(UAVState(north, east, wrap_angle(heading), bank, altitude, gust, airspeed)),
                             altitude, gust)

    def gust_parameters(self, dt_s: float) -> np.ndarray:
        """The gust kernels' numbers for steps of dt_s (`turbulence.GUST_FIELDS`; zeros without turbulence)."""
        if self.turbulence is None:
            return np.zeros(len(GUST_FIELDS))
        return self.turbulence.parameters(float(dt_s))

    def parameter_block(self, count: int) -> np.ndarray:
        """The per-UAV parameters (CRUISE, PLANT_BANK_LIMIT, PLANT_WIND_NORTH, PLANT_WIND_EAST,
        PLANT_TAN_BANK_LIMIT) of the kernels."""
        block = np.empty((5, count))
        block[CRUISE], block[PLANT_BANK_LIMIT] = self.airspeed_mps, self.bank_limit_rad
        block[PLANT_WIND_NORTH], block[PLANT_WIND_EAST] = self.wind_north_mps, self.wind_east_mps
        block[PLANT_TAN_BANK_LIMIT] = self._tan_bank_limit
        return block

    @functools.cached_property
    def _tan_bank_limit(self) -> np.ndarray | float:
        """tan φ_max, once per plant: `parameter_block` runs every NumPy step."""
        return np.tan(self.bank_limit_rad)

    @functools.cached_property
    def scalar_parameters(self) -> np.ndarray:
        """The kernels' scalar parameters (SCALAR_GRAVITY … VARIABLE_AIRSPEED)."""
        limits = self.airspeed_range_mps or (math.nan, math.nan)
        return np.array([self.gravity_mps2, self.roll_time_constant_s,
                         -1.0 if self.bank_rate_limit_rps is None else self.bank_rate_limit_rps, limits[0], limits[1],
                         self.airspeed_time_constant_s, 1.0 if self.variable_airspeed else 0.0,
                         1.0 if self.still_air else 0.0])

    @property
    def still_air(self) -> bool:
        """No wind given (scalar zeros): `Kinematics.still_air` of this plant's kinematics."""
        return all(np.ndim(w) == 0 and w == 0.0 for w in (self.wind_north_mps, self.wind_east_mps))

    def state_block(self, state: UAVState) -> np.ndarray:
        """The STATE_ROWS block of a state (the cruise in the airspeed row at constant airspeed)."""
        block = np.empty((len(STATE_ROWS), state.count))
        block[NORTH], block[EAST], block[STATE_HEADING], block[STATE_BANK] = (state.north_m, state.east_m,
                                                                            state.heading_rad, state.bank_rad)
        block[STATE_AIRSPEED] = self.airspeed_mps if state.airspeed_mps is None else state.airspeed_mps
        carried = state.carried
        # Carried values hold for the heading and bank they were carried with: a state whose ψ or φ
        # was set anew (dataclasses.replace) has them computed afresh.
        if carried is None or carried.shape != (6, state.count) or not (
                np.array_equal(carried[4], state.heading_rad) and np.array_equal(carried[5], state.bank_rad)):
            renew_all(block)
        else:
            block[STATE_SIN:] = carried[:4]
        return block

    def state_of(self, block: np.ndarray, altitude_m: np.ndarray, gust: np.ndarray | None) -> UAVState:
        """The UAVState of a STATE_ROWS block."""
        airspeed = block[STATE_AIRSPEED].copy() if self.variable_airspeed else None
        carried = np.vstack([block[STATE_SIN:], block[STATE_HEADING], block[STATE_BANK]])
        return UAVState(block[NORTH].copy(), block[EAST].copy(), block[STATE_HEADING].copy(), block[STATE_BANK].copy(),
                        altitude_m, gust, airspeed, carried)

    def _gust(self, state: UAVState) -> tuple[np.ndarray, np.ndarray]:
        """(north, east) gust velocity of each UAV (zeros without turbulence)."""
        if state.gust is None:
            return np.zeros(state.count), np.zeros(state.count)
        assert self.turbulence is not None, "gusts need a plant with turbulence"
        north, east = np.empty(state.count), np.empty(state.count)
        gust_ned_all(self.gust_parameters(1.0), np.ascontiguousarray(state.gust, dtype=float),
                     column(state.heading_rad, state.count), north, east)
        return north, east

    def kinematics(self, state: UAVState) -> Kinematics:
        """What the laws know (`kinematics_at` over the UAVs): the plant's airspeed, bank limit and
        steady wind stay the scalars they are (the gust is in the ground velocity only)."""
        count = state.count
        block = np.empty((len(KINEMATIC_ROWS), count))
        kinematics_all(self.parameter_block(count), self.scalar_parameters, self.state_block(state), *self._gust(state),
                       block)
        return Kinematics(
            ground_north_mps=block[GROUND_NORTH],
            ground_east_mps=block[GROUND_EAST],
            heading_rad=state.heading_rad,
            cos_heading=block[COS_HEADING],
            sin_heading=block[SIN_HEADING],
            bank_rad=state.bank_rad,
            airspeed_mps=self.airspeed_mps if state.airspeed_mps is None else state.airspeed_mps,
            bank_limit_rad=self.bank_limit_rad,
            gravity_mps2=self.gravity_mps2,
            wind_north_mps=self.wind_north_mps,
            wind_east_mps=self.wind_east_mps,
            bank_tangent=block[[BANK, TAN_BANK]],
        )

    def step(self, state: UAVState, bank_cmd_rad: np.ndarray, dt_s: float, rng: np.random.Generator | None = None,
             airspeed_cmd_mps: np.ndarray | None = None) -> UAVState:
        """Advance every UAV by dt with the bank commands (N,) held over the step (`step_at`; the
        gust moves on with fresh noise from `rng`). `airspeed_cmd_mps` (N,): the airspeed command
        on a plant with an airspeed range (None: cruise); ignored at constant airspeed."""
        count = state.count
        block = self.state_block(state)
        gust_north, gust_east = self._gust(state)
        commands = np.full(count, math.nan) if airspeed_cmd_mps is None else \
            column(airspeed_cmd_mps, count)
        bank = column(bank_cmd_rad, count)
        step_all(self.parameter_block(count), self.scalar_parameters, block, bank, commands, gust_north, gust_east,
                 float(dt_s))
        gust = state.gust
        if gust is not None:
            if rng is None:
                raise ValueError("a plant with turbulence needs a seeded rng for its step")
            assert self.turbulence is not None  # a state has gust filters only on a plant with turbulence
            gust = self.turbulence.step(gust, rng, dt_s)
        return self.state_of(block, state.altitude_m, gust)


def check_airspeed_range(airspeed_mps: float | np.ndarray, min_airspeed_mps: float | None,
                         max_airspeed_mps: float | None, time_constant_s: float) -> None:
    """A one-line ValueError unless the range is absent (both None) or 0 < min < max with the
    cruise airspeed inside it, and τ_v ≥ 0."""
    if (min_airspeed_mps is None) != (max_airspeed_mps is None):
        raise ValueError(f"min_airspeed_mps = {min_airspeed_mps!r}, max_airspeed_mps = {max_airspeed_mps!r}: "
                         "give both (an airspeed range) or neither (constant airspeed)")
    if time_constant_s < 0.0 or not math.isfinite(time_constant_s):
        raise ValueError(f"airspeed_time_constant_s must be finite and ≥ 0, got {time_constant_s!r}")
    if min_airspeed_mps is None or max_airspeed_mps is None:
        return
    if not (0.0 < min_airspeed_mps < max_airspeed_mps and math.isfinite(max_airspeed_mps)):
        raise ValueError(f"airspeed range [{min_airspeed_mps!r}, {max_airspeed_mps!r}] m/s: need "
                         "0 < min_airspeed_mps < max_airspeed_mps")
    cruise = np.asarray(airspeed_mps, dtype=float)
    if np.any(cruise < min_airspeed_mps) or np.any(cruise > max_airspeed_mps):
        raise ValueError(f"airspeed_mps = {airspeed_mps!r} is outside the airspeed range "
                         f"[{min_airspeed_mps:g}, {max_airspeed_mps:g}] m/s; the range must include it")
