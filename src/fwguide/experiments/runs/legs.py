"""legs.csv: the one legs schema that `fwguide mission` (the plan), runs on a route and `fwguide
score` (plan and flown) write.

Plan columns: index (1-based, in flying order), kind (leg | turn | loiter), length_m (what is
flown of it), turn_angle_deg (a turn's change of course, + to the right), fillet_fits,
planned_turn (fillet or "dubins RLR", ...), extra_length_m (a turn's length against the corner
of the straight legs: negative for a fillet, which cuts the corner). Flown columns
(`sim.route_record`): time_s (when the UAV's projection entered the piece), max_abs_cross_track_m,
max_abs_course_error_deg, max_abs_bank_deg, counted from the first leg's capture. Empty cells are
"not applicable" (a leg's turn angle) or "not flown".
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from fwguide.atomic import write_atomic
from fwguide.paths.route_plan import RoutePiece
from fwguide.sim.route_record import FLOWN_FIELDS

PLAN_COLUMNS = ("index", "kind", "length_m", "turn_angle_deg", "fillet_fits", "planned_turn", "extra_length_m")
LEGS_COLUMNS = PLAN_COLUMNS + FLOWN_FIELDS


def _cell(value: object) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6f}"
    return str(value)


def legs_rows(pieces: tuple[RoutePiece, ...], flown: list[dict[str, float]] | None = None) -> list[dict[str, str]]:
    """legs.csv's rows: the plan of every piece, with its flown figures where given."""
    rows = []
    for index, piece in enumerate(pieces):
        row = {"index": str(index + 1), "kind": piece.kind, "length_m": _cell(piece.length_m),
               "turn_angle_deg": _cell(None if piece.turn_angle_rad is None else math.degrees(piece.turn_angle_rad)),
               "fillet_fits": _cell(piece.fillet_fits), "planned_turn": _cell(piece.planned_turn),
               "extra_length_m": _cell(piece.extra_length_m)}
        figures = flown[index] if flown is not None else {}
        row.update({name: _cell(figures.get(name)) for name in FLOWN_FIELDS})
        rows.append(row)
    return rows


def write_legs(target: Path, pieces: tuple[RoutePiece, ...], flown: list[dict[str, float]] | None = None) -> Path:
    """legs.csv, atomically."""
    rows = legs_rows(pieces, flown)

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(LEGS_COLUMNS))
            writer.writeheader()
            writer.writerows(rows)

    return write_atomic(target, write)
