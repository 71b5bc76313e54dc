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

from fwguide.messages import Kinematics, UAVState
from fwguide.frames import GRAVITY_MPS2, min_turn_radius, sin_cos, sinc_half, wrap_angle
from fwguide.turbulence import DrydenTurbulence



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

    @functools.cached_property
    def _windy(self) -> bool:
        return bool(np.any(np.asarray(self.wind_north_mps) != 0.0) or np.any(np.asarray(self.wind_east_mps) != 0.0))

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
        return UAVState(north, east, wrap_angle(heading), bank, altitude, gust, airspeed)

    def gust_ned(self, state: UAVState, sin_heading: np.ndarray, cos_heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(north, east) gust velocity of each UAV, from its body-axis gust and heading."""
        assert self.turbulence is not None and state.gust is not None, "gusts need a plant with turbulence"
        u, v = self.turbulence.gust_body(state.gust)
        return u * cos_heading - v * sin_heading, u * sin_heading + v * cos_heading

    def kinematics(self, state: UAVState) -> Kinematics:
        sin_heading, cos_heading = sin_cos(state.heading_rad)
        airspeed = self.airspeed_mps if state.airspeed_mps is None else state.airspeed_mps
        ground_north = airspeed * cos_heading
        ground_east = airspeed * sin_heading
        if self._windy:
            ground_north = ground_north + self.wind_north_mps
            ground_east = ground_east + self.wind_east_mps
        if state.gust is not None:
            gust_north, gust_east = self.gust_ned(state, sin_heading, cos_heading)
            ground_north = ground_north + gust_north
            ground_east = ground_east + gust_east
        return Kinematics(
            ground_north_mps=ground_north,
            ground_east_mps=ground_east,
            heading_rad=state.heading_rad,
            cos_heading=cos_heading,
            sin_heading=sin_heading,
            bank_rad=state.bank_rad,
            airspeed_mps=airspeed,
            bank_limit_rad=self.bank_limit_rad,
            gravity_mps2=self.gravity_mps2,
            wind_north_mps=self.wind_north_mps,
            wind_east_mps=self.wind_east_mps,
        )

    def step(self, state: UAVState, bank_cmd_rad: np.ndarray, dt_s: float, rng: np.random.Generator | None = None,
             airspeed_cmd_mps: np.ndarray | None = None) -> UAVState:
        """Advance every UAV by dt with the bank commands (N,) held over the step (and the gust,
        which then moves on with fresh noise from `rng`). `airspeed_cmd_mps` (N,): the airspeed
        command on a plant with an airspeed range (None: cruise); ignored at constant airspeed."""
        airspeed, airspeed_next = self._airspeed_over_step(state, airspeed_cmd_mps, dt_s)
        bank_target = np.clip(bank_cmd_rad, -self.bank_limit_rad, self.bank_limit_rad)
        lagged = self.roll_time_constant_s > 0.0
        if lagged:
            decay = math.exp(-dt_s / self.roll_time_constant_s)
            bank_next = bank_target + (state.bank_rad - bank_target) * decay
        else:
            bank_next = bank_target
        if self.bank_rate_limit_rps is not None:
            max_change = self.bank_rate_limit_rps * dt_s
            bank_next = state.bank_rad + np.clip(bank_next - state.bank_rad, -max_change, max_change)
            lagged = True
        turn_per_tan = self.gravity_mps2 / airspeed * dt_s
        if lagged:
            heading_change = turn_per_tan * 0.5 * (np.tan(state.bank_rad) + np.tan(bank_next))
        else:
            heading_change = turn_per_tan * np.tan(bank_next)
        half_change = 0.5 * heading_change
        mid_heading = state.heading_rad + half_change
        chord = (airspeed * dt_s) * sinc_half(half_change)
        sin_mid, cos_mid = sin_cos(mid_heading)
        north = state.north_m + chord * cos_mid
        east = state.east_m + chord * sin_mid
        if self._windy:
            north = north + self.wind_north_mps * dt_s
            east = east + self.wind_east_mps * dt_s
        gust = state.gust
        if gust is not None:
            sin_heading, cos_heading = sin_cos(state.heading_rad)
            gust_north, gust_east = self.gust_ned(state, sin_heading, cos_heading)
            north = north + gust_north * dt_s
            east = east + gust_east * dt_s
            if rng is None:
                raise ValueError("a plant with turbulence needs a seeded rng for its step")
            assert self.turbulence is not None  # a state has gust filters only on a plant with turbulence
            gust = self.turbulence.step(gust, rng, dt_s)
        return UAVState(north, east, wrap_angle(state.heading_rad + heading_change), bank_next, state.altitude_m, gust,
                        airspeed_next)

    def _airspeed_over_step(self, state: UAVState, command_mps: np.ndarray | None,
                            dt_s: float) -> tuple[np.ndarray | float, np.ndarray | None]:
        """(mean airspeed over the step, airspeed at its end; None at constant airspeed)."""
        limits = self.airspeed_range_mps
        if state.airspeed_mps is None or limits is None:
            return self.airspeed_mps, None
        wanted = self.airspeed_mps if command_mps is None else command_mps
        command = np.clip(np.asarray(wanted, dtype=float), *limits)
        now = state.airspeed_mps
        tau = self.airspeed_time_constant_s
        if tau <= 0.0:
            command = np.broadcast_to(command, now.shape).astype(float)
            return command, command
        decay = math.exp(-dt_s / tau)
        mean = command + (now - command) * (tau / dt_s) * (1.0 - decay)
        return mean, command + (now - command) * decay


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
