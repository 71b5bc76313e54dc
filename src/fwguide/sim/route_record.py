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

import math

import numpy as np

from fwguide.compiled import column, njit
from fwguide.messages import PathErrors
from fwguide.paths.route import RoutePath

CAPTURE_COURSE_ERROR_RAD = math.radians(10.0)
FLOWN_FIELDS = ("time_s", "max_abs_cross_track_m", "max_abs_course_error_deg", "max_abs_bank_deg")


RECORD_FIELDS = ("captured", "max_abs_cross_track_after_capture_m", "completed_at_s", "first_along_m")
"""The per-UAV rows of a record's block; the per-piece figures are (N, pieces) arrays."""
CAPTURED, MAX_CROSS_AFTER, COMPLETED_AT, FIRST_ALONG = range(len(RECORD_FIELDS))


@njit
def fmax(a: float, b: float) -> float:
    """np.fmax: the larger, a NaN ignored."""
    if a != a:
        return b
    if b != b:
        return a
    return a if a >= b else b


@njit
def route_record_at(block: np.ndarray, entered: np.ndarray, max_cross: np.ndarray, max_course: np.ndarray,
                    max_bank: np.ndarray, starts: np.ndarray, parameters: np.ndarray, end_arc_m: float, band_m: float,
                    i: int, time_s: float, first: bool, along_track_m: float, cross_track_m: float,
                    course_error_rad: float, bank_rad: float) -> None:
    """UAV i's record after one step (the module docstring's rules); `parameters` the route's
    (closed, first arc, length), `first` the run's first step."""
    closed, first_arc, length = parameters[0] != 0.0, parameters[1], parameters[2]
    cross = abs(cross_track_m)
    if first:
        block[FIRST_ALONG, i] = along_track_m
    done = block[COMPLETED_AT, i] == block[COMPLETED_AT, i]
    finished = along_track_m - block[FIRST_ALONG, i] >= length if closed else along_track_m >= end_arc_m
    if not done and finished and block[CAPTURED, i] != 0.0:
        block[COMPLETED_AT, i] = time_s
    if cross <= band_m and abs(course_error_rad) <= CAPTURE_COURSE_ERROR_RAD:
        block[CAPTURED, i] = 1.0
    counting = block[CAPTURED, i] != 0.0 and block[COMPLETED_AT, i] != block[COMPLETED_AT, i]
    if not counting:
        return
    block[MAX_CROSS_AFTER, i] = fmax(block[MAX_CROSS_AFTER, i], cross)
    position = first_arc + (along_track_m - first_arc) % length if closed else along_track_m
    piece = np.searchsorted(starts, position, side="right") - 1
    if piece < 0 or not position < end_arc_m:
        return
    if entered[i, piece] != entered[i, piece]:
        entered[i, piece] = time_s
    max_cross[i, piece] = fmax(max_cross[i, piece], cross)
    max_course[i, piece] = fmax(max_course[i, piece], abs(course_error_rad))
    max_bank[i, piece] = fmax(max_bank[i, piece], abs(bank_rad))


@njit
def _record(block: np.ndarray, entered: np.ndarray, max_cross: np.ndarray, max_course: np.ndarray,
            max_bank: np.ndarray, starts: np.ndarray, parameters: np.ndarray, end_arc_m: float, band_m: float,
            time_s: float, first: bool, along: np.ndarray, cross: np.ndarray, course: np.ndarray,
            bank: np.ndarray) -> None:
    for i in range(along.size):
        route_record_at(block, entered, max_cross, max_course, max_bank, starts, parameters, end_arc_m, band_m, i,
                        time_s, first, along[i], cross[i], course[i], bank[i])


class RouteRecord:
    def __init__(self, route: RoutePath, count: int, reach_band_m: float) -> None:
        self.route = route
        self.starts = np.array([p.start_arc_m for p in route.pieces], dtype=float)
        self.end_arc_m = float(route.pieces[-1].end_arc_m) if route.pieces else float(route.curve.arc_m[-1])
        self.band = float(reach_band_m)
        self.parameters = route.curve.kernel_parameters
        shape = (count, len(route.pieces))
        self.entered = np.full(shape, np.nan)
        self.max_cross = np.full(shape, np.nan)
        self.max_course = np.full(shape, np.nan)
        self.max_bank = np.full(shape, np.nan)
        self.block = np.zeros((len(RECORD_FIELDS), count))
        self.block[MAX_CROSS_AFTER] = self.block[COMPLETED_AT] = np.nan
        self.updated = False

    @property
    def captured(self) -> np.ndarray:
        return self.block[CAPTURED] != 0.0

    @property
    def completed_at(self) -> np.ndarray:
        return self.block[COMPLETED_AT]

    @property
    def max_cross_after_capture(self) -> np.ndarray:
        return self.block[MAX_CROSS_AFTER]

    def update(self, time_s: float, errors: PathErrors, bank_rad: np.ndarray) -> None:
        """One step of every UAV (`route_record_at`)."""
        count = self.block.shape[1]
        _record(self.block, self.entered, self.max_cross, self.max_course, self.max_bank, self.starts,
                self.parameters, self.end_arc_m, self.band, float(time_s), not self.updated,
                column(errors.along_track_m, count), column(errors.cross_track_m, count),
                column(errors.course_error_rad, count), column(bank_rad, count))
        self.updated = True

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
