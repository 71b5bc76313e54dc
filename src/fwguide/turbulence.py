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

A step of one UAV's filters and its gust in NED are kernels (`gust_step_at`, `gust_ned_at`) of the
filters' numbers for one dt (`DrydenTurbulence.parameters`); `step` and `gust_body` run them over
N, as the compiled loops do. A step draws 3·N standard normals: the u filter's for every UAV,
then the v filter's first and second inputs.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from fwguide.compiled import njit, sin_cos

FT = 0.3048
KNOT = 0.514444
W20_KNOTS = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
LEVELS = ("none", *W20_KNOTS)

_Filter = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # what _discrete_filter returns
GUST_FIELDS = ("sigma_mps", "cu", "cv0", "cv1", "pu", "qu", "pv00", "pv01", "pv10", "pv11", "qv00", "qv01", "qv10",
               "qv11")
"""The numbers of the gust kernels (`DrydenTurbulence.parameters`): σ, the outputs C_u and C_v,
and for one dt the transitions Φ and noise gains chol(Q) of the u and v filters."""
G_SIGMA, G_CU, G_CV0, G_CV1, G_PU, G_QU, G_PV, G_QV = 0, 1, 2, 3, 4, 5, 6, 10


@njit
def gust_body_at(G: np.ndarray, gust: np.ndarray, i: int) -> tuple[float, float]:
    """(u along the nose, v towards the right wing) of UAV i's gust filters (column i of `gust`)."""
    sigma = G[G_SIGMA]
    return sigma * (G[G_CU] * gust[0, i]), sigma * (G[G_CV0] * gust[1, i] + G[G_CV1] * gust[2, i])


@njit
def gust_ned_at(G: np.ndarray, gust: np.ndarray, i: int, heading_rad: float) -> tuple[float, float]:
    """(north, east) gust velocity of UAV i, from its body-axis gust and heading."""
    u, v = gust_body_at(G, gust, i)
    sin_heading, cos_heading = sin_cos(heading_rad)
    return u * cos_heading - v * sin_heading, u * sin_heading + v * cos_heading


@njit
def gust_step_at(G: np.ndarray, gust: np.ndarray, i: int, noise_u: float, noise_v0: float, noise_v1: float) -> None:
    """UAV i's filters one dt on, in place: x' = Φ·x + chol(Q)·n."""
    g1, g2 = gust[1, i], gust[2, i]
    gust[0, i] = G[G_PU] * gust[0, i] + G[G_QU] * noise_u
    gust[1, i] = (G[G_PV] * g1 + G[G_PV + 1] * g2) + (G[G_QV] * noise_v0 + G[G_QV + 1] * noise_v1)
    gust[2, i] = (G[G_PV + 2] * g1 + G[G_PV + 3] * g2) + (G[G_QV + 2] * noise_v0 + G[G_QV + 3] * noise_v1)


@njit
def _gust_steps(G: np.ndarray, gust: np.ndarray, noise: np.ndarray) -> None:
    count = gust.shape[1]
    for i in range(count):
        gust_step_at(G, gust, i, noise[i], noise[count + i], noise[2 * count + i])


@njit
def _gust_bodies(G: np.ndarray, gust: np.ndarray, u: np.ndarray, v: np.ndarray) -> None:
    for i in range(gust.shape[1]):
        u[i], v[i] = gust_body_at(G, gust, i)


@njit
def gust_ned_all(G: np.ndarray, gust: np.ndarray, heading_rad: np.ndarray, north: np.ndarray,
                 east: np.ndarray) -> None:
    """`gust_ned_at` of every UAV."""
    for i in range(gust.shape[1]):
        north[i], east[i] = gust_ned_at(G, gust, i, heading_rad[i])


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

    @functools.lru_cache(maxsize=8)
    def parameters(self, dt_s: float) -> np.ndarray:
        """GUST_FIELDS for steps of dt_s."""
        (pu, qu, cu, _), (pv, qv, cv, _) = self._filters(dt_s)
        return np.array([self.sigma_mps, cu[0, 0], cv[0, 0], cv[0, 1], pu[0, 0], qu[0, 0], *pv.ravel(), *qv.ravel()])

    def gust_body(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u along the nose, v towards the right wing) in m/s, each (N,) (`gust_body_at`)."""
        gust = np.ascontiguousarray(state, dtype=float)
        u, v = np.empty(gust.shape[1]), np.empty(gust.shape[1])
        _gust_bodies(self.parameters(1.0), gust, u, v)
        return u, v

    def step(self, state: np.ndarray, rng: np.random.Generator, dt_s: float) -> np.ndarray:
        """The filters one dt on (`gust_step_at`), with 3·N fresh normals from `rng`."""
        nxt = np.array(state, dtype=float)
        _gust_steps(self.parameters(float(dt_s)), nxt, rng.standard_normal(3 * nxt.shape[1]))
        return nxt
