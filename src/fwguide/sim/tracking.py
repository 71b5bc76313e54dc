"""Tracking runs through the one engine: a `TrackingProvider` (tracking/provider.py) flown by
`sim.engine.simulate`, with the result in the shape tracking's callers read.

Each step the engine asks the provider for the errors: target truth → what the UAV knows of it (the
truth, or the camera pipeline's filtered estimate) → the mode controller's errors (loiter, convoy's
capture and weave) → the law (its `weave_law()` on convoy's weave) → the plant. The metrics are the
provider's (tracking/provider.py lists them).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fwguide.guidance.base import GuidanceLaw
from fwguide.sim.engine import Plant, SimulationResult, StateT, simulate
from fwguide.targets import ConstantVelocityTargets, TargetTrack
from fwguide.tracking.modes import TrackingController
from fwguide.tracking.provider import SIGHT_METRICS, TrackingProvider

if TYPE_CHECKING:
    from fwguide.sensing.navigation import NavigationNoise
    from fwguide.tracking.camera_loop import CameraInTheLoop

__all__ = ["SIGHT_METRICS", "TrackingResult", "simulate_tracking"]


@dataclass(frozen=True)
class TrackingResult:
    time_s: np.ndarray
    trace: dict[str, np.ndarray]  # (T, N) each: the engine's TRACE_FIELDS and the provider's TRACKING_TRACE
    metrics: dict[str, np.ndarray]  # (N,) each
    final_state: object
    controller_state: object

    def column(self, name: str, uav: int = 0) -> np.ndarray:
        return self.trace[name][:, uav]

    @classmethod
    def of(cls, result: SimulationResult) -> TrackingResult:
        """The engine's result of a recorded tracking run, in this shape."""
        if result.trace is None:
            raise ValueError("a tracking result needs the recorded trace (simulate(..., record=True))")
        return cls(result.trace.time_s, result.trace.fields, result.metrics, result.final_state, result.provider_state)


def simulate_tracking(plant: Plant[StateT], law: GuidanceLaw, controller: TrackingController,
                      target: TargetTrack | ConstantVelocityTargets, initial_state: StateT, *, duration_s: float,
                      dt_s: float, record_every: int = 1, seed: int = 0, sensor: CameraInTheLoop | None = None,
                      navigation: NavigationNoise | None = None, roll_time_constant_s: float = 0.0) -> TrackingResult:
    """Fly every UAV of `initial_state` after `target` (a TargetTrack or a batch) with
    `controller` (TrackingController) and `law` (any guidance law; on convoy's pattern turns
    its `weave_law()`, else the pattern's arcs). `sensor` (a CameraInTheLoop) replaces the truth the
    controller sees by its estimate; `navigation` adds the navigation errors of the UAV's own
    position and course; `roll_time_constant_s` is the plant's τ_φ, for the pattern's arcs."""
    provider = TrackingProvider(controller, target, sensor, roll_time_constant_s)
    result = simulate(plant, provider, law, initial_state, duration_s=duration_s,
                      dt_s=dt_s, record_every=record_every, seed=seed, navigation=navigation)
    return TrackingResult.of(result)
