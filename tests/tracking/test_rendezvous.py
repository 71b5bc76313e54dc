"""The CSC rendezvous with a moving point (tracking/rendezvous.py) and its use in convoy capture."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwguide.tracking.rendezvous import FINAL_TURNS as FINAL, FIRST_TURNS as FIRST, csc_path_at, rendezvous_plan_at

FIRST_TURNS, FINAL_TURNS = np.array(FIRST), np.array(FINAL)
PLAN_KEYS = ("ok", "time_s", "first_turn", "first_rad", "heading_rad", "final_turn", "side", "behind_m")


def csc_paths(x0, y0, h0, x1, y1, h1, radius_m):
    """(length, θ₁, ψ, ℓ, θ₂) of the four CSC types (RSR, LSL, RSL, LSR) as arrays (1, 4)."""
    rows = [csc_path_at(x0[0], y0[0], h0[0], x1[0], y1[0], h1[0], radius_m, FIRST[k], FINAL[k]) for k in range(4)]
    return tuple(np.array([[row[j] for row in rows]]) for j in range(5))


def rendezvous_plans(along, lateral, heading, speed, airspeed, radius, gap, offset, keep_out, horizon):
    plan = rendezvous_plan_at(along[0], lateral[0], heading[0], speed, airspeed, radius, gap, offset, keep_out, horizon)
    return {key: np.array([value]) for key, value in zip(PLAN_KEYS, plan)}

RADIUS_M = 70.0
AIRSPEED_MPS = 20.0


def fly_csc(x, y, heading, first_turn, first_rad, straight_heading, final_turn, final_rad, straight_m,
            radius_m=RADIUS_M, dt_s=1e-3, airspeed_mps=AIRSPEED_MPS, target_speed_mps=0.0):
    """Integrate a Dubins car through turn, straight, turn (Euler, independent of csc_position):
    (final x, y, heading, closest distance to a target at the origin moving along x)."""
    omega = airspeed_mps / radius_m
    phases = [(first_turn * omega, first_rad / omega), (0.0, straight_m / airspeed_mps),
              (final_turn * omega, final_rad / omega)]
    t, closest = 0.0, math.hypot(x, y)
    for rate, duration in phases:
        steps = int(math.ceil(duration / dt_s))
        step = duration / steps if steps else 0.0
        for _ in range(steps):
            # midpoint heading: second order, so the end point is accurate to ~mm
            mid = heading + 0.5 * rate * step
            x += airspeed_mps * math.cos(mid) * step
            y += airspeed_mps * math.sin(mid) * step
            heading += rate * step
            t += step
            closest = min(closest, math.hypot(x - target_speed_mps * t, y))
        if rate == 0.0:
            heading = straight_heading
    return x, y, heading, closest, t


@pytest.mark.parametrize("seed", range(6))
def test_csc_paths_reach_the_goal_pose(seed):
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = rng.uniform(-400.0, 400.0, 4)
    h0, h1 = rng.uniform(-math.pi, math.pi, 2)
    length, first, psi, straight, final = (v[0] for v in csc_paths([x0], [y0], [h0], [x1], [y1], [h1], RADIUS_M))
    finite = np.isfinite(length)
    assert finite[:2].all()  # equal-direction types always exist
    for kind in np.flatnonzero(finite):
        x, y, heading, _, _ = fly_csc(x0, y0, h0, FIRST_TURNS[kind], first[kind], psi[kind], FINAL_TURNS[kind],
                                      final[kind], straight[kind], dt_s=5e-3)
        assert math.hypot(x - x1, y - y1) < 0.05, kind
        assert abs(math.remainder(heading - h1, 2.0 * math.pi)) < 1e-6
        assert length[kind] == pytest.approx(RADIUS_M * (first[kind] + final[kind]) + straight[kind])


@pytest.mark.parametrize("along, lateral, heading_deg", [(0.0, 150.0, 90.0), (-105.0, 105.0, 135.0),
                                                          (0.0, 150.0, -90.0), (-300.0, -40.0, 180.0)])
def test_rendezvous_meets_the_moving_point_and_keeps_out(along, lateral, heading_deg):
    """The plan, flown by an independent integrator, is on the capture line at the meeting point
    behind the target when the plan says, heading along û, and never nearer than the keep-out."""
    speed, gap, offset, keep_out = 18.0, 98.0, 21.0, 90.0
    plan = rendezvous_plans(np.array([along]), np.array([lateral]), np.array([math.radians(heading_deg)]), speed,
                            AIRSPEED_MPS, RADIUS_M, gap, offset, keep_out, 900.0)
    assert plan["ok"][0]
    meet_time = plan["time_s"][0] - plan["behind_m"][0] / (AIRSPEED_MPS - speed)
    # Rebuild the segment lengths the plan implies from its meeting time.
    goal_x = -(gap + plan["behind_m"][0]) + speed * meet_time
    length, first, psi, straight, final = (v[0] for v in csc_paths(
        [along], [lateral], [math.radians(heading_deg)], [goal_x], [plan["side"][0] * offset], [0.0], RADIUS_M))
    kind = int(np.flatnonzero((FIRST_TURNS == plan["first_turn"][0]) & (FINAL_TURNS == plan["final_turn"][0])
                              & np.isclose(psi, plan["heading_rad"][0]))[0])
    x, y, heading, closest, flown_s = fly_csc(along, lateral, math.radians(heading_deg), FIRST_TURNS[kind],
                                              first[kind], psi[kind], FINAL_TURNS[kind], final[kind], straight[kind],
                                              dt_s=2e-3, target_speed_mps=speed)
    assert flown_s == pytest.approx(meet_time, abs=0.15)  # the path takes exactly the time to the meeting
    assert math.hypot(x - speed * flown_s - (-(gap + plan["behind_m"][0])), y - plan["side"][0] * offset) < 3.0
    assert abs(math.remainder(heading, 2.0 * math.pi)) < 1e-6
    assert closest >= keep_out - 0.5
    assert final[kind] <= math.pi  # the final turn is the short way, as the line-following law flies it


def test_no_plan_when_the_keep_out_cannot_be_kept():
    """Starting inside the keep-out there is no plan (the capture falls back to the other phases)."""
    plan = rendezvous_plans(np.array([-20.0]), np.array([0.0]), np.array([0.0]), 18.0, AIRSPEED_MPS, RADIUS_M, 98.0,
                            21.0, 90.0, 600.0)
    assert not plan["ok"][0]
    assert np.isinf(plan["time_s"][0])


def test_fast_target_beside_heading_away_is_captured_by_rendezvous():
    """Issue 13's slowest start (ρ = 0.7 against 0.2·v_u of wind, i.e. 0.9·v_a through the air,
    1.5·R_d beside the target heading away): 172 s with the line-following phases (194 s from
    behind at 135°); the rendezvous captures within 3·bound + 2 periods (measured 14.7 s and 63 s)."""
    from fwguide.experiments.thesis.capture_grid import Cell, fly_mode
    records = fly_mode([Cell(0.7, 1.4, "against", "convoy")], [(1.5, math.radians(90.0), "away"),
                                                                (1.5, math.radians(135.0), "away")], extra_s=150.0)
    for record in records:
        assert record["held"]
        assert record["capture_time_s"] >= record["capture_time_bound_s"]
        allowance = 3.0 * record["capture_time_bound_s"] + 2.0 * record["pattern_period_s"]
        assert record["capture_time_s"] <= allowance, record
