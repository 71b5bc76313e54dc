"""Guidance laws, by scenario name."""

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

__all__ = ["LAWS", "ArctanSMC", "DubinsSMC", "GuidanceLaw", "LinearSMC", "MixedSMC", "ParamSpec", "VectorFieldLaw",
           "bank_for_course_rate"]
