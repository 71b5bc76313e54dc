"""Capture metrics of a tracking run, accumulated online for N UAVs (no stored history).

- capture_time_s: the first time from which the distance R has stayed within R_d·(1 ± b) for one
  full pattern period (in convoy also with the UAV not ahead of the target); NaN if never.
- capture_undershoot_fraction: (min(R_d, R₀) − the smallest R before capture)/R_d, floored at 0
  (over the whole run when there is no capture).
- lost_time_fraction: the share of the time after capture spent beyond 2·R_d.
- mean_distance_error_fraction_after_capture: (mean R − R_d)/R_d after capture;
  max_distance_deviation_fraction_after_capture: max |R − mean R|/R_d after capture.

A run of samples in the band is a candidate; its sums are kept from its first sample, so when it
has lasted a period the capture time is its start and the sums are already those after capture.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from fwguide.compiled import column, maximum, minimum, njit

METER_FIELDS = ("standoff_m", "low_m", "high_m", "period_s", "convoy", "start_distance_m", "run_start_s", "captured",
                "min_before_m", "run_min_m", "count", "sum_m", "low_seen_m", "high_seen_m", "beyond")
"""The meter's rows per UAV: its band and period (set at the start), then what it has seen (the
current run in the band: its start, its smallest distance; the sums kept from its first sample)."""
(STANDOFF, LOW, HIGH, PERIOD, CONVOY, START_DISTANCE, RUN_START, CAPTURED, MIN_BEFORE, RUN_MIN, COUNT, SUM, LOW_SEEN,
 HIGH_SEEN, BEYOND) = range(len(METER_FIELDS))


@njit
def meter_update_at(meter: np.ndarray, i: int, time_s: float, distance_m: float, ahead: bool) -> None:
    """UAV i's meter after a sample of the distance R (`ahead`: the UAV is ahead of the target)."""
    inside = meter[LOW, i] <= distance_m <= meter[HIGH, i] and not (meter[CONVOY, i] != 0.0 and ahead)
    free = meter[CAPTURED, i] == 0.0
    if free and not inside:  # the run in the band is broken: start over
        meter[MIN_BEFORE, i] = minimum(minimum(meter[MIN_BEFORE, i], meter[RUN_MIN, i]), distance_m)
        meter[COUNT, i] = meter[SUM, i] = meter[BEYOND, i] = 0.0
        meter[RUN_START, i] = math.nan
        meter[RUN_MIN, i] = math.inf
        meter[LOW_SEEN, i] = math.inf
        meter[HIGH_SEEN, i] = -math.inf
    if free and inside:
        if meter[RUN_START, i] != meter[RUN_START, i]:
            meter[RUN_START, i] = time_s
        meter[RUN_MIN, i] = minimum(meter[RUN_MIN, i], distance_m)
    if not free or inside:
        meter[COUNT, i] = meter[COUNT, i] + 1.0
        meter[SUM, i] = meter[SUM, i] + distance_m
        meter[LOW_SEEN, i] = minimum(meter[LOW_SEEN, i], distance_m)
        meter[HIGH_SEEN, i] = maximum(meter[HIGH_SEEN, i], distance_m)
        if distance_m > 2.0 * meter[STANDOFF, i]:
            meter[BEYOND, i] = meter[BEYOND, i] + 1.0
    if free and inside and time_s - meter[RUN_START, i] >= meter[PERIOD, i]:
        meter[CAPTURED, i] = 1.0


@njit
def _meter_updates(meter: np.ndarray, time_s: float, distance_m: np.ndarray, ahead: np.ndarray) -> None:
    for i in range(meter.shape[1]):
        meter_update_at(meter, i, time_s, distance_m[i], ahead[i])


class CaptureMeter:
    """The capture metrics of N UAVs (module docstring), over a (METER_FIELDS, N) block."""

    def __init__(self, standoff_m: ArrayLike, band_fraction: np.ndarray | float, period_s: ArrayLike, convoy: ArrayLike,
                 start_distance_m: ArrayLike) -> None:
        standoff = np.asarray(standoff_m, dtype=float) + np.zeros_like(band_fraction, dtype=float)
        count = standoff.shape[0]
        self.block = np.zeros((len(METER_FIELDS), count))
        self.block[STANDOFF] = standoff
        self.block[LOW] = standoff * (1.0 - band_fraction)
        self.block[HIGH] = standoff * (1.0 + band_fraction)
        self.block[PERIOD] = period_s
        self.block[CONVOY] = np.asarray(convoy, dtype=bool)
        self.block[START_DISTANCE] = start_distance_m
        self.block[RUN_START] = np.nan
        self.block[[MIN_BEFORE, RUN_MIN, LOW_SEEN]] = np.inf
        self.block[HIGH_SEEN] = -np.inf

    def update(self, time_s: float, distance_m: np.ndarray, ahead: np.ndarray) -> None:
        count = self.block.shape[1]
        _meter_updates(self.block, float(time_s), column(distance_m, count), column(ahead, count, bool))

    def metrics(self) -> dict[str, np.ndarray]:
        b = self.block
        captured = b[CAPTURED] != 0.0
        standoff = b[STANDOFF]
        count = np.maximum(b[COUNT], 1.0)
        mean = b[SUM] / count
        smallest = np.where(captured, b[MIN_BEFORE], np.minimum(b[MIN_BEFORE], b[RUN_MIN]))
        undershoot = np.where(np.isfinite(smallest),
                              (np.minimum(standoff, b[START_DISTANCE]) - smallest) / standoff, 0.0)
        nan = np.full(captured.shape, np.nan)
        return {
            "capture_time_s": np.where(captured, b[RUN_START], nan),
            "capture_undershoot_fraction": np.maximum(undershoot, 0.0),
            "lost_time_fraction": np.where(captured, b[BEYOND] / count, nan),
            "mean_distance_error_fraction_after_capture": np.where(captured, (mean - standoff) / standoff, nan),
            "max_distance_deviation_fraction_after_capture": np.where(
                captured, np.maximum(b[HIGH_SEEN] - mean, mean - b[LOW_SEEN]) / standoff, nan),
        }
