"""Guidance laws, by scenario name."""

from typing import Any

from fwguide.guidance.base import GuidanceLaw, ParamSpec, bank_for_course_rate
from fwguide.guidance.geometric import CarrotLaw, NonlinearGuidanceLaw, PursuitLineOfSightLaw
from fwguide.guidance.l1 import L1Law
from fwguide.guidance.lqr import LQRLaw
from fwguide.guidance.npfg import NPFGLaw
from fwguide.guidance.smc import ArctanSMC, DubinsSMC, LinearSMC, MixedSMC
from fwguide.guidance.vector_field import VectorFieldLaw

LAWS: dict[str, type[GuidanceLaw]] = {
    law.name: law
    for law in (LinearSMC, MixedSMC, ArctanSMC, DubinsSMC, CarrotLaw, NonlinearGuidanceLaw, PursuitLineOfSightLaw,
                VectorFieldLaw, LQRLaw, L1Law, NPFGLaw)
}
"""Every law the scenario's `[guidance] law = ...` can name: the thesis's four sliding-mode laws,
the five it surveys, ArduPilot's L1 and PX4's NPFG."""

INNER_LOOP_KEY = "roll_time_constant_s"
AIRSPEED_KEYS = ("nominal_airspeed_mps", "max_airspeed_mps")


def make_law(name: str, values: dict[str, Any] | None = None, *, roll_time_constant_s: float = 0.0,
             airspeed_range_mps: tuple[float, float] | None = None) -> GuidanceLaw:
    """Law `name` from scenario-unit `values`. Laws that model the inner loop (a
    `roll_time_constant_s` key: the sliding-mode laws, npfg) take the plant's τ_φ unless `values`
    sets it — the way an autopilot integrator configures PX4's NPFG_ROLL_TC. Laws with an airspeed
    part (npfg) take `airspeed_range_mps` = (cruise, max) of a UAV with an airspeed range as their
    nominal and maximum airspeed unless `values` sets them (FW_AIRSPD_TRIM, FW_AIRSPD_MAX)."""
    law = LAWS[name]
    values = dict(values or {})
    keys = {spec.key for spec in law.parameter_specs()}
    if INNER_LOOP_KEY in keys and values.get(INNER_LOOP_KEY) is None:
        values[INNER_LOOP_KEY] = roll_time_constant_s
    if airspeed_range_mps is not None:
        for key, value in zip(AIRSPEED_KEYS, airspeed_range_mps):
            if key in keys and values.get(key) is None:
                values[key] = value
    return law.from_scenario_values(values)


__all__ = ["LAWS", "make_law", "ArctanSMC", "DubinsSMC", "GuidanceLaw", "LinearSMC", "MixedSMC", "ParamSpec", "VectorFieldLaw",
           "bank_for_course_rate"]
