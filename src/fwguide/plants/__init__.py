"""Plant models. Every plant answers `initial_state(...)`, `kinematics(state)` and
`step(state, bank_cmd, dt)` on arrays of shape (N,)."""

from fwguide.plants.kinematic import KinematicPlant, Kinematics, UAVState

__all__ = ["KinematicPlant", "Kinematics", "UAVState"]
