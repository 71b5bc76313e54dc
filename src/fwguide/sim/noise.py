"""The random elements of a run in the compiled loops: Dryden gusts on the plant and navigation
errors on what the laws see, each drawing from its own stream.

The NumPy engine loop draws each stream's normals step by step (`DrydenTurbulence.step`: 3·N per
plant step; `NavigationNoise.step`: 3·N per step, the last included). The compiled loops fly a
run in stretches of steps and draw between them, from the same streams in the same order, so
both give the same numbers (`RunNoise.draw`). Per UAV step the loops call `gust_ned_at` before the
plant's kinematics, `observed_at` for the law's view, and the two filters' steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwguide.compiled import GROUND_EAST, GROUND_NORTH, KINEMATIC_ROWS, njit
from fwguide.sensing.navigation import NAVIGATION_FIELDS, NavigationNoise, observe_at

NORMALS_PER_STRETCH = 1 << 20
"""Normals drawn at most this many at a time per stream (8 MB): how long a stretch of steps is."""


@njit
def observed_at(kinematics: np.ndarray, law_kinematics: np.ndarray, errors: np.ndarray, i: int, north_m: float,
                east_m: float) -> tuple[float, float]:
    """Column i of `law_kinematics`: `kinematics` with the ground velocity the navigation solution
    reports (`navigation.observe_at`); returns the position it reports."""
    for row in range(len(KINEMATIC_ROWS)):
        law_kinematics[row, i] = kinematics[row, i]
    seen_n, seen_e, law_kinematics[GROUND_NORTH, i], law_kinematics[GROUND_EAST, i] = observe_at(
        errors, i, north_m, east_m, kinematics[GROUND_NORTH, i], kinematics[GROUND_EAST, i])
    return seen_n, seen_e


@dataclass
class RunNoise:
    """A run's gusts (`gust` (3, N), moved on in place; none: an empty block) and navigation errors
    (`navigation` (3, N) likewise), their kernels' numbers and their streams."""

    gust_parameters: np.ndarray
    gust: np.ndarray
    plant_rng: np.random.Generator | None
    navigation_parameters: np.ndarray
    navigation: np.ndarray
    navigation_rng: np.random.Generator | None

    @classmethod
    def of(cls, count: int, dt_s: float, gust: np.ndarray | None, gust_parameters: np.ndarray,
           plant_rng: np.random.Generator | None, navigation: NavigationNoise | None,
           navigation_errors: np.ndarray | None, navigation_rng: np.random.Generator | None) -> RunNoise:
        if gust is not None and plant_rng is None:
            raise ValueError("a plant with turbulence needs a seeded rng for its step")
        noisy = navigation is not None and navigation_errors is not None
        if noisy and navigation_rng is None:
            raise ValueError("navigation noise needs a seeded rng for its steps")
        return cls(np.ascontiguousarray(gust_parameters, dtype=float),
                   np.array(gust, dtype=float) if gust is not None else np.zeros((3, 0)),
                   plant_rng if gust is not None else None,
                   navigation.parameters(dt_s) if noisy and navigation is not None else np.zeros(len(NAVIGATION_FIELDS)),
                   np.array(navigation_errors, dtype=float) if noisy else np.zeros((3, 0)),
                   navigation_rng if noisy else None)

    @property
    def has_gust(self) -> bool:
        return self.gust.shape[1] > 0

    @property
    def noisy(self) -> bool:
        return self.navigation.shape[1] > 0

    @property
    def final_gust(self) -> np.ndarray | None:
        """The gust filters as the run left them (`UAVState.gust`), None without gusts."""
        return self.gust if self.has_gust else None

    def stretch(self, count: int, steps: int, other_normals_per_step: int = 0) -> int:
        """Steps per stretch: every stream's normals for it within NORMALS_PER_STRETCH."""
        per_step = max(3 * count * self.has_gust, 3 * count * self.noisy, other_normals_per_step)
        return steps + 1 if per_step == 0 else max(1, NORMALS_PER_STRETCH // per_step)

    def draw(self, first: int, end: int, steps: int, count: int) -> tuple[np.ndarray, np.ndarray]:
        """(plant normals, navigation normals) for steps first … end − 1, one row per step, as the
        NumPy loop draws them (the plant steps up to the last step but not at it)."""
        plant_rows = max(0, min(end, steps) - first) if self.has_gust else 0
        navigation_rows = end - first if self.noisy else 0
        plant = self.plant_rng.standard_normal((plant_rows, 3 * count)) if self.plant_rng is not None and plant_rows \
            else np.empty((0, 3 * count))
        navigation = self.navigation_rng.standard_normal((navigation_rows, 3 * count)) \
            if self.navigation_rng is not None and navigation_rows else np.empty((0, 3 * count))
        return plant, navigation
