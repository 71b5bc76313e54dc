"""Several laws flown side by side in one engine call (`fwguide compare`): UAV i flies
`laws[group[i]]` — its kernel, its parameters and its memory in UAV i's column of the blocks
(`guidance.dispatch`) — the same numbers each law gives flown alone."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from fwguide.guidance.base import MEMORY_ROWS, PARAMETER_ROWS, GuidanceLaw, compiled_law, memory_block
from fwguide.guidance.dispatch import kernel_id, run_kernels
from fwguide.messages import Kinematics, PathErrors, take_rows


@dataclass(frozen=True)
class LawSet(GuidanceLaw):
    """`laws` (k laws) and `group` (N,), the index of the law each UAV flies."""

    name = "law-set"
    summary = "several laws side by side in one engine call (UAV i flies laws[group[i]])"

    laws: tuple[GuidanceLaw, ...] = ()
    group: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    def __post_init__(self) -> None:
        group = np.asarray(self.group)
        if not self.laws or group.ndim != 1 or group.size == 0 or group.min() < 0 or group.max() >= len(self.laws):
            raise ValueError(f"LawSet: group must index the {len(self.laws)} laws, one entry per UAV")

    def law_of(self, uav: int) -> GuidanceLaw:
        """The law UAV `uav` flies."""
        return self.laws[int(self.group[uav])]

    @functools.cached_property
    def _row_index(self) -> tuple[np.ndarray, ...]:
        """The UAVs of each law, found once (the set is frozen): `command` runs every step."""
        group = np.asarray(self.group)
        return tuple(np.flatnonzero(group == j) for j in range(len(self.laws)))

    def _rows(self, j: int) -> np.ndarray:
        return self._row_index[j]

    @functools.cached_property
    def compiled(self) -> bool:
        """Whether every law of the set flies its kernel (`compiled_law`); else each law runs its
        own `command` on its rows (a law of one's own, in NumPy)."""
        return all(compiled_law(law) for law in self.laws)

    @functools.cached_property
    def kernel_ids(self) -> np.ndarray:
        """(N,) the kernel id each UAV flies (`guidance.dispatch.KERNELS`)."""
        kernels = np.empty(np.asarray(self.group).size, dtype=np.int64)
        for j, law in enumerate(self.laws):
            kernels[self._rows(j)] = kernel_id(law)
        return kernels

    def initial_memory(self, count: int) -> np.ndarray:
        """One (MEMORY_ROWS, N) block: each law's memory in its UAVs' columns (compiled); else an
        object array of each law's own memory."""
        if not self.compiled:
            memories = np.empty(len(self.laws), dtype=object)
            for j, law in enumerate(self.laws):
                memories[j] = law.initial_memory(self._rows(j).size)
            return memories
        block = np.zeros((MEMORY_ROWS, count))
        for j, law in enumerate(self.laws):
            rows = self._rows(j)
            block[:, rows] = memory_block(law.initial_memory(rows.size), law.memory_rows, rows.size)
        return block

    def parameter_block(self, count: int) -> np.ndarray:
        block = np.zeros((PARAMETER_ROWS, count))
        for j, law in enumerate(self.laws):
            rows = self._rows(j)
            block[:, rows] = law.parameter_block(rows.size)
        return block

    def command(self, errors: PathErrors, kinematics: Kinematics, memory: np.ndarray | None,
                dt_s: float) -> tuple[np.ndarray, np.ndarray | None]:
        assert memory is not None, "LawSet.command needs the memory of initial_memory()"
        count = np.asarray(self.group).size
        if not self.compiled:
            bank = np.zeros(count)
            memories = np.empty(len(self.laws), dtype=object)
            for j, law in enumerate(self.laws):
                rows = self._rows(j)
                bank[rows], memories[j] = law.command(take_rows(errors, rows, count), take_rows(kinematics, rows, count),
                                                      memory[j], dt_s)
            return bank, memories
        next_memory = np.array(memory, dtype=float)
        bank, _ = run_kernels(self.kernel_ids, self.parameter_block(count), next_memory, errors, kinematics, dt_s)
        return bank, next_memory

    def airspeed_command(self, errors: PathErrors, kinematics: Kinematics) -> np.ndarray | None:
        """Each law's airspeed command on its UAVs (NaN, i.e. the cruise, where a law has none);
        None if no law of the set commands one (or the set is not compiled)."""
        if not self.compiled or not any(getattr(law, "regulates_airspeed", False) for law in self.laws):
            return None
        count = np.asarray(self.group).size
        _, airspeed = run_kernels(self.kernel_ids, self.parameter_block(count), self.initial_memory(count), errors,
                                  kinematics, 0.0)
        return None if np.all(np.isnan(airspeed)) else airspeed
