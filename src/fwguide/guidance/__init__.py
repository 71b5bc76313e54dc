"""Guidance laws, by scenario name."""

from fwguide.guidance.base import GuidanceLaw, ParamSpec, bank_for_course_rate
from fwguide.guidance.smc import ArctanSMC, DubinsSMC, LinearSMC, MixedSMC
from fwguide.guidance.vector_field import VectorFieldLaw

LAWS: dict[str, type[GuidanceLaw]] = {
    law.name: law for law in (LinearSMC, MixedSMC, ArctanSMC, DubinsSMC, VectorFieldLaw)
}
"""Every law the scenario's `[guidance] law = ...` can name."""

__all__ = ["LAWS", "ArctanSMC", "DubinsSMC", "GuidanceLaw", "LinearSMC", "MixedSMC", "ParamSpec", "VectorFieldLaw",
           "bank_for_course_rate"]
