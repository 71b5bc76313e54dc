"""The quickest turn–straight–turn path onto a point moving straight ahead (convoy capture of a fast target).

Frame: the air mass at the moment of planning, x along the target's velocity through the air u
(its speed U = |u|), y to the right, the target at the origin; headings φ from x towards y (a
right turn increases φ). In the air mass the UAV is a Dubins car (speed v_a, radius r) and the
goal — the weave's entry point behind the target on the capture line at lateral s·q, heading
along û — moves at U: at time T it is at G(T) = (−g_e + U·T, s·q). The UAV meets it at T when a
path of length v_a·T reaches G(T); the earliest such T over the CSC paths (RSR, LSL, RSL, LSR) is
the plan. CSC rather than the full Dubins set: the straight's heading is fixed in the air mass
(the target flies straight), so the UAV can fly it as a heading hold and hand the final turn to
the path-following law on the capture line; a plan whose final turn goes the long way (> π) is
left out for the same reason (the law turns the short way).

Why: where U is close to v_a (e.g. ρ = 0.7 against a 0.2·v_a wind: U = 0.9·v_a), every metre the
UAV drops behind costs v_a/(v_a − U) = 10 s of catch-up, and every sideways metre flown on the way
costs U·(1 − cos)… of gap; the loiter-field fall-back and the line-following join spend both
freely (measured: 172 s from 1.5·R_d beside, heading away). A plan is flown only when it keeps
its distance to the target (`rendezvous_plan_at`'s keep-out), which the path-following phases
otherwise guarantee.

CSC geometry, with n(φ) = (−sin φ, cos φ) (right of the heading) and turn direction d (+1 right):
the turn centre is c = p + d·r·n(φ); for equal directions the straight runs along c₂ − c₁
(length |c₂ − c₁|), for opposite ones its heading is ψ = β + atan2(2·d₁·r, ℓ) with β the
bearing of c₂ − c₁ and ℓ = √(|c₂ − c₁|² − 4r²); the turns are θ₁ = (d₁(ψ − φ₀)) mod 2π and
θ₂ = (d₂(φ₁ − ψ)) mod 2π; the length r(θ₁ + θ₂) + ℓ.
"""

from __future__ import annotations

import math

import numpy as np

from fwguide.compiled import njit
from fwguide.paths.dubins import mod_two_pi

TWO_PI = 2.0 * math.pi
FIRST_TURNS = (1.0, -1.0, 1.0, -1.0)
FINAL_TURNS = (1.0, -1.0, -1.0, 1.0)
"""The four CSC types, in order: RSR, LSL, RSL, LSR."""
GRID_POINTS = 320
BEHIND_TURN_RADII = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0)
"""Meeting points on the capture line this many r behind the entry point are planned too (then
the UAV closes on the line at v_a − U): the room behind lets a UAV beside or ahead of the target
keep its distance where the entry point itself cannot be reached safely."""
KEEP_OUT_SAMPLES = 64
_GRID = np.linspace(0.0, 1.0, GRID_POINTS) ** 2
"""Plan times as shares of the horizon: a grid dense near zero."""
_KEEP_OUT_FRACTIONS = np.linspace(0.0, 1.0, KEEP_OUT_SAMPLES)


@njit
def csc_path_at(x0: float, y0: float, heading0: float, x1: float, y1: float, heading1: float, radius_m: float,
                first_turn: float, final_turn: float) -> tuple[float, float, float, float, float]:
    """(length, first turn θ₁, straight heading ψ, straight length ℓ, final turn θ₂) of the CSC path
    with turns `first_turn`, `final_turn` (±1) from pose 0 to pose 1. An opposite-direction type
    whose circles are nearer than 2r has length inf."""
    c1x = x0 + first_turn * radius_m * -math.sin(heading0)
    c1y = y0 + first_turn * radius_m * math.cos(heading0)
    c2x = x1 + final_turn * radius_m * -math.sin(heading1)
    c2y = y1 + final_turn * radius_m * math.cos(heading1)
    dx, dy = c2x - c1x, c2y - c1y
    centres = math.hypot(dx, dy)
    bearing = math.atan2(dy, dx)
    same = first_turn == final_turn
    inner = centres * centres - 4.0 * radius_m * radius_m
    straight = centres if same else math.sqrt(max(inner, 0.0))
    heading = bearing if same else bearing + math.atan2(2.0 * first_turn * radius_m, straight)
    first = mod_two_pi(first_turn * (heading - heading0))
    final = mod_two_pi(final_turn * (heading1 - heading))
    length = radius_m * (first + final) + straight
    if not (same or inner >= 0.0):
        length = math.inf
    return length, first, heading, straight, final


@njit
def csc_position_at(x0: float, y0: float, heading0: float, first_turn: float, first_rad: float, heading_rad: float,
                    straight_m: float, final_turn: float, radius_m: float, arc_m: float) -> tuple[float, float]:
    """Where a CSC path (from `csc_path_at`) is after `arc_m` of its length."""
    c1x = x0 + first_turn * radius_m * -math.sin(heading0)
    c1y = y0 + first_turn * radius_m * math.cos(heading0)
    turn1 = min(arc_m, radius_m * first_rad)
    h1 = heading0 + first_turn * turn1 / radius_m
    px = c1x - first_turn * radius_m * -math.sin(h1)
    py = c1y - first_turn * radius_m * math.cos(h1)
    run = min(max(arc_m - radius_m * first_rad, 0.0), straight_m)
    px, py = px + run * math.cos(heading_rad), py + run * math.sin(heading_rad)
    turn2 = max(arc_m - radius_m * first_rad - straight_m, 0.0)
    if turn2 > 0.0:
        c2x = px + final_turn * radius_m * -math.sin(heading_rad)
        c2y = py + final_turn * radius_m * math.cos(heading_rad)
        h2 = heading_rad + final_turn * turn2 / radius_m
        return c2x - final_turn * radius_m * -math.sin(h2), c2y - final_turn * radius_m * math.cos(h2)
    return px, py


@njit
def _closest_approach(along_m: float, lateral_m: float, heading_rad: float, first_turn: float, first_rad: float,
                      psi: float, straight: float, final_turn: float, radius_m: float, length: float, speed: float,
                      airspeed: float) -> float:
    """The nearest the path comes to the target (moving at U along x), over KEEP_OUT_SAMPLES points."""
    extent = length if math.isfinite(length) else 0.0
    closest = math.inf
    for j in range(KEEP_OUT_SAMPLES):
        arc = extent * _KEEP_OUT_FRACTIONS[j]
        px, py = csc_position_at(along_m, lateral_m, heading_rad, first_turn, first_rad, psi, straight, final_turn,
                                 radius_m, arc)
        distance = math.hypot(px - speed * (arc / airspeed), py)
        if distance != distance:
            return math.nan
        closest = min(closest, distance)
    return closest


@njit
def rendezvous_plan_at(along_m: float, lateral_m: float, heading_rad: float, target_speed_mps: float,
                       airspeed_mps: float, radius_m: float, entry_gap_m: float, line_offset_m: float,
                       keep_out_m: float, horizon_s: float) -> tuple[bool, float, float, float, float, float, float,
                                                                     float]:
    """The quickest safe CSC rendezvous with the entry point on either capture line, for one UAV.

    Inputs in the frame of the module docstring: the UAV's along-track and lateral position
    relative to the target, its heading relative to û, U, v_a, r, g_e, q, the keep-out distance
    the whole path must keep from the target, and the longest plan considered. Returns (ok: a plan
    exists, time_s: T to the meeting point plus the closing from there, Δ/(v_a − U), first_turn
    ±1, first_rad, heading_rad ψ relative to û, final_turn ±1, side ±1 (the capture line),
    behind_m Δ (the meeting point behind the entry point))."""
    speed, airspeed, radius = target_speed_mps, airspeed_mps, radius_m
    best_ok, best_time, best_first_turn, best_first = False, math.inf, 1.0, 0.0
    best_heading, best_final_turn, best_side, best_behind = 0.0, 1.0, 1.0, 0.0
    closing = max(airspeed - speed, 1e-3)
    slack = np.empty((GRID_POINTS, 4))
    first_grid = np.empty((GRID_POINTS, 4))
    final_grid = np.empty((GRID_POINTS, 4))
    for side in (1.0, -1.0):
        for behind_r in BEHIND_TURN_RADII:
            behind = behind_r * radius
            meet = entry_gap_m + behind
            for k in range(GRID_POINTS):
                time = horizon_s * _GRID[k]
                for kind in range(4):
                    length, first, _, _, final = csc_path_at(along_m, lateral_m, heading_rad, -meet + speed * time,
                                                             side * line_offset_m, 0.0, radius, FIRST_TURNS[kind],
                                                             FINAL_TURNS[kind])
                    slack[k, kind] = airspeed * time - length
                    first_grid[k, kind] = first
                    final_grid[k, kind] = final
            for kind in range(4):
                # A root is where the slack crosses zero continuously: a turn wrapping through 2π, or
                # an opposite-direction type appearing, jumps the length by up to 2πr and is no meeting.
                found = False
                interval = 0
                for k in range(GRID_POINTS - 1):
                    before, after = slack[k, kind], slack[k + 1, kind]
                    if math.isfinite(before) and abs(first_grid[k + 1, kind] - first_grid[k, kind]) < math.pi and \
                            abs(final_grid[k + 1, kind] - final_grid[k, kind]) < math.pi and before < 0.0 and \
                            after >= 0.0:
                        found, interval = True, k
                        break
                there = slack[0, kind] >= 0.0  # already at the meeting point
                if there:
                    plan_time = 0.0
                elif found:
                    s_low, s_high = slack[interval, kind], slack[interval + 1, kind]
                    t_low, t_high = horizon_s * _GRID[interval], horizon_s * _GRID[interval + 1]
                    plan_time = t_low + (-s_low / (s_high - s_low)) * (t_high - t_low)
                else:
                    continue
                length, first, psi, straight, final = csc_path_at(along_m, lateral_m, heading_rad,
                                                                  -meet + speed * plan_time, side * line_offset_m, 0.0,
                                                                  radius, FIRST_TURNS[kind], FINAL_TURNS[kind])
                arrival = airspeed * plan_time
                if not (abs(arrival - length) <= max(2.0, 0.02 * arrival)) or not math.isfinite(length) or \
                        not final <= math.pi:
                    continue
                # The path must keep its distance: sample it against the target moving at U along x.
                closest = _closest_approach(along_m, lateral_m, heading_rad, FIRST_TURNS[kind], first, psi, straight,
                                            FINAL_TURNS[kind], radius, length, speed, airspeed)
                if not closest >= keep_out_m:
                    continue
                total = plan_time + behind / closing
                if total < best_time:
                    best_ok, best_time, best_first_turn, best_first = True, total, FIRST_TURNS[kind], first
                    best_heading, best_final_turn, best_side, best_behind = psi, FINAL_TURNS[kind], side, behind
    return best_ok, best_time, best_first_turn, best_first, best_heading, best_final_turn, best_side, best_behind
