"""Several laws flown side by side in one engine call (`fwguide compare`): UAV i flies
`laws[group[i]]`, on its own rows of the errors and kinematics, with its own memory — the same
numbers each law gives flown alone."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from fwguide.guidance.base import GuidanceLaw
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

    def initial_memory(self, count: int) -> np.ndarray:
        memories = np.empty(len(self.laws), dtype=object)
        for j, law in enumerate(self.laws):
            memories[j] = law.initial_memory(self._rows(j).size)
        return memories

    def command(self, errors: PathErrors, kinematics: Kinematics, memory: np.ndarray | None,
                dt_s: float) -> tuple[np.ndarray, np.ndarray | None]:
        assert memory is not None, "LawSet.command needs the memory of initial_memory()"
        count = np.asarray(self.group).size
        bank = np.zeros(count)
        next_memory = np.empty(len(self.laws), dtype=object)
        for j, law in enumerate(self.laws):
            rows = self._rows(j)
            bank[rows], next_memory[j] = law.command(take_rows(errors, rows, count), take_rows(kinematics, rows, count),
                                                     memory[j], dt_s)
        return bank, next_memory
