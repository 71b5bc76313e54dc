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

import numpy as np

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


class MetricsAccumulator:
    """Per-UAV running sums; `update` once per step with the state's errors and bank."""

    def __init__(self, count: int, duration_s: float, dt_s: float, reach_band_m: float) -> None:
        self.dt_s = dt_s
        self.reach_band_m = reach_band_m
        self.steady_start_s = 0.75 * duration_s
        self.last_outside_s = np.full(count, -math.inf)
        self.start_side = np.zeros(count)
        self.sides_decided = False
        self.all_entered = False
        self.overshoot_m = np.zeros(count)
        self.steady_sum_sq = np.zeros(count)
        self.steady_samples = 0
        self.max_abs_bank = np.zeros(count)
        self.bank_variation = np.zeros(count)
        self.bank_cmd_variation = np.zeros(count)
        self.effort = np.zeros(count)
        self.entered = np.zeros(count, dtype=bool)
        self.max_after_entry = np.zeros(count)
        self.previous_bank: np.ndarray | None = None
        self.previous_bank_cmd: np.ndarray | None = None
        self.final_time_s = 0.0

    def update(self, time_s: float, cross_track_m: np.ndarray, bank_rad: np.ndarray, bank_cmd_rad: np.ndarray,
               last: bool = False) -> None:
        abs_y = np.abs(cross_track_m)
        outside = abs_y > self.reach_band_m
        np.putmask(self.last_outside_s, outside, time_s)
        if not self.all_entered:
            self.entered |= ~outside
            self.all_entered = bool(self.entered.all())
            np.maximum(self.max_after_entry, abs_y * self.entered, out=self.max_after_entry)
        else:
            np.maximum(self.max_after_entry, abs_y, out=self.max_after_entry)
        if not self.sides_decided:
            decided = np.where(np.abs(cross_track_m) > SIDE_NOISE_M, np.sign(cross_track_m), 0.0)
            self.start_side = np.where(self.start_side == 0.0, decided, self.start_side)
            self.sides_decided = bool(np.all(self.start_side != 0.0))
        beyond = cross_track_m * self.start_side < 0.0
        # abs_y ≥ 0, so masking by multiplication keeps the running maximum exact.
        np.maximum(self.overshoot_m, abs_y * beyond, out=self.overshoot_m)
        if time_s >= self.steady_start_s - 1e-9 * self.dt_s:
            self.steady_sum_sq += np.square(cross_track_m)
            self.steady_samples += 1
        abs_bank = np.abs(bank_rad)
        np.maximum(self.max_abs_bank, abs_bank, out=self.max_abs_bank)
        if self.previous_bank is not None:
            self.bank_variation += np.abs(bank_rad - self.previous_bank)
            self.bank_cmd_variation += np.abs(bank_cmd_rad - self.previous_bank_cmd)
        self.previous_bank = bank_rad
        self.previous_bank_cmd = bank_cmd_rad
        if not last:
            self.effort += np.square(bank_rad)
        self.final_time_s = time_s

    def result(self) -> dict[str, np.ndarray]:
        never_outside = np.isneginf(self.last_outside_s)
        outside_at_end = self.last_outside_s >= self.final_time_s
        reach = np.where(never_outside, 0.0, self.last_outside_s + self.dt_s)
        reach = np.where(outside_at_end, np.nan, reach)
        rms = np.sqrt(self.steady_sum_sq / max(self.steady_samples, 1))
        return {
            "reach_time_s": reach,
            "overshoot_m": self.overshoot_m.copy(),
            "rms_cross_track_m": rms,
            "max_abs_bank_deg": np.degrees(self.max_abs_bank),
            "bank_total_variation_deg": np.degrees(self.bank_variation),
            "bank_cmd_total_variation_deg": np.degrees(self.bank_cmd_variation),
            "control_effort_rad2s": self.effort * self.dt_s,
            "max_abs_cross_track_after_reach_m": np.where(self.entered, self.max_after_entry, np.nan),
        }
