"""Plant models. Every plant answers `initial_state(...)`, `kinematics(state)` and
`step(state, bank_cmd, dt)` on arrays of shape (N,); their messages (UAVState, Kinematics) are
`fwguide.messages`."""

from fwguide.plants.kinematic import KinematicPlant

__all__ = ["KinematicPlant"]
