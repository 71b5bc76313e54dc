"""Target state from successive fixes: finite differences (THESIS 3.20) and Kalman filters.

- `finite_difference`: v(t_i) = (p(t_i) − p(t_j))/(t_i − t_j), j the previous frame with a fix,
  exactly the thesis's (3.20); the position is the fix itself.
- `TargetFilter`: a Kalman filter on position and velocity in a Cartesian NED frame with
  measurement covariances R_k from `fix_covariance` (each fix's own, elongated along the line of
  sight). Models: "cv" — constant velocity, white acceleration of power spectral density q
  (m²/s³) per axis, Q = q·[[dt³/3, dt²/2], [dt²/2, dt]]; "ca" — constant acceleration, white
  jerk of PSD q_j (m²/s⁵); "imm" — interacting multiple model (Blom & Bar-Shalom) mixing a quiet
  and a manoeuvring CV model, switching as a Poisson process of rate `switch_rate_hz` (so the
  per-step probability 1 − exp(−rate·dt) does not depend on the frame rate). With q = 0 and a stationary target the CV filter is the
  covariance-weighted least-squares mean of all fixes so far, which is what makes an orbit
  average out an attitude bias (its error rotates with the line of sight).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

MEASURED, PREDICTED, NO_ESTIMATE = 0, 1, 2
MEASUREMENT_FLOOR_M2 = 1e-4


@dataclass(frozen=True)
class TargetTrack:
    """Per frame: position (N, 3), velocity (N, 3), position covariance (N, 3, 3) and MEASURED,
    PREDICTED or NO_ESTIMATE; NaN velocity where not known (first fix of finite differences)."""

    position: np.ndarray
    velocity: np.ndarray
    position_covariance: np.ndarray
    status: np.ndarray


def finite_difference(times_s: ArrayLike, fixes: ArrayLike, has_fix: np.ndarray,
                      fix_covariances: ArrayLike | None = None) -> TargetTrack:
    """Thesis (3.20) over the frames with a fix; frames without one have NO_ESTIMATE."""
    times = np.asarray(times_s, dtype=float)
    fixes = np.asarray(fixes, dtype=float)
    count = times.size
    velocity = np.full((count, 3), np.nan)
    index = np.flatnonzero(has_fix)
    if index.size >= 2:
        velocity[index[1:]] = np.diff(fixes[index], axis=0) / np.diff(times[index])[:, None]
    covariance = np.zeros((count, 3, 3)) if fix_covariances is None else np.asarray(fix_covariances)
    status = np.where(has_fix, MEASURED, NO_ESTIMATE)
    return TargetTrack(np.where(has_fix[:, None], fixes, np.nan), velocity, covariance, status)


def cv_matrices(dt: float, q: float) -> tuple[np.ndarray, np.ndarray]:
    """(F, Q) of the constant-velocity model over dt with white-acceleration PSD q, state (p, v) in 3-D."""
    f = np.eye(6)
    f[:3, 3:] = dt * np.eye(3)
    block = q * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]])
    return f, np.kron(block, np.eye(3))


def _ca_matrices(dt: float, q: float) -> tuple[np.ndarray, np.ndarray]:
    f = np.eye(9)
    f[:3, 3:6] = dt * np.eye(3)
    f[:3, 6:] = 0.5 * dt * dt * np.eye(3)
    f[3:6, 6:] = dt * np.eye(3)
    block = q * np.array([
        [dt**5 / 20.0, dt**4 / 8.0, dt**3 / 6.0],
        [dt**4 / 8.0, dt**3 / 3.0, dt**2 / 2.0],
        [dt**3 / 6.0, dt**2 / 2.0, dt],
    ])
    return f, np.kron(block, np.eye(3))


def _update(x: np.ndarray, p: np.ndarray, z: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Kalman measurement update for a position measurement; returns (x, P, likelihood)."""
    h = np.zeros((3, x.size))
    h[:, :3] = np.eye(3)
    innovation = z - x[:3]
    s = p[:3, :3] + r
    gain = np.linalg.solve(s, h @ p).T
    x = x + gain @ innovation
    i_kh = np.eye(x.size) - gain @ h
    p = i_kh @ p @ i_kh.T + gain @ r @ gain.T  # Joseph form: stays symmetric positive definite
    _, logdet = np.linalg.slogdet(s)
    mahalanobis = float(innovation @ np.linalg.solve(s, innovation))
    likelihood = math.exp(-0.5 * (mahalanobis + logdet + 3.0 * math.log(2.0 * math.pi)))
    return x, p, max(likelihood, 1e-300)


@dataclass(frozen=True)
class TargetFilter:
    """Kalman tracker of a ground target; see the module docstring for the models."""

    model: str = "imm"
    acceleration_psd: float = 0.01
    jerk_psd: float = 0.5
    manoeuvre_acceleration_psd: float = 3.0
    switch_rate_hz: float = 0.02
    initial_speed_sigma_mps: float = 15.0
    initial_acceleration_sigma_mps2: float = 3.0

    def __post_init__(self) -> None:
        if self.model not in ("cv", "ca", "imm"):
            raise ValueError(f"model = {self.model!r}: must be one of cv, ca, imm")
        for name in ("acceleration_psd", "jerk_psd", "manoeuvre_acceleration_psd",
                     "initial_speed_sigma_mps", "initial_acceleration_sigma_mps2"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} = {value!r}: must be finite and ≥ 0")
        if not (math.isfinite(self.switch_rate_hz) and self.switch_rate_hz >= 0.0):
            raise ValueError(f"switch_rate_hz = {self.switch_rate_hz!r}: must be finite and ≥ 0")

    def _dimension(self) -> int:
        return 9 if self.model == "ca" else 6

    def _predict_matrices(self, dt: float) -> list[tuple[np.ndarray, np.ndarray]]:
        if self.model == "ca":
            return [_ca_matrices(dt, self.jerk_psd)]
        if self.model == "cv":
            return [cv_matrices(dt, self.acceleration_psd)]
        return [cv_matrices(dt, self.acceleration_psd), cv_matrices(dt, self.manoeuvre_acceleration_psd)]

    def _initial(self, z: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self._dimension()
        x = np.zeros(n)
        x[:3] = z
        p = np.zeros((n, n))
        p[:3, :3] = r + 1e-9 * np.eye(3)
        p[3:6, 3:6] = self.initial_speed_sigma_mps**2 * np.eye(3)
        if n == 9:
            p[6:, 6:] = self.initial_acceleration_sigma_mps2**2 * np.eye(3)
        return x, p

    def run(self, times_s: ArrayLike, fixes: np.ndarray, has_fix: np.ndarray,
            fix_covariances: np.ndarray) -> TargetTrack:
        """Filter the fixes in time order; before the first fix the frames have NO_ESTIMATE."""
        times = np.asarray(times_s, dtype=float)
        count = times.size
        position = np.full((count, 3), np.nan)
        velocity = np.full((count, 3), np.nan)
        covariance = np.zeros((count, 3, 3))
        status = np.full(count, NO_ESTIMATE, dtype=np.int8)
        models = 2 if self.model == "imm" else 1
        weights = np.full(models, 1.0 / models)
        states: list[tuple[np.ndarray, np.ndarray]] | None = None
        last_time: float | None = None
        for k in range(count):  # sequential in time by nature
            if states is not None:
                dt = times[k] - last_time
                # Mode switches as a Poisson process: the per-step probability scales with dt.
                switch = -math.expm1(-self.switch_rate_hz * dt)
                transition = np.array([[1.0 - switch, switch], [switch, 1.0 - switch]])
                mixed = _mix(states, weights, transition) if models > 1 else states
                predicted_weights = transition.T @ weights if models > 1 else weights
                states = [(f @ x, f @ p @ f.T + q) for (x, p), (f, q) in zip(mixed, self._predict_matrices(dt))]
                weights = predicted_weights
                last_time = times[k]
            if has_fix[k]:
                # A fix on known ground has (nearly) no vertical variance; a 1 cm floor keeps
                # the innovation covariance invertible.
                z, r = fixes[k], fix_covariances[k] + MEASUREMENT_FLOOR_M2 * np.eye(3)
                if states is None:
                    states = [self._initial(z, r) for _ in range(models)]
                    last_time = times[k]
                else:
                    updated = [_update(x, p, z, r) for x, p in states]
                    states = [(x, p) for x, p, _ in updated]
                    if models > 1:
                        weights = weights * np.array([like for _, _, like in updated])
                        weights = weights / weights.sum() if weights.sum() > 0 else np.full(models, 1.0 / models)
                status[k] = MEASURED
            elif states is not None:
                status[k] = PREDICTED
            if states is not None:
                x, p = _combine(states, weights)
                position[k], velocity[k], covariance[k] = x[:3], x[3:6], p[:3, :3]
        return TargetTrack(position, velocity, covariance, status)


def _mix(states: list[tuple[np.ndarray, np.ndarray]], weights: np.ndarray,
         transition: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """IMM interaction step: each model starts from the mixture the switching probabilities give."""
    predicted = transition.T @ weights
    mixed = []
    for j in range(len(states)):
        mu = transition[:, j] * weights / max(predicted[j], 1e-300)
        x = np.sum([m * s[0] for m, s in zip(mu, states)], axis=0)
        p = np.sum([m * (s[1] + np.outer(s[0] - x, s[0] - x)) for m, s in zip(mu, states)], axis=0)
        mixed.append((x, p))
    return mixed


def _combine(states: list[tuple[np.ndarray, np.ndarray]], weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if len(states) == 1:
        return states[0]
    x = np.sum([w * s[0] for w, s in zip(weights, states)], axis=0)
    p = np.sum([w * (s[1] + np.outer(s[0] - x, s[0] - x)) for w, s in zip(weights, states)], axis=0)
    return x, p
