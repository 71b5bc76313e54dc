"""What a run on a route records at every step: each piece's (leg, turn, loiter) flown figures
and the mission's summary (issue: ground-station missions).

Per UAV and piece, from the first leg's capture on (the first step with |cross-track| within the
reach band and |course error| within CAPTURE_COURSE_ERROR_RAD: on the route and along it, not
crossing it on the approach) and until the mission is completed: the time the projection first entered the piece,
and the largest |cross-track|, |course error| and |bank| while the projection was on it. The
mission is completed when the projection reaches the route's end (a loop: one lap past where it
started); `max_abs_cross_track_m` is the largest |cross-track| between capture and completion.
"""

from __future__ import annotations

import numpy as np

from fwguide.messages import PathErrors
from fwguide.paths.route import RoutePath

CAPTURE_COURSE_ERROR_RAD = np.radians(10.0)
FLOWN_FIELDS = ("time_s", "max_abs_cross_track_m", "max_abs_course_error_deg", "max_abs_bank_deg")


class RouteRecord:
    def __init__(self, route: RoutePath, count: int, reach_band_m: float) -> None:
        self.route = route
        self.starts = np.array([p.start_arc_m for p in route.pieces])
        self.end_arc_m = float(route.pieces[-1].end_arc_m) if route.pieces else float(route.curve.arc_m[-1])
        self.band = reach_band_m
        shape = (count, len(route.pieces))
        self.entered = np.full(shape, np.nan)
        self.max_cross = np.full(shape, np.nan)
        self.max_course = np.full(shape, np.nan)
        self.max_bank = np.full(shape, np.nan)
        self.captured = np.zeros(count, dtype=bool)
        self.max_cross_after_capture = np.full(count, np.nan)
        self.completed_at = np.full(count, np.nan)
        self.first_along: np.ndarray | None = None

    def update(self, time_s: float, errors: PathErrors, bank_rad: np.ndarray) -> None:
        along = np.asarray(errors.along_track_m, dtype=float)
        cross = np.abs(errors.cross_track_m)
        if self.first_along is None:
            self.first_along = along.copy()
        done = ~np.isnan(self.completed_at)
        if self.route.curve.closed:
            finished = along - self.first_along >= self.route.curve.length_m
        else:
            finished = along >= self.end_arc_m
        self.completed_at = np.where(~done & finished & self.captured, time_s, self.completed_at)
        self.captured |= (cross <= self.band) & (np.abs(errors.course_error_rad) <= CAPTURE_COURSE_ERROR_RAD)
        counting = self.captured & np.isnan(self.completed_at)
        self.max_cross_after_capture = np.where(counting, np.fmax(self.max_cross_after_capture, cross),
                                                self.max_cross_after_capture)
        position = self.route.piece_arc(along)
        piece = np.searchsorted(self.starts, position, side="right") - 1
        on_route = counting & (piece >= 0) & (position < self.end_arc_m)
        rows = np.nonzero(on_route)[0]
        if rows.size == 0:
            return
        cols = piece[rows]
        self.entered[rows, cols] = np.where(np.isnan(self.entered[rows, cols]), time_s, self.entered[rows, cols])
        self.max_cross[rows, cols] = np.fmax(self.max_cross[rows, cols], cross[rows])
        self.max_course[rows, cols] = np.fmax(self.max_course[rows, cols], np.abs(errors.course_error_rad[rows]))
        self.max_bank[rows, cols] = np.fmax(self.max_bank[rows, cols], np.abs(np.asarray(bank_rad)[rows]))

    def metrics(self) -> dict[str, np.ndarray]:
        """(N,) each: mission_time_s (NaN if not completed), mission_completed (1/0) and
        max_abs_cross_track_m after capture (NaN if never captured)."""
        return {"mission_time_s": self.completed_at.copy(),
                "mission_completed": (~np.isnan(self.completed_at)).astype(float),
                "max_abs_cross_track_m": self.max_cross_after_capture.copy()}

    def flown(self, uav: int = 0) -> list[dict[str, float]]:
        """Each piece's flown figures for one UAV (FLOWN_FIELDS; NaN where it was not flown)."""
        return [{"time_s": float(self.entered[uav, p]), "max_abs_cross_track_m": float(self.max_cross[uav, p]),
                 "max_abs_course_error_deg": float(np.degrees(self.max_course[uav, p])),
                 "max_abs_bank_deg": float(np.degrees(self.max_bank[uav, p]))}
                for p in range(self.entered.shape[1])]
