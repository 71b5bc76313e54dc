"""PX4 logs in (issue 21): geolocation from a log's poses and gimbal, scoring a flown path against
its mission; on fwguide's own fixed-wing flights written as ULog, and on PX4's public sample logs."""

import csv
import os
import stat
from dataclasses import replace
import json
import math
from pathlib import Path

import numpy as np
import pymap3d
import pytest
from typer.testing import CliRunner

from fwguide.cli import app
from fwguide.experiments.runs.flight_log import write_flight_log
from fwguide.experiments.runs.geolocate import geolocate_frames
from fwguide.experiments.runs.log_geolocate import log_frames, synthesise_detections
from fwguide.experiments.runs.mission_cases import HOME, mission_scenario, zigzag
from fwguide.experiments.runs.score import score_log
from fwguide.experiments.runs.single import fly
from fwguide.flightlogs.poses import gimbal_frame_of
from fwguide.flightlogs.ulog import LogError, read_log
from fwguide.flightlogs.write import write_ulog
from fwguide.sensing.camera import PinholeCamera
from fwguide.sensing.camera_noise import CameraNoise
from fwguide.sensing.geolocation import Geolocator
from fwguide.sensing.terrain import FlatTerrain

runner = CliRunner()
SAMPLES = Path(__file__).resolve().parents[1] / "data" / "ulog"
"""PX4's public pyulog sample logs (BSD-3, LICENSE.md there): a 31 s SITL quadrotor flight, a VTOL
bench log without a global fix."""
EVENTS, SMALL = SAMPLES / "sample_px4_events.ulg", SAMPLES / "sample_log_small.ulg"
CAMERA = PinholeCamera(800.0, 1280, 720)
CAMERA_ARGS = ["--focal-px", "800", "--width", "1280", "--height", "720"]
AIM_NED = np.array([150.0, 260.0, 0.0])
"""The ground point the flights' gimbal points at (the origin's height)."""
TARGET_OFFSET_NED = np.array([18.0, -12.0, 0.0])
"""The target seen, off the aim point: off the image centre."""


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    """A fixed-wing mission flight (smc-dubins, 20 m/s, wind 2 m/s north, −1 east, from off the
    route), recorded every step, its route's radius and the folder with its m.plan."""
    folder = tmp_path_factory.mktemp("flight")
    scenario = mission_scenario(folder, zigzag(120.0, legs=4, length_m=300.0), wind=(2.0, -1.0), start=(-80.0, 60.0),
                                heading_deg=200.0, record_every=1, duration_s=170)
    return fly(scenario), folder


@pytest.fixture(scope="module", params=["earth", "heading"])
def gimbal_log(request, flight, tmp_path_factory):
    run, _ = flight
    target = tmp_path_factory.mktemp("log") / f"gimbal_{request.param}.ulg"
    return write_flight_log(target, run.result, HOME, wind_mps=(2.0, -1.0), aim_ned=AIM_NED,
                            gimbal_frame=request.param), request.param


def _distance_m(a, b):
    north, east, down = pymap3d.geodetic2ned(a[:, 0], a[:, 1], a[:, 2], b[:, 0], b[:, 1], b[:, 2])
    return np.sqrt(north**2 + east**2 + down**2)


def _synthesised(log, times):
    """Detections of the target from the log's own poses at `times` (pixels by projection)."""
    target = np.array(HOME.geodetic(*(AIM_NED + TARGET_OFFSET_NED)[:2], 0.0)).reshape(1, 3)
    detections, in_view = synthesise_detections(log, CAMERA, target, times)
    assert in_view.all()
    return detections, target


def test_gimbal_flags_pick_the_frame():
    # MAVLink: YAW_IN_VEHICLE_FRAME (32) → heading, YAW_IN_EARTH_FRAME (64) → earth; neither: YAW_LOCK (16)
    flags = np.array([32, 64, 16, 0, 32 | 16, 64 | 16, 4 | 8])
    assert gimbal_frame_of(flags).tolist() == [False, True, True, False, False, True, False]


def test_geolocation_from_a_log_round_trip(gimbal_log):
    path, frame = gimbal_log
    log = read_log(path)
    # on samples, between them (slerp and linear interpolation) and at the span's ends
    times = np.concatenate([[0.0], np.arange(3.0, 168.0, 7.31), [170.0]])
    detections, target = _synthesised(log, times)
    found = log_frames(log, detections, "DET.csv")
    assert found.gimbal == f"gimbal_device_attitude_status ({frame} frame)"
    assert np.ptp(detections["pixel_u"]) > 10.0  # off the centre, and moving in the image
    run = geolocate_frames(found.frames, Geolocator(CAMERA, FlatTerrain(float(target[0, 2]))), CameraNoise(), "none")
    assert run.status.count("measured") == times.size
    assert float(_distance_m(run.target_geodetic, np.repeat(target, times.size, axis=0)).max()) <= 1e-6


def test_geolocate_cli_on_a_log(gimbal_log, tmp_path):
    path, _ = gimbal_log
    times = np.arange(1.0, 169.0, 4.7)
    detections, target = _synthesised(read_log(path), times)
    det = tmp_path / "det.csv"
    with det.open("w", newline="") as handle:
        sink = csv.writer(handle)
        sink.writerow(["pixel_v", "time_s", "pixel_u"])
        for k in range(times.size):
            sink.writerow([repr(float(detections["pixel_v"][k])), repr(float(times[k])),
                           repr(float(detections["pixel_u"][k]))])
    out = tmp_path / "fixes.csv"
    result = runner.invoke(app, ["geolocate", str(path), "--detections", str(det), *CAMERA_ARGS, "--terrain-height-m",
                                 repr(float(target[0, 2])), "--filter", "none", "--out", str(out)])
    assert result.exit_code == 0, result.output
    with out.open() as handle:
        rows = list(csv.DictReader(handle))
    assert [float(r["time_s"]) for r in rows] == times.tolist()
    fixes = np.array([[float(r["target_lat_deg"]), float(r["target_lon_deg"]), float(r["target_alt_m"])] for r in rows])
    assert float(_distance_m(fixes, np.repeat(target, len(rows), axis=0)).max()) <= 2e-5


def test_detections_outside_the_log_are_rejected(gimbal_log, tmp_path):
    path, _ = gimbal_log
    det = tmp_path / "det.csv"
    det.write_text("time_s,pixel_u,pixel_v\n10,640,360\n170.5,640,360\n")
    out = tmp_path / "fixes.csv"
    result = runner.invoke(app, ["geolocate", str(path), "--detections", str(det), *CAMERA_ARGS,
                                 "--terrain-height-m", "488", "--out", str(out)])
    assert result.exit_code == 2
    assert "line 3, column 'time_s'" in result.output and "outside the logged span" in result.output
    assert "Traceback" not in result.output and not out.exists()


def test_score_reproduces_the_flights_own_metrics(flight, tmp_path):
    run, folder = flight
    log_path = write_flight_log(tmp_path / "mission.ulg", run.result, HOME, wind_mps=(2.0, -1.0))
    radius = run.path.route.turn_radius_m
    score = score_log(read_log(log_path), folder / "m.plan", tmp_path, turn_radius_m=radius, roll_time_constant_s=0.3)
    metres = ("overshoot_m", "rms_cross_track_m", "max_abs_cross_track_after_reach_m", "path_progress_m",
              "max_abs_cross_track_m")
    for key in metres:
        assert abs(score.metrics[key] - run.metrics[key]) <= 1e-6, key
    assert run.metrics["mission_completed"] and score.metrics["mission_completed"]
    for key in ("reach_time_s", "mission_time_s", "duration_s"):
        assert abs(score.metrics[key] - run.metrics[key]) <= 1e-9, key
    # the log's attitude is float32 (PX4's q): bank figures to its rounding
    assert abs(score.metrics["max_abs_bank_deg"] - run.metrics["max_abs_bank_deg"]) <= 1e-4
    assert score.metrics["airspeed_mps"] == pytest.approx(20.0, abs=1e-5)
    assert (score.metrics["wind_north_mps"], score.metrics["wind_east_mps"]) == pytest.approx((2.0, -1.0))
    for flown, scored in zip(run.result.route_record.flown(0), score.record.flown(0)):
        assert (math.isnan(flown["time_s"]) and math.isnan(scored["time_s"])) or flown["time_s"] == pytest.approx(scored["time_s"], abs=1e-9)
        if not math.isnan(flown["max_abs_cross_track_m"]):
            assert abs(flown["max_abs_cross_track_m"] - scored["max_abs_cross_track_m"]) <= 1e-6


def test_score_cli_from_the_logs_setpoints(flight, tmp_path):
    run, folder = flight
    nodes = run.path.route.nodes
    log_path = write_flight_log(tmp_path / "mission.ulg", run.result, HOME, wind_mps=(2.0, -1.0), nodes=nodes)
    out = tmp_path / "score"
    result = runner.invoke(app, ["score", str(log_path), "--out", str(out), "--turn-radius-m",
                                 repr(run.path.route.turn_radius_m), "--simulate", "smc-dubins"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == ["legs.csv", "score.json", "score.png", "setpoints.plan",
                                                     "simulated", "track.geojson"]
    score = json.loads((out / "score.json").read_text())
    assert abs(score["max_abs_cross_track_m"] - run.metrics["max_abs_cross_track_m"]) <= 1e-6
    assert score["simulated"]["law"] == "smc-dubins" and score["simulated"]["mission_completed"]
    with (out / "legs.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == len(run.path.pieces)
    for row, flown in zip(rows, run.result.route_record.flown(0)):  # the legs the run flew after capture
        cell = row["max_abs_cross_track_m"]
        assert (cell == "") == math.isnan(flown["max_abs_cross_track_m"])
        assert cell == "" or abs(float(cell) - flown["max_abs_cross_track_m"]) <= 1e-6
    assert sum(row["max_abs_cross_track_m"] != "" for row in rows) >= 5
    geo = json.loads((out / "track.geojson").read_text())
    assert [f["properties"]["name"] for f in geo["features"]] == ["flown", "route"]


def test_a_log_without_a_needed_topic_names_it(flight, tmp_path):
    run, folder = flight
    times = run.result.trace.time_s[:50]
    path = write_ulog(tmp_path / "no_attitude.ulg", 10**15, {
        "vehicle_global_position": (times, {"lat": np.full(50, 47.0), "lon": np.full(50, 8.0),
                                            "alt_ellipsoid": np.full(50, 500.0)})})
    det = tmp_path / "det.csv"
    det.write_text("time_s,pixel_u,pixel_v\n0.5,640,360\n")
    result = runner.invoke(app, ["geolocate", str(path), "--detections", str(det), *CAMERA_ARGS, "--terrain-height-m",
                                 "0", "--mount-pan-deg", "0", "--mount-tilt-deg", "-90", "--out", str(tmp_path / "f.csv")])
    assert result.exit_code == 2 and "no topic 'vehicle_attitude'" in result.output
    result = runner.invoke(app, ["score", str(path), "--mission", str(folder / "m.plan"), "--out", str(tmp_path / "s")])
    assert result.exit_code == 2 and "no topic 'vehicle_attitude'" in result.output
    assert not (tmp_path / "s").exists()


def test_amsl_heights_need_the_geoid_offset(tmp_path):
    times = np.arange(0.0, 5.0, 0.1)
    q = {f"q[{k}]": np.full(times.shape, 1.0 if k == 0 else 0.0) for k in range(4)}
    path = write_ulog(tmp_path / "amsl.ulg", 10**15, {
        "vehicle_global_position": (times, {"lat": np.full(times.shape, 47.0), "lon": np.full(times.shape, 8.0),
                                            "alt": np.full(times.shape, 600.0)}),
        "vehicle_attitude": (times, q)}, formats={"vehicle_global_position": (("double", "lat"), ("double", "lon"),
                                                                               ("float", "alt"))})
    det = tmp_path / "det.csv"
    det.write_text("time_s,pixel_u,pixel_v\n1.0,640,360\n")
    args = ["geolocate", str(path), "--detections", str(det), *CAMERA_ARGS, "--terrain-height-m", "548",
            "--mount-pan-deg", "0", "--mount-tilt-deg", "-90", "--filter", "none"]
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "a.csv")])
    assert result.exit_code == 2 and "AMSL heights only" in result.output and "--geoid-offset-m" in result.output
    result = runner.invoke(app, [*args, "--geoid-offset-m", "48", "--out", str(tmp_path / "b.csv")])
    assert result.exit_code == 0, result.output
    with (tmp_path / "b.csv").open() as handle:
        row = next(csv.DictReader(handle))
    # straight down from h = 600 + 48 onto flat ground at 548: the point below, 100 m down
    assert (float(row["target_lat_deg"]), float(row["target_lon_deg"])) == pytest.approx((47.0, 8.0), abs=1e-9)


def test_not_a_log(tmp_path):
    fake = tmp_path / "x.ulg"
    fake.write_text("time_s,pixel_u\n")
    with pytest.raises(LogError, match="not a ULog file"):
        read_log(fake)
    result = runner.invoke(app, ["score", str(fake), "--out", str(tmp_path / "s")])
    assert result.exit_code == 2 and "not a ULog file" in result.output


def test_px4_sample_logs_end_to_end(tmp_path):
    # geolocation from a real log: a camera fixed looking down 60° from a SITL quadrotor
    det = tmp_path / "det.csv"
    det.write_text("time_s,pixel_u,pixel_v\n12.0,640,360\n20.0,,\n25.25,100,50\n")
    out = tmp_path / "fixes.csv"
    result = runner.invoke(app, ["geolocate", str(EVENTS), "--detections", str(det), *CAMERA_ARGS, "--terrain-height-m",
                                 "487.9", "--mount-pan-deg", "0", "--mount-tilt-deg", "-60", "--filter", "none",
                                 "--out", str(out)])
    assert result.exit_code == 0, result.output
    with out.open() as handle:
        rows = list(csv.DictReader(handle))
    assert [r["status"] for r in rows] == ["measured", "no-detection", "measured"]
    # the vehicle hovers ~2.5 m above the ground near its home: the fixes are within metres of it
    fix = np.array([[float(rows[0]["target_lat_deg"]), float(rows[0]["target_lon_deg"]), 487.9]])
    assert float(_distance_m(fix, np.array([[47.3977418, 8.545594, 487.9]]))[0]) < 20.0
    # its setpoints are one spot (takeoff, hold, land): fewer than 2 waypoints
    result = runner.invoke(app, ["score", str(EVENTS), "--out", str(tmp_path / "s")])
    assert result.exit_code == 2 and "fewer than 2 waypoints" in result.output
    # scored against a mission near home
    plan = tmp_path / "near.plan"
    plan.write_text(json.dumps({"fileType": "Plan", "version": 1, "mission": {
        "version": 2, "plannedHomePosition": [47.3977418, 8.545594, 488.0], "items": [
            {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, None, 47.3977, 8.5450, 50]},
            {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, None, 47.3978, 8.5470, 50]}]}}))
    result = runner.invoke(app, ["score", str(EVENTS), "--mission", str(plan), "--out", str(tmp_path / "s")])
    assert result.exit_code == 0, result.output
    score = json.loads((tmp_path / "s" / "score.json").read_text())
    assert score["airspeed_mps"] is None and score["wind_north_mps"] is None  # a quadrotor log without them
    assert 0.0 < score["rms_cross_track_m"] < 10.0 and score["samples"] > 100
    # the bench log has no global fix
    for command in (["score", str(SMALL), "--out", str(tmp_path / "t")],
                    ["geolocate", str(SMALL), "--detections", str(det), *CAMERA_ARGS, "--terrain-height-m", "0",
                     "--mount-pan-deg", "0", "--mount-tilt-deg", "-90", "--out", str(tmp_path / "t.csv")]):
        result = runner.invoke(app, command)
        assert result.exit_code == 2 and "no global position" in result.output
        assert len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "t").exists() and not (tmp_path / "t.csv").exists()


def _telemetry_csv(path, roll, pitch, yaw, pan, tilt):
    with path.open("w", newline="") as handle:
        sink = csv.writer(handle)
        sink.writerow(["time_s", "lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "yaw_deg", "pan_deg",
                       "tilt_deg", "pixel_u", "pixel_v"])
        for k, (u, v) in enumerate([(640, 360), (100, 80), (1200, 700), (900, 200)]):
            sink.writerow([k * 0.1, 47.0, 8.0, 600.0, roll, pitch, yaw, pan, tilt, u, v])
    return path


def test_csv_gimbal_frames(tmp_path):
    # A levelled gimbal at azimuth 100°, elevation −40°: the vehicle's roll and pitch do not move
    # its camera; in the heading frame its pan is counted from the vehicle's yaw (30°).
    cases = {"body": (0, 0, 0, 100, -40), "earth": (20, 5, 30, 100, -40), "heading": (20, 5, 30, 70, -40)}
    fixes = {}
    for frame, angles in cases.items():
        telemetry = _telemetry_csv(tmp_path / f"{frame}.csv", *angles)
        out = tmp_path / f"{frame}_fixes.csv"
        result = runner.invoke(app, ["geolocate", str(telemetry), *CAMERA_ARGS, "--terrain-height-m", "500",
                                     "--filter", "none", "--gimbal-frame", frame, "--out", str(out)])
        assert result.exit_code == 0, result.output
        with out.open() as handle:
            fixes[frame] = [(r["target_lat_deg"], r["target_lon_deg"]) for r in csv.DictReader(handle)]
    assert fixes["earth"] == fixes["body"] == fixes["heading"]
    assert len(set(fixes["body"])) == 4
    # the same angles in the body frame do depend on the roll
    telemetry = _telemetry_csv(tmp_path / "rolled.csv", *cases["earth"])
    out = tmp_path / "rolled_fixes.csv"
    assert runner.invoke(app, ["geolocate", str(telemetry), *CAMERA_ARGS, "--terrain-height-m", "500", "--filter",
                               "none", "--out", str(out)]).exit_code == 0
    with out.open() as handle:
        assert [(r["target_lat_deg"], r["target_lon_deg"]) for r in csv.DictReader(handle)] != fixes["body"]


def test_log_options_need_a_log(tmp_path):
    telemetry = _telemetry_csv(tmp_path / "t.csv", 0, 0, 0, 0, -90)
    for extra, message in ((["--detections", str(telemetry)], "--detections: applies to a flight log"),
                           (["--mount-pan-deg", "0"], "--mount-pan-deg: applies to a flight log"),
                           (["--gimbal-frame", "sideways"], "--gimbal-frame: 'sideways'")):
        result = runner.invoke(app, ["geolocate", str(telemetry), *CAMERA_ARGS, "--terrain-height-m", "500",
                                     *extra, "--out", str(tmp_path / "f.csv")])
        assert result.exit_code == 2 and message in result.output, result.output
    assert not (tmp_path / "f.csv").exists()


def test_a_gimbal_that_switches_frames_is_read_in_the_earth_frame(flight, tmp_path):
    run, _ = flight
    earth = read_log(write_flight_log(tmp_path / "e.ulg", run.result, HOME, aim_ned=AIM_NED, gimbal_frame="earth"))
    heading = read_log(write_flight_log(tmp_path / "h.ulg", run.result, HOME, aim_ned=AIM_NED, gimbal_frame="heading"))
    # a log whose gimbal reports the heading frame for its first half, then the earth frame
    name = "gimbal_device_attitude_status"
    half = len(earth.topics[name]) // 2
    fields = {k: np.concatenate([heading.topics[name].get(k)[:half], earth.topics[name].get(k)[half:]])
              for k in earth.topics[name].fields}
    mixed = replace(earth, topics={**earth.topics, name: replace(earth.topics[name], fields=fields)})
    times = np.array([5.0, 40.0, 100.0, 150.0])
    placeholder = {"time_s": times, "pixel_u": np.full(4, 640.0), "pixel_v": np.full(4, 360.0)}
    got = log_frames(mixed, placeholder, "DET.csv")
    want = log_frames(earth, placeholder, "DET.csv")
    assert got.gimbal == "gimbal_device_attitude_status (earth frame)"
    np.testing.assert_allclose(got.frames.attitude.camera_to_ned(), want.frames.attitude.camera_to_ned(), atol=1e-6)


def _thinned(log, keep):
    """The log with only the samples `keep` (a boolean mask over the position samples' times) of
    every topic logged at the flight's rate."""
    base = log.topics["vehicle_global_position"].time_s
    wanted = set(base[keep].tolist())
    topics = {}
    for name, topic in log.topics.items():
        if topic.time_s.size == base.size:
            mask = np.array([t in wanted for t in topic.time_s.tolist()])
            topic = replace(topic, time_s=topic.time_s[mask], fields={k: v[mask] for k, v in topic.fields.items()})
        topics[name] = topic
    return replace(log, topics=topics)


def test_score_of_an_unevenly_sampled_log(flight, tmp_path):
    # PX4 logs jitter and drop samples: a log keeping a random 30 % of the flight's samples (and its
    # ends) scores on a uniform grid, close to the flight's own figures
    run, folder = flight
    log = read_log(write_flight_log(tmp_path / "m.ulg", run.result, HOME, wind_mps=(2.0, -1.0)))
    rng = np.random.default_rng(3)
    keep = rng.random(log.topics["vehicle_global_position"].time_s.size) < 0.3
    keep[[0, -1]] = True
    radius = run.path.route.turn_radius_m
    score = score_log(_thinned(log, keep), folder / "m.plan", tmp_path, turn_radius_m=radius,
                      roll_time_constant_s=0.3)
    assert score.metrics["control_effort_rad2s"] == pytest.approx(run.metrics["control_effort_rad2s"], rel=0.02)
    assert score.metrics["reach_time_s"] == pytest.approx(run.metrics["reach_time_s"], abs=0.5)
    assert score.metrics["mission_time_s"] == pytest.approx(run.metrics["mission_time_s"], abs=0.5)
    assert score.metrics["max_abs_cross_track_m"] == pytest.approx(run.metrics["max_abs_cross_track_m"], abs=0.05)
    assert score.metrics["largest_sample_gap_s"] > 0.1


def test_local_position_only_log_uses_px4s_projection(flight, tmp_path):
    # Without vehicle_global_position, the referenced local position (PX4's map projection) gives
    # the same positions back
    run, folder = flight
    log = read_log(write_flight_log(tmp_path / "m.ulg", run.result, HOME))
    local_only = replace(log, topics={k: v for k, v in log.topics.items() if k != "vehicle_global_position"})
    from fwguide.flightlogs.poses import read_positions

    global_track = read_positions(log)
    local_track = read_positions(local_only, geoid_offset_m=0.0)
    assert local_track.source == "vehicle_local_position"
    distance = _distance_m(local_track.geodetic, global_track.geodetic)
    assert float(distance.max()) < 0.01  # float32 x, y of PX4's local position: mm over 700 m
    with pytest.raises(LogError, match="reference height is AMSL"):
        read_positions(local_only)


def test_detections_in_a_gap_are_rejected(flight, tmp_path):
    run, _ = flight
    log = read_log(write_flight_log(tmp_path / "g.ulg", run.result, HOME, aim_ned=AIM_NED))
    times = log.topics["vehicle_global_position"].time_s
    keep = (times < 50.0) | (times > 55.0)
    thinned = _thinned(log, keep)
    detections = {"time_s": np.array([10.0, 52.0]), "pixel_u": np.full(2, 640.0), "pixel_v": np.full(2, 360.0),
                  "line": np.array([2, 3])}
    with pytest.raises(Exception, match=r"DET.csv: line 3, column 'time_s': 52.0 s is in a 5.0\d* s gap"):
        log_frames(thinned, detections, "DET.csv")


def test_a_gimbal_without_frame_flags_warns_and_can_be_told(flight, tmp_path):
    run, _ = flight
    log = read_log(write_flight_log(tmp_path / "g.ulg", run.result, HOME, aim_ned=AIM_NED, gimbal_frame="earth"))
    name = "gimbal_device_attitude_status"
    legacy = replace(log, topics={**log.topics, name: replace(log.topics[name], fields={
        **log.topics[name].fields, "device_flags": np.full(len(log.topics[name]), 16)})})
    detections = {"time_s": np.array([10.0, 20.0]), "pixel_u": np.full(2, 640.0), "pixel_v": np.full(2, 360.0)}
    found = log_frames(legacy, detections, "DET.csv")
    assert found.gimbal.endswith("(earth frame)") and "YAW_LOCK" in found.note and "--gimbal-frame body" in found.note
    told = log_frames(legacy, detections, "DET.csv", gimbal_frame="heading")
    assert told.gimbal.endswith("(heading frame)") and told.note is None
    assert not np.allclose(told.frames.attitude.camera_to_ned(), found.frames.attitude.camera_to_ned())
    assert log_frames(log, detections, "DET.csv").note is None  # YAW_IN_EARTH_FRAME set: no doubt


def test_damaged_logs_are_one_line_errors(tmp_path):
    raw = EVENTS.read_bytes()
    header_overflow = bytearray(raw)
    header_overflow[8:16] = (2**64 - 1).to_bytes(8, "little")  # a header timestamp beyond int64
    bad_parameter = raw.replace(b"float EKF2_WIND_NSD", b"floa4 EKF2_WIND_NSD", 1)
    no_timestamp = raw.replace(b"uint64_t timestamp;", b"uint64_t timesta4;", 1)
    for name, data in (("overflow", bytes(header_overflow)), ("parameter", bad_parameter), ("stamp", no_timestamp)):
        path = tmp_path / f"{name}.ulg"
        path.write_bytes(data)
        result = runner.invoke(app, ["score", str(path), "--out", str(tmp_path / name)])
        assert result.exit_code in (0, 2), result.output
        assert "Traceback" not in result.output
        assert result.exit_code == 0 or len(result.output.strip().splitlines()) == 1, result.output


def test_score_refuses_what_is_not_the_flight(flight, tmp_path):
    run, folder = flight
    log = read_log(write_flight_log(tmp_path / "m.ulg", run.result, HOME))
    radius = run.path.route.turn_radius_m
    # a stray timestamp far after the flight: the samples cover a tiny part of the span
    stray = {}
    for name, topic in log.topics.items():
        if topic.time_s.size > 100:
            time_s = topic.time_s.copy()
            time_s[-1] = 1e5
            topic = replace(topic, time_s=time_s)
        stray[name] = topic
    with pytest.raises(LogError, match="a stray timestamp"):
        score_log(replace(log, topics=stray), folder / "m.plan", tmp_path, turn_radius_m=radius)
    # a mission on another continent
    far = tmp_path / "far.plan"
    far.write_text(json.dumps({"fileType": "Plan", "version": 1, "mission": {
        "version": 2, "plannedHomePosition": [-33.8, 151.0, 10.0], "items": [
            {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, None, -33.8, 151.0, 50]},
            {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, None, -33.81, 151.01, 50]}]}}))
    with pytest.raises(LogError, match="km from the mission's home"):
        score_log(log, far, tmp_path)
    # a velocity spike (1e5 m/s) is dropped, not flown
    local = log.topics["vehicle_local_position"]
    vy = local.get("vy").copy()
    vy[3000] = 1e5
    spiked = replace(log, topics={**log.topics, "vehicle_local_position": replace(local, fields={**local.fields, "vy": vy})})
    score = score_log(spiked, folder / "m.plan", tmp_path, turn_radius_m=radius, roll_time_constant_s=0.3)
    assert score.metrics["mission_time_s"] == pytest.approx(run.metrics["mission_time_s"], abs=0.1)


def test_outputs_are_checked_before_any_move(tmp_path):
    # a folder in the way of score.png: nothing of the new results replaces the old ones
    plan = tmp_path / "near.plan"
    plan.write_text(json.dumps({"fileType": "Plan", "version": 1, "mission": {
        "version": 2, "plannedHomePosition": [47.3977418, 8.545594, 488.0], "items": [
            {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, None, 47.3977, 8.5450, 50]},
            {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, None, 47.3978, 8.5470, 50]}]}}))
    out = tmp_path / "D"
    (out / "score.png").mkdir(parents=True)
    (out / "legs.csv").write_text("old\n")
    result = runner.invoke(app, ["score", str(EVENTS), "--mission", str(plan), "--out", str(out)])
    assert result.exit_code == 2 and "score.png" in result.output
    assert (out / "legs.csv").read_text() == "old\n" and not (out / "score.json").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    # and a FIFO is not replaced by geolocate's CSV
    fifo = tmp_path / "f.csv"
    os.mkfifo(fifo)
    det = tmp_path / "det.csv"
    det.write_text("time_s,pixel_u,pixel_v\n12,640,360\n")
    result = runner.invoke(app, ["geolocate", str(EVENTS), "--detections", str(det), *CAMERA_ARGS, "--terrain-height-m",
                                 "487.9", "--mount-pan-deg", "0", "--mount-tilt-deg", "-60", "--out", str(fifo)])
    assert result.exit_code == 2 and "not a regular file" in result.output
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
