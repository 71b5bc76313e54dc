"""The best constant-airspeed convoy pattern per Table 1 cell, by direct optimisation, one command:

    python benchmarks/convoy_patterns.py --out docs/results/convoy_patterns.md

For each (v_t/v_u, R_d/r): the thesis's value, the ideal weave, the bound for non-winding
patterns, and the optimum over non-winding and over winding (one loop) periodic patterns
(`fwguide.experiments.thesis.patterns`, ideal kinematics, r = v_u = 1). Last line printed: JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from fwguide.atomic import json_ready, write_report
from fwguide.experiments.thesis.patterns import best_patterns
from fwguide.experiments.thesis.table1 import COLUMNS, THESIS_TABLE1, deviation_bound
from fwguide.tracking.weave import predicted_convoy_deviation


def _deviation(optimum) -> float:
    return float("nan") if optimum is None else optimum.deviation


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--rows", default="0.3,0.4,0.5,0.6,0.7,0.8")
    parser.add_argument("--restarts", type=int, default=2, help="random / circle-like starts per family")
    args = parser.parse_args()
    rows = [float(v) for v in args.rows.split(",")]
    start = time.perf_counter()
    cells = []
    for rho in rows:
        for c in COLUMNS:
            best = best_patterns(rho, c, restarts=args.restarts)
            thesis_row = THESIS_TABLE1.get(rho)
            cells.append({"vt_over_vu": rho, "rd_over_r": c,
                          "thesis": None if thesis_row is None else thesis_row[COLUMNS.index(c)],
                          "ideal_weave": predicted_convoy_deviation(rho, c), "bound": float(deviation_bound(rho, c)),
                          "optimum_non_winding": _deviation(best["non_winding"]),
                          "optimum_winding": _deviation(best["winding"])})
            print(f"{rho:g} {c:g}: {cells[-1]}", flush=True)
    elapsed = time.perf_counter() - start

    def f(v):
        return "–" if v is None or v != v else f"{v:.3f}"

    lines = ["# Best constant-airspeed convoy patterns (issue 6)", "",
             f"Measured with `python benchmarks/convoy_patterns.py {' '.join(sys.argv[1:])}` ({elapsed:.0f} s). "
             "Ideal kinematics (v_u, r fixed); measure max |R − R̄|/R_d with R̄ = R_d; optimum over periodic "
             "piecewise-constant-curvature paths (48 segments, SLSQP, the weave and two seeded random starts for "
             f"non-winding, {args.restarts} circle-like starts for winding; a local optimiser, so these are the best "
             "found, upper bounds on the true optimum).", "",
             "| v_t/v_u | R_d/r | thesis | ideal weave | bound (non-winding) | optimum non-winding | optimum winding |",
             "|---|---|---|---|---|---|---|"]
    lines += [f"| {c['vt_over_vu']:g} | {c['rd_over_r']:g} | {f(c['thesis'])} | {f(c['ideal_weave'])} | {f(c['bound'])} | "
              f"{f(c['optimum_non_winding'])} | {f(c['optimum_winding'])} |" for c in cells]
    text = "\n".join(lines) + "\n"
    write_report(args.out, text)
    print(json.dumps(json_ready({"cells": cells, "seconds": elapsed})))


if __name__ == "__main__":
    main()
