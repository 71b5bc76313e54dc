"""Guidance laws, by scenario name."""

from fwguide.guidance.base import GuidanceLaw, ParamSpec, bank_for_course_rate
from fwguide.guidance.vector_field import VectorFieldLaw

LAWS: dict[str, type[GuidanceLaw]] = {law.name: law for law in (VectorFieldLaw,)}
"""Every law the scenario's `[guidance] law = ...` can name."""

__all__ = ["LAWS", "GuidanceLaw", "ParamSpec", "VectorFieldLaw", "bank_for_course_rate"]
