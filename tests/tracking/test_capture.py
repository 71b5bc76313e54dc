"""Tracking capture (issue 13): the capture-time lower bound, the capture metrics, capture from a
grid of starts in every mode, the guard, wind, and singular geometry."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwguide.experiments.thesis.capture_grid import cells_for, fly_mode, geometric_minimum_undershoot, grid_starts
from fwguide.experiments.thesis.reference_tracking import AIRSPEED_MPS, BANK_LIMIT_RAD, reference_radius_m
from fwguide.guidance.smc import DubinsSMC
from fwguide.plants import KinematicPlant
from fwguide.tracking.capture_metrics import CaptureMeter
from fwguide.sim.tracking import simulate_tracking
from fwguide.targets import ConstantVelocityTargets
from fwguide.tracking.capture import capture_band_fraction, capture_time_bound_s
from fwguide.tracking.convoy_state import FALL_BACK, JOIN, REGULATED, WEAVE
from fwguide.tracking.modes import TrackingController

from conftest import finite

V, R = AIRSPEED_MPS, reference_radius_m()


def test_band_is_the_allowed_error_or_one_and_a_half_predicted_deviations():
    assert capture_band_fraction(0.2, 0.05) == pytest.approx(0.2)
    assert capture_band_fraction(0.2, 0.3) == pytest.approx(0.45)


def test_bound_of_a_straight_chase_and_of_a_chase_that_must_turn_round_first():
    # 500 m behind a target at 16 m/s, heading after it: closing at v_a − v_t to the band's edge.
    standoff, band = 100.0, 0.2
    edge = standoff * (1 + band)
    assert capture_time_bound_s(-500.0, 0.0, 0.0, 16.0, 0.0, V, R, standoff, band) == pytest.approx((500 - edge) / 4.0)
    # Heading away: a half turn first, which advances nothing and costs π·r of flying:
    # v_a·t − π·r = 500 + 16·t − edge.
    expected = (500 - edge + math.pi * R) / (V - 16.0)
    assert capture_time_bound_s(-500.0, 0.0, math.pi, 16.0, 0.0, V, R, standoff, band) == pytest.approx(expected)
    # Inside the band: nothing to do; outrun through the air: never.
    assert capture_time_bound_s(-100.0, 0.0, 0.0, 16.0, 0.0, V, R, standoff, band) == 0.0
    assert capture_time_bound_s(-500.0, 0.0, 0.0, 16.0, 0.0, V, R, standoff, band, wind_north_mps=-5.0) == math.inf
    # Convoy: a UAV alongside but ahead must at least let the target reach it.
    ahead = capture_time_bound_s(60.0, 80.0, 0.0, 16.0, 0.0, V, R, standoff, band, convoy=True)
    assert ahead > capture_time_bound_s(60.0, 80.0, 0.0, 16.0, 0.0, V, R, standoff, band) == 0.0


def _first_capture_entry(north, east, heading, bank_plan, target_speed, wind, standoff, band, convoy, dt=0.05):
    """First time any bank history enters the capture condition (an upper bound's witness)."""
    plant = KinematicPlant(V, BANK_LIMIT_RAD, wind_north_mps=wind[0], wind_east_mps=wind[1])
    state = plant.initial_state(np.array([north]), np.array([east]), np.array([heading]))
    low, high = standoff * (1 - band), standoff * (1 + band)
    steps_per_segment = int(round(10.0 / dt))
    t = 0.0
    for bank in bank_plan:
        for _ in range(steps_per_segment):
            target_n = target_speed * t
            d_n, d_e = state.north_m[0] - target_n, state.east_m[0]
            distance = math.hypot(d_n, d_e)
            ahead = d_n * (target_speed - wind[0]) - d_e * wind[1] > 0.0
            if low <= distance <= high and not (convoy and ahead):
                return t
            state = plant.step(state, np.array([bank]), dt)
            t += dt
    return math.inf


@settings(max_examples=40, deadline=None)
@given(distance=st.floats(0.3, 6.0), bearing=st.floats(-math.pi, math.pi), heading=st.floats(-math.pi, math.pi),
       ratio=st.floats(0.2, 0.85), convoy=st.booleans(), wind=st.sampled_from([(0.0, 0.0), (0.0, 4.0), (-4.0, 0.0)]),
       plan=st.lists(st.sampled_from([-1.0, -0.5, 0.0, 0.5, 1.0]), min_size=6, max_size=6))
def test_no_bank_history_beats_the_bound(distance, bearing, heading, ratio, convoy, wind, plan):
    """The bound is a lower bound: no flown trajectory enters the capture band before it."""
    standoff, band = 1.5 * R, 0.2
    north, east = distance * standoff * math.cos(bearing), distance * standoff * math.sin(bearing)
    if math.hypot(ratio * V - wind[0], -wind[1]) >= 0.95 * V:
        return
    bound = capture_time_bound_s(north, east, heading, ratio * V, 0.0, V, R, standoff, band,
                                 wind_north_mps=wind[0], wind_east_mps=wind[1], convoy=convoy)
    entry = _first_capture_entry(north, east, heading, [b * BANK_LIMIT_RAD for b in plan], ratio * V, wind, standoff,
                                 band, convoy)
    assert entry >= bound - 0.05 - 1e-9  # one step of the discrete check


def test_capture_meter_on_a_known_distance_history():
    period, standoff = 10.0, 100.0
    meter = CaptureMeter(standoff, np.array([0.2, 0.2]), np.array([period, period]), np.array([False, True]),
                         np.array([300.0, 300.0]))
    times = np.arange(0.0, 60.0, 0.5)
    for t in times:
        # far until 10 s, a dip to 70 m at 12 s, in band 15–21 s, out at 21.5 s, in band from 25 s
        # (250 m, beyond 2·R_d, at 50 s for one sample); UAV 1 is ahead until 30 s.
        d = 300.0 if t < 10 else (70.0 if t == 12.0 else (150.0 if 21 < t < 25 else (250.0 if t == 50.0 else 100.0)))
        if 10 <= t < 15 and t != 12.0:
            d = 130.0
        meter.update(t, np.array([d, d]), np.array([False, t < 30.0]))
    m = meter.metrics()
    assert m["capture_time_s"][0] == 25.0  # 15–21 s is shorter than a period
    assert m["capture_time_s"][1] == 30.0  # not before it stops being ahead
    assert m["capture_undershoot_fraction"][0] == pytest.approx(0.3)  # (min(R_d, 300) − 70)/R_d
    after = np.sum(times >= 25.0)
    assert m["lost_time_fraction"][0] == pytest.approx(1.0 / after)  # the one 250 m sample
    mean = (250.0 + 100.0 * (after - 1)) / after
    assert m["mean_distance_error_fraction_after_capture"][0] == pytest.approx((mean - standoff) / standoff)
    assert m["max_distance_deviation_fraction_after_capture"][0] == pytest.approx((250.0 - mean) / standoff)


def test_capture_meter_reports_time_beyond_twice_the_standoff_after_capture():
    meter = CaptureMeter(100.0, np.array([1.5]), np.array([5.0]), np.array([False]), np.array([100.0]))
    for t in np.arange(0.0, 20.0, 1.0):
        meter.update(t, np.array([230.0 if t >= 10 else 100.0]), np.array([False]))
    m = meter.metrics()
    assert m["capture_time_s"][0] == 0.0 and m["lost_time_fraction"][0] == pytest.approx(0.5)
    never = CaptureMeter(100.0, np.array([0.2]), np.array([5.0]), np.array([False]), np.array([500.0]))
    for t in range(20):
        never.update(float(t), np.array([500.0 - t]), np.array([False]))
    n = never.metrics()
    assert math.isnan(n["capture_time_s"][0]) and math.isnan(n["lost_time_fraction"][0])
    assert n["capture_undershoot_fraction"][0] == 0.0


@pytest.fixture(scope="module")
def reduced_grid():
    """A reduced capture grid for CI: 1.5 and 4·R_d × 8 bearings × towards/away (32 starts) from
    convoy cells in still air and crosswind, a loiter cell and auto, runs of bound + 300 s."""
    starts = grid_starts((1.5, 4.0), range(0, 360, 45))
    convoy, _ = cells_for((0.7,), (2.0,), ("still", "across"), ("convoy",))
    loiter, _ = cells_for((0.3,), (2.0,), ("still",), ("loiter",))
    auto, _ = cells_for((0.55,), (1.4,), ("still",), ("auto",))
    return [run for cells in (convoy, loiter, auto) for run in fly_mode(cells, starts, extra_s=300.0)]


def test_every_mode_captures_and_holds_from_the_reduced_grid(reduced_grid):
    assert len(reduced_grid) >= 40
    not_held = [(r["mode"], r["wind"], r["start_distance_over_rd"], r["start_bearing_deg"], r["heading"])
                for r in reduced_grid if not r["held"]]
    assert not not_held
    for r in reduced_grid:
        assert r["capture_time_s"] >= r["capture_time_bound_s"] - 1e-9
        assert r["lost_time_fraction"] == 0.0
        assert abs(r["mean_distance_error_fraction_after_capture"]) <= 0.03


@pytest.fixture(scope="module")
def reduced_grid_with_range():
    """The reduced grid with Table 1's airspeed range (70–100 % of cruise, τ_v = 2 s): loiter at
    ρ = 0.55, R_d = 2·r, feasible only with the range (R_d ≥ (v_min + |u|)²/(g·tan φ_max) = 1.56·r,
    against r(1 + ρ)² = 2.40·r at constant airspeed), convoy in crosswind, auto."""
    from fwguide.experiments.thesis.table1 import AIRSPEED_RANGE_FRACTION

    starts = grid_starts((1.5, 4.0), range(0, 360, 45))
    flight = {"airspeed_range_fraction": AIRSPEED_RANGE_FRACTION, "airspeed_time_constant_s": 2.0}
    loiter, _ = cells_for((0.55,), (2.0,), ("still",), ("loiter",), airspeed_range_fraction=AIRSPEED_RANGE_FRACTION)
    assert loiter and not cells_for((0.55,), (2.0,), ("still",), ("loiter",))[0]
    convoy, _ = cells_for((0.7,), (2.0,), ("across",), ("convoy",), airspeed_range_fraction=AIRSPEED_RANGE_FRACTION)
    auto, _ = cells_for((0.55,), (1.4,), ("still",), ("auto",), airspeed_range_fraction=AIRSPEED_RANGE_FRACTION)
    return [run for cells in (loiter, convoy, auto) for run in fly_mode(cells, starts, extra_s=300.0, **flight)]


def test_the_reduced_grid_with_an_airspeed_range_is_held(reduced_grid_with_range):
    runs = reduced_grid_with_range
    assert len(runs) == 96
    assert [(r["mode"], r["start_distance_over_rd"], r["start_bearing_deg"], r["heading"]) for r in runs
            if not r["held"]] == []
    for r in runs:
        assert r["capture_time_s"] >= r["capture_time_bound_s"] - 1e-9
        assert abs(r["mean_distance_error_fraction_after_capture"]) <= 0.03
    # Auto at (0.55, 1.4): loiter needs (14 + 11)²/(g·tan 30°) = 110 m > R_d = 99 m even at v_min, so
    # it convoys; 0.55 < 0.7 of cruise: at v_min the convoy ratio is 11/14 = 0.79.
    assert {r["auto_choice"] for r in runs if r["mode"] == "auto"} == {"convoy"}


def test_undershoot_from_the_reduced_grid(reduced_grid):
    far = [r["capture_undershoot_fraction"] for r in reduced_grid if r["start_distance_over_rd"] >= 4.0]
    assert max(far) <= 0.15
    near = [r["capture_undershoot_fraction"] - r["geometric_minimum_undershoot"] for r in reduced_grid
            if r["start_distance_over_rd"] < 4.0]
    assert max(near) <= 0.15


def test_geometric_minimum_undershoot_is_zero_when_escaping_is_easy_and_positive_head_on():
    standoff = 1.4 * R
    # 1.5·R_d beside, heading away from the target: no need to come nearer.
    beside = geometric_minimum_undershoot(np.array([0.0]), np.array([1.5 * standoff]), np.array([math.pi / 2]),
                                          np.array([16.0]), np.array([0.0]), np.array([0.0]), np.array([0.0]),
                                          np.array([standoff]), R)
    # 1.5·R_d straight ahead, heading at the target closing at 36 m/s: it must come nearer than R_d.
    head_on = geometric_minimum_undershoot(np.array([1.5 * standoff]), np.array([0.0]), np.array([math.pi]),
                                           np.array([16.0]), np.array([0.0]), np.array([0.0]), np.array([0.0]),
                                           np.array([standoff]), R)
    assert beside[0] == 0.0 and head_on[0] > 0.2


def _convoy_run(north, east, heading, ratio=0.75, standoff_over_r=1.5, wind=(0.0, 0.0), duration=600.0,
                pattern="regulated"):
    plant = KinematicPlant(V, BANK_LIMIT_RAD, wind_north_mps=wind[0], wind_east_mps=wind[1])
    count = len(north)
    target = ConstantVelocityTargets(np.zeros(count), np.zeros(count), np.full(count, ratio * V), np.zeros(count))
    controller = TrackingController("convoy", standoff_over_r * R, R, V, convoy_pattern=pattern)
    return simulate_tracking(plant, DubinsSMC(dubins_radius_m=R), controller, target,
                             plant.initial_state(np.asarray(north, float), np.asarray(east, float),
                                                 np.asarray(heading, float)), duration_s=duration, dt_s=0.05,
                             record_every=20)


@pytest.mark.parametrize("pattern, weave", [("regulated", REGULATED), ("thesis", WEAVE)])
def test_convoy_captures_from_far_ahead_behind_and_beside_as_documented(pattern, weave):
    """The phases a UAV goes through: ahead → falls back round the target, then joins; far behind
    → joins and catches up; then the weave (the regulated one by default, which fits at ρ = 0.75,
    R_d = 1.5·r). The issue's measured failures (ahead and ≥ 4·R_d) hold."""
    standoff = 1.5 * R
    north = np.array([8 * standoff, -8 * standoff, 0.0, 15 * standoff])
    east = np.array([0.0, 0.0, 4 * standoff, 0.0])
    result = _convoy_run(north, east, np.array([0.0, 0.0, 0.0, math.pi]), duration=900.0, pattern=pattern)
    phases = result.trace["convoy_phase"]
    assert phases[1, 0] == FALL_BACK and phases[1, 1] == JOIN
    assert (phases[-1] == weave).all()
    m = result.metrics
    assert np.isfinite(m["capture_time_s"]).all()
    assert (m["capture_time_s"] >= m["capture_time_bound_s"]).all()
    assert (m["lost_time_fraction"] == 0.0).all()
    assert (np.abs(m["mean_distance_error_fraction"]) <= 0.03).all()


def test_the_guard_recaptures_when_the_target_turns_back():
    """A car that drives 2 km north and comes back: the UAV weaving behind it (the thesis's weave)
    is suddenly ahead. The guard sends it back to capture; it falls back round the car and weaves
    behind it again. (The regulated weave passes instead: tests/tracking/test_regulated.py.)"""
    from fwguide.targets import route

    standoff = 1.5 * R
    plant = KinematicPlant(V, BANK_LIMIT_RAD)
    target = route(0.0, 0.0, [[2000.0, 0.0], [-8000.0, 0.0]], [15.0])
    controller = TrackingController("convoy", standoff, R, V, convoy_pattern="thesis")
    result = simulate_tracking(plant, DubinsSMC(dubins_radius_m=R), controller, target,
                               plant.initial_state(np.array([-standoff]), np.array([0.0]), np.array([0.0])),
                               duration_s=700.0, dt_s=0.05, record_every=20)
    assert result.metrics["recaptures"][0] >= 1.0
    time, distance = result.time_s, result.column("distance_m")
    turned = time > 2000.0 / 15.0
    assert np.nanmax(result.column("convoy_phase")[turned]) == FALL_BACK  # captured again by falling back
    last = time >= time[-1] - 200.0
    assert result.column("convoy_phase")[-1] == WEAVE
    assert abs(distance[last].mean() - standoff) <= 0.05 * standoff
    assert (result.column("north_m")[last] > result.column("target_north_m")[last]).all()  # behind a southbound car


def test_convoy_in_crosswind_and_headwind_holds_the_mean_distance():
    standoff = 2.0 * R
    for wind in ((0.0, 4.0), (-4.0, 0.0)):
        result = _convoy_run([-standoff, 6 * standoff], [0.0, 0.0], [0.0, math.pi], ratio=0.6, standoff_over_r=2.0,
                             wind=wind, duration=700.0)
        m = result.metrics
        assert np.isfinite(m["capture_time_s"]).all(), wind
        assert (np.abs(m["mean_distance_error_fraction"]) <= 0.03).all(), wind
        assert (m["lost_time_fraction"] == 0.0).all(), wind


def test_singular_starts_give_finite_commands():
    """UAV exactly at the target, a stationary target, and a target faster than the UAV."""
    plant = KinematicPlant(V, BANK_LIMIT_RAD)
    for speed in (0.0, 15.0, 25.0):
        for mode in ("convoy", "loiter", "auto"):
            target = ConstantVelocityTargets(np.zeros(2), np.zeros(2), np.full(2, speed), np.zeros(2))
            controller = TrackingController(mode, 1.5 * R, R, V)
            start = plant.initial_state(np.array([0.0, 1e-9]), np.array([0.0, 0.0]), np.array([0.0, math.pi]))
            result = simulate_tracking(plant, DubinsSMC(dubins_radius_m=R), controller, target, start,
                                       duration_s=60.0, dt_s=0.05, record_every=1)
            assert finite(result.trace["north_m"], result.trace["bank_rad"]), (speed, mode)
            assert finite(result.metrics["capture_time_bound_s"][np.isfinite(result.metrics["capture_time_bound_s"])])


@pytest.mark.parametrize("air_speed_ratio, standoff_m", [(0.999975, 150.0), (2.5e-5, 40.0)],
                         ids=["just-below-1", "just-above-0"])
def test_auto_decides_where_the_speed_ratio_rounds_to_the_ends_of_the_weaves_domain(air_speed_ratio, standoff_m):
    """The ideal weave is looked up by ρ rounded to 1e-4; ρ in [0.99995, 1) or (0, 5e-5) rounded
    to 1 or 0, where there is no weave, and auto mode stopped with a ValueError (a differential
    fuzz found it on a random target in wind, 147 s into the run). They look up 0.9999 and 1e-4:
    convoy just below 1; just above 0 neither mode (a large deviation), so auto convoys at the
    larger error, as it does wherever neither meets it; the run and its metrics complete."""
    from fwguide.experiments.runs.track import fly_tracking
    from fwguide.scenario import scenario_from_mapping
    from fwguide.tracking.weave import predicted_convoy_deviation

    from fwguide.tracking.choice import CONVOY, NONE, choose_mode

    assert math.isfinite(predicted_convoy_deviation(air_speed_ratio, standoff_m / R))
    assert choose_mode(air_speed_ratio, standoff_m / R, 0.2)[0] == (CONVOY if air_speed_ratio > 0.5 else NONE)
    wind_north = 12.0 - air_speed_ratio * 20.0  # the target's 12 m/s through this wind: |u| = ρ·v_a
    run = fly_tracking(scenario_from_mapping({
        "simulation": {"duration_s": 30.0, "dt_s": 0.05},
        "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": -300.0, "east_m": 100.0, "heading_deg": 0.0},
        "wind": {"north_mps": wind_north},
        "target": {"motion": "constant-velocity", "speed_mps": 12.0, "course_deg": 0.0},
        "tracking": {"mode": "auto", "standoff_m": standoff_m}}))
    assert finite(run.result.column("bank_cmd_rad"))
    assert run.metrics["mode"] == "convoy", run.metrics["mode"]


def test_c10_and_c11_weigh_the_runs_from_other_starts():
    from fwguide.experiments.thesis.claims_tracking import verdict_c10, verdict_c11
    from fwguide.experiments.thesis.table1 import Table1Cell

    cells = [Table1Cell(0.8, 1.4, 0.08, 0.09, 0.08, 0.0, 0.06, 0.01, 0.0, 0.08, "weave", 0.0),
             Table1Cell(0.6, 1.4, 0.20, 0.21, 0.2, 0.0, 0.17, 0.02, 0.0, 0.2, "weave", 0.0)]
    held = {"vt_over_vu": 0.8, "rd_over_r": 1.4, "held": True, "max_distance_deviation_fraction": 0.081}
    lost = dict(held, held=False)
    assert verdict_c10(cells)["verdict"] == "confirmed"
    assert verdict_c10(cells, capture_runs=[held])["verdict"] == "confirmed"
    assert verdict_c10(cells, capture_runs=[held, lost])["verdict"] == "partly"
    assert verdict_c11(cells, capture_runs=[held])["verdict"] == "confirmed"
    c11 = verdict_c11(cells, capture_runs=[held, lost])
    assert c11["verdict"] == "refuted" and c11["evidence"]["from_any_start"]["held"] == 1


def test_vectorised_mode_choice_is_choose_mode():
    from fwguide.tracking.choice import choose_mode, choose_modes

    ratios = np.array([0.0, 0.2, 0.45, 0.55, 0.7, 0.8, 0.95, 1.0, 1.3])
    for over in (1.2, 1.4, 2.0, 3.0):
        for allowed in (0.05, 0.2, 0.5):
            expected = [choose_mode(rho, over, allowed)[0] for rho in ratios]
            np.testing.assert_array_equal(choose_modes(ratios, over, allowed), expected)


def test_capture_in_turbulence():
    """Dryden turbulence (the bound assumes the steady wind only, so it is checked only in the tests
    without gusts). Loiter, moderate turbulence on a 4 m/s crosswind: captures and holds from
    ahead, beside and behind. Convoy, light turbulence in still air: captures and follows, but the
    gusts cost the weave its precision — a known limitation (docs/tracking.md): the mean distance
    is held to 15 %, not 3 %, and up to 5 % of the time after capture is spent beyond 2·R_d."""
    from fwguide.turbulence import DrydenTurbulence

    for mode, ratio, over, level, wind, mean_tolerance, lost in (("loiter", 0.3, 2.0, "moderate", 4.0, 0.03, 0.0),
                                                                 ("convoy", 0.7, 2.0, "light", 0.0, 0.15, 0.05)):
        standoff = over * R
        plant = KinematicPlant(V, BANK_LIMIT_RAD, wind_north_mps=0.0, wind_east_mps=wind,
                               turbulence=DrydenTurbulence(level, 100.0, V))
        north = np.array([6 * standoff, 0.0, -6 * standoff])
        east = np.array([0.0, 3 * standoff, 0.0])
        target = ConstantVelocityTargets(np.zeros(3), np.zeros(3), np.full(3, ratio * V), np.zeros(3))
        result = simulate_tracking(plant, DubinsSMC(dubins_radius_m=R), TrackingController(mode, standoff, R, V),
                                   target, plant.initial_state(north, east, np.array([math.pi, 0.0, 0.0]),
                                                               rng=np.random.default_rng(1)),
                                   duration_s=800.0, dt_s=0.05, record_every=20, seed=3)
        m = result.metrics
        assert np.isfinite(m["capture_time_s"]).all(), mode
        assert (m["lost_time_fraction"] <= lost).all(), (mode, m["lost_time_fraction"])
        assert (np.abs(m["mean_distance_error_fraction"]) <= mean_tolerance).all(), \
            (mode, m["mean_distance_error_fraction"])
