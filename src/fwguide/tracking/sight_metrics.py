"""What the camera saw during a tracking run: in-view fractions and reacquisition after occlusions.

- target_in_view_fraction: share of steps with the target in the image (NaN without a camera);
- target_in_view_fraction_after_capture: the same from the capture time on, leaving out the steps
  while the target is hidden (`[target] hidden_intervals_s`); NaN without capture;
- reacquisition_time_s: the longest, over the occlusions that end within the run, of the time from
  the end of the occlusion to the first fix whose estimate is within `REACQUIRED_WITHIN_M` of the
  truth; NaN without occlusions, and NaN with `reacquisitions_missed` counting the occlusions after
  which no such fix came before the run ended.
"""

from __future__ import annotations

import numpy as np

from fwguide.compiled import column, njit

REACQUIRED_WITHIN_M = 10.0
"""A fix counts as reacquiring when the filtered estimate is this close to the truth."""


@njit
def reacquired_at(fixed: bool, estimate_error_m: float) -> bool:
    """Whether a step reacquires the target: a fix with the estimate within REACQUIRED_WITHIN_M."""
    return fixed and estimate_error_m <= REACQUIRED_WITHIN_M


@njit
def _reacquired(fixed: np.ndarray, estimate_error_m: np.ndarray, out: np.ndarray) -> None:
    for i in range(out.size):
        out[i] = reacquired_at(fixed[i], estimate_error_m[i])


class SightMeter:
    """Per-step record of the camera's view for N UAVs; `metrics` once the capture time is known."""

    def __init__(self, steps: int, count: int, dt_s: float, hidden_intervals_s: tuple[tuple[float, float], ...]):
        self.dt_s = dt_s
        self.visible = np.zeros((steps + 1, count), dtype=bool)
        self.reacquired = np.zeros((steps + 1, count), dtype=bool)
        self.hidden = np.zeros(steps + 1, dtype=bool)
        self.intervals = hidden_intervals_s  # merged (CameraInTheLoop merges them)

    def update(self, step: int, visible: np.ndarray, fixed: np.ndarray, hidden: bool, estimate_error_m: np.ndarray) -> None:
        self.visible[step] = visible
        count = self.reacquired.shape[1]
        _reacquired(column(fixed, count, bool), column(estimate_error_m, count), self.reacquired[step])
        self.hidden[step] = hidden

    def metrics(self, capture_time_s: np.ndarray) -> dict[str, np.ndarray]:
        steps, count = self.visible.shape
        times = np.arange(steps) * self.dt_s
        after = (times[:, None] >= capture_time_s[None, :]) & ~self.hidden[:, None]  # NaN capture: all False
        counted = after.sum(axis=0)
        in_view_after = np.where(counted > 0, (self.visible & after).sum(axis=0) / np.maximum(counted, 1), np.nan)
        ends = np.array([end for _, end in self.intervals if end <= times[-1]], dtype=float)
        if ends.size:
            # For every step, the first step from it on with a reacquiring fix (steps: none).
            index = np.where(self.reacquired, np.arange(steps)[:, None], steps)
            following = np.minimum.accumulate(index[::-1], axis=0)[::-1]
            first = following[np.searchsorted(times, ends - 1e-9 * self.dt_s)]  # (M, N)
            found = first < steps
            delay = np.where(found, times[np.minimum(first, steps - 1)] - ends[:, None], np.nan)
            missed = (~found).sum(axis=0).astype(float)
            worst = np.where(found, delay, -np.inf).max(axis=0)
            reacquisition = np.where(missed == 0, worst, np.nan)
        else:
            missed = np.full(count, np.nan)
            reacquisition = np.full(count, np.nan)
        return {
            "target_in_view_fraction": self.visible.mean(axis=0),
            "target_in_view_fraction_after_capture": in_view_after,
            "reacquisition_time_s": reacquisition,
            "reacquisitions_missed": missed,
        }
