"""Issue 14: the camera in the loop from a hand-off cue, occlusion and search, the view check before
flying, the new scenario keys, and the reduced manoeuvre set against its floors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from conftest import to_toml
from fwguide.cli import app
from fwguide.experiments.thesis import manoeuvres
from fwguide.plants import KinematicPlant
from fwguide.sensing.camera import PinholeCamera
from fwguide.sensing.camera_noise import CameraNoise
from fwguide.sensing.gimbal import Gimbal
from fwguide.targets import constant_velocity
from fwguide.tracking.camera_loop import CameraInTheLoop
from fwguide.tracking.view import view_warnings

runner = CliRunner()
CAMERA = PinholeCamera(800.0, 1280, 720)
QUIET = CameraNoise(0.0, 0.0, 0.0, (0.0, 0.0, 0.0), 0.0, (0.0, 0.0), 0.0)


def _mapping(**target_extra):
    case = manoeuvres.Case("t", "loiter", {"motion": "constant-velocity", "speed_mps": 5.0, **target_extra}, 20.0)
    return manoeuvres._mapping(case, "still")


@pytest.mark.parametrize("case, condition", manoeuvres.quick_set(), ids=lambda x: getattr(x, "name", x))
def test_the_reduced_manoeuvre_set_meets_its_floors(case, condition):
    row = manoeuvres.judge(case, condition)
    assert row["held"], row
    assert row["max_distance_over_standoff"] <= manoeuvres.HELD_MAX_FRACTION
    assert row["stretches"] >= 1 and row["worst_stretch_mean_error"] <= manoeuvres.MEAN_WITHIN_FRACTION, row
    assert row["in_view_after_capture"] >= manoeuvres.IN_VIEW_FLOOR, row
    if row["reacquisition_ok"] is not None:
        assert row["reacquisition_ok"] and row["reacquisition_time_s"] <= manoeuvres.REACQUISITION_FLOOR_S, row


def _sensor(**kw):
    return CameraInTheLoop(CAMERA, QUIET, **kw)


def _uav(plant, north=-150.0, east=0.0, heading=math.pi / 2):
    return plant.initial_state(np.array([north]), np.array([east]), np.array([heading]), np.array([100.0]))


def test_the_filter_starts_at_the_cue_and_an_exact_cue_is_the_truth():
    truth = constant_velocity(0.0, 0.0, 5.0, 0.0).state(0.0)
    rng = np.random.default_rng(1)
    exact = _sensor(cue_sigma_m=0.0, cue_speed_sigma_mps=0.0).initial(1, truth, rng)
    np.testing.assert_allclose(exact.x[0, [0, 1, 3, 4]], [0.0, 0.0, 5.0, 0.0])
    assert not exact.started[0]
    cues = _sensor(cue_sigma_m=50.0).initial(4000, truth, np.random.default_rng(2))
    assert np.std(cues.x[:, 0]) == pytest.approx(50.0, rel=0.05)  # the cue's error has the σ asked for
    assert np.sqrt(cues.p[0, 0, 0]) == pytest.approx(50.0)


def test_no_fix_while_hidden_and_the_estimate_predicts_through_it():
    plant = KinematicPlant(20.0, math.radians(30.0))
    state = _uav(plant)
    target = constant_velocity(0.0, 0.0, 5.0, 0.0)
    sensor = _sensor(cue_sigma_m=0.0, cue_speed_sigma_mps=0.0, hidden_intervals_s=((0.0, 1.0),))
    rng = np.random.default_rng(0)
    sensed = sensor.initial(1, target.state(0.0), rng)
    for k in range(40):
        time_s = 0.05 * k
        truth = target.state(time_s)
        estimate, sensed, report = sensor.step(sensed, state, plant.kinematics(state), truth, time_s, 0.05, rng)
        assert report.hidden == (time_s < 1.0)
        if time_s < 1.0:
            assert not report.visible[0] and not report.fixed[0]
            # Predicted from the exact cue at 5 m/s north: the truth, though nothing is seen.
            assert estimate.north_m[0] == pytest.approx(truth.north_m[0], abs=1e-6)
    assert report.fixed[0] and sensed.started[0]


def test_the_gimbal_searches_a_spiral_when_the_estimate_is_too_uncertain():
    plant = KinematicPlant(20.0, math.radians(30.0))
    state = _uav(plant)
    target = constant_velocity(0.0, 0.0, 0.0, 0.0)
    # The cue is 250 m off and says so (σ = 150 m): the camera, pointed at the cue, does not see the
    # target; the search sweeps until it does.
    sensor = _sensor(cue_sigma_m=150.0, cue_speed_sigma_mps=0.0)
    rng = np.random.default_rng(0)
    sensed = sensor.initial(1, target.state(0.0), rng)
    sensed = sensed.moved(north_m=250.0)
    found_at, radii = None, []
    for k in range(1200):
        time_s = 0.05 * k
        estimate, sensed, report = sensor.step(sensed, state, plant.kinematics(state), target.state(time_s), time_s,
                                               0.05, rng)
        if not sensed.started[0]:
            assert report.searching[0]
            radii.append(sensed.search_phase_rad[0])
        else:
            found_at = time_s
            break
    assert found_at is not None and found_at < 30.0
    assert radii[-1] > radii[0]  # the spiral winds out


def test_view_check_names_the_limit_that_binds():
    wide_open = Gimbal()
    assert view_warnings(CAMERA, wide_open, 100.0, 150.0, 0.2, math.radians(30.0), 1, convoy=True) == []
    looking_down = Gimbal(tilt_min_rad=-math.pi / 2, tilt_max_rad=math.radians(-80.0))
    found = view_warnings(CAMERA, looking_down, 100.0, 150.0, 0.2, math.radians(30.0), 1, convoy=False)
    assert len(found) == 1 and found[0].startswith("[camera] gimbal_tilt_max_deg = -80")
    forward_only = Gimbal(pan_min_rad=math.radians(-30.0), pan_max_rad=math.radians(30.0))
    found = view_warnings(CAMERA, forward_only, 100.0, 150.0, 0.2, math.radians(30.0), 1, convoy=False)
    assert len(found) == 1 and "gimbal_pan_limit_deg = 30" in found[0]


def test_a_binding_gimbal_limit_is_warned_before_flying(tmp_path):
    data = _mapping()
    data["camera"] = {**data["camera"], "gimbal_pan_limit_deg": 20.0}
    path = tmp_path / "s.toml"
    path.write_text(to_toml(data))
    result = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 0 and "gimbal_pan_limit_deg = 20" in result.output, result.output


@pytest.mark.parametrize("table, changes, fragment", [
    ("target", {"hidden_intervals_s": [[30.0, 10.0]]}, "hidden_intervals_s"),
    ("target", {"hidden_intervals_s": [[-1.0, 10.0]]}, "hidden_intervals_s"),
    ("target", {"hidden_intervals_s": [[1.0, 2.0, 3.0]]}, "hidden_intervals_s"),
    ("target", {"cue_sigma_m": -1.0}, "cue_sigma_m"),
    ("camera", {"gimbal_tilt_min_deg": 20.0, "gimbal_tilt_max_deg": 10.0}, "gimbal_tilt_min_deg"),
    ("camera", {"gimbal_pan_limit_deg": 0.0}, "gimbal_pan_limit_deg"),
    ("camera", {"gimbal_pan_limit_deg": 270.0}, "gimbal_pan_limit_deg"),
])
def test_bad_manoeuvre_and_camera_keys_are_one_line_errors(tmp_path, table, changes, fragment):
    data = _mapping()
    data[table] = {**data[table], **changes}
    path = tmp_path / "s.toml"
    path.write_text(to_toml(data))
    out = tmp_path / "out"
    result = runner.invoke(app, ["run", str(path), "--out", str(out)])
    assert result.exit_code == 2 and fragment in result.output and "Traceback" not in result.output
    assert not out.exists()


@pytest.mark.parametrize("key, value", [("turn_rate_max_dps", 0.0), ("turn_rate_max_dps", 120.0),
                                        ("acceleration_max_mps2", 0.0), ("acceleration_max_mps2", 50.0)])
def test_motion_limits_out_of_range_are_one_line_errors(tmp_path, key, value):
    data = _mapping()
    data["target"] = {"motion": "route", "waypoints_m": [[500.0, 0.0]], "leg_speeds_mps": [5.0], key: value}
    path = tmp_path / "s.toml"
    path.write_text(to_toml(data))
    result = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and key in result.output


def test_hiding_without_a_camera_is_refused(tmp_path):
    data = _mapping(hidden_intervals_s=[[10.0, 20.0]])
    del data["camera"]
    path = tmp_path / "s.toml"
    path.write_text(to_toml(data))
    result = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and "[camera]" in result.output


def test_reacquisition_counts_from_the_end_of_merged_occlusions():
    from fwguide.tracking.sight_metrics import SightMeter
    from fwguide.tracking.camera_loop import merged_intervals

    intervals = merged_intervals([[10.0, 30.0], [20.0, 25.0], [40.0, 41.0]])
    assert intervals == ((10.0, 30.0), (40.0, 41.0))
    meter = SightMeter(600, 1, 0.1, intervals)
    for step in range(601):
        t = 0.1 * step
        hidden = any(a <= t < b for a, b in intervals)
        fix = not hidden and not (30.0 <= t < 30.5) and not (41.0 <= t < 43.0)
        meter.update(step, np.array([fix]), np.array([fix]), hidden, np.array([1.0]))
    m = meter.metrics(np.array([5.0]))
    # By hand: 0.5 s after the first occlusion, 2 s after the second; the longest is reported.
    assert m["reacquisition_time_s"][0] == pytest.approx(2.0, abs=1e-9)
    assert m["reacquisitions_missed"][0] == 0.0
    # After capture at 5 s, the steps not hidden: 600 − 5·10 + 1 − 200 − 10; not in view: 5 + 20.
    counted = 601 - 50 - 200 - 10
    assert m["target_in_view_fraction_after_capture"][0] == pytest.approx((counted - 25) / counted)


def test_view_check_at_ground_level_and_near_nadir():
    assert "altitude_m = 0" in view_warnings(CAMERA, Gimbal(), 0.0, 150.0, 0.2, math.radians(30.0), 1, False)[0]
    forward_only = Gimbal(pan_min_rad=math.radians(-30.0), pan_max_rad=math.radians(30.0))
    # 1 m off nadir from 100 m, wings level: in the image whatever the pan.
    assert view_warnings(CAMERA, forward_only, 100.0, 1.0, 0.2, math.radians(1.0), 1, False) == []


def test_a_cue_without_a_camera_is_warned_about(tmp_path):
    data = _mapping(cue_sigma_m=10.0)
    del data["camera"]
    path = tmp_path / "s.toml"
    path.write_text(to_toml(data))
    result = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 0 and "cue_sigma_m apply with a [camera]" in result.output, result.output
    plain = _mapping()
    del plain["camera"]
    path.write_text(to_toml(plain))
    assert "apply with a [camera]" not in runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "o2")]).output
