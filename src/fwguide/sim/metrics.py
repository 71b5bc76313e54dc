"""Run metrics, accumulated online at every integration step (so decimating the recorded trace
never changes them). Every metric is an array of shape (N,); NaN marks "not defined" (e.g. a
reach time that never happens) and becomes null in JSON.

Definitions (all per UAV):
    reach_time_s          first time after which |y_e| ≤ reach band to the end of the run
    overshoot_m           largest |y_e| on the far side of the path after the first crossing
                          (the starting side is the sign of the first y_e beyond SIDE_NOISE_M:
                          a start on the path is not decided by rounding); 0 if none
    rms_cross_track_m     RMS of y_e over the last quarter of the run (t ≥ 0.75·T)
    max_abs_bank_deg      max |φ| of the aircraft's bank
    bank_total_variation_deg      Σ|Δφ| of the aircraft's bank (the chattering measure)
    bank_cmd_total_variation_deg  Σ|Δφ_c| of the commanded bank (chattering before the lag)
    control_effort_rad2s  ∫ φ² dt (left Riemann sum over the steps)
    max_abs_cross_track_after_reach_m  largest |y_e| after the first entry into the reach band
                          (excursions after a first capture, e.g. on a curve's tight part); NaN if
                          the band is never entered
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import column, maximum, njit

METRIC_NAMES = (
    "reach_time_s",
    "overshoot_m",
    "rms_cross_track_m",
    "max_abs_bank_deg",
    "bank_total_variation_deg",
    "bank_cmd_total_variation_deg",
    "control_effort_rad2s",
    "max_abs_cross_track_after_reach_m",
)


SIDE_NOISE_M = 1e-6
"""|y_e| at or below this is on the path for deciding the starting side: a UAV started on the path
sees y_e of ~1e-13 m from rounding alone, and its sign (which the same flight read back from a log
may not share) must not pick the side the overshoot is measured on."""


ACCUMULATOR_ROWS = ("last_outside_s", "entered", "max_after_entry", "start_side", "overshoot_m", "steady_sum_sq",
                    "max_abs_bank", "bank_variation", "bank_cmd_variation", "effort", "previous_bank",
                    "previous_bank_cmd")
"""The rows of the accumulator block, one column per UAV."""
(LAST_OUTSIDE, ENTERED, MAX_AFTER_ENTRY, START_SIDE, OVERSHOOT, STEADY_SUM_SQ, MAX_ABS_BANK, BANK_VARIATION,
 BANK_CMD_VARIATION, EFFORT, PREVIOUS_BANK, PREVIOUS_BANK_CMD) = range(len(ACCUMULATOR_ROWS))


@njit
def metrics_update_at(sums: np.ndarray, i: int, time_s: float, cross_track_m: float, bank_rad: float,
                      bank_cmd_rad: float, first: bool, last: bool, steady: bool, reach_band_m: float) -> None:
    """One step of UAV i's running sums (module docstring). `first`: the first step (no Δφ yet);
    `last`: the last (no effort term: the left Riemann sum); `steady`: t ≥ 0.75·T."""
    # Every row is stored at every step, the choices by selects: a loop over UAVs with no
    # conditional store vectorises.
    abs_y = abs(cross_track_m)
    outside = abs_y > reach_band_m
    sums[LAST_OUTSIDE, i] = time_s if outside else sums[LAST_OUTSIDE, i]
    entered = 1.0 if not outside else sums[ENTERED, i]
    sums[ENTERED, i] = entered
    sums[MAX_AFTER_ENTRY, i] = maximum(sums[MAX_AFTER_ENTRY, i], abs_y) if entered > 0.0 else sums[MAX_AFTER_ENTRY, i]
    side = sums[START_SIDE, i]
    side = (1.0 if cross_track_m > 0.0 else -1.0) if (side == 0.0 and abs_y > SIDE_NOISE_M) else side
    sums[START_SIDE, i] = side
    overshot = cross_track_m * side < 0.0 or abs_y != abs_y  # a NaN error spoils the maxima, as in NumPy
    sums[OVERSHOOT, i] = maximum(sums[OVERSHOOT, i], abs_y) if overshot else sums[OVERSHOOT, i]
    sums[STEADY_SUM_SQ, i] += cross_track_m * cross_track_m if steady else 0.0
    sums[MAX_ABS_BANK, i] = maximum(sums[MAX_ABS_BANK, i], abs(bank_rad))
    if not first:
        sums[BANK_VARIATION, i] += abs(bank_rad - sums[PREVIOUS_BANK, i])
        sums[BANK_CMD_VARIATION, i] += abs(bank_cmd_rad - sums[PREVIOUS_BANK_CMD, i])
    sums[PREVIOUS_BANK, i] = bank_rad
    sums[PREVIOUS_BANK_CMD, i] = bank_cmd_rad
    if not last:
        sums[EFFORT, i] += bank_rad * bank_rad


@njit
def metrics_update(sums: np.ndarray, time_s: float, cross_track_m: np.ndarray, bank_rad: np.ndarray,
                   bank_cmd_rad: np.ndarray, first: bool, last: bool, steady: bool, reach_band_m: float) -> None:
    for i in range(cross_track_m.size):
        metrics_update_at(sums, i, time_s, cross_track_m[i], bank_rad[i], bank_cmd_rad[i], first, last, steady,
                          reach_band_m)


def is_steady(time_s: Any, steady_start_s: float, dt_s: float) -> Any:
    """Whether a step at `time_s` (or each of an array of them) counts towards the steady RMS
    (t ≥ 0.75·T, within rounding)."""
    return time_s >= steady_start_s - 1e-9 * dt_s


class MetricsAccumulator:
    """Per-UAV running sums (`metrics_update_at`); `update` once per step with the state's errors and bank."""

    def __init__(self, count: int, duration_s: float, dt_s: float, reach_band_m: float) -> None:
        self.dt_s = dt_s
        self.reach_band_m = reach_band_m
        self.steady_start_s = 0.75 * duration_s
        self.sums = np.zeros((len(ACCUMULATOR_ROWS), count))
        self.sums[LAST_OUTSIDE] = -math.inf
        self.steady_samples = 0
        self.steps = 0
        self.final_time_s = 0.0

    def update(self, time_s: float, cross_track_m: np.ndarray, bank_rad: np.ndarray, bank_cmd_rad: np.ndarray,
               last: bool = False) -> None:
        count = self.sums.shape[1]
        steady = bool(is_steady(time_s, self.steady_start_s, self.dt_s))
        metrics_update(self.sums, float(time_s), column(cross_track_m, count), column(bank_rad, count), column(bank_cmd_rad, count),
                       self.steps == 0, last, steady, float(self.reach_band_m))
        self.steady_samples += int(steady)
        self.steps += 1
        self.final_time_s = time_s

    def result(self) -> dict[str, np.ndarray]:
        sums = self.sums
        last_outside = sums[LAST_OUTSIDE]
        reach = np.where(np.isneginf(last_outside), 0.0, last_outside + self.dt_s)
        reach = np.where(last_outside >= self.final_time_s, np.nan, reach)
        rms = np.sqrt(sums[STEADY_SUM_SQ] / max(self.steady_samples, 1))
        return {
            "reach_time_s": reach,
            "overshoot_m": sums[OVERSHOOT].copy(),
            "rms_cross_track_m": rms,
            "max_abs_bank_deg": np.degrees(sums[MAX_ABS_BANK]),
            "bank_total_variation_deg": np.degrees(sums[BANK_VARIATION]),
            "bank_cmd_total_variation_deg": np.degrees(sums[BANK_CMD_VARIATION]),
            "control_effort_rad2s": sums[EFFORT] * self.dt_s,
            "max_abs_cross_track_after_reach_m": np.where(sums[ENTERED] > 0.0, sums[MAX_AFTER_ENTRY], np.nan),
        }


@njit
def progress_update_at(progress: np.ndarray, i: int, along_track_m: float, first: bool, period_m: float) -> None:
    """Arc length travelled by UAV i's reference point (row 1), from its last along-track position
    (row 0); on a closed path (period > 0) each step is unwrapped to (−period/2, period/2]."""
    if not first:
        step = along_track_m - progress[0, i]
        if period_m > 0.0:
            step = step - period_m * np.rint(step / period_m)
        progress[1, i] += step
    progress[0, i] = along_track_m


@njit
def progress_update(progress: np.ndarray, along_track_m: np.ndarray, first: bool, period_m: float) -> None:
    for i in range(along_track_m.size):
        progress_update_at(progress, i, along_track_m[i], first, period_m)


class ProgressAccumulator:
    """Arc length travelled by each UAV's reference point, unwrapped on closed paths (`progress_update_at`)."""

    def __init__(self, period_m: float | None) -> None:
        self.period_m = period_m
        self.block: np.ndarray | None = None
        """(2, N): the last along-track position and the total, once `update` has run."""

    def update(self, along_track_m: ArrayLike) -> None:
        along = np.ascontiguousarray(np.atleast_1d(np.asarray(along_track_m, dtype=float)))
        first = self.block is None
        if self.block is None:
            self.block = np.zeros((2, along.size))
        progress_update(self.block, along, first, float(self.period_m or 0.0))

    @property
    def total(self) -> np.ndarray:
        """(N,) arc length so far (zeros before the second update)."""
        if self.block is None:
            raise ValueError("ProgressAccumulator.total before any update")
        return self.block[1].copy()
