"""The [plant] table: the kinematic model or JSBSim, and what a JSBSim scenario must satisfy."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import Field, model_validator

from fwguide.plants.aircraft import AIRCRAFT
from fwguide.scenario_ranges import Table

if TYPE_CHECKING:
    from fwguide.scenario import Scenario


class PlantConfig(Table):
    type: Literal["kinematic", "jsbsim"] = Field("kinematic", description="kinematic (THESIS §1) or jsbsim (6-DOF)")
    aircraft: str | None = Field(None, description="JSBSim aircraft, type = jsbsim only: " + ", ".join(AIRCRAFT))
    guidance_rate_hz: float = Field(20.0, gt=0.0, le=1000.0,
                                    description="guidance-law rate, Hz, jsbsim only (physics runs at [simulation] dt_s)")

    @model_validator(mode="after")
    def _aircraft_for_jsbsim(self) -> "PlantConfig":
        if self.type == "jsbsim":
            if self.aircraft not in AIRCRAFT:
                got = "missing" if self.aircraft is None else repr(self.aircraft)
                raise ValueError(f"aircraft {got}: type = 'jsbsim' needs one of {', '.join(AIRCRAFT)}")
        elif self.aircraft is not None:
            raise ValueError("aircraft is set but type = 'kinematic'; set type = 'jsbsim' or drop aircraft")
        return self


def check_jsbsim_envelope(scenario: Scenario) -> None:
    """A JSBSim scenario's physics step, guidance rate, airspeed, bank, altitude and tables must
    suit the aircraft; ValueError names the field otherwise."""
    if scenario.plant.type != "jsbsim":
        return
    assert scenario.plant.aircraft is not None  # PlantConfig requires it with type = 'jsbsim'
    model = AIRCRAFT[scenario.plant.aircraft]
    dt, period = scenario.simulation.dt_s, 1.0 / scenario.plant.guidance_rate_hz
    low, high = model.airspeed_range_mps
    problems = [
        (not 1.0 / 1000.0 <= dt <= 1.0 / 50.0,
         f"[simulation] dt_s = {dt!r}: JSBSim physics needs 1/1000 … 1/50 s (e.g. 1/120)"),
        (abs(period / dt - round(period / dt)) > 1e-6 or round(period / dt) < 1,
         f"[plant] guidance_rate_hz = {scenario.plant.guidance_rate_hz!r}: its period must be a whole number of "
         f"[simulation] dt_s = {dt!r}"),
        (not low <= scenario.uav.airspeed_mps <= high,
         f"[uav] airspeed_mps = {scenario.uav.airspeed_mps!r}: outside {model.name}'s envelope [{low:g}, {high:g}] m/s"),
        (scenario.uav.min_airspeed_mps is not None and scenario.uav.min_airspeed_mps < low,
         f"[uav] min_airspeed_mps = {scenario.uav.min_airspeed_mps!r}: below {model.name}'s envelope "
         f"[{low:g}, {high:g}] m/s"),
        (scenario.uav.max_airspeed_mps is not None and scenario.uav.max_airspeed_mps > high,
         f"[uav] max_airspeed_mps = {scenario.uav.max_airspeed_mps!r}: above {model.name}'s envelope "
         f"[{low:g}, {high:g}] m/s"),
        (scenario.uav.bank_limit_deg > model.max_bank_deg,
         f"[uav] bank_limit_deg = {scenario.uav.bank_limit_deg!r}: {model.name} allows at most {model.max_bank_deg:g}"),
        (scenario.uav.altitude_m < model.min_altitude_m,
         f"[uav] altitude_m = {scenario.uav.altitude_m!r}: {model.name} needs at least {model.min_altitude_m:g} m"),
        (scenario.wind.turbulence != "none", "[wind] turbulence: not available on the jsbsim plant yet; use 'none'"),
        (scenario.uav.roll_time_constant_s != 0.0 or scenario.uav.bank_rate_limit_dps is not None,
         "[uav] roll_time_constant_s / bank_rate_limit_dps describe the kinematic plant's inner loop; "
         "the jsbsim plant has its own (drop them)"),
    ]
    for failed, message in problems:
        if failed:
            raise ValueError(message)
