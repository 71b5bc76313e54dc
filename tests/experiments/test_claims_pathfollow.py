"""THESIS §5 claims C1–C4 as tests that can fail, on the kinematic plant with every law's defaults
(the start grids are the ones `fwguide reproduce` judges the claims on, experiments/claims_pathfollow)."""

import functools
import math

import numpy as np
import pytest

from fwguide.experiments.thesis.claims_pathfollow import line_starts, orbit_starts, verdict_c2, verdict_c4
from fwguide.guidance import LAWS, DubinsSMC
from fwguide.paths import LinePath, OrbitPath
from fwguide.plants import KinematicPlant
from fwguide.sim import simulate
from fwguide.sim.limit import limit_metrics

SMC = ["smc-linear", "smc-mixed", "smc-arctan", "smc-dubins"]
V, BANK = 20.0, math.radians(30.0)
R_MIN = V**2 / (9.80665 * math.tan(BANK))


def line_grid(plant):
    state = line_starts(plant)
    return state.east_m, state.heading_rad, state


@pytest.mark.parametrize("name", SMC)
@pytest.mark.parametrize("path", [LinePath(0.0, 0.0, 0.0), OrbitPath(0.0, 0.0, 200.0, 1), OrbitPath(0.0, 0.0, 200.0, -1)],
                         ids=["line", "orbit-cw", "orbit-ccw"])
def test_c1_every_surface_converges(name, path):
    plant = KinematicPlant(V, BANK)
    if isinstance(path, LinePath):
        _, _, state = line_grid(plant)
    else:
        state = orbit_starts(plant)  # centre, inside, near, outside, far
    result = simulate(plant, path, LAWS[name](), state, duration_s=100.0, dt_s=0.01, record=False)
    assert np.all(np.isfinite(result.metrics["reach_time_s"])), name
    assert np.max(result.metrics["rms_cross_track_m"]) < 0.05


@functools.lru_cache(maxsize=None)
def reach_times(name):
    plant = KinematicPlant(V, BANK)
    y, chi, state = line_grid(plant)
    result = simulate(plant, LinePath(0.0, 0.0, 0.0), LAWS[name](), state, duration_s=90.0, dt_s=0.01, record=False)
    assert np.all(np.isfinite(result.metrics["reach_time_s"])), name
    return y, chi, result.metrics["reach_time_s"]


def test_c2_arctan_reaches_faster_than_linear():
    _, _, arctan = reach_times("smc-arctan")
    _, _, linear = reach_times("smc-linear")
    assert np.median(arctan) < np.median(linear)
    assert np.mean(arctan <= linear + 0.05) > 0.9  # faster (or equal) from nearly every start


def test_c2_and_c4_verdicts_follow_from_the_evidence():
    c2 = verdict_c2()
    assert c2["verdict"] == "confirmed"
    assert c2["evidence"]["median_reach_s"]["smc-arctan"] < c2["evidence"]["median_reach_s"]["smc-linear"]
    c4 = verdict_c4()
    assert c4["verdict"] == "confirmed" and c4["evidence"]["worst_relative_error"] < 0.02


def test_c3_dubins_fastest_of_the_sliding_modes_and_rank_among_all():
    medians = {name: float(np.median(reach_times(name)[2])) for name in LAWS}
    smc_rank = sorted(SMC, key=medians.get)
    assert smc_rank[0] == "smc-dubins", medians
    overall = sorted(medians, key=medians.get)
    # measured rank among all eleven laws: first (benchmarks/pathfollow.py reports the table)
    assert overall.index("smc-dubins") == 0, overall


@pytest.mark.parametrize("epsilon", [1.0, 2.0])
def test_c4_reach_time_from_the_dubins_surface(epsilon):
    r = R_MIN / 0.9
    plant = KinematicPlant(V, BANK)
    y = np.array([5.0, 20.0, 45.0, 70.0, -5.0, -20.0, -45.0, -70.0])
    chi0 = -np.sign(y) * np.arccos(1.0 - np.abs(y) / r)  # points on the surface s = 0
    state = plant.initial_state(0.0 * y, y, chi0)
    result = simulate(plant, LinePath(0.0, 0.0, 0.0), DubinsSMC(), state, duration_s=8.0, dt_s=0.001,
                      reach_band_m=epsilon, record=False)
    predicted = r * (np.arccos(1.0 - np.abs(y) / r) - math.acos(1.0 - epsilon / r)) / V
    np.testing.assert_array_less(np.abs(result.metrics["reach_time_s"] - predicted), 0.02 * predicted + 0.002)


def test_dubins_meets_the_time_optimal_limit_on_a_grid():
    plant = KinematicPlant(V, BANK)
    y0 = np.repeat([10.0, 100.0, 500.0], 6)
    chi0 = np.tile(np.radians([-150.0, -60.0, 0.0, 60.0, 150.0, 180.0]), 3)
    state = plant.initial_state(0.0 * y0, y0, chi0)
    result = simulate(plant, LinePath(0.0, 0.0, 0.0), DubinsSMC(), state, duration_s=80.0, dt_s=0.01, record=False)
    limit = limit_metrics(y0, chi0, result.metrics["reach_time_s"], speed_mps=V, bank_limit_rad=BANK, reach_band_m=1.0)
    ratio = limit["reach_ratio"]
    assert np.all(ratio >= 0.999)  # nothing beats the time-optimal path (checks the solver too)
    assert np.median(ratio) <= 1.05 and np.max(ratio) <= 1.15
    assert np.all(result.metrics["overshoot_m"] <= limit["optimal_overshoot_m"] + 0.5)


def test_inner_loop_tau_reaches_the_laws_that_model_it():
    from fwguide.guidance import make_law

    assert make_law("smc-dubins", roll_time_constant_s=0.5).roll_time_constant_s == 0.5
    assert make_law("npfg", roll_time_constant_s=0.5).roll_time_constant_s == 0.5
    assert make_law("smc-dubins", {"roll_time_constant_s": 0.1}, roll_time_constant_s=0.5).roll_time_constant_s == 0.1
    assert not hasattr(make_law("vector-field", roll_time_constant_s=0.5), "roll_time_constant_s")


@pytest.mark.parametrize("name", SMC)
def test_sliding_modes_settle_with_a_lagged_inner_loop(name):
    from fwguide.guidance import make_law

    plant = KinematicPlant(V, BANK, roll_time_constant_s=0.5)
    _, _, state = line_grid(plant)
    result = simulate(plant, LinePath(0.0, 0.0, 0.0), make_law(name, roll_time_constant_s=0.5), state,
                      duration_s=120.0, dt_s=0.01, record=False)
    assert np.all(np.isfinite(result.metrics["reach_time_s"]))
    assert np.max(result.metrics["rms_cross_track_m"]) < 0.1
