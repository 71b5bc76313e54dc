"""The fused fast path (sim/fused.py) agrees with the NumPy reference engine to rounding."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwguide.guidance.smc import DubinsSMC, LinearSMC
from fwguide.paths import LinePath, OrbitPath
from fwguide.plants import KinematicPlant
from fwguide.sim import fused, simulate


def _both(monkeypatch, plant, path, law, state, **kwargs):
    out = {}
    for flag in ("0", "1"):
        monkeypatch.setenv("FWGUIDE_FUSED", flag)
        out[flag] = simulate(plant, path, law, state, **kwargs)
    return out["0"], out["1"]


@pytest.mark.parametrize("plant, law", [
    (KinematicPlant(20.0, math.radians(30.0)), DubinsSMC()),
    (KinematicPlant(20.0, math.radians(30.0), roll_time_constant_s=0.5, wind_east_mps=4.0, wind_north_mps=-2.0),
     DubinsSMC(roll_time_constant_s=0.5, dubins_radius_m=90.0)),
    (KinematicPlant(np.linspace(15.0, 25.0, 300), math.radians(35.0), bank_rate_limit_rps=math.radians(40.0)),
     DubinsSMC(course_gain_per_s=2.0, reaching_fraction=1.0)),
], ids=["ideal", "lag-wind-tau", "rate-limit-per-uav-airspeed"])
def test_fused_steps_match_the_numpy_engine(monkeypatch, plant, law):
    assert fused.supports(plant, LinePath(0.0, 0.0, 0.3), law, None)
    rng = np.random.default_rng(4)
    # Starts everywhere, course errors up to 180°: latched turns, mirror-branch turns and decisions.
    state = plant.initial_state(rng.uniform(-500, 500, 300), rng.uniform(-500, 500, 300), rng.uniform(-np.pi, np.pi, 300))
    reference, fast = _both(monkeypatch, plant, LinePath(50.0, -20.0, 0.3), law, state, duration_s=60.0, dt_s=0.01,
                            record_every=500)
    for key, values in reference.metrics.items():
        np.testing.assert_array_equal(np.isnan(values), np.isnan(fast.metrics[key]), err_msg=key)
        np.testing.assert_allclose(fast.metrics[key], values, rtol=1e-9, atol=1e-8, equal_nan=True, err_msg=key)
    np.testing.assert_allclose(fast.final_state.north_m, reference.final_state.north_m, atol=1e-8)
    np.testing.assert_allclose(fast.final_state.heading_rad, reference.final_state.heading_rad, atol=1e-10)
    # Recorded samples come from the NumPy steps in between the fused stretches.
    for name in ("north_m", "bank_cmd_rad", "cross_track_m"):
        np.testing.assert_allclose(fast.trace[name], reference.trace[name], atol=1e-8, err_msg=name)


def test_what_the_fused_path_does_not_cover_stays_on_numpy():
    plant = KinematicPlant(20.0, math.radians(30.0))
    assert not fused.supports(plant, OrbitPath(0.0, 0.0, 200.0, 1), DubinsSMC(), None)
    assert not fused.supports(plant, LinePath(0.0, 0.0, 0.0), LinearSMC(), None)
    assert not fused.supports(plant, LinePath(0.0, 0.0, 0.0), DubinsSMC(course_gain_per_s=np.array([1.0, 2.0])), None)
