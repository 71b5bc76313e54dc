"""The reference tracking setup shared by Table 1 and the loiter feasibility map: kinematic plant
at 20 m/s, 30° bank limit, ideal inner loop, the Dubins law with radius r = r_min, one UAV per
cell after a constant-velocity target moving north at ρ·v_u."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from fwguide.frames import min_turn_radius
from fwguide.guidance.smc import DubinsSMC
from fwguide.plants import KinematicPlant
from fwguide.plants.jsbsim_plant import JSBSimPlant
from fwguide.build import FlightSetup, fly_setup
from fwguide.sim.tracking import TrackingResult
from fwguide.tracking.provider import TrackingProvider
from fwguide.targets import ConstantVelocityTargets
from fwguide.tracking.modes import TrackingController

AIRSPEED_MPS = 20.0
BANK_LIMIT_RAD = math.radians(30.0)


def reference_radius_m(airspeed_mps: float = AIRSPEED_MPS) -> float:
    """r = r_min at `airspeed_mps` and the 30° bank limit."""
    return float(min_turn_radius(airspeed_mps, BANK_LIMIT_RAD))


def fly_reference_cells(mode: str, ratios: ArrayLike, standoffs_over_r: ArrayLike, start_north_m: ArrayLike,
                        start_east_m: ArrayLike, start_heading_rad: ArrayLike, *,
                        duration_s: float, dt_s: float = 0.05, record_every: int = 10,
                        convoy_pattern: str = "thesis", airspeed_range_fraction: tuple[float, float] | None = None,
                        airspeed_time_constant_s: float = 0.0, aircraft: str | None = None,
                        airspeed_mps: float = AIRSPEED_MPS) -> TrackingResult:
    """One vectorised tracking run: cell i has target speed ratios[i]·v_u and standoff
    standoffs_over_r[i]·r; starts in metres relative to the target's start at the origin. Convoy
    flies the thesis's weave by default: this is the setup its claims are checked on. With
    `airspeed_range_fraction` (low, high) the plant flies an airspeed command within low·v_u …
    high·v_u (lag `airspeed_time_constant_s`), which the modes set (`tracking.speed_range`).
    `aircraft` (a JSBSim model name) flies the same setup on the 6-DOF plant at cruise v_u =
    `airspeed_mps` (its airspeed loop replaces the lag), r = r_min at that cruise."""
    ratios = np.asarray(ratios, dtype=float)
    count = ratios.size
    r = reference_radius_m(airspeed_mps)
    low, high = (None, None) if airspeed_range_fraction is None else \
        (airspeed_range_fraction[0] * airspeed_mps, airspeed_range_fraction[1] * airspeed_mps)
    plant: KinematicPlant | JSBSimPlant
    if aircraft is None:
        plant = KinematicPlant(airspeed_mps, BANK_LIMIT_RAD, min_airspeed_mps=low, max_airspeed_mps=high,
                               airspeed_time_constant_s=airspeed_time_constant_s)
    else:
        plant = JSBSimPlant(aircraft, airspeed_mps, BANK_LIMIT_RAD, min_airspeed_mps=low, max_airspeed_mps=high)
    target = ConstantVelocityTargets(np.zeros(count), np.zeros(count), ratios * airspeed_mps, np.zeros(count))
    controller = TrackingController(mode, np.asarray(standoffs_over_r, dtype=float) * r, r, airspeed_mps,
                                    convoy_pattern=convoy_pattern, min_airspeed_mps=low, max_airspeed_mps=high,
                                    bank_limit_rad=BANK_LIMIT_RAD if low is not None else None)
    start = plant.initial_state(start_north_m, start_east_m, start_heading_rad)
    setup = FlightSetup.of(plant, TrackingProvider(controller, target), DubinsSMC(dubins_radius_m=r), start,
                           duration_s=duration_s, dt_s=dt_s, record_every=record_every)
    return TrackingResult.of(fly_setup(setup))
