"""The guidance-law interface and what every law shares.

A law is a frozen dataclass of parameters (SI units) with a pure, vectorised method
`bank_command(errors, kinematics) -> bank_cmd` on arrays of shape (N,). A law that needs memory
(an integrator) overrides `initial_memory` and `command`, which return the next memory
explicitly; the engine always calls `command`. The built-in laws are scalar numba kernels of one
UAV (`kernel`, `kernel_loop`, `kernel_parameters`) that `command` runs over the UAVs and the
engine's compiled loop calls directly; a law of one's own may implement `bank_command` or
`command` in NumPy instead (`compiled_law` tells them apart).

Scenario keys: each dataclass field carries its scenario key, display unit scale, bounds and a
one-line doc (`law_param`), so the scenario schema, the docs and the CLI help are generated from
the law itself.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from dataclasses import dataclass
from collections.abc import Callable
from typing import Any, ClassVar, Self, overload

import numpy as np

from fwguide.compiled import (
    AIRSPEED,
    BANK_LIMIT,
    COS_HEADING,
    GRAVITY,
    GROUND_EAST,
    GROUND_NORTH,
    SIN_HEADING,
    STILL_AIR,
    TAN_BANK,
    TAN_BANK_LIMIT,
    WIND_EAST,
    WIND_NORTH,
    atan,
    errors_block,
    kinematics_block,
    njit,
)
from fwguide.frames import min_turn_radius
from fwguide.messages import Kinematics, PathErrors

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


@njit
def along_nose_at(kinematics: np.ndarray, i: int) -> float:
    """v_g·cos N = v_a + w·(cos ψ, sin ψ) of UAV i (a KINEMATIC_ROWS block): the ground velocity along the nose."""
    if kinematics[STILL_AIR, i] > 0.0:
        return kinematics[AIRSPEED, i]
    return kinematics[AIRSPEED, i] + kinematics[WIND_NORTH, i] * kinematics[COS_HEADING, i] \
        + kinematics[WIND_EAST, i] * kinematics[SIN_HEADING, i]


@njit
def ground_speed_squared_at(kinematics: np.ndarray, i: int) -> float:
    """v_g² of UAV i; v_a² in still air (the ground velocity is the air velocity)."""
    if kinematics[STILL_AIR, i] > 0.0:
        return kinematics[AIRSPEED, i] * kinematics[AIRSPEED, i]
    north, east = kinematics[GROUND_NORTH, i], kinematics[GROUND_EAST, i]
    return north * north + east * east


@njit
def bank_for_rate(course_rate_rps: float, kinematics: np.ndarray, i: int) -> float:
    """Bank that gives the ground course the rate χ̇, clipped to ±φ_max (`bank_for_course_rate` of one UAV)."""
    along_nose = along_nose_at(kinematics, i)
    if not kinematics[STILL_AIR, i] > 0.0:
        along_nose = max(along_nose, MIN_CRAB_COSINE * kinematics[AIRSPEED, i])
    tan_bank = course_rate_rps * ground_speed_squared_at(kinematics, i) / (kinematics[GRAVITY, i] * along_nose)
    limit = kinematics[BANK_LIMIT, i]
    return min(max(atan(tan_bank), -limit), limit)


@njit
def bank_for_acceleration(acceleration_mps2: float, kinematics: np.ndarray, i: int) -> float:
    """φ = atan(a/g), clipped to ±φ_max: a lateral acceleration as bank at zero pitch."""
    limit = kinematics[BANK_LIMIT, i]
    return min(max(atan(acceleration_mps2 / kinematics[GRAVITY, i]), -limit), limit)


@njit
def course_rate_of_bank_at(kinematics: np.ndarray, i: int) -> float:
    """χ̇ the current bank gives, g·tan φ·(v_g cos N)/v_g² (the inverse of `bank_for_rate`)."""
    return kinematics[GRAVITY, i] * kinematics[TAN_BANK, i] * along_nose_at(kinematics, i) \
        / max(ground_speed_squared_at(kinematics, i), 1e-9)


@njit
def max_turn_rate_at(kinematics: np.ndarray, i: int) -> float:
    """ω_max = g·tan φ_max / v_a of UAV i (THESIS (1.19))."""
    return kinematics[GRAVITY, i] * kinematics[TAN_BANK_LIMIT, i] / kinematics[AIRSPEED, i]


@njit
def _banks_for_rates(rates: np.ndarray, kinematics: np.ndarray) -> np.ndarray:
    out = np.empty(rates.size)
    for i in range(rates.size):
        out[i] = bank_for_rate(rates[i], kinematics, i)
    return out


@njit
def _rates_of_banks(kinematics: np.ndarray) -> np.ndarray:
    out = np.empty(kinematics.shape[1])
    for i in range(out.size):
        out[i] = course_rate_of_bank_at(kinematics, i)
    return out


def bank_for_course_rate(course_rate_rps: np.ndarray | float, kinematics: Kinematics) -> np.ndarray:
    """Bank that gives the ground course the rate χ̇, clipped to ±φ_max (`bank_for_rate` over the UAVs).

    With steady wind, χ̇ = ψ̇·v_a·cos N / v_g and ψ̇ = (g/v_a)·tan φ, so
    tan φ = χ̇·v_g / (g·cos N) = χ̇·v_g² / (g·v_g cos N) — THESIS (1.21)'s u = u₁ + u₂ + u₃ with
    the crab-rate term u₃ folded in exactly. v_g·cos N is the ground velocity projected on the
    nose (v_a plus the wind along the nose), floored at MIN_CRAB_COSINE·v_a so it stays finite and
    positive when the wind is nearly as fast as the airspeed.
    """
    block = kinematics_block(kinematics)
    rates = np.ascontiguousarray(np.broadcast_to(np.asarray(course_rate_rps, dtype=float), (block.shape[1],)))
    return _banks_for_rates(rates, block)


def course_rate_of_bank(kinematics: Kinematics) -> np.ndarray:
    """χ̇ the current bank gives: the inverse of `bank_for_course_rate`, χ̇ = g·tan φ·(v_g cos N)/v_g²."""
    block = kinematics_block(kinematics)
    return _rates_of_banks(block)


def max_turn_rate(kinematics: Kinematics) -> np.ndarray | float:
    """ω_max = g·tan φ_max / v_a, the largest heading rate (THESIS (1.19))."""
    return kinematics.gravity_mps2 * np.tan(kinematics.bank_limit_rad) / kinematics.airspeed_mps


def min_turn_radius_of(kinematics: Kinematics) -> np.ndarray | float:
    """r_min = v_a² / (g·tan φ_max), THESIS (1.19)."""
    return min_turn_radius(kinematics.airspeed_mps, kinematics.bank_limit_rad, kinematics.gravity_mps2)


KernelParameters = tuple["np.ndarray | float", ...]
"""A law's parameters in its kernel's order (scalars or (N,) arrays), the rows of its parameter block."""
KernelLoop = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, np.ndarray, np.ndarray], None]
PARAMETER_ROWS = 8
"""Rows of a parameter block: the most any kernel reads."""
MEMORY_ROWS = 2
"""Rows of a memory block: the most any law keeps per UAV."""


def parameter_block(values: KernelParameters, count: int) -> np.ndarray:
    """A law's kernel parameters (scalars or (N,) arrays) as the rows of a (PARAMETER_ROWS, N) block."""
    if len(values) > PARAMETER_ROWS:
        raise ValueError(f"{len(values)} kernel parameters; the block has {PARAMETER_ROWS} rows")
    block = np.zeros((PARAMETER_ROWS, count))
    for row, value in enumerate(values):
        block[row] = value
    return block


def memory_block(memory: np.ndarray | None, rows: int, count: int) -> np.ndarray:
    """A law's memory ((N,) for one row, (rows, N), or None) as a fresh (MEMORY_ROWS, N) block."""
    block = np.zeros((MEMORY_ROWS, count))
    if memory is not None and rows:
        block[:rows] = np.asarray(memory, dtype=float).reshape(rows, count)
    return block


def uav_count(errors: PathErrors, kinematics: Kinematics) -> int:
    """N of a law's inputs (1 for scalars, 0 for arrays of no UAVs)."""
    values = (errors.cross_track_m, kinematics.ground_north_mps)
    if any(np.ndim(v) > 0 and np.size(v) == 0 for v in values):
        return 0
    return max(int(np.size(v)) for v in values)


def run_law(law: GuidanceLaw, errors: PathErrors, kinematics: Kinematics, memory: np.ndarray | None,
            dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(bank (N,), airspeed command (N,), NaN where none, next memory) of `law`'s kernel over the UAVs."""
    loop = type(law).kernel_loop
    if loop is None:
        raise TypeError(f"{type(law).__name__} has no compiled kernel (kernel_loop); a law without one implements "
                        "bank_command (memoryless, StatelessLaw) or command")
    count = uav_count(errors, kinematics)
    rows = law.memory_rows
    block = memory_block(memory, rows, count)
    bank, airspeed = np.empty(count), np.empty(count)
    loop(law.parameter_block(count), block, errors_block(errors, count), kinematics_block(kinematics, count),
         float(dt_s), bank, airspeed)
    next_memory = memory if memory is None or not rows else block[:rows].reshape(np.shape(memory)).copy()
    return bank, airspeed, next_memory


@dataclass(frozen=True)
class GuidanceLaw(abc.ABC):
    """Base of every lateral guidance law: `command` maps errors and kinematics (and the law's
    memory, if any) to bank commands (N,) and the next memory.

    Each law is one compiled kernel of one UAV (`kernel`, a name in `guidance.dispatch.KERNELS`)
    reading its parameter block (`kernel_parameters`, rows × N), its memory rows, the errors and
    the kinematics; `command` runs it over the N UAVs and the engine's compiled loop calls the same
    kernel (`guidance.dispatch.law_command`)."""

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    kernel: ClassVar[str] = ""
    kernel_loop: ClassVar[KernelLoop | None] = None
    """The kernel over N UAVs, (p, memory, errors, kinematics, dt_s, bank_out, airspeed_out) -> None."""
    memory_rows: ClassVar[int] = 0
    """Rows of the law's memory per UAV (0: memoryless; 1: memory (N,); more: (rows, N))."""

    def initial_memory(self, count: int) -> np.ndarray | None:
        return None

    def kernel_parameters(self) -> KernelParameters:
        """The kernel's parameters, SI, in its order (the law's module says which)."""
        return ()

    def parameter_block(self, count: int) -> np.ndarray:
        """`kernel_parameters` as the rows of a (PARAMETER_ROWS, N) block."""
        return parameter_block(self.kernel_parameters(), count)

    def command(self, errors: PathErrors, kinematics: Kinematics, memory: np.ndarray | None,
                dt_s: float) -> tuple[np.ndarray, np.ndarray | None]:
        """(bank_cmd (N,), next memory): the law's kernel over the UAVs."""
        bank, _, memory = run_law(self, errors, kinematics, memory, dt_s)
        return bank, memory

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
    """A law without memory: `bank_command(errors, kinematics) -> (N,)`. The built-in laws run
    their kernel; a law of one's own may implement `bank_command` in NumPy instead (it then flies
    on the engine's NumPy loop, `compiled_law`)."""

    def bank_command(self, errors: PathErrors, kinematics: Kinematics) -> np.ndarray:
        """Bank commands (N,), radians, within ±φ_max."""
        return run_law(self, errors, kinematics, None, 0.0)[0]

    def command(self, errors: PathErrors, kinematics: Kinematics, memory: np.ndarray | None,
                dt_s: float) -> tuple[np.ndarray, np.ndarray | None]:
        return self.bank_command(errors, kinematics), memory


def compiled_law(law: GuidanceLaw) -> bool:
    """Whether `law` flies exactly its kernel: its class has one (`kernel_loop`) and no class below
    the one that set it overrides `command` or `bank_command` (a subclass of a built-in law that
    does flies its own NumPy code, not the kernel)."""
    classes = type(law).__mro__
    owner = next((i for i, c in enumerate(classes) if c.__dict__.get("kernel_loop") is not None), None)
    if owner is None:
        return False
    return not any("command" in c.__dict__ or "bank_command" in c.__dict__ for c in classes[:owner])
