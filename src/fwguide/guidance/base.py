"""The guidance-law interface and what every law shares.

A law is a frozen dataclass of parameters (SI units) with a pure, vectorised method
`bank_command(errors, kinematics) -> bank_cmd` on arrays of shape (N,). A law that needs memory
(an integrator) overrides `initial_memory` and `command`, which return the next memory
explicitly; the engine always calls `command`.

Scenario keys: each dataclass field carries its scenario key, display unit scale, bounds and a
one-line doc (`law_param`), so the scenario schema, the docs and the CLI help are generated from
the law itself.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar, Self, overload

import numpy as np

from fwguide.frames import min_turn_radius
from fwguide.messages import PathErrors
from fwguide.messages import Kinematics

MIN_CRAB_COSINE = 0.1
"""The ground velocity along the nose, v_g·cos N, is floored at this fraction of v_a when a course
rate is turned into bank: with wind nearly as fast as the airspeed it can approach 0 and the
conversion would blow up."""


# Typed as the value the field holds, as dataclasses.field is (it returns the field specifier).
@overload
def law_param(default: float, *, key: str, doc: str, scale: float = 1.0, gt: float | None = None,
              ge: float | None = None, lt: float | None = None, le: float | None = None) -> float: ...
@overload
def law_param(default: None, *, key: str, doc: str, scale: float = 1.0, gt: float | None = None,
              ge: float | None = None, lt: float | None = None, le: float | None = None) -> float | None: ...
def law_param(default: float | None, *, key: str, doc: str, scale: float = 1.0, gt: float | None = None,
              ge: float | None = None, lt: float | None = None, le: float | None = None) -> Any:
    """A law parameter. `default` and the bounds are in scenario units; the field holds SI
    (scenario value × `scale`, e.g. π/180 for a `*_deg` key). A default of None means "derived
    from the aircraft at run time" (the doc says how)."""
    metadata = {"key": key, "doc": doc, "scale": scale, "gt": gt, "ge": ge, "lt": lt, "le": le, "default": default}
    return dataclasses.field(default=None if default is None else default * scale, metadata=metadata)


@dataclass(frozen=True)
class ParamSpec:
    """One scenario key of a law, in scenario units."""

    field_name: str
    key: str
    default: float | None
    doc: str
    scale: float
    bounds: dict[str, float]


def bank_for_course_rate(course_rate_rps: np.ndarray | float, kinematics: Kinematics) -> np.ndarray:
    """Bank that gives the ground course the rate χ̇, clipped to ±φ_max.

    With steady wind, χ̇ = ψ̇·v_a·cos N / v_g and ψ̇ = (g/v_a)·tan φ, so
    tan φ = χ̇·v_g / (g·cos N) = χ̇·v_g² / (g·v_g cos N) — THESIS (1.21)'s u = u₁ + u₂ + u₃ with
    the crab-rate term u₃ folded in exactly. v_g·cos N is the ground velocity projected on the
    nose (v_a plus the wind along the nose), floored at MIN_CRAB_COSINE·v_a so it stays finite and
    positive when the wind is nearly as fast as the airspeed.
    """
    along_nose = kinematics.along_nose_mps
    if not kinematics.still_air:
        along_nose = np.maximum(along_nose, MIN_CRAB_COSINE * kinematics.airspeed_mps)
    tan_bank = course_rate_rps * kinematics.ground_speed_squared / (kinematics.gravity_mps2 * along_nose)
    limit = kinematics.bank_limit_rad
    return np.minimum(np.maximum(np.arctan(tan_bank), -limit), limit)


def course_rate_of_bank(kinematics: Kinematics) -> np.ndarray:
    """χ̇ the current bank gives: the inverse of `bank_for_course_rate`, χ̇ = g·tan φ·(v_g cos N)/v_g²."""
    along_nose = kinematics.along_nose_mps
    return kinematics.gravity_mps2 * np.tan(kinematics.bank_rad) * along_nose / np.maximum(kinematics.ground_speed_squared, 1e-9)


def max_turn_rate(kinematics: Kinematics) -> np.ndarray | float:
    """ω_max = g·tan φ_max / v_a, the largest heading rate (THESIS (1.19))."""
    return kinematics.gravity_mps2 * np.tan(kinematics.bank_limit_rad) / kinematics.airspeed_mps


def min_turn_radius_of(kinematics: Kinematics) -> np.ndarray | float:
    """r_min = v_a² / (g·tan φ_max), THESIS (1.19)."""
    return min_turn_radius(kinematics.airspeed_mps, kinematics.bank_limit_rad, kinematics.gravity_mps2)


@dataclass(frozen=True)
class GuidanceLaw(abc.ABC):
    """Base of every lateral guidance law: `command` maps errors and kinematics (and the law's
    memory, if any) to bank commands (N,) and the next memory."""

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""

    def initial_memory(self, count: int) -> np.ndarray | None:
        return None

    @abc.abstractmethod
    def command(self, errors: PathErrors, kinematics: Kinematics, memory: np.ndarray | None,
                dt_s: float) -> tuple[np.ndarray, np.ndarray | None]:
        """(bank_cmd (N,), next memory)."""

    def airspeed_command(self, errors: PathErrors, kinematics: Kinematics) -> np.ndarray | None:
        """Airspeed command (N,), m/s, for a plant with an airspeed range; None (the default): the
        law is lateral only and the plant flies its cruise. NPFG overrides it (its airspeed
        reference)."""
        return None

    def weave_law(self) -> GuidanceLaw | None:
        """This law's own way of flying convoy's weave (`tracking.convoy`), or None. The weave
        switches between two lines 2q = 2r(1 − cos α) apart and its geometry assumes the switch is
        the two arcs of chord angle α at the pattern's turn radius r (THESIS (3.66)–(3.68)). The
        Dubins law has it: its surface over the full domain |e₁| ≤ 2r (`smc.WeaveDubinsSMC`) is
        exactly those arcs. None (the default): the pattern flies its arcs with that surface at
        its own r (`tracking.provider.TrackingSession.weave_law`); the law flies the rest."""
        return None

    @classmethod
    def parameter_specs(cls) -> list[ParamSpec]:
        specs = []
        for f in dataclasses.fields(cls):
            meta = f.metadata
            if "key" not in meta:
                continue
            bounds = {k: meta[k] for k in ("gt", "ge", "lt", "le") if meta[k] is not None}
            specs.append(ParamSpec(f.name, meta["key"], meta["default"], meta["doc"], meta["scale"], bounds))
        return specs

    @classmethod
    def from_scenario_values(cls, values: dict[str, Any]) -> Self:
        """Build from scenario keys (already validated against `parameter_specs`)."""
        kwargs: dict[str, float] = {}
        for spec in cls.parameter_specs():
            if spec.key in values and values[spec.key] is not None:
                kwargs[spec.field_name] = float(values[spec.key]) * spec.scale
        return cls(**kwargs)


DEG = math.pi / 180.0


@dataclass(frozen=True)
class StatelessLaw(GuidanceLaw):
    """A law without memory: implement `bank_command(errors, kinematics) -> (N,)`."""

    @abc.abstractmethod
    def bank_command(self, errors: PathErrors, kinematics: Kinematics) -> np.ndarray:
        """Bank commands (N,), radians, within ±φ_max."""

    def command(self, errors: PathErrors, kinematics: Kinematics, memory: np.ndarray | None,
                dt_s: float) -> tuple[np.ndarray, np.ndarray | None]:
        return self.bank_command(errors, kinematics), memory
