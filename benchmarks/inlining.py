"""What the compiled path loop's two low-level choices buy, side by side in this run:

- a law's kernel called inside a loop at numba's inlining threshold (LLVM's 250) against the same
  loop compiled as one function (`compiled.inline_whole_step`, as `sim.loop.flight` is): the vector
  field's `vector_field_command` over 10 000 UAVs' errors;
- glibc's atan and atan2 (`math.*` in numba) against `compiled.atan` and `atan2`, each in a loop
  over 10 000 arguments.

    python benchmarks/inlining.py [--out FILE.md]

Nanoseconds per call (per UAV), one thread, the best of five repetitions of 200 passes. The last
line printed is JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numba
import numpy as np

from fwguide import compiled
from fwguide.atomic import write_text_atomic
from fwguide.guidance import VectorFieldLaw
from fwguide.guidance.base import memory_block
from fwguide.guidance.vector_field import vector_field_command
from fwguide.paths import LinePath
from fwguide.plants import KinematicPlant

COUNT = 10_000
PASSES = 200


def _law_loop() -> object:
    def loop(parameters, memory, errors, kinematics, out, passes):
        for _ in range(passes):
            for i in range(out.size):
                out[i] = vector_field_command(parameters, memory, errors, kinematics, i, 0.01)[0]
    return numba.njit(error_model="numpy")(loop)


def _elementary_loop(function) -> object:
    def loop(x, y, out, passes):
        for _ in range(passes):
            for i in range(out.size):
                out[i] = function(x[i], y[i])
    return numba.njit(error_model="numpy")(loop)


@numba.njit
def _libm_atan(x, y):
    return math.atan(x)


@numba.njit
def _own_atan(x, y):
    return compiled.atan(x)


@numba.njit
def _libm_atan2(x, y):
    return math.atan2(y, x)


@numba.njit
def _own_atan2(x, y):
    return compiled.atan2(y, x)


def _best_ns(call) -> float:
    call(1)
    best = math.inf
    for _ in range(5):
        start = time.perf_counter()
        call(PASSES)
        best = min(best, (time.perf_counter() - start) / (PASSES * COUNT))
    return best * 1e9


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="also write the table as Markdown to this file")
    args = parser.parse_args(argv)
    numba.set_num_threads(1)
    rng = np.random.default_rng(0)
    plant = KinematicPlant(20.0, math.radians(30.0))
    start = plant.initial_state(rng.uniform(-500, 500, COUNT), rng.uniform(-500, 500, COUNT),
                                rng.uniform(-3, 3, COUNT))
    kinematics = plant.kinematics(start)
    errors = LinePath(0.0, 0.0, 0.0).errors(start.north_m, start.east_m, kinematics.ground_north_mps,
                                            kinematics.ground_east_mps)
    law = VectorFieldLaw()
    blocks = (law.parameter_block(COUNT), memory_block(law.initial_memory(COUNT), law.memory_rows, COUNT),
              compiled.errors_block(errors, COUNT), compiled.kinematics_block(kinematics, COUNT))
    out = np.empty(COUNT)
    called, inlined = _law_loop(), compiled.inline_whole_step(_law_loop())
    rows = [("vector field's kernel in a loop", "called", "one function",
             _best_ns(lambda p: called(*blocks, out, p)), _best_ns(lambda p: inlined(*blocks, out, p)))]
    x, y = rng.uniform(-10.0, 10.0, COUNT), rng.uniform(-3.1, 3.1, COUNT)
    for name, libm, own in (("atan", _libm_atan, _own_atan), ("atan2", _libm_atan2, _own_atan2)):
        first, second = _elementary_loop(libm), _elementary_loop(own)
        rows.append((name, "glibc", "compiled", _best_ns(lambda p: first(x, y, out, p)),
                     _best_ns(lambda p: second(x, y, out, p))))
    lines = ["| what | before | ns | after | ns | × |", "|---|---|---|---|---|---|"]
    lines += [f"| {what} | {a} | {ta:.1f} | {b} | {tb:.1f} | {ta / tb:.1f} |" for what, a, b, ta, tb in rows]
    table = "\n".join(lines)
    print(table)
    if args.out:
        write_text_atomic(args.out, table + f"\n\n`python benchmarks/inlining.py --out {args.out}`, one thread.\n")
    print(json.dumps({what: {"before_ns": ta, "after_ns": tb} for what, _, _, ta, tb in rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
