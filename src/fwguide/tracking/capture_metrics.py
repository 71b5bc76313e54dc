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

import numpy as np
from numpy.typing import ArrayLike


class CaptureMeter:
    def __init__(self, standoff_m: ArrayLike, band_fraction: np.ndarray | float, period_s: ArrayLike, convoy: ArrayLike,
                 start_distance_m: ArrayLike) -> None:
        self.standoff = np.asarray(standoff_m, dtype=float) + np.zeros_like(band_fraction, dtype=float)
        self.low = self.standoff * (1.0 - band_fraction)
        self.high = self.standoff * (1.0 + band_fraction)
        self.period = np.asarray(period_s, dtype=float)
        self.convoy = np.asarray(convoy, dtype=bool)
        self.start_distance = np.asarray(start_distance_m, dtype=float)
        count = self.low.shape[0]
        self.run_start = np.full(count, np.nan)
        self.captured = np.zeros(count, dtype=bool)
        self.min_before = np.full(count, np.inf)
        self.run_min = np.full(count, np.inf)
        self.count = np.zeros(count)
        self.sum = np.zeros(count)
        self.low_seen = np.full(count, np.inf)
        self.high_seen = np.full(count, -np.inf)
        self.beyond = np.zeros(count)

    def update(self, time_s: float, distance_m: np.ndarray, ahead: np.ndarray) -> None:
        inside = (distance_m >= self.low) & (distance_m <= self.high) & ~(self.convoy & ahead)
        free = ~self.captured
        broken = free & ~inside
        if np.any(broken):
            self.min_before = np.where(broken, np.minimum(np.minimum(self.min_before, self.run_min), distance_m),
                                       self.min_before)
            for name in ("count", "sum", "beyond"):
                setattr(self, name, np.where(broken, 0.0, getattr(self, name)))
            self.run_start = np.where(broken, np.nan, self.run_start)
            self.run_min = np.where(broken, np.inf, self.run_min)
            self.low_seen = np.where(broken, np.inf, self.low_seen)
            self.high_seen = np.where(broken, -np.inf, self.high_seen)
        keep = self.captured | inside
        self.run_start = np.where(free & inside & np.isnan(self.run_start), time_s, self.run_start)
        self.run_min = np.where(free & inside, np.minimum(self.run_min, distance_m), self.run_min)
        self.count = self.count + keep
        self.sum = self.sum + np.where(keep, distance_m, 0.0)
        self.low_seen = np.where(keep, np.minimum(self.low_seen, distance_m), self.low_seen)
        self.high_seen = np.where(keep, np.maximum(self.high_seen, distance_m), self.high_seen)
        self.beyond = self.beyond + (keep & (distance_m > 2.0 * self.standoff))
        self.captured = self.captured | (free & inside & (time_s - self.run_start >= self.period))

    def metrics(self) -> dict[str, np.ndarray]:
        captured = self.captured
        count = np.maximum(self.count, 1.0)
        mean = self.sum / count
        smallest = np.where(captured, self.min_before, np.minimum(self.min_before, self.run_min))
        undershoot = np.where(np.isfinite(smallest),
                              (np.minimum(self.standoff, self.start_distance) - smallest) / self.standoff, 0.0)
        nan = np.full(captured.shape, np.nan)
        return {
            "capture_time_s": np.where(captured, self.run_start, nan),
            "capture_undershoot_fraction": np.maximum(undershoot, 0.0),
            "lost_time_fraction": np.where(captured, self.beyond / count, nan),
            "mean_distance_error_fraction_after_capture": np.where(captured, (mean - self.standoff) / self.standoff, nan),
            "max_distance_deviation_fraction_after_capture": np.where(
                captured, np.maximum(self.high_seen - mean, mean - self.low_seen) / self.standoff, nan),
        }
