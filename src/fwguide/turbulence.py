"""Dryden turbulence, MIL-HDBK-1797 / MIL-F-8785C low-altitude model (below 1000 ft), for the
horizontal gust components along and across the aircraft's heading.

Spectra (Ω spatial frequency, V airspeed):
    longitudinal  Φ_u = σ_u²·(2L_u/π)/(1 + (L_u Ω)²)                      first order
    lateral       Φ_v = σ_v²·(L_v/π)·(1 + 3(L_v Ω)²)/(1 + (L_v Ω)²)²       second order
with, at altitude h (ft), L_u = L_v = h/(0.177 + 0.000823h)^1.2 ft and
σ_u = σ_v = σ_w/(0.177 + 0.000823h)^0.4, σ_w = 0.1·W₂₀, W₂₀ the wind speed at 20 ft: 15 kt
(light), 30 kt (moderate), 45 kt (severe). Altitudes are clamped to [10, 1000] ft.

The shaping filters, H_u = 1/(1 + (L/V)s) and H_v = (1 + √3(L/V)s)/(1 + (L/V)s)², are
discretised exactly for white noise (Van Loan's matrix exponential), and each is scaled so that
its stationary variance is σ² exactly, which sidesteps the one- vs two-sided PSD conventions.
Filter states start from their stationary distribution, so a run has no warm-up transient.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

FT = 0.3048
KNOT = 0.514444
W20_KNOTS = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
LEVELS = ("none", *W20_KNOTS)

_Filter = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # what _discrete_filter returns


def dryden_parameters(level: str, altitude_m: float) -> tuple[float, float]:
    """(σ_u = σ_v in m/s, L_u = L_v in m) at the altitude."""
    if level not in W20_KNOTS:
        raise ValueError(f"turbulence level must be one of {', '.join(W20_KNOTS)}, got {level!r}")
    h_ft = min(max(altitude_m / FT, 10.0), 1000.0)
    factor = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * W20_KNOTS[level] * KNOT
    return sigma_w / factor**0.4, h_ft / factor**1.2 * FT


@functools.lru_cache(maxsize=64)
def _discrete_filter(time_constant_s: float, dt_s: float, second_order: bool) -> _Filter:
    """(Φ, chol(Q), C) of the unit-variance shaping filter: x' = Φx + chol(Q)·n, gust = C·x."""
    tau = time_constant_s
    if second_order:
        # (1 + √3 τ s)/(1 + τ s)² in controllable canonical form
        a = np.array([[0.0, 1.0], [-1.0 / tau**2, -2.0 / tau]])
        b = np.array([[0.0], [1.0]])
        c = np.array([[1.0 / tau**2, math.sqrt(3.0) / tau]])
    else:
        a = np.array([[-1.0 / tau]])
        b = np.array([[1.0]])
        c = np.array([[1.0 / tau]])
    n = a.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n] = -a
    block[:n, n:] = b @ b.T
    block[n:, n:] = a.T
    from scipy.linalg import expm, solve_discrete_lyapunov  # imported here: scipy costs every command's start

    van_loan = expm(block * dt_s)
    phi = van_loan[n:, n:].T
    q = phi @ van_loan[:n, n:]
    q = 0.5 * (q + q.T)
    stationary = solve_discrete_lyapunov(phi, q)
    variance = (c @ stationary @ c.T).item()
    scale = 1.0 / math.sqrt(variance)
    return phi, np.linalg.cholesky(q + 1e-300 * np.eye(n)) * scale, c, np.linalg.cholesky(stationary + 1e-300 * np.eye(n)) * scale


@dataclass(frozen=True)
class DrydenTurbulence:
    """Horizontal Dryden gusts for N UAVs. State: (3, N) = [u filter, v filter (2 states)]."""

    level: str
    altitude_m: float
    airspeed_mps: float

    @property
    def sigma_mps(self) -> float:
        return dryden_parameters(self.level, self.altitude_m)[0]

    @property
    def scale_length_m(self) -> float:
        return dryden_parameters(self.level, self.altitude_m)[1]

    def _filters(self, dt_s: float) -> tuple[_Filter, _Filter]:
        tau = self.scale_length_m / self.airspeed_mps
        return _discrete_filter(tau, dt_s, False), _discrete_filter(tau, dt_s, True)

    def initial_state(self, count: int, rng: np.random.Generator, dt_s: float) -> np.ndarray:
        (_, _, _, su), (_, _, _, sv) = self._filters(dt_s)
        state = np.empty((3, count))
        state[0:1] = su @ rng.standard_normal((1, count))
        state[1:3] = sv @ rng.standard_normal((2, count))
        return state

    def gust_body(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u along the nose, v towards the right wing) in m/s, each (N,)."""
        sigma = self.sigma_mps
        (_, _, cu, _), (_, _, cv, _) = self._filters(1.0)
        return sigma * (cu @ state[0:1])[0], sigma * (cv @ state[1:3])[0]

    def step(self, state: np.ndarray, rng: np.random.Generator, dt_s: float) -> np.ndarray:
        (pu, qu, _, _), (pv, qv, _, _) = self._filters(dt_s)
        count = state.shape[1]
        nxt = np.empty_like(state)
        nxt[0:1] = pu @ state[0:1] + qu @ rng.standard_normal((1, count))
        nxt[1:3] = pv @ state[1:3] + qv @ rng.standard_normal((2, count))
        return nxt
