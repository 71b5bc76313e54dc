"""The compiled tracking loop (sim/tracking_loop.py) gives the NumPy engine loop's numbers bit for
bit: both run the same kernels (the target, the controller's step, the session's updates, the law
or its weave law, the plant), one call per run or one call per kernel and step. Cases: every
mode, both convoy patterns, an airspeed range, turning and stopping targets, a law with and one
without a weave law of its own, a batch of constant-velocity targets in different winds, and the
camera in the loop (its noise drawn between stretches of steps, an occlusion, a batch)."""

from __future__ import annotations

import numpy as np
import pytest

from fwguide.build import FlightSetup, build_batch, build_setup
from fwguide.scenario import scenario_from_mapping
from fwguide.sim import noise, simulate, tracking_loop


def _scenario(mode: str, target: dict, law: str = "smc-dubins", pattern: str = "regulated", wind_east: float = 0.0,
              start: tuple[float, float, float] = (-500.0, 250.0, 60.0), ranged: bool = False,
              duration: float = 150.0) -> dict:
    uav = {"airspeed_mps": 20.0, "bank_limit_deg": 30.0, "north_m": start[0], "east_m": start[1],
           "heading_deg": start[2], "roll_time_constant_s": 0.3, "bank_rate_limit_dps": 60.0}
    if ranged:
        uav.update(min_airspeed_mps=14.0, max_airspeed_mps=20.0, airspeed_time_constant_s=2.0)
    return {"simulation": {"duration_s": duration, "dt_s": 0.05}, "uav": uav, "wind": {"east_mps": wind_east},
            "target": target, "guidance": {"law": law},
            "tracking": {"mode": mode, "standoff_m": 150.0, "convoy_pattern": pattern}}


STRAIGHT = {"motion": "constant-velocity", "speed_mps": 13.0, "course_deg": 20.0}
CASES = {
    "convoy-regulated-route": _scenario("convoy", {"motion": "route",
                                                   "waypoints_m": [[600.0, 0.0], [600.0, 700.0], [0.0, 700.0]],
                                                   "leg_speeds_mps": [12.0]}, wind_east=3.0),
    "convoy-thesis-l1": _scenario("convoy", STRAIGHT, law="l1", pattern="thesis", wind_east=-4.0),
    "auto-range-stop-and-go": _scenario("auto", {"motion": "stop-and-go", "speed_mps": 14.0, "course_deg": 0.0,
                                                 "go_s": 60.0, "stop_s": 20.0}, ranged=True, duration=200.0),
    "loiter-random-npfg": _scenario("loiter", {"motion": "random", "course_deg": 0.0, "speed_min_mps": 3.0,
                                               "speed_max_mps": 8.0, "turn_rate_max_dps": 20.0, "seed": 4},
                                    law="npfg", start=(300.0, -900.0, 180.0)),
    "auto-vector-field": _scenario("auto", STRAIGHT, law="vector-field", start=(900.0, 0.0, 0.0)),
    # ρ about 1 through the air: the camera's estimate decides whether the UAV may convoy (a helper's
    # fuzz found the compiled loop deciding it on the controller's smoothed velocity instead).
    "auto-l1-wind": dict(_scenario("auto", STRAIGHT, law="l1"), wind={"north_mps": -8.0}),
}


def _both(setup):
    def fly(compiled: bool):
        return simulate(setup.plant, setup.path, setup.law, setup.initial_state, duration_s=setup.duration_s,
                        dt_s=setup.dt_s, seed=setup.seed, compiled=compiled)
    return fly(True), fly(False)


def _identical(compiled, stepped) -> None:
    assert compiled.trace.fields.keys() == stepped.trace.fields.keys()
    for name, values in stepped.trace.fields.items():
        np.testing.assert_array_equal(compiled.trace.fields[name], values, err_msg=name)
    assert compiled.metrics.keys() == stepped.metrics.keys()
    for name, value in stepped.metrics.items():
        np.testing.assert_array_equal(compiled.metrics[name], value, err_msg=name)
    np.testing.assert_array_equal(compiled.provider_state.block, stepped.provider_state.block)
    assert compiled.provider_state.time_s == stepped.provider_state.time_s
    for name in ("north_m", "east_m", "heading_rad", "bank_rad"):
        np.testing.assert_array_equal(getattr(compiled.final_state, name), getattr(stepped.final_state, name))


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_compiled_tracking_loop_gives_the_numpy_loops_numbers(case):
    setup = build_setup(scenario_from_mapping(CASES[case]))
    assert tracking_loop.supports(setup.plant, setup.path, setup.law)
    compiled, stepped = _both(setup)
    _identical(compiled, stepped)
    assert np.isfinite(compiled.trace.fields["bank_cmd_rad"]).all()


def test_a_batch_of_constant_velocity_targets_in_different_winds_matches_too():
    scenarios = [scenario_from_mapping(_scenario("convoy", dict(STRAIGHT, speed_mps=speed), wind_east=wind,
                                                 start=start))
                 for speed, wind, start in [(11.0, 0.0, (-600.0, 0.0, 0.0)), (15.0, 4.0, (400.0, 300.0, 180.0)),
                                            (13.0, -3.0, (0.0, 500.0, 270.0)), (9.0, 2.0, (1200.0, 0.0, 0.0))]]
    setup = build_batch(scenarios)
    assert tracking_loop.supports(setup.plant, setup.path, setup.law)
    _identical(*_both(setup))


CAMERA = {"focal_px": 800.0, "width_px": 1280, "height_px": 720}


@pytest.mark.parametrize("case", ["auto-vector-field", "convoy-thesis-l1", "loiter-random-npfg", "auto-l1-wind"])
def test_the_camera_in_the_compiled_loop_gives_the_numpy_loops_numbers(case, monkeypatch):
    # Stretches of 7 steps: the camera's normals are drawn between them, as the NumPy loop draws
    # them step by step; an occlusion and a cue 60 m off bring in the search and reacquisition.
    monkeypatch.setattr(noise, "NORMALS_PER_STRETCH", 7 * 11)
    mapping = dict(CASES[case], camera=dict(CAMERA, pixel_sigma_px=3.0))
    mapping["target"] = dict(mapping["target"], hidden_intervals_s=[[40.0, 55.0]], cue_sigma_m=60.0)
    setup = build_setup(scenario_from_mapping(mapping))
    assert tracking_loop.supports(setup.plant, setup.path, setup.law)
    compiled, stepped = _both(setup)
    _identical(compiled, stepped)
    visible = compiled.trace.fields["target_visible"]
    assert 0.2 < np.mean(visible) < 1.0 and np.isfinite(compiled.trace.fields["bank_cmd_rad"]).all()
    assert np.isfinite(compiled.metrics["reacquisition_time_s"]).all()


def test_three_uavs_with_cameras_after_one_target_match_too():
    one = build_setup(scenario_from_mapping(dict(CASES["auto-vector-field"], camera=CAMERA)))
    starts = one.plant.initial_state(np.array([900.0, -600.0, 0.0]), np.array([0.0, 0.0, 500.0]),
                                     np.radians([0.0, 90.0, 270.0]), np.full(3, 100.0))
    setup = FlightSetup.of(one.plant, one.path, one.law, starts, duration_s=one.duration_s, dt_s=one.dt_s)
    assert tracking_loop.supports(setup.plant, setup.path, setup.law)
    _identical(*_both(setup))


def test_gusts_navigation_noise_and_the_camera_together_match_too(monkeypatch):
    monkeypatch.setattr(noise, "NORMALS_PER_STRETCH", 5 * 11)
    mapping = dict(CASES["convoy-regulated-route"], camera=CAMERA,
                   navigation={"position_sigma_m": 3.0, "course_sigma_deg": 2.0, "correlation_time_s": 4.0})
    mapping["wind"] = dict(mapping["wind"], turbulence="light")
    setup = build_setup(scenario_from_mapping(mapping))
    assert setup.navigation is not None and setup.plant.turbulence is not None
    assert tracking_loop.supports(setup.plant, setup.path, setup.law)

    def fly(compiled: bool):
        return simulate(setup.plant, setup.path, setup.law, setup.initial_state, duration_s=setup.duration_s,
                        dt_s=setup.dt_s, seed=setup.seed, navigation=setup.navigation, compiled=compiled)

    compiled, stepped = fly(True), fly(False)
    _identical(compiled, stepped)
    np.testing.assert_array_equal(compiled.final_state.gust, stepped.final_state.gust)

def test_tracking_runs_from_two_python_threads_at_once_give_the_serial_numbers():
    """The weave memo is shared by the process; runs from two Python threads take turns at it
    (`weave.MEMO_LOCK`) and each gives what it gives alone."""
    import math
    import threading
    from pathlib import Path

    from fwguide.experiments.runs.track import fly_tracking
    from fwguide.scenario import load_scenario

    examples = Path(__file__).resolve().parents[2] / "examples"
    scenarios = [load_scenario(examples / name) for name in ("track_convoy_capture.toml", "track_loiter.toml",
                                                              "track_camera_stop_and_go.toml")]
    alone = [fly_tracking(s).metrics for s in scenarios]
    together: list = [None] * len(scenarios)

    def fly(k):
        together[k] = fly_tracking(scenarios[k]).metrics

    threads = [threading.Thread(target=fly, args=(k,)) for k in range(len(scenarios))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for one, other in zip(alone, together):
        assert one.keys() == other.keys()
        for key, value in one.items():
            same = value == other[key] or (isinstance(value, float) and math.isnan(value) and math.isnan(other[key]))
            assert same, (key, value, other[key])
