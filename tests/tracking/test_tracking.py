"""Targets, loiter and convoy geometry, mode choice, Table 1, and the verdicts on C8–C12."""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from fwguide.cli import app
from fwguide.experiments.thesis.better_convoy import fly_pattern
from fwguide.experiments.thesis.claims_tracking import verdict_c8, verdict_c9, verdict_c10, verdict_c11, verdict_c12
from fwguide.experiments.thesis.feasibility import feasibility_map
from fwguide.experiments.thesis.patterns import best_patterns, integrate_curvature
from fwguide.experiments.thesis.table1 import table1
from fwguide.scenario import ScenarioError, scenario_from_mapping
from fwguide.messages import TargetState
from fwguide.targets import constant_velocity, random_manoeuvres, route, stop_and_go
from fwguide.tracking.weave import chord_angle_exact, chord_angle_start, gap_change, predicted_convoy_deviation
from fwguide.tracking.loiter import LoiterGeometry, feasible_exact, required_turn_rate_ratio
from fwguide.tracking.choice import APPROACH, CONVOY, LOITER, NONE, choose_mode

from conftest import to_toml

runner = CliRunner()


def test_targets_move_as_their_motion_says():
    cv = constant_velocity(10.0, 20.0, 5.0, math.radians(90.0)).state(np.array([0.0, 10.0]))
    np.testing.assert_allclose(cv.east_m, [20.0, 70.0]) and np.testing.assert_allclose(cv.north_m, [10.0, 10.0])
    a = random_manoeuvres(0.0, 0.0, 0.0, seed=3, speed_min_mps=2.0, speed_max_mps=8.0, turn_rate_max_rps=0.2)
    b = random_manoeuvres(0.0, 0.0, 0.0, seed=3, speed_min_mps=2.0, speed_max_mps=8.0, turn_rate_max_rps=0.2)
    times = np.linspace(0, 600, 6001)
    sa, sb = a.state(times), b.state(times)
    np.testing.assert_array_equal(sa.north_m, sb.north_m)
    assert (sa.speed_mps >= 2.0 - 1e-9).all() and (sa.speed_mps <= 8.0 + 1e-9).all()
    step = np.hypot(np.diff(sa.north_m), np.diff(sa.east_m))
    assert step.max() <= 8.0 * 0.1 + 1e-6  # continuous: no jumps between segments
    assert np.abs(np.diff(np.unwrap(np.arctan2(sa.east_mps, sa.north_mps)))).max() > 0.001  # it turns


def test_exact_loiter_condition_is_the_peak_turn_rate():
    bearings = np.linspace(-math.pi, math.pi, 20001)
    for rho in (0.2, 0.5, 0.8):
        peak = required_turn_rate_ratio(rho, 1.0, bearings).max()
        assert peak == pytest.approx((1 + rho) ** 2, rel=1e-6)
        assert feasible_exact(rho, 1.0, (1 + rho) ** 2 * 1.001, 1.0) and not feasible_exact(rho, 1.0, (1 + rho) ** 2 * 0.999, 1.0)
    assert not feasible_exact(1.0, 1.0, 100.0, 1.0)


def test_loiter_geometry_is_finite_at_the_target_and_for_a_faster_target():
    still = TargetState(np.zeros(3), np.zeros(3), np.array([0.0, 30.0, 0.0]), np.zeros(3), np.zeros(3))
    geometry = LoiterGeometry(100.0, 1)
    errors = geometry.errors(np.array([0.0, 50.0, 100.0]), np.zeros(3), np.array([20.0, 20.0, 0.0]),
                             np.zeros(3), still, 20.0)
    for name in ("cross_track_m", "course_error_rad", "path_course_rad", "path_course_rate_rps", "cross_track_rate_mps"):
        assert np.isfinite(getattr(errors, name)).all(), name
    # On the circle, moving along the desired velocity: no course error, no radial rate.
    target = TargetState(np.zeros(1), np.zeros(1), np.array([5.0]), np.zeros(1), np.zeros(1))
    e = geometry.errors(np.array([-100.0]), np.array([0.0]), np.array([5.0]), np.array([-math.sqrt(20.0**2 - 25.0)]),
                        target, 20.0)
    # Behind a northbound 5 m/s target the cw tangent points west: a = (5, −√(20² − 5²)) by hand.
    assert e.path_course_rad[0] == pytest.approx(math.atan2(-math.sqrt(375.0), 5.0), abs=1e-12)
    chi_p = e.path_course_rad[0]
    e = geometry.errors(np.array([-100.0]), np.array([0.0]), np.array([20.0 * math.cos(chi_p)]),
                        np.array([20.0 * math.sin(chi_p)]), target, 20.0)
    assert abs(e.course_error_rad[0]) < 1e-12 and abs(e.cross_track_rate_mps[0]) < 1e-9 and e.cross_track_m[0] == 0.0


def test_convoy_start_values_and_gap_equation():
    for rho in (0.5, 0.7, 0.9):
        alpha = chord_angle_exact(rho)
        assert math.sin(alpha) / alpha == pytest.approx(rho, abs=1e-12)
        assert abs(gap_change(alpha, rho, 50.0)) < 1e-9
        # (3.74) is its Taylor root: close for fast targets, off for slow ones.
        assert chord_angle_start(rho) == pytest.approx(alpha, rel=0.25 if rho >= 0.7 else 0.6)
        # The derived sign: a larger α loses ground (ΔL grows with α at the root).
        assert gap_change(alpha + 0.05, rho, 50.0) > 0 > gap_change(alpha - 0.05, rho, 50.0)
    with pytest.raises(ValueError, match="convoy needs"):
        chord_angle_exact(1.0)


def test_mode_choice_and_reasons():
    assert choose_mode(0.3, 2.0, 0.2)[0] == LOITER
    mode, reason = choose_mode(0.75, 2.0, 0.2)
    assert mode == CONVOY and "convoy deviation" in reason
    mode, reason = choose_mode(0.5, 1.4, 0.2)
    assert mode == NONE and "neither feasible" in reason and "exceeds" in reason
    mode, reason = choose_mode(1.2, 3.0, 0.2)
    assert mode == NONE and "not slower" in reason
    assert predicted_convoy_deviation(0.8, 1.2) == pytest.approx(0.0987, abs=2e-3)


@pytest.fixture(scope="module")
def table():
    # The optimised winding patterns are tested on their own below (minutes for the whole table).
    return table1(duration_s=600.0, pattern_restarts=0)


@pytest.fixture(scope="module")
def feasibility():
    return feasibility_map(ratios=(0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8))


def test_table1_reproduces_the_thesis_within_the_floor(table):
    for cell in table:
        if cell.thesis is None:
            continue
        floor = 0.05 if cell.vt_over_vu == 0.5 else 0.03
        assert abs(cell.difference) <= floor, cell
        assert abs(cell.mean_distance_error_fraction) < 0.02, cell  # no drift: the mean holds R_d
        assert cell.ours == pytest.approx(cell.ideal_weave, abs=0.03)
    for cell in table:
        # The bound holds for the weave (a non-winding pattern), flown or ideal.
        assert cell.bound <= cell.ours and cell.bound <= cell.ideal_weave, cell
        # Flown with an airspeed range of 70–100 % of cruise: never worse than the weave, the mean
        # holds; below the printed table everywhere, ≤ 0.02 in rows 0.7–0.8 (issue 15's floors).
        assert cell.airspeed_modulated_flown <= cell.ours + 1e-3, cell
        assert abs(cell.airspeed_modulated_flown_mean_error_fraction) < 0.02, cell
        if cell.thesis is not None:
            assert cell.airspeed_modulated_flown < cell.thesis, cell
        if cell.vt_over_vu >= 0.7:
            assert cell.airspeed_modulated_flown <= 0.02, cell
        # The better convoy: never worse than the weave, and it holds the mean as convoy mode does.
        # (Rows 0.3–0.4 are the weave's slowest to converge: (0.3, 1.2) is still 8 % short at 600 s.)
        assert cell.better <= cell.ours, cell
        if cell.better_pattern != "weave" or cell.vt_over_vu >= 0.5:
            assert abs(cell.better_mean_error_fraction) < 0.02, cell
        assert cell.better_pattern == "weave" or cell.better_pattern.startswith("loiter-"), cell
    printed = [c for c in table if c.thesis is not None]
    assert np.mean([c.airspeed_modulated_flown / c.thesis for c in printed]) <= 0.5
    # The same flight on J3Cub (6-DOF, 22.4–32 m/s through its energy loop) in rows 0.6–0.8:
    # within 0.03 of the kinematic column (issue 15's floor), and there only.
    for cell in table:
        if cell.vt_over_vu in (0.6, 0.7, 0.8):
            assert cell.airspeed_modulated_jsbsim is not None, cell
            assert abs(cell.airspeed_modulated_jsbsim - cell.airspeed_modulated_flown) <= 0.03, cell
        else:
            assert cell.airspeed_modulated_jsbsim is None, cell
    by_cell = {(c.vt_over_vu, c.rd_over_r): c for c in table}
    # Near loiter feasibility the adapted loiter beats the weave by far (0.5, 2.0: R_d/r(1+ρ)² = 0.89).
    assert by_cell[(0.5, 2.0)].better < 0.5 * by_cell[(0.5, 2.0)].thesis
    assert by_cell[(0.4, 1.8)].better < 0.25 * by_cell[(0.4, 1.8)].ours
    # Far from it nothing beats the weave (0.6, 1.4) and the thesis's row-0.8 cells stay the weave's.
    assert by_cell[(0.6, 1.4)].better_pattern == "weave"


def test_exact_arc_integration_closes_a_circle():
    heading, north, east = integrate_curvature(np.full(400, 1.0 / 50.0), 2.0 * math.pi * 50.0 / 400)
    assert heading[-1] == pytest.approx(2.0 * math.pi)
    assert abs(north[-1]) < 1e-9 and abs(east[-1]) < 1e-9
    quarter = 100
    assert north[quarter - 1] == pytest.approx(50.0, abs=1e-9) and east[quarter - 1] == pytest.approx(50.0, abs=1e-9)


def test_an_optimised_winding_pattern_is_flown_close_to_its_design():
    optimum = best_patterns(0.3, 1.6, restarts=1, families=("winding",))["winding"]
    assert optimum is not None and optimum.converged and optimum.winding
    flown = fly_pattern(optimum, 0.3, 1.6)
    assert optimum.deviation < 0.02  # loiter is infeasible here (1.6 < 1.3² = 1.69), yet nearly a circle
    assert flown.deviation < optimum.deviation + 0.03 and abs(flown.mean_distance_error_fraction) < 0.02
    assert flown.deviation < 0.1 * predicted_convoy_deviation(0.3, 1.6)


def test_claims_c8_to_c12_verdicts(table, feasibility):
    c8 = verdict_c8(feasibility)
    assert c8["verdict"] == "refuted"
    assert (0.8, 2.0) in c8["evidence"]["not_held_with_R_ge_2r"]
    assert len(c8["evidence"]["exact_condition_disagreements"]) <= 3
    for rho, c, _ in c8["evidence"]["exact_condition_disagreements"]:
        assert abs(c / (1 + rho) ** 2 - 1.0) < 0.03  # only right at the derived boundary
    c9 = verdict_c9(feasibility)
    assert c9["verdict"] == "partly" and c9["evidence"]["worst_deviation_where_feasible"] < 1e-3
    c10 = verdict_c10(table)
    assert c10["verdict"] in ("partly", "confirmed") and c10["evidence"]["largest_excess"] <= 0.03
    c11 = verdict_c11(table)
    assert c11["verdict"] == "confirmed" and c11["evidence"]["worst"] < 0.2
    slow = [c for c in table if c.vt_over_vu < 0.5]
    loiter = {(c.vt_over_vu, c.r_over_rmin): c.simulated_deviation
              for c in feasibility_map(ratios=(0.3, 0.4), radii=(1.2, 1.4, 1.6, 1.8, 2.0))}
    c12 = verdict_c12(slow, loiter)
    assert c12["verdict"] in ("partly", "confirmed")
    assert all(v > 0.2 for v in c12["evidence"]["convoy"].values())


TRACK = {
    "simulation": {"duration_s": 400.0, "dt_s": 0.05},
    "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": -300.0, "east_m": 0.0, "heading_deg": 0.0},
    "target": {"motion": "constant-velocity", "speed_mps": 15.0, "course_deg": 0.0},
    "tracking": {"mode": "auto", "standoff_m": 150.0},
}


def changed(table, **values):
    data = {k: dict(v) for k, v in TRACK.items()}
    data.setdefault(table, {}).update(values)
    return data


def test_tracking_scenarios_validate():
    scenario = scenario_from_mapping(TRACK)
    assert scenario.is_tracking and scenario.path is None
    bad = [
        (changed("tracking", mode="orbit"), "[tracking] mode"),
        (changed("target", motion="teleport"), "[target]"),
        ({k: v for k, v in TRACK.items() if k != "tracking"}, "[tracking] is missing"),
        (changed("guidance", law="l1", frame="serret-frenet"), "drop frame"),
        (changed("path", type="line", north_m=0.0, east_m=0.0, course_deg=0.0), "exclude each other"),
        (changed("target", motion="random", speed_min_mps=9.0, speed_max_mps=3.0, speed_mps=None), "speed"),
    ]
    for data, expected in bad:
        data["target"] = {k: v for k, v in data["target"].items() if v is not None}
        if data["target"].get("motion") == "random":
            data["target"].pop("speed_mps", None)
            data["target"].pop("course_deg", None)
        with pytest.raises(ScenarioError) as info:
            scenario_from_mapping(data)
        assert expected in str(info.value), (expected, str(info.value))


def test_fwguide_run_tracking_auto_chooses_convoy_and_writes_results(tmp_path):
    scenario = tmp_path / "track.toml"
    scenario.write_text(to_toml(TRACK), encoding="utf-8")
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(scenario), "--out", str(out)])
    assert result.exit_code == 0, result.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["mode"] == "convoy" and metrics["estimated_target_speed_mps"] == pytest.approx(15.0, abs=0.1)
    for key in ("mode_switches", "mean_distance_m", "mean_distance_error_fraction", "max_distance_deviation_fraction",
                "distance_rms_error_m", "target_in_view_fraction"):
        assert key in metrics
    assert abs(metrics["mean_distance_error_fraction"]) < 0.1
    assert (out / "trajectory.png").stat().st_size > 0 and (out / "trajectory.parquet").stat().st_size > 0


def test_operator_choice_infeasible_warns_with_the_expected_error(tmp_path):
    scenario = tmp_path / "loiter.toml"
    scenario.write_text(to_toml(changed("tracking", mode="loiter")), encoding="utf-8")
    result = runner.invoke(app, ["run", str(scenario), "--out", str(tmp_path / "o")])
    assert result.exit_code == 0
    assert "warning: [tracking] mode = 'loiter'" in result.output and "infeasible" in result.output


def test_auto_mode_rechooses_when_the_target_stops_and_reports_neither():
    from fwguide.experiments.runs.track import fly_tracking

    data = changed("target", motion="route", waypoints_m=[[3000.0, 0.0], [3000.0, 100.0]], leg_speeds_mps=[15.0, 3.0])
    data["target"].pop("speed_mps")
    data["target"].pop("course_deg")
    data["simulation"]["duration_s"] = 500.0
    run = fly_tracking(scenario_from_mapping(data))
    assert run.metrics["mode_switches"] >= 1 and run.metrics["mode"] == "loiter"
    fast = changed("target", speed_mps=25.0)
    run = fly_tracking(scenario_from_mapping(fast))
    assert run.metrics["mode"] == "none" and any("neither feasible" in w for w in run.metrics["warnings"])
    assert np.isfinite(run.result.column("north_m")).all()


def test_camera_in_the_loop_tracks_on_the_estimate():
    from fwguide.experiments.runs.track import fly_tracking

    data = changed("target", speed_mps=4.0)
    data["tracking"] = {"mode": "loiter", "standoff_m": 250.0}
    data["uav"]["altitude_m"] = 120.0
    data["camera"] = {"focal_px": 1000.0, "width_px": 1280, "height_px": 720}
    data["simulation"]["duration_s"] = 150.0
    run = fly_tracking(scenario_from_mapping(data))
    assert run.metrics["target_in_view_fraction"] > 0.7
    assert abs(run.metrics["mean_distance_error_fraction"]) < 0.05
    estimate_error = np.hypot(run.result.column("estimate_north_m") - run.result.column("target_north_m"),
                              run.result.column("estimate_east_m") - run.result.column("target_east_m"))
    assert np.median(estimate_error[len(estimate_error) // 2:]) < 5.0
    assert np.any(estimate_error > 0.0)  # it really flew on the estimate, not the truth


def test_pattern_optimisation_from_the_weave_finds_no_better_non_winding_pattern():
    from fwguide.experiments.thesis.patterns import optimise_pattern, weave_start

    flat = optimise_pattern(0.8, 1.2, False, weave_start(0.8, 1.2))
    assert flat.converged
    weave = predicted_convoy_deviation(0.8, 1.2)
    assert weave - 0.01 <= flat.deviation <= weave + 1e-3  # the weave is (locally) optimal


def _auto_route(waypoints, speeds, duration_s, wind_north=0.0, wind_east=0.0):
    """Auto mode after a route car, without a camera (the estimate is the truth): 20 m/s, 30° bank,
    roll lag 0.3 s, R_d = 150 m, so loiter is feasible up to 9.14 m/s through the air."""
    return scenario_from_mapping({
        "simulation": {"duration_s": duration_s, "dt_s": 0.05},
        "uav": {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": -300.0, "east_m": -150.0,
                "heading_deg": 0.0, "roll_time_constant_s": 0.3, "bank_rate_limit_dps": 60.0},
        "wind": {"north_mps": wind_north, "east_mps": wind_east},
        "target": {"motion": "route", "waypoints_m": waypoints, "leg_speeds_mps": speeds},
        "tracking": {"mode": "auto", "standoff_m": 150.0}})


@pytest.mark.parametrize("wind", [(0.0, 0.0), (0.0, 4.0), (4.0, 0.0), (0.0, -4.0)], ids=["still", "west", "south", "east"])
def test_auto_does_not_switch_for_a_car_braking_through_a_corner(wind):
    """A 14 m/s car slows for a 90° corner (in a 4 m/s wind its speed through the air dips to
    about 2 m/s for ~8 s): a dip, not a speed change, so auto stays in convoy."""
    from fwguide.experiments.runs.track import fly_tracking

    run = fly_tracking(_auto_route([[2000.0, 0.0], [2000.0, 3000.0]], [14.0], 2000.0 / 14.0 + 150.0, *wind))
    mode = run.result.column("mode")
    assert run.metrics["mode_switches"] == 0 and (mode[run.result.time_s >= 20.0] == CONVOY).all()


@pytest.mark.parametrize("wind", [(0.0, 0.0), (0.0, 4.0)], ids=["still", "west"])
def test_auto_switches_once_within_two_windows_of_a_sustained_speed_change(wind):
    from fwguide.experiments.runs.track import fly_tracking
    from fwguide.scenario_tracking import build_target

    scenario = _auto_route([[2000.0, 0.0], [4000.0, 0.0]], [14.0, 4.0], 2000.0 / 14.0 + 120.0, *wind)
    run = fly_tracking(scenario)
    t, mode = run.result.time_s, run.result.column("mode")
    truth = build_target(scenario.target).state(t)
    air = np.hypot(truth.north_mps - wind[0], truth.east_mps - wind[1])
    crossing = t[np.argmax(air < 9.14)]
    switch = t[1:][(np.diff(mode) != 0) & (mode[:-1] != APPROACH)]  # after the first choice
    assert run.metrics["mode_switches"] == 1 and switch.size == 1 and mode[-1] == LOITER
    assert crossing < switch[0] <= crossing + 2.0 * scenario.tracking.estimate_window_s


def test_auto_convoys_where_neither_mode_meets_the_allowance_and_warns():
    from fwguide.experiments.runs.track import fly_tracking

    assert choose_mode(9.5 / 20.0, 150.0 / (20.0**2 / (9.80665 * math.tan(math.radians(30.0)))), 0.2)[0] == NONE
    run = fly_tracking(_auto_route([[5000.0, 0.0]], [9.5], 200.0))
    mode = run.result.column("mode")
    assert run.metrics["mode"] == "convoy" and run.metrics["mode_switches"] == 0
    assert (mode[run.result.time_s >= 10.0] == CONVOY).all()
    assert any("neither feasible" in w for w in run.metrics["warnings"])


@pytest.mark.parametrize("east", [-150.0, 150.0], ids=["left", "right"])
def test_auto_keeps_the_circles_sense_when_a_stopping_car_turns_convoy_into_loiter(east):
    """A 14 m/s car stops at the end of its route: convoy circles it, auto then switches to
    loiter, which goes on round the same way (whichever way that is) rather than reversing."""
    from fwguide.experiments.runs.track import fly_tracking

    scenario = _auto_route([[1500.0, 0.0]], [14.0], 1500.0 / 14.0 + 150.0)
    scenario = scenario.model_copy(update={"uav": scenario.uav.model_copy(update={"east_m": east})})
    run = fly_tracking(scenario)
    t, mode, distance = run.result.time_s, run.result.column("mode"), run.result.column("distance_m")
    switched = t[1:][(np.diff(mode) != 0) & (mode[:-1] != APPROACH)]
    assert mode[-1] == LOITER and switched.size == 1
    assert distance[t >= switched[0]].max() <= 1.3 * 150.0
    control = run.result.controller_state
    assert control.loiter_direction is not None and abs(control.loiter_direction[0]) == 1.0


def test_the_pattern_pool_runs_parallel_kernels_after_its_parent_has(tmp_path):
    """reproduce's pattern optimisation flies in a pool after the parent has flown the convoy
    grid (a parallel kernel): forked workers were terminated by GNU OpenMP as soon as they ran one
    too, which stopped `fwguide reproduce`; the pool's workers are spawned."""
    import subprocess
    import sys
    import textwrap

    script = tmp_path / "pool.py"
    script.write_text(textwrap.dedent('''
        import numpy as np
        from fwguide.experiments.thesis.better_convoy import pattern_pool
        from fwguide.guidance import LAWS
        from fwguide.paths.line import LinePath
        from fwguide.plants.kinematic import KinematicPlant
        from fwguide.sim import simulate

        def fly(count):
            plant = KinematicPlant(20.0, 0.5)
            state = plant.initial_state(np.linspace(0, 100, count), np.full(count, 150.0), np.zeros(count))
            result = simulate(plant, LinePath(0.0, 0.0, 0.0), LAWS["smc-dubins"](), state, duration_s=5.0, dt_s=0.05)
            return float(np.abs(result.metrics["rms_cross_track_m"]).max())

        if __name__ == "__main__":
            fly(64)  # the parent runs the parallel loop first, as reproduce does
            with pattern_pool(2) as pool:
                print(list(pool.map(fly, [64, 64])))
    '''))
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    values = eval(done.stdout.strip().splitlines()[-1])
    assert len(values) == 2 and all(0.0 < v < 200.0 for v in values)
