"""The time-optimal limit of a line capture as run metrics: `dubins_optimal_time_s` (when the
time-optimal path with turn radius r_min last enters the reach band), `optimal_overshoot_m`
(that path's own overshoot), `optimal_bank_total_variation_deg` (its bang-bang bank's Σ|Δφ|) and
`reach_ratio` = reach_time_s / dubins_optimal_time_s. Defined for line paths in still air only;
null (NaN) elsewhere, and the ratio is null where either time is null or the optimal time is 0.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike

from fwguide.frames import min_turn_radius
from fwguide.paths.dubins import reach_in_band, time_optimal_capture

LIMIT_METRICS = ("dubins_optimal_time_s", "optimal_overshoot_m", "optimal_bank_total_variation_deg", "reach_ratio")


@functools.lru_cache(maxsize=4096)
def _optimal(y0: float, chi0: float, speed: float, radius: float, band: float,
             bank_limit: float) -> tuple[float, float, float]:
    capture = time_optimal_capture(y0, chi0, speed, radius)
    reach, overshoot = reach_in_band(capture, band)
    return reach, overshoot, math.degrees(capture.bank_total_variation(bank_limit))


def limit_metrics(cross_track_m: ArrayLike, course_error_rad: ArrayLike, reach_time_s: ArrayLike, *, speed_mps: float,
                  bank_limit_rad: float, reach_band_m: float, gravity_mps2: float = 9.80665,
                  applicable: bool = True) -> dict[str, np.ndarray]:
    """Limit metrics for N UAVs from their starting path errors and their reach times (N,)."""
    y0 = np.atleast_1d(np.asarray(cross_track_m, dtype=float))
    chi0 = np.atleast_1d(np.asarray(course_error_rad, dtype=float))
    reach = np.atleast_1d(np.asarray(reach_time_s, dtype=float))
    out = {name: np.full(y0.shape, np.nan) for name in LIMIT_METRICS}
    if not applicable:
        return out
    radius = float(min_turn_radius(speed_mps, bank_limit_rad, gravity_mps2))
    for i, (y, chi) in enumerate(zip(y0, chi0)):
        optimal, overshoot, variation = _optimal(round(float(y), 9), round(float(chi), 12), float(speed_mps), radius,
                                                 float(reach_band_m), float(bank_limit_rad))
        out["dubins_optimal_time_s"][i] = optimal
        out["optimal_overshoot_m"][i] = overshoot
        out["optimal_bank_total_variation_deg"][i] = variation
        if optimal > 0.0 and np.isfinite(reach[i]):
            out["reach_ratio"][i] = reach[i] / optimal
    return out
