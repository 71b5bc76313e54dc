"""Sweep files: a base scenario plus a full-factorial grid and seeded random draws over any
scenario key (`fwguide sweep`).

    base = "line.toml"                 # relative to the sweep file, or an inline [base] table
    [grid]                             # full factorial, keys in file order
    "uav.heading_deg" = [0, 90, 180]
    [random]                           # `count` draws at every grid point
    count = 100
    seed = 1
    "wind.east_mps" = { uniform = [-5, 5] }     # or normal = [mean, sd], choice = [a, b, ...]

Runs are numbered grid point by grid point: run_id = g·count + j (j the draw). Each key's draws
come from its own stream, SeedSequence([seed, key index]), so the runs of a sweep are fixed by
the file alone. Every run gets its own `simulation.seed` (unless the sweep sets it):
SeedSequence([seed, run_id]) — Monte Carlo over turbulence and noise needs no extra key.
The file's structure (tables, keys, distributions) is checked up front; a run whose values make
an invalid scenario is recorded as failed by the sweep, not rejected here.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fwguide.files import InputFileError, read_text_capped
from fwguide.scenario import TAGGED_TABLES as TAGS, ScenarioError, allowed_keys, parse_scenario_text

DISTRIBUTIONS = ("uniform", "normal", "choice")
MAX_RUNS = 10_000_000


class SweepError(ValueError):
    """A malformed sweep file: one line naming the key, the value and what is allowed."""


@dataclass(frozen=True)
class SweepSpec:
    base: dict
    grid: dict  # key -> list of values, in file order
    random: dict  # key -> {"uniform": [a, b]} | {"normal": [mean, sd]} | {"choice": [...]}
    count: int
    seed: int
    source: str = "sweep"

    @property
    def keys(self) -> list[str]:
        return list(self.grid) + list(self.random)

    @property
    def grid_points(self) -> int:
        return math.prod(len(v) for v in self.grid.values())

    @property
    def runs(self) -> int:
        return self.grid_points * self.count

    def to_dict(self) -> dict:
        return {"base": self.base, "grid": self.grid, "random": self.random, "count": self.count, "seed": self.seed,
                "source": self.source}

    @classmethod
    def from_dict(cls, data: dict) -> "SweepSpec":
        return cls(**data)

    def digest(self) -> str:
        """Identifies the sweep's runs (not its file name): same digest, same runs."""
        canonical = json.dumps({k: v for k, v in self.to_dict().items() if k != "source"}, sort_keys=True)
        return hashlib.sha256(canonical.encode()).hexdigest()[:16]

    def parameters(self, start: int, stop: int) -> list[dict[str, Any]]:
        """The swept values of runs start..stop-1 (plus "seed", the run's simulation seed)."""
        ids = np.arange(start, stop)
        grid_index = ids // self.count
        sizes = [len(v) for v in self.grid.values()]
        out: list[dict[str, Any]] = [dict() for _ in ids]
        if self.grid:
            digits = np.array(np.unravel_index(grid_index, sizes)).T if sizes else np.zeros((len(ids), 0), int)
            for row, index in zip(out, digits):
                for (key, values), i in zip(self.grid.items(), index):
                    row[key] = values[int(i)]
        for key_index, (key, dist) in enumerate(self.random.items()):
            draws = _draws(dist, self.runs, np.random.default_rng(np.random.SeedSequence([self.seed, key_index])))
            for row, run_id in zip(out, ids):
                row[key] = draws[run_id].item() if hasattr(draws[run_id], "item") else draws[run_id]
        for row, run_id in zip(out, ids):
            if "simulation.seed" not in row:
                row["seed"] = int(np.random.SeedSequence([self.seed, int(run_id)]).generate_state(1)[0] >> 1)
            else:
                row["seed"] = int(row["simulation.seed"])
        return out

    def scenario_mapping(self, parameters: dict[str, Any]) -> dict:
        data = copy.deepcopy(self.base)
        for key, value in parameters.items():
            if key == "seed":
                continue
            _set(data, key.split("."), value)
        data.setdefault("simulation", {})["seed"] = parameters["seed"]
        return data


def _draws(dist: dict, size: int, rng: np.random.Generator) -> np.ndarray:
    (kind, args), = dist.items()
    if kind == "uniform":
        return rng.uniform(args[0], args[1], size)
    if kind == "normal":
        return rng.normal(args[0], args[1], size)
    return np.asarray(args, dtype=object)[rng.integers(0, len(args), size)]


def _set(data: dict, parts: list[str], value: object) -> None:
    for part in parts[:-1]:
        data = data.setdefault(part, {})
    data[parts[-1]] = value


def _number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


INT64_MAX = 2**63 - 1


def _kind(value: object) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, (int, float)):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "array"
    return "table"


def _check_values(where: str, key: str, values: list) -> None:
    """One kind of value per key (numbers, strings, booleans or arrays: a results column has one
    type), numbers finite and integers within int64; `simulation.seed` integers in [0, 2^63)."""
    kinds = sorted({_kind(v) for v in values})
    if len(kinds) > 1:
        raise SweepError(f"{where} {key!r}: mixes {' and '.join(kinds)} values ({values!r}); give one kind per key")
    for value in values:
        if kinds[0] == "table":
            raise SweepError(f"{where} {key!r}: {value!r}; allowed: numbers, strings, booleans or arrays")
        if kinds[0] == "number" and not math.isfinite(value):
            raise SweepError(f"{where} {key!r}: {value!r}; numbers must be finite")
        if isinstance(value, int) and not isinstance(value, bool) and abs(value) > INT64_MAX:
            raise SweepError(f"{where} {key!r}: {value!r}; integers must be within ±(2^63 − 1)")
    if key == "simulation.seed" and not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in values):
        raise SweepError(f"{where} {key!r}: {values!r}; allowed: integers ≥ 0")


def _check_key(key: str, base: dict, grid: dict, where: str) -> None:
    parts = key.split(".")
    table = parts[0]
    if len(parts) != 2 or not all(parts):
        raise SweepError(f"{where} {key!r}: a key is 'table.field' (one dot), e.g. 'uav.heading_deg'")
    if table not in {"simulation", "uav", "wind", "navigation", "metrics", "path", "guidance", "plant", "target",
                     "tracking", "camera"}:
        raise SweepError(f"{where} {key!r}: unknown table {table!r}")
    if table in TAGS and parts[1] == TAGS[table]:
        return
    tag_key = f"{table}.{TAGS[table]}" if table in TAGS else None
    # [guidance] may be absent from a tracking scenario: its default is the Dubins law.
    default = "smc-dubins" if table == "guidance" else None
    tags = {base.get(table, {}).get(TAGS[table], default)} if table in TAGS else {None}
    if tag_key in grid:
        tags |= set(grid[tag_key])
    allowed = sorted({k for tag in tags for k in allowed_keys(table, tag)} | ({TAGS[table]} if table in TAGS else set()))
    if parts[1] not in allowed:
        raise SweepError(f"{where} {key!r}: unknown key {parts[1]!r} in [{table}]; allowed: {', '.join(allowed)}")


def parse_sweep(data: dict, source: str = "sweep", folder: Path | None = None) -> SweepSpec:
    """A SweepSpec from a parsed sweep file; SweepError on any structural problem."""
    unknown = sorted(set(data) - {"base", "grid", "random"})
    if unknown:
        raise SweepError(f"{source}: unknown top-level key {unknown[0]!r}; allowed: base, grid, random")
    if "base" not in data:
        raise SweepError(f"{source}: 'base' is missing (a scenario file path or an inline [base] table)")
    base = data["base"]
    if isinstance(base, str):
        path = (folder or Path(".")) / base
        try:  # read once: validated as a scenario, kept as its table
            text = read_text_capped(path, "scenario")
            parse_scenario_text(text, str(path))
        except (InputFileError, ScenarioError) as exc:
            raise SweepError(f"{source}: base: {' '.join(str(exc).split())}") from None
        base = tomllib.loads(text)
    elif isinstance(base, dict):
        from fwguide.scenario import scenario_from_mapping

        try:
            scenario_from_mapping(base, f"{source}: [base]")
        except ScenarioError as exc:
            raise SweepError(str(exc)) from None
    else:
        raise SweepError(f"{source}: base = {base!r}; allowed: a scenario file path or an inline [base] table")
    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise SweepError(f"{source}: [grid] must be a table of key = [values]")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise SweepError(f"{source}: [grid] {key!r} = {values!r}; allowed: a non-empty list of values")
        _check_values(f"{source}: [grid]", key, values)
    random = dict(data.get("random", {}))
    if not isinstance(random, dict):
        raise SweepError(f"{source}: [random] must be a table")
    count = random.pop("count", 1)
    seed = random.pop("seed", 0)
    if not (isinstance(count, int) and not isinstance(count, bool) and count >= 1):
        raise SweepError(f"{source}: [random] count = {count!r}; allowed: an integer ≥ 1")
    if not (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed <= INT64_MAX):
        raise SweepError(f"{source}: [random] seed = {seed!r}; allowed: an integer in [0, 2^63)")
    for key, dist in random.items():
        where = f"{source}: [random] {key!r}"
        if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
            raise SweepError(f"{where} = {dist!r}; allowed: {{ uniform = [low, high] }}, {{ normal = [mean, sd] }} "
                             "or { choice = [values] }")
        (kind, args), = dist.items()
        if not isinstance(args, list) or not args:
            raise SweepError(f"{where}: {kind} = {args!r}; allowed: a non-empty list")
        if kind in ("uniform", "normal") and (len(args) != 2 or not all(_number(a) for a in args)):
            raise SweepError(f"{where}: {kind} = {args!r}; allowed: two finite numbers")
        if kind == "uniform" and not args[0] < args[1]:
            raise SweepError(f"{where}: uniform = {args!r}; allowed: low < high")
        if kind == "uniform" and not math.isfinite(args[1] - args[0]):
            raise SweepError(f"{where}: uniform = {args!r}; high − low overflows a float")
        if kind == "normal" and not args[1] > 0:
            raise SweepError(f"{where}: normal = {args!r}; allowed: sd > 0")
        if kind == "normal" and not math.isfinite(abs(args[0]) + 40.0 * args[1]):
            raise SweepError(f"{where}: normal = {args!r}; mean ± 40 sd must be finite (draws would overflow)")
        if kind == "choice":
            _check_values(f"{source}: [random]", key, args)
        elif key == "simulation.seed":
            raise SweepError(f"{where}: {kind} draws are not integers; sweep a seed with choice or [grid]")
        if key in grid:
            raise SweepError(f"{where}: also in [grid]; a key is swept one way")
    for where, keys in (("[grid]", grid), ("[random]", random)):
        for key in keys:
            _check_key(key, base, grid, f"{source}: {where}")
    if not grid and not random and count == 1:
        raise SweepError(f"{source}: nothing to sweep; give [grid] values or [random] draws")
    spec = SweepSpec(base, dict(grid), random, count, seed, source)
    if spec.runs > MAX_RUNS:
        raise SweepError(f"{source}: {spec.runs} runs; at most {MAX_RUNS} allowed")
    return spec


def load_sweep(path: str | Path) -> SweepSpec:
    path = Path(path)
    try:
        text = read_text_capped(path, "sweep")
    except InputFileError as exc:
        raise SweepError(str(exc)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(" ".join(f"{path}: not valid TOML: {exc}".split())) from None
    except RecursionError:
        raise SweepError(f"{path}: TOML nested too deeply") from None
    return parse_sweep(data, str(path), path.parent)


def parameter_columns(spec: SweepSpec) -> list[str]:
    return spec.keys + ["seed"]
