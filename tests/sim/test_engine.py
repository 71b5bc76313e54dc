import math

import numpy as np
import pytest

from fwguide.guidance import VectorFieldLaw
from fwguide.paths import LinePath, OrbitPath
from fwguide.plants import KinematicPlant
from fwguide.sim import simulate
from fwguide.sim.metrics import MetricsAccumulator


def test_metric_definitions_on_a_hand_made_sequence():
    cross = [5.0, 3.0, 0.5, -2.0, -0.5, 0.2, 0.1]
    bank = [0.0, 0.2, 0.1, -0.1, 0.0, 0.0, 0.05]
    acc = MetricsAccumulator(1, duration_s=6.0, dt_s=1.0, reach_band_m=1.0)
    for k, (y, b) in enumerate(zip(cross, bank)):
        acc.update(float(k), np.array([y]), np.array([b]), np.array([b]), last=k == len(cross) - 1)
    m = {k: float(v[0]) for k, v in acc.result().items()}
    assert m["reach_time_s"] == 4.0  # last |y| > 1 at t = 3
    assert m["overshoot_m"] == 2.0
    assert math.isclose(m["rms_cross_track_m"], math.sqrt((0.2**2 + 0.1**2) / 2))  # t ≥ 4.5
    assert math.isclose(m["max_abs_bank_deg"], math.degrees(0.2))
    assert math.isclose(m["bank_total_variation_deg"], math.degrees(0.2 + 0.1 + 0.2 + 0.1 + 0.0 + 0.05))
    assert math.isclose(m["control_effort_rad2s"], 0.04 + 0.01 + 0.01)  # left sum, last sample excluded


def test_reach_time_null_when_never_settles_and_zero_when_always_in():
    acc = MetricsAccumulator(2, duration_s=2.0, dt_s=1.0, reach_band_m=1.0)
    for k, y in enumerate([(0.5, 3.0), (0.2, 2.0), (0.1, 1.5)]):
        acc.update(float(k), np.array(y), np.zeros(2), np.zeros(2), last=k == 2)
    result = acc.result()
    assert result["reach_time_s"][0] == 0.0
    assert math.isnan(result["reach_time_s"][1])
    assert result["overshoot_m"].tolist() == [0.0, 0.0]


def test_start_on_path_takes_side_from_first_departure():
    acc = MetricsAccumulator(1, duration_s=3.0, dt_s=1.0, reach_band_m=1.0)
    for k, y in enumerate([0.0, 2.0, -1.5, 0.0]):
        acc.update(float(k), np.array([y]), np.zeros(1), np.zeros(1))
    assert acc.result()["overshoot_m"][0] == 1.5


@pytest.mark.parametrize("path", [LinePath(0.0, 0.0, 0.5), OrbitPath(0.0, 0.0, 150.0, -1)])
def test_batch_of_uavs_equals_individual_runs(path):
    plant = KinematicPlant(20.0, math.radians(30.0), roll_time_constant_s=0.3, wind_north_mps=-2.0)
    starts = [(0.0, 300.0, 0.0), (-200.0, 50.0, 2.5), (40.0, -10.0, -1.0), (0.0, 0.0, 3.0)]
    north, east, heading = (np.array(c) for c in zip(*starts))
    batch = simulate(plant, path, VectorFieldLaw(), plant.initial_state(north, east, heading), duration_s=30.0,
                     dt_s=0.01)
    for i, start in enumerate(starts):
        single = simulate(plant, path, VectorFieldLaw(), plant.initial_state(*start), duration_s=30.0, dt_s=0.01)
        for name, values in single.metrics.items():
            np.testing.assert_array_equal(batch.metrics[name][i], values[0])
        np.testing.assert_array_equal(batch.trace["north_m"][:, i], single.trace["north_m"][:, 0])


def test_decimation_keeps_metrics_and_last_sample():
    plant = KinematicPlant(20.0, math.radians(30.0))
    state = plant.initial_state(0.0, 200.0, 0.0)
    full = simulate(plant, LinePath(0.0, 0.0, 0.0), VectorFieldLaw(), state, duration_s=10.0, dt_s=0.01)
    thin = simulate(plant, LinePath(0.0, 0.0, 0.0), VectorFieldLaw(), state, duration_s=10.0, dt_s=0.01,
                    record_every=7)
    assert full.metrics.keys() == thin.metrics.keys()
    for name in full.metrics:
        np.testing.assert_array_equal(full.metrics[name], thin.metrics[name])
    assert len(full.trace.time_s) == 1001
    assert thin.trace.time_s[-1] == full.trace.time_s[-1] == pytest.approx(10.0)
    np.testing.assert_array_equal(thin.trace.time_s[:-1], full.trace.time_s[:-1:7])


def test_overshoot_side_is_not_decided_by_rounding():
    # A start on the path (y_e of ~1e-13 from rounding): the side is the first beyond 1e-6 m.
    metrics = MetricsAccumulator(2, 4.0, 1.0, 1.0)
    for k, y in enumerate([(1e-13, -1e-13), (-0.5, -0.5), (-1.0, -1.0), (0.5, 0.5)]):
        metrics.update(float(k), np.array(y), np.zeros(2), np.zeros(2))
    overshoot = metrics.result()["overshoot_m"]
    assert overshoot.tolist() == [0.5, 0.5]


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("law_name", ["smc-dubins", "l1", "npfg", "lqr"])
def test_no_uavs_fly_to_empty_results_in_both_loops(compiled, law_name):
    from fwguide.guidance import LAWS

    plant = KinematicPlant(20.0, math.radians(30.0))
    nobody = plant.initial_state(np.zeros(0), np.zeros(0), np.zeros(0))
    result = simulate(plant, OrbitPath(0.0, 0.0, 200.0, 1), LAWS[law_name](), nobody, duration_s=1.0, dt_s=0.1,
                      compiled=compiled)
    assert result.final_state.north_m.shape == (0,)
    assert all(np.shape(values) == (0,) for values in result.metrics.values())
    assert result.trace is not None and result.trace.fields["north_m"].shape == (11, 0)
