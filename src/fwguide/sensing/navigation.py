"""Navigation errors on the state the guidance laws see (the metrics always use the truth).

Position error (north, east) and course error, each a first-order Gauss–Markov process with
standard deviation σ and correlation time T_c (white, fresh every step, when T_c = 0):
x_{k+1} = a·x_k + σ·sqrt(1 − a²)·n_k, a = exp(−dt/T_c). The course error rotates the ground
velocity the law is given; the heading (from the attitude solution) is left exact.

One UAV's observation and step are kernels (`observe_at`, `navigation_step_at`) of the process's
numbers (`NavigationNoise.parameters`); `observe` and `step` run them over N, as the compiled loops
do. A step draws 3·N standard normals: the north errors' for every UAV, then the east, then the
course errors'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from fwguide.compiled import column, njit, sin_cos

if TYPE_CHECKING:
    from fwguide.messages import Kinematics

NAVIGATION_FIELDS = ("decay", "position_gain", "course_gain")
"""A step's numbers (`NavigationNoise.parameters`): a = exp(−dt/T_c) and σ·√(1 − a²) of position and course."""


@njit
def observe_at(errors: np.ndarray, i: int, north_m: float, east_m: float, ground_north_mps: float,
               ground_east_mps: float) -> tuple[float, float, float, float]:
    """(north, east, ground velocity north, east) of UAV i as its navigation solution reports them."""
    sin_d, cos_d = sin_cos(errors[2, i])
    return (north_m + errors[0, i], east_m + errors[1, i], ground_north_mps * cos_d - ground_east_mps * sin_d,
            ground_north_mps * sin_d + ground_east_mps * cos_d)


@njit
def navigation_step_at(parameters: np.ndarray, errors: np.ndarray, i: int, noise_north: float, noise_east: float,
                       noise_course: float) -> None:
    """UAV i's errors one dt on, in place: x' = a·x + σ·√(1 − a²)·n."""
    a, position_gain, course_gain = parameters[0], parameters[1], parameters[2]
    errors[0, i] = a * errors[0, i] + position_gain * noise_north
    errors[1, i] = a * errors[1, i] + position_gain * noise_east
    errors[2, i] = a * errors[2, i] + course_gain * noise_course


@njit
def _steps(parameters: np.ndarray, errors: np.ndarray, noise: np.ndarray) -> None:
    count = errors.shape[1]
    for i in range(count):
        navigation_step_at(parameters, errors, i, noise[i], noise[count + i], noise[2 * count + i])


@njit
def _observe(errors: np.ndarray, north: np.ndarray, east: np.ndarray, ground_north: np.ndarray,
             ground_east: np.ndarray, out: np.ndarray) -> None:
    for i in range(errors.shape[1]):
        out[0, i], out[1, i], out[2, i], out[3, i] = observe_at(errors, i, north[i], east[i], ground_north[i],
                                                                ground_east[i])


@dataclass(frozen=True)
class NavigationNoise:
    position_sigma_m: float = 0.0
    course_sigma_rad: float = 0.0
    correlation_time_s: float = 0.0

    @property
    def active(self) -> bool:
        return self.position_sigma_m > 0.0 or self.course_sigma_rad > 0.0

    def _decay(self, dt_s: float) -> float:
        return math.exp(-dt_s / self.correlation_time_s) if self.correlation_time_s > 0.0 else 0.0

    def initial_state(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """(3, N): north, east and course errors, drawn from the stationary distribution."""
        scale = np.array([[self.position_sigma_m], [self.position_sigma_m], [self.course_sigma_rad]])
        return scale * rng.standard_normal((3, count))

    def parameters(self, dt_s: float) -> np.ndarray:
        """NAVIGATION_FIELDS for steps of dt_s."""
        a = self._decay(dt_s)
        gain = math.sqrt(1.0 - a * a)
        return np.array([a, self.position_sigma_m * gain, self.course_sigma_rad * gain])

    def step(self, errors: np.ndarray, rng: np.random.Generator, dt_s: float) -> np.ndarray:
        """The errors (3, N) one dt on (`navigation_step_at`), with 3·N fresh normals from `rng`."""
        nxt = np.array(errors, dtype=float)
        _steps(self.parameters(dt_s), nxt, rng.standard_normal(3 * nxt.shape[1]))
        return nxt

    def observe(self, north_m: np.ndarray, east_m: np.ndarray, kinematics: Kinematics,
                errors: np.ndarray) -> tuple[np.ndarray, np.ndarray, Kinematics]:
        """(north, east, kinematics) as the navigation solution reports them (`observe_at`)."""
        count = errors.shape[1]
        out = np.empty((4, count))
        _observe(np.ascontiguousarray(errors, dtype=float), column(north_m, count), column(east_m, count),
                 column(kinematics.ground_north_mps, count), column(kinematics.ground_east_mps, count), out)
        seen = replace(kinematics, ground_north_mps=out[2], ground_east_mps=out[3])
        return out[0], out[1], seen
