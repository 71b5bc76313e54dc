"""The manoeuvre set: a car that turns, U-turns, changes speed across the loiter/convoy boundary,
stops and goes, drives at random, and hides, tracked with the camera in the loop.

Every case is a scenario mapping (what `fwguide run` reads), flown with `fly_tracking`, and judged
against the floors of docs/tracking.md ("Manoeuvres"):

- held: after capture no sample beyond 2·R_d, and on each manoeuvre-free stretch the mean
  distance within 5 % of R_d (a stretch: a steady segment of the target's track, from two pattern
  periods after the manoeuvre before it, at least one period long);
- in view: `target_in_view_fraction_after_capture` ≥ 0.99 (occlusions left out);
- reacquisition ≤ 10 s after each occlusion;
- auto mode: a switch within two estimate windows of each crossing of the loiter/convoy boundary
  by the target's speed that lasts at least that long (a car braking for a corner for a few
  seconds dips below it without asking for a switch), and never more than one switch per crossing.

The UAV flies at 20 m/s with a 30° bank limit (r = 70.6 m) at 100 m, its roll lagging (τ = 0.3 s,
at most 60°/s); R_d = 150 m, so loiter is
feasible up to 9.1 m/s of target speed through the air and convoy above. The camera: 800 px focal
length, 1280 × 720, the default gimbal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from fwguide.frames import min_turn_radius
from fwguide.scenario import scenario_from_mapping
from fwguide.scenario_tracking import build_target
from fwguide.targets import TargetTrack

AIRSPEED_MPS = 20.0
STANDOFF_M = 150.0
HELD_MAX_FRACTION = 2.0
MEAN_WITHIN_FRACTION = 0.05
IN_VIEW_FLOOR = 0.99
REACQUISITION_FLOOR_S = 10.0
SWITCH_WITHIN_WINDOWS = 2.0
CONDITIONS = {"still": {}, "wind": {"north_mps": 0.0, "east_mps": 0.2 * AIRSPEED_MPS},
              "turbulence": {"turbulence": "moderate"}}
UAV_DYNAMICS = {"roll_time_constant_s": 0.3, "bank_rate_limit_dps": 60.0}
"""A small fixed-wing's roll: the bank follows its command with τ = 0.3 s, at most 60°/s."""
CAMERA = {"focal_px": 800.0, "width_px": 1280, "height_px": 720}


@dataclass(frozen=True)
class Case:
    name: str
    mode: str
    target: dict[str, Any]
    duration_s: float
    start: tuple[float, float, float] = (-300.0, -150.0, 0.0)
    """UAV north, east, heading (deg) relative to the target's start."""


def _route(waypoints: list[list[float]], speeds: list[float], **extra: Any) -> dict[str, Any]:
    return {"motion": "route", "waypoints_m": waypoints, "leg_speeds_mps": speeds, **extra}


def cases() -> list[Case]:
    """The manoeuvre set, in each mode where the mode can fly it (convoy cannot follow a car that
    stops; loiter cannot circle one faster than 9.1 m/s)."""
    slow, fast = 0.3 * AIRSPEED_MPS, 0.7 * AIRSPEED_MPS
    out = []
    for mode, speed in (("loiter", slow), ("convoy", fast), ("auto", slow), ("auto", fast)):
        tag = f"{mode}-{speed:g}mps"
        out += [
            Case(f"turn90/{tag}", mode, _route([[2000.0, 0.0], [2000.0, 3000.0]], [speed]), 2000.0 / speed + 250.0),
            Case(f"uturn/{tag}", mode, _route([[2000.0, 0.0], [-1000.0, 0.0]], [speed]), 2000.0 / speed + 250.0),
            Case(f"random/{tag}", mode, {"motion": "random", "speed_min_mps": 0.8 * speed,
                                          "speed_max_mps": min(1.2 * speed, 0.8 * AIRSPEED_MPS), "seed": 1}, 600.0),
        ]
    for mode in ("loiter", "auto"):
        out.append(Case(f"stop-and-go/{mode}", mode, {"motion": "stop-and-go", "speed_mps": slow, "go_s": 60.0,
                                                      "stop_s": 30.0}, 500.0))
    out.append(Case("speed-change/auto", "auto",
                    _route([[2500.0, 0.0], [8500.0, 0.0], [10000.0, 0.0]], [slow, 0.8 * AIRSPEED_MPS, slow]), 1100.0))
    return out


def occlusion_cases() -> list[Case]:
    """A 20 s occlusion on a straight road, and one during which the car turns 60° at 3°/s."""
    out = []
    for mode, speed in (("loiter", 0.3 * AIRSPEED_MPS), ("convoy", 0.7 * AIRSPEED_MPS)):
        straight = 200.0 * speed
        out.append(Case(f"occlusion/{mode}", mode, _route([[straight * 2.0, 0.0]], [speed],
                                                          hidden_intervals_s=[[200.0, 220.0]]), 300.0))
        bend = math.radians(60.0)
        far = [straight + 3000.0 * math.cos(bend), 3000.0 * math.sin(bend)]
        target = _route([[straight, 0.0], far], [speed], turn_rate_max_dps=3.0)
        config = scenario_from_mapping(_mapping(Case("", mode, target, 10.0), "still")).target
        assert config is not None
        track = build_target(config)
        turn = _turn_interval(track)
        out.append(Case(f"occlusion-turning/{mode}", mode, {**target, "hidden_intervals_s": [list(turn)]},
                        turn[1] + 80.0))
    return out


def _turn_interval(track: TargetTrack) -> tuple[float, float]:
    """(start, end) of the track's first turning segment."""
    k = int(np.flatnonzero(track.turn_rate_rps != 0.0)[0])
    return float(track.start_s[k]), float(track.start_s[k + 1])


def _mapping(case: Case, condition: str) -> dict[str, Any]:
    north, east, heading = case.start
    return {
        "simulation": {"duration_s": case.duration_s, "dt_s": 0.05, "seed": 7},
        "uav": {"airspeed_mps": AIRSPEED_MPS, "bank_limit_deg": 30.0, "north_m": north, "east_m": east,
                "heading_deg": heading, "altitude_m": 100.0, **UAV_DYNAMICS},
        "wind": CONDITIONS[condition],
        "target": case.target,
        "camera": CAMERA,
        "tracking": {"mode": case.mode, "standoff_m": STANDOFF_M},
    }


def steady_stretches(track: TargetTrack, period_s: float, end_s: float) -> list[tuple[float, float]]:
    """Manoeuvre-free stretches: steady segments (no turn, no speed change) from two pattern
    periods after the previous manoeuvre, at least one period long, within the run."""
    stretches = []
    starts = list(track.start_s) + [end_s]
    for k in range(track.start_s.size):
        if track.turn_rate_rps[k] != 0.0 or track.acceleration_mps2[k] != 0.0:
            continue
        begin = float(starts[k]) + (2.0 * period_s if k > 0 else 0.0)
        finish = min(float(starts[k + 1]), end_s)
        if finish - begin >= period_s:
            stretches.append((begin, finish))
    return stretches


def judge(case: Case, condition: str) -> dict[str, Any]:
    """Fly one case in one condition; its measured figures and each floor's verdict."""
    from fwguide.experiments.runs.track import fly_tracking

    scenario = scenario_from_mapping(_mapping(case, condition), case.name)
    run = fly_tracking(scenario)
    result, m = run.result, run.metrics
    assert scenario.target is not None
    track = build_target(scenario.target)
    t, distance = result.time_s, result.column("distance_m")
    capture = m["capture_time_s"]
    period = m["pattern_period_s"] if math.isfinite(m["pattern_period_s"]) else 30.0
    captured = capture is not None and math.isfinite(capture)
    after = t >= (capture if captured else np.inf)
    worst = float(np.max(distance[after]) / STANDOFF_M) if captured else math.nan
    means = []
    for begin, finish in steady_stretches(track, period, float(t[-1])):
        inside = (t >= max(begin, capture if captured else begin)) & (t <= finish)
        if inside.sum() > 1:
            means.append(float(np.mean(distance[inside]) / STANDOFF_M - 1.0))
    worst_mean = max((abs(x) for x in means), default=math.nan)
    row = {"case": case.name, "condition": condition, "mode": case.mode, "capture_time_s": capture,
           "max_distance_over_standoff": worst, "stretches": len(means), "worst_stretch_mean_error": worst_mean,
           "in_view_after_capture": m["target_in_view_fraction_after_capture"],
           "reacquisition_time_s": m["reacquisition_time_s"], "reacquisitions_missed": m["reacquisitions_missed"],
           "mode_switches": m["mode_switches"], "recaptures": m["recaptures"]}
    row["held"] = bool(captured and worst <= HELD_MAX_FRACTION and (not means or worst_mean <= MEAN_WITHIN_FRACTION))
    row["in_view_ok"] = bool(row["in_view_after_capture"] is not None and row["in_view_after_capture"] >= IN_VIEW_FLOOR)
    hidden = scenario.target.hidden_intervals_s
    missed = m["reacquisitions_missed"]
    judged = bool(hidden) and missed is not None and math.isfinite(missed)  # an occlusion ended within the run
    row["reacquisition_ok"] = (None if not judged else bool(
        missed == 0 and m["reacquisition_time_s"] <= REACQUISITION_FLOOR_S))
    if case.mode == "auto":
        row.update(_switch_verdict(result, track, scenario))
    return row


def _switch_verdict(result: Any, track: TargetTrack, scenario: Any) -> dict[str, Any]:
    """Crossings of the loiter/convoy boundary by the true speed through the air, and the mode
    switches after each (within two estimate windows, at most one)."""
    from fwguide.tracking.choice import CONVOY, LOITER, choose_modes

    t = result.time_s
    truth = track.state(t)
    wind = scenario.wind
    speed = np.hypot(truth.north_mps - wind.north_mps, truth.east_mps - wind.east_mps)
    radius = float(min_turn_radius(AIRSPEED_MPS, math.radians(30.0)))
    wanted = choose_modes(speed / AIRSPEED_MPS, STANDOFF_M / radius, 0.2)
    mode = result.column("mode")
    window = scenario.tracking.estimate_window_s
    crossings = np.flatnonzero(np.diff(wanted) != 0) + 1
    late, extra = 0, 0
    allowed = SWITCH_WITHIN_WINDOWS * window
    for i, k in enumerate(crossings):
        if wanted[k] not in (LOITER, CONVOY):
            continue
        # Steps of the mode after the crossing, up to the next crossing (or the run's end).
        stop = crossings[i + 1] if i + 1 < len(crossings) else t.size
        segment = mode[k:stop]
        switches = int(np.count_nonzero(np.diff(segment)))
        reached = np.flatnonzero(segment == wanted[k])
        # A speed change is one that lasts as long as the switch is allowed to take: a car braking
        # for a corner for a few seconds crosses the boundary without asking for a switch.
        sustained = t[stop - 1] - t[k] >= allowed
        if sustained and (reached.size == 0 or t[k + reached[0]] - t[k] > allowed):
            late += 1
        extra += max(switches - 1, 0)
    return {"boundary_crossings": int(crossings.size), "late_switches": late, "extra_switches": extra,
            "switch_ok": late == 0 and extra == 0}


def quick_set() -> list[tuple[Case, str]]:
    """The reduced set CI flies (tests/experiments/test_manoeuvres.py): loitering a car through a 90° turn in
    still air, through stop-and-go in wind, and through a 20 s occlusion; convoying a fast car
    through a 90° turn."""
    everything = {c.name: c for c in cases() + occlusion_cases()}
    return [(everything["turn90/loiter-6mps"], "still"), (everything["stop-and-go/loiter"], "wind"),
            (everything["occlusion/loiter"], "still"), (everything["turn90/convoy-14mps"], "still")]
