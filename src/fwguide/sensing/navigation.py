"""Navigation errors on the state the guidance laws see (the metrics always use the truth).

Position error (north, east) and course error, each a first-order Gauss–Markov process with
standard deviation σ and correlation time T_c (white, fresh every step, when T_c = 0):
x_{k+1} = a·x_k + σ·sqrt(1 − a²)·n_k, a = exp(−dt/T_c). The course error rotates the ground
velocity the law is given; the heading (from the attitude solution) is left exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from fwguide.frames import sin_cos

if TYPE_CHECKING:
    from fwguide.messages import Kinematics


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

    def step(self, errors: np.ndarray, rng: np.random.Generator, dt_s: float) -> np.ndarray:
        a = self._decay(dt_s)
        scale = np.array([[self.position_sigma_m], [self.position_sigma_m], [self.course_sigma_rad]])
        return a * errors + scale * math.sqrt(1.0 - a * a) * rng.standard_normal(errors.shape)

    def observe(self, north_m: np.ndarray, east_m: np.ndarray, kinematics: Kinematics,
                errors: np.ndarray) -> tuple[np.ndarray, np.ndarray, Kinematics]:
        """(north, east, kinematics) as the navigation solution reports them."""
        sin_d, cos_d = sin_cos(errors[2])
        gn, ge = kinematics.ground_north_mps, kinematics.ground_east_mps
        seen = replace(kinematics, ground_north_mps=gn * cos_d - ge * sin_d, ground_east_mps=gn * sin_d + ge * cos_d)
        return north_m + errors[0], east_m + errors[1], seen
