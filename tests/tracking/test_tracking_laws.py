"""Every law in every tracking mode: tracking is a path provider of the one engine, so any
`[guidance] law` flies loiter and convoy (docs/tracking.md, "Every law in every mode").

Floors: the feedback laws hold a feasible loiter (ρ = 0.3, R_d = 2.2·r) within 2 % mean and 5 %
max distance deviation once captured, and fly convoy within 5 % mean; carrot and plos keep the
steady offset their geometry predicts (`tracking.steady_offset`, derived in
docs/laws/geometric.md) within 20 %, nlgl on a fixed circle.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwguide.frames import min_turn_radius
from fwguide.guidance import make_law
from fwguide.plants import KinematicPlant
from fwguide.scenario import scenario_from_mapping
from fwguide.sim.tracking import simulate_tracking
from fwguide.targets import ConstantVelocityTargets
from fwguide.tracking.loiter import relative_period_s
from fwguide.tracking.modes import TrackingController
from fwguide.tracking.steady_offset import predicted_loiter_offset_m

AIRSPEED_MPS = 20.0
BANK_LIMIT_RAD = math.radians(30.0)
TURN_RADIUS_M = float(min_turn_radius(AIRSPEED_MPS, BANK_LIMIT_RAD))
FEEDBACK_LAWS = ("smc-linear", "smc-mixed", "smc-arctan", "smc-dubins", "vector-field", "lqr", "l1", "npfg")
CONVOY_CELLS = ((0.3, 1.6), (0.5, 1.6), (0.7, 1.4))
"""(ρ, R_d/r) where loiter is infeasible: the thesis's weave (0.3 and 0.5 at 1.6·r) and the
gap-regulated one (0.7 at 1.4·r)."""


def _law(name: str):
    return make_law(name, {"dubins_radius_m": TURN_RADIUS_M} if name == "smc-dubins" else {})


def _starts(standoff_m: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`count` starts 3·R_d from the target on a ring of bearings, alternately towards and away."""
    bearing = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False) + 0.3
    north, east = 3.0 * standoff_m * np.cos(bearing), 3.0 * standoff_m * np.sin(bearing)
    heading = np.arctan2(-east, -north) + np.where(np.arange(count) % 2 == 1, math.pi, 0.0)
    return north, east, heading


def _fly(mode: str, law_name: str, ratios: np.ndarray, standoffs_over_r: np.ndarray, duration_s: float,
         wind_east_mps: np.ndarray | float = 0.0) -> dict[str, np.ndarray]:
    count = ratios.size
    standoff = standoffs_over_r * TURN_RADIUS_M
    plant = KinematicPlant(AIRSPEED_MPS, BANK_LIMIT_RAD, wind_east_mps=wind_east_mps)
    target = ConstantVelocityTargets(np.zeros(count), np.zeros(count), ratios * AIRSPEED_MPS, np.zeros(count))
    controller = TrackingController(mode, standoff, TURN_RADIUS_M, AIRSPEED_MPS)
    north, east, heading = _starts(standoff, count)
    result = simulate_tracking(plant, _law(law_name), controller, target, plant.initial_state(north, east, heading),
                               duration_s=duration_s, dt_s=0.05, record_every=200)
    return result.metrics


@pytest.mark.parametrize("law", FEEDBACK_LAWS)
def test_feedback_laws_hold_a_feasible_loiter(law):
    # Half the starts in a 4 m/s crosswind (ρ through the air 0.36: still feasible at 2.2·r).
    count = 8
    ratios = np.full(count, 0.3)
    wind = np.where(np.arange(count) < count // 2, 0.0, 4.0)
    duration = 8.0 * relative_period_s(0.3, 2.2 * TURN_RADIUS_M, AIRSPEED_MPS)  # the settled half: 4 revolutions
    m = _fly("loiter", law, ratios, np.full(count, 2.2), duration, wind)
    assert np.all(m["capture_time_s"] < 0.5 * duration), m["capture_time_s"]
    assert np.max(np.abs(m["mean_distance_error_fraction"])) <= 0.02, m["mean_distance_error_fraction"]
    assert np.max(m["max_distance_deviation_fraction"]) <= 0.05, m["max_distance_deviation_fraction"]


@pytest.mark.parametrize("law", FEEDBACK_LAWS)
def test_feedback_laws_fly_convoy(law):
    per_cell = 4
    ratios = np.repeat([c[0] for c in CONVOY_CELLS], per_cell)
    over = np.repeat([c[1] for c in CONVOY_CELLS], per_cell)
    duration = 400.0
    m = _fly("convoy", law, ratios, over, duration)
    assert np.all(m["capture_time_s"] < 0.5 * duration), m["capture_time_s"]
    assert np.max(np.abs(m["mean_distance_error_fraction"])) <= 0.05, m["mean_distance_error_fraction"]


@pytest.mark.parametrize(("law", "ratio"), [("carrot", 0.0), ("carrot", 0.3), ("plos", 0.0), ("plos", 0.3),
                                            ("nlgl", 0.0)])
def test_geometric_laws_keep_their_predicted_offset(law, ratio):
    count = 4
    standoff = 2.2 * TURN_RADIUS_M
    duration = 8.0 * relative_period_s(ratio, standoff, AIRSPEED_MPS)  # whole revolutions in the settled half
    m = _fly("loiter", law, np.full(count, ratio), np.full(count, 2.2), duration)
    flown = m["mean_distance_m"] - standoff
    predicted = predicted_loiter_offset_m(make_law(law), standoff, AIRSPEED_MPS, ratio)
    if law == "nlgl":  # its L₁ point lies on the circle: the formula's offset is 0
        assert abs(predicted) < 1e-6 * standoff
        assert np.max(np.abs(flown)) <= 1e-3 * standoff, flown
    else:
        assert predicted < -0.05 * standoff  # inside the circle, by metres
        assert np.max(np.abs(flown - predicted)) <= 0.2 * abs(predicted), (flown, predicted)


def test_steady_offset_refuses_other_laws_and_bad_ratios():
    with pytest.raises(ValueError, match="carrot, nlgl and plos"):
        predicted_loiter_offset_m(make_law("l1"), 150.0, 20.0)
    with pytest.raises(ValueError, match="0 ≤ ρ < 1"):
        predicted_loiter_offset_m(make_law("carrot"), 150.0, 20.0, 1.2)


def _tracking_scenario(**guidance):
    data = {
        "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": -300.0, "east_m": 0.0, "heading_deg": 0.0},
        "target": {"motion": "constant-velocity", "speed_mps": 6.0},
        "tracking": {"mode": "loiter", "standoff_m": 160.0},
        "simulation": {"duration_s": 150.0, "dt_s": 0.05},
    }
    if guidance:
        data["guidance"] = guidance
    return scenario_from_mapping(data)


def test_a_tracking_scenario_takes_any_law_and_its_navigation():
    from fwguide.experiments.runs.track import fly_tracking

    flown = {}
    for law in ("smc-dubins", "l1", "carrot"):
        run = fly_tracking(_tracking_scenario(law=law))
        assert run.metrics["law"] == law
        flown[law] = run.metrics["mean_distance_m"]
    assert len(set(flown.values())) == 3  # three laws, three flights
    noisy = _tracking_scenario(law="l1")
    noisy = noisy.model_copy(update={"navigation": noisy.navigation.model_copy(update={"position_sigma_m": 3.0})})
    with_noise = fly_tracking(noisy).metrics
    assert with_noise["mean_distance_m"] != flown["l1"]  # the law flies on the navigation solution
    assert abs(with_noise["mean_distance_error_fraction"]) < 0.05


def test_only_a_moving_circle_has_a_moving_path_rate():
    from fwguide.paths import OrbitPath
    from fwguide.messages import TargetState
    from fwguide.tracking.loiter import LoiterGeometry

    rng = np.random.default_rng(4)
    north, east = rng.uniform(-400, 400, 64), rng.uniform(-400, 400, 64)
    v_n, v_e = rng.uniform(-20, 20, 64), rng.uniform(-20, 20, 64)
    assert OrbitPath(0.0, 0.0, 150.0).errors(north, east, v_n, v_e).moving_path_rate_rps == 0.0
    still = TargetState(np.zeros(64), np.zeros(64), np.zeros(64), np.zeros(64), np.zeros(64))
    fixed = LoiterGeometry(150.0).errors(north, east, v_n, v_e, still, 20.0)
    assert np.max(np.abs(fixed.moving_path_rate_rps)) < 1e-6  # central differences of the field's course
    moving = TargetState(np.zeros(64), np.zeros(64), np.full(64, 6.0), np.zeros(64), np.zeros(64))
    assert np.max(np.abs(LoiterGeometry(150.0).errors(north, east, v_n, v_e, moving, 20.0).moving_path_rate_rps)) > 1e-3


def test_a_tracking_batch_of_different_pattern_radii_is_refused():
    from fwguide.build import build_batch

    base = _tracking_scenario(law="smc-dubins", dubins_radius_m=80.0)
    other = _tracking_scenario(law="smc-dubins", dubins_radius_m=120.0)
    with pytest.raises(TypeError, match="pattern turn radius"):
        build_batch([base, other])
    assert build_batch([base, _tracking_scenario(law="smc-dubins", dubins_radius_m=80.0)]).initial_state.count == 2


def test_the_dubins_law_flies_the_patterns_radius_with_or_without_guidance():
    from fwguide.build import build_setup

    bare, named = build_setup(_tracking_scenario()), build_setup(_tracking_scenario(law="smc-dubins"))
    assert bare.tracking is not None and named.tracking is not None
    assert bare.law == named.law and named.law.dubins_radius_m == named.tracking.controller.turn_radius_m
    wide = build_setup(_tracking_scenario(law="smc-dubins", dubins_radius_m=100.0))
    assert wide.law.dubins_radius_m == wide.tracking.controller.turn_radius_m == 100.0


@pytest.mark.parametrize("law", ["l1", "npfg"])
def test_a_law_of_ours_tracks_on_jsbsim(law):
    from fwguide.experiments.runs.track import fly_tracking

    scenario = scenario_from_mapping({
        "simulation": {"duration_s": 90.0, "dt_s": 1.0 / 120.0},
        "plant": {"type": "jsbsim", "aircraft": "J3Cub", "guidance_rate_hz": 20.0},
        "uav": {"airspeed_mps": 30.0, "bank_limit_deg": 30.0, "north_m": -500.0, "east_m": 0.0, "heading_deg": 0.0,
                "altitude_m": 300.0},
        "target": {"motion": "constant-velocity", "speed_mps": 6.0},
        "tracking": {"mode": "loiter", "standoff_m": 350.0},  # ρ 0.2, R_d 2.2·r_min: feasible
        "guidance": {"law": law}})
    metrics = fly_tracking(scenario).metrics
    assert metrics["plant"] == "jsbsim/J3Cub" and metrics["law"] == law
    assert metrics["capture_time_s"] < 45.0
    assert abs(metrics["mean_distance_error_fraction"]) < 0.02 and metrics["max_distance_deviation_fraction"] < 0.05
