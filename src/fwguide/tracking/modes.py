"""Running the tracking mode, THESIS §10 (the choice itself: `tracking.choice`).

`TrackingController` runs a mode per UAV: "loiter" and
"convoy" are the operator's choice (with a warning and the expected error when infeasible);
"auto" approaches the target while it averages the target's speed over `estimate_window_s` —
with convoy's capture when the running estimate points to convoy, else on a loiter circle that
can be flown at that speed — then chooses, and re-chooses when a lightly smoothed estimate has
pointed to the other pattern for 1.5 windows net (docs/tracking.md, "Auto mode's re-choice").
Where neither mode meets the allowed error, auto convoys (the run warns); for a target that is not
slower than the UAV its mode is "none", and it chases on the loiter circle.
Capture and the guard: `TrackingController` (docs/tracking.md, "Capture and the guard").
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from fwguide.frames import min_turn_radius, wrap_angle
from fwguide.messages import PathErrors
from fwguide.paths.base import select_errors
from fwguide.messages import Kinematics
from fwguide.messages import TargetState
from fwguide.targets import velocity_through_air
from fwguide.tracking import regulated, speed_range
from fwguide.tracking.capture import capture_band_fraction, capture_time_bounds_s
from fwguide.tracking.convoy import INTERCEPT_BEYOND_TURN_RADII, ConvoyGeometry
from fwguide.tracking.convoy_state import (CIRCLING, ConvoyState, FALL_BACK, JOIN, REGULATED, RENDEZVOUS, SETTLE_IN,
                                           SETTLE_OUT, WEAVE, where_state)
from fwguide.tracking.choice import APPROACH, CONVOY, LOITER, NONE, choose_modes
from fwguide.tracking.loiter import LoiterGeometry, relative_period_s
from fwguide.tracking.weave import predicted_convoy_deviation, weave_period_s

GUARD_BAND_FACTOR, GUARD_BAND_MIN = 2.0, 0.5
"""The guard's band: |R − R_d| beyond max(2·b, 0.5)·R_d for a weave period means the pattern is lost."""
AHEAD_MARGIN_TURN_RADII = 0.5
"""The guard's "ahead of the target": more than this many turn radii along its track."""
GEOMETRY_REFRESH_RATIO = 0.02
"""Capture rebuilds the weave's geometry once the speed estimate has moved this far (share of v_a)."""
FAR_LOST_FRACTION = 1.5
"""The guard: a UAV on the pattern farther than this many R_d from the target has lost it at once."""
PATTERN_TURN_RAD = np.radians(30.0)
"""The guard: a target that has turned this far from the course the weave was captured on has moved
the pattern (a route's corner, a U-turn): capture again along the new course."""
APPROACH_MARGIN = 1.05
"""Auto mode approaches on a circle this much wider than the smallest flyable one, r(1 + ρ)²."""
RECHOICE_HOLD_WINDOWS = 1.5
"""Auto re-chooses once the new choice has been wanted for this many estimate windows, net: the
hold clock runs up while the decision estimate points to another pattern and back down while it
points to the one flown (an estimate that hovers at the boundary does not restart it)."""
DECISION_TIME_CONSTANT_WINDOWS = 0.1
"""The re-choice's speed estimate: time constant this many estimate windows (it only has to
smooth the camera's frame-to-frame noise; the hold does the rest)."""
CATCH_UP_DISTANCE_FRACTION = 1.5
"""With an airspeed range, a UAV farther than this many R_d from the target flies the top speed."""
JOIN_SLOWING_FRACTION = 1.0
"""Joining convoy's capture line with a range, the command falls from v_max to the pattern's
airspeed over the last R_d to the entry point. Joining at v_max onto a geometry built for the
pattern's slower airspeed overran it: on the capture grid with the 70–100 % range, 87 of 1536
convoy runs dipped below 0.85·R_d during capture (to 0.35·R_d)."""


@dataclass(frozen=True)
class ControllerState:
    mode: np.ndarray
    convoy: ConvoyState
    speed_estimate_mps: np.ndarray
    candidate: np.ndarray
    candidate_time_s: np.ndarray
    switches: np.ndarray
    time_s: float
    outside_band_s: np.ndarray
    """How long each convoying UAV has been out of its capture band (the guard's clock)."""
    recaptures: np.ndarray
    """How often the guard sent each UAV back to capture."""
    provisional: np.ndarray
    """Auto, before its first choice: the mode the running estimate points to (a convoy target is
    approached with convoy's capture rather than on a circle)."""
    smoothed_velocity_mps: np.ndarray | None = None
    """(N, 2) the target's ground velocity, smoothed (`TrackingController.velocity_smoothing_s`)."""
    decision_estimate_mps: np.ndarray | None = None
    """Auto: the speed estimate its re-choice is made on (time constant
    DECISION_TIME_CONSTANT_WINDOWS·estimate_window_s)."""
    airspeed_command_mps: np.ndarray | None = None
    """Per UAV, the airspeed the pattern asks of the plant (None: the plant's cruise). The
    tracking mode is the path provider: it returns this beside its errors."""
    loiter_direction: np.ndarray | None = None
    """Per UAV, the loiter circle's sense (+1 clockwise); None: `TrackingController.direction`.
    Auto switching to loiter from convoy's circle keeps the sense it circles in (reversing at R_d
    took the UAV out to 2.16·R_d, measured)."""


def air_relative_speed(seen: TargetState, kinematics: Kinematics) -> np.ndarray:
    """|v_t − w|: the target's speed through the air, which sets ρ for both patterns."""
    return np.hypot(*velocity_through_air(seen, kinematics))


def air_frame_kinematics(kinematics: Kinematics, mask: np.ndarray) -> Kinematics:
    """The kinematics of the UAVs in `mask` as seen from the air mass (ground velocity = air
    velocity, no wind), for the convoy, whose errors are in that frame."""
    airspeed = kinematics.airspeed_mps
    return replace(
        kinematics,
        ground_north_mps=np.where(mask, airspeed * kinematics.cos_heading, kinematics.ground_north_mps),
        ground_east_mps=np.where(mask, airspeed * kinematics.sin_heading, kinematics.ground_east_mps),
        wind_north_mps=np.where(mask, 0.0, kinematics.wind_north_mps),
        wind_east_mps=np.where(mask, 0.0, kinematics.wind_east_mps))


@dataclass(frozen=True)
class TrackingController:
    """Per-UAV mode logic and the errors the Dubins law flies. `mode`: auto, loiter or convoy.

    Capture and guard (docs/tracking.md, "Capture"): loiter's vector field captures the circle
    from anywhere by itself. A convoying UAV starts in capture (`ConvoyGeometry`: join a line from
    behind, or fall back first when ahead) and hands over to the weave at its entry phase. The
    guard sends a UAV on the thesis's weave back to capture when it is ahead of the target, or out
    of the band R_d·(1 ± b) for longer than one weave period (b = `capture.capture_band_fraction`).
    The regulated weave and its circle (phases REGULATED, CIRCLING) have no guard: they follow the
    target from wherever they are."""

    mode: str
    standoff_m: float | np.ndarray
    turn_radius_m: float
    airspeed_mps: float
    allowed_error_fraction: float = 0.2
    direction: int = 1
    estimate_window_s: float = 10.0
    velocity_smoothing_s: float = 0.0
    """With a camera: the patterns fly on the estimate's velocity smoothed with this time constant
    (a filtered velocity is noisy from frame to frame; the weave's lines are laid along it)."""
    convoy_pattern: str = "regulated"
    """Convoy's pattern (`tracking.convoy.PATTERNS`): the gap-regulated weave (where it fits) or the
    thesis's."""
    min_airspeed_mps: float | None = None
    """With `max_airspeed_mps`: the airspeed range the patterns may command (`tracking.speed_range`;
    `airspeed_mps` is then the cruise). None: every pattern at `airspeed_mps`."""
    max_airspeed_mps: float | None = None
    bank_limit_rad: float | None = None
    """φ_max, for loiter's feasibility with an airspeed range (needed with one)."""

    def __post_init__(self) -> None:
        if self.mode not in ("auto", "loiter", "convoy"):
            raise ValueError(f"mode = {self.mode!r}: allowed: auto, loiter, convoy")
        if (self.min_airspeed_mps is None) != (self.max_airspeed_mps is None) or \
                (self.min_airspeed_mps is not None and self.bank_limit_rad is None):
            raise ValueError("an airspeed range needs min_airspeed_mps, max_airspeed_mps and bank_limit_rad")

    @property
    def _fastest_mps(self) -> float:
        return float(self.airspeed_mps if self.max_airspeed_mps is None else self.max_airspeed_mps)

    @property
    def speed_range(self) -> tuple[float, float] | None:
        if self.min_airspeed_mps is None or self.max_airspeed_mps is None:
            return None
        return self.min_airspeed_mps, self.max_airspeed_mps

    def pattern_airspeed(self, target_speed_mps: ArrayLike, convoy: ArrayLike) -> np.ndarray:
        """The airspeed each UAV's pattern flies for a target at |u| through the air: loiter's or
        convoy's (`speed_range.pattern_airspeed`); the cruise without a range."""
        speed = np.asarray(target_speed_mps, dtype=float)
        limits = self.speed_range
        if limits is None:
            return np.full(speed.shape, float(self.airspeed_mps))
        if self.convoy_pattern == "thesis":
            # The thesis's weave is a constant-airspeed pattern (its S-turn capture, measured with a
            # range, kept gaining the gap it is there to lose): it flies the cruise.
            convoy_speed = np.full(speed.shape, float(self.airspeed_mps))
        else:
            convoy_speed = speed_range.pattern_airspeed(speed, *limits, speed_range.CONVOY_SPEED_RATIO)
            # Slower only where the regulated weave fits at that speed: elsewhere the thesis's
            # weave is flown, a constant-airspeed pattern (measured on Table 1's cells: at
            # ρ = 0.3–0.4, R_d ≤ 1.6·r its mean distance drifted 27–113 % off R_d at the slower
            # airspeed; at the cruise it holds).
            fits = regulated.fits(speed / convoy_speed, self.turn_radius_m, self.standoff_m)
            convoy_speed = np.where(fits, convoy_speed, float(self.airspeed_mps))
            # A target the regulated pattern circles at top speed is circled there (as without a
            # range), not weaved around at a lower speed whose wider weave does worse.
            circled = regulated.can_circle(speed / limits[1], self.standoff_m, self.turn_radius_m)
            convoy_speed = np.where(circled, limits[1], convoy_speed)
        return np.where(convoy, convoy_speed, speed_range.pattern_airspeed(speed, *limits, speed_range.LOITER_SPEED_RATIO))

    def commanded_airspeed(self, pattern_mps: np.ndarray, distance_m: np.ndarray, convoying: np.ndarray,
                           phase: np.ndarray, to_entry_m: np.ndarray) -> np.ndarray:
        """The airspeed command: the pattern's, but the top of the range while catching up (farther
        than CATCH_UP_DISTANCE_FRACTION·R_d, or on convoy's rendezvous): the pattern's airspeed is
        only just above the target's. Joining convoy's capture line, v_max while farther than
        JOIN_SLOWING_FRACTION·R_d from the entry point (`to_entry_m`: the distance to it, its
        along-track part counted only behind it), then linearly down to the pattern's airspeed."""
        assert self.max_airspeed_mps is not None  # called with a range only
        standoff = np.asarray(self.standoff_m, dtype=float)
        far = distance_m > CATCH_UP_DISTANCE_FRACTION * standoff
        rendezvous = convoying & (phase == RENDEZVOUS)
        joining = convoying & (phase == JOIN)
        share = np.clip(to_entry_m / (JOIN_SLOWING_FRACTION * standoff), 0.0, 1.0)
        joined = pattern_mps + (self.max_airspeed_mps - pattern_mps) * share
        return np.where(joining, joined, np.where(far | rendezvous, self.max_airspeed_mps, pattern_mps))

    # Built once per controller (it is frozen): they were rebuilt at every access, several times a step.
    @functools.cached_property
    def loiter(self) -> LoiterGeometry:
        return LoiterGeometry(self.standoff_m, self.direction,
                              intercept_beyond_m=self.standoff_m + INTERCEPT_BEYOND_TURN_RADII * self.turn_radius_m)

    @functools.cached_property
    def convoy(self) -> ConvoyGeometry:
        return ConvoyGeometry(self.standoff_m, self.turn_radius_m, pattern=self.convoy_pattern)

    def mode_choice(self, speed_mps: ArrayLike) -> np.ndarray:
        """`choose_modes` for a target at |u| through the air (LOITER, CONVOY or NONE), with the
        airspeed range where one is set: loiter's exact condition with the range, convoy's ratio
        at the airspeed its pattern flies."""
        speed = np.asarray(speed_mps, dtype=float)
        over = np.asarray(self.standoff_m, dtype=float) / self.turn_radius_m
        limits = self.speed_range
        if limits is None:
            return choose_modes(speed / self.airspeed_mps, over, self.allowed_error_fraction)
        assert self.bank_limit_rad is not None  # __post_init__: a range comes with the bank limit
        loiter = speed_range.loiter_feasible_with_range(speed, self.standoff_m, self.bank_limit_rad, *limits)
        return choose_modes(speed / self.pattern_airspeed(speed, True), over, self.allowed_error_fraction,
                            loiter_feasible=loiter)

    def _decide(self, speed_mps: np.ndarray) -> np.ndarray:
        """Auto's choice: the pattern it flies. Where neither mode meets the allowed error and the
        target is slower than the UAV, that is convoy (flown at the larger error; the run's
        warnings say so): "none" and "convoy" are then the same flight, and a choice hovering
        between them must not count as a switch."""
        speed = np.asarray(speed_mps, dtype=float)
        chosen = self.mode_choice(speed)
        slower = (speed > 0.0) & (speed < self.pattern_airspeed(speed, True))
        return np.where((chosen == NONE) & slower, float(CONVOY), chosen)

    def initial(self, count: int, target_speed_mps: ArrayLike, target_course_rad: ArrayLike) -> ControllerState:
        """`target_speed_mps`: the target's speed through the air, |v_t − w|."""
        fixed = {"loiter": LOITER, "convoy": CONVOY, "auto": APPROACH}[self.mode]
        speed = np.broadcast_to(np.asarray(target_speed_mps, dtype=float), (count,)).copy()
        convoy = self.convoy.start(count, np.clip(speed / self.airspeed_mps, 1e-3, 0.999), target_course_rad)
        zeros = np.zeros(count)
        return ControllerState(np.full(count, float(fixed)), convoy, speed if self.mode != "auto" else zeros,
                               np.full(count, float(fixed)), zeros.copy(), zeros.copy(), 0.0, zeros.copy(),
                               zeros.copy(), np.full(count, float(fixed)))

    def capture_plan(self, north_m: np.ndarray, east_m: np.ndarray, kinematics: Kinematics,
                     target: TargetState) -> dict[str, np.ndarray]:
        """Before flying, per UAV: the pattern it will fly (convoy's weave or not: a target slow
        enough for the regulated pattern's circle is judged as loiter), the capture band b,
        the pattern period and the capture-time lower bound (`capture.capture_time_bound_s`),
        for the target's velocity now. Auto mode is judged by the mode it would choose."""
        count = np.shape(north_m)[0]
        wind_n = np.broadcast_to(np.asarray(kinematics.wind_north_mps, dtype=float), (count,))
        wind_e = np.broadcast_to(np.asarray(kinematics.wind_east_mps, dtype=float), (count,))
        target_n = np.broadcast_to(target.north_mps, (count,))
        target_e = np.broadcast_to(target.east_mps, (count,))
        speed = np.hypot(target_n - wind_n, target_e - wind_e)
        standoff = np.broadcast_to(np.asarray(self.standoff_m, dtype=float), (count,))
        radius = np.broadcast_to(np.asarray(self.turn_radius_m, dtype=float), (count,))
        if self.mode == "auto":
            convoy = self._decide(speed) == CONVOY
        else:
            convoy = np.full(count, self.mode == "convoy")
        flown = self.pattern_airspeed(speed, convoy)
        ratio = speed / flown
        if self.convoy_pattern == "regulated":
            # Convoy's capture circles a target slow enough to circle: that is loiter's pattern,
            # judged by loiter's band, period and bound.
            convoy = convoy & ~regulated.can_circle(ratio, standoff, radius)
        feasible = ratio < 1.0
        clipped = np.clip(ratio, 1e-3, 0.999)
        deviation = np.array([predicted_convoy_deviation(rho, c) if is_convoy else 0.0
                              for rho, c, is_convoy in zip(clipped, standoff / radius, convoy)])
        band = cast(np.ndarray, capture_band_fraction(self.allowed_error_fraction, deviation))  # deviation is (N,)
        period = np.where(convoy, weave_period_s(clipped, radius, flown),
                          [relative_period_s(rho, s, v) if ok else np.inf
                           for rho, s, v, ok in zip(clipped, standoff, flown, feasible)])
        # The bound holds for the fastest the UAV may fly and, with a range, its tightest turn (at
        # v_min: measured, a UAV turning round at 14 m/s beat the bound taken with r at 20 m/s), so
        # it stays a lower bound on the capture time.
        bound_radius = radius
        if self.speed_range is not None:
            assert self.bank_limit_rad is not None  # __post_init__: a range comes with the bank limit
            bound_radius = np.minimum(radius, min_turn_radius(self.speed_range[0], self.bank_limit_rad,
                                                              kinematics.gravity_mps2))
        bound = capture_time_bounds_s(north_m - target.north_m, east_m - target.east_m, kinematics.heading_rad,
                                      target_n, target_e, self._fastest_mps, bound_radius, standoff, band,
                                      wind_north_mps=wind_n, wind_east_mps=wind_e, convoy=convoy)
        return {"convoy": convoy, "band_fraction": band, "period_s": period, "bound_s": bound}

    def convoying(self, state: ControllerState, seen: TargetState, kinematics: Kinematics) -> np.ndarray:
        """UAVs flying convoy mode now (its capture or its weave)."""
        return _flies_convoy(state.mode, state.provisional, air_relative_speed(seen, kinematics) < self._fastest_mps)

    def weaving(self, state: ControllerState, seen: TargetState, kinematics: Kinematics) -> np.ndarray:
        """UAVs on the weave itself, which the full-domain Dubins surface flies."""
        return self.convoying(state, seen, kinematics) & _on_pattern(state.convoy.phase)

    def step(self, state: ControllerState, north_m: np.ndarray, east_m: np.ndarray, kinematics: Kinematics,
             seen: TargetState, dt_s: float) -> tuple[PathErrors, ControllerState]:
        """(PathErrors for the law, new state) for UAVs seeing the target estimate `seen`."""
        time_s = state.time_s + dt_s
        smoothed = state.smoothed_velocity_mps
        if self.velocity_smoothing_s > 0.0:
            measured = np.stack(np.broadcast_arrays(seen.north_mps, seen.east_mps), axis=-1).astype(float)
            gain = min(dt_s / self.velocity_smoothing_s, 1.0)
            smoothed = measured if smoothed is None else smoothed + gain * (measured - smoothed)
            seen = TargetState(seen.north_m, seen.east_m, smoothed[:, 0], smoothed[:, 1], seen.turn_rate_rps)
        speed_seen = air_relative_speed(seen, kinematics)
        estimate = state.speed_estimate_mps
        mode, candidate, since, switches = state.mode, state.candidate, state.candidate_time_s, state.switches
        loiter_direction = state.loiter_direction
        provisional = state.provisional
        if self.mode == "auto" and np.any(mode == APPROACH):
            first_estimate = np.where(state.time_s == 0.0, speed_seen, estimate)
            provisional = np.where(mode == APPROACH, self._decide(first_estimate), mode)
        # The running speed estimate (time constant estimate_window_s; auto: a running mean over
        # the first window) sets the patterns' geometry in every mode: a filtered velocity is
        # noisy from frame to frame, and the weave's α, q and g_e should not follow that noise.
        if self.mode == "auto":
            weight = min(dt_s / max(time_s, dt_s), 1.0) if time_s <= self.estimate_window_s else \
                dt_s / self.estimate_window_s
        else:
            weight = min(dt_s / self.estimate_window_s, 1.0)
        estimate = estimate + weight * (speed_seen - estimate)
        deciding = state.decision_estimate_mps
        if self.mode == "auto":
            # The re-choice's own estimate (after the first window's running mean): time
            # constant W/10, and a choice wanted for 1.5·W net. A sustained change is followed
            # within 2·W; a car that slows for a corner for 10 s (W = 10 s) is not followed
            # (measured: with W/2 and a hold of W that restarted, it was; docs/tracking.md).
            if deciding is None or time_s <= self.estimate_window_s:
                deciding = estimate
            else:
                gain = min(dt_s / (DECISION_TIME_CONSTANT_WINDOWS * self.estimate_window_s), 1.0)
                deciding = deciding + gain * (speed_seen - deciding)
            if time_s >= self.estimate_window_s:
                wanted = self._decide(deciding)
                first = mode == APPROACH
                mode = np.where(first, wanted, mode)
                since = np.where(wanted != mode, since + dt_s, np.maximum(since - dt_s, 0.0))
                candidate = np.where(wanted != mode, wanted, candidate)
                commit = since >= RECHOICE_HOLD_WINDOWS * self.estimate_window_s
                switches = switches + commit
                to_loiter = commit & (candidate == LOITER)
                if np.any(to_loiter):
                    circling = state.convoy.phase == CIRCLING
                    default = np.full(mode.shape, float(self.direction))
                    previous = default if loiter_direction is None else loiter_direction
                    loiter_direction = np.where(to_loiter, np.where(circling, state.convoy.circulation, default),
                                                previous)
                mode = np.where(commit, candidate, mode)
                since = np.where(commit, 0.0, since)
        ground_n, ground_e = kinematics.ground_north_mps, kinematics.ground_east_mps
        wind_n, wind_e = kinematics.wind_north_mps, kinematics.wind_east_mps
        loiter = self.loiter if loiter_direction is None else replace(self.loiter, direction=loiter_direction)
        slower = speed_seen < self._fastest_mps
        convoying = _flies_convoy(mode, provisional, slower)
        # The circle's errors only where some UAV flies it: they are most of a convoy step's cost.
        loiter_errors = None if convoying.size and np.all(convoying) else \
            loiter.errors(north_m, east_m, ground_n, ground_e, seen, kinematics.airspeed_mps, wind_n, wind_e)
        approaching = (mode == APPROACH) & ~convoying
        if np.any(approaching):
            assert loiter_errors is not None  # an approaching UAV is not convoying
            # Approach on a circle that can be flown at the speed seen so far (never inside R_d):
            # an infeasible circle is cut on its upwind side, which is how the approach used to dive.
            ratio_seen = np.minimum(np.where(time_s > dt_s, estimate, speed_seen) / self.airspeed_mps, 0.999)
            flyable = APPROACH_MARGIN * self.turn_radius_m * (1.0 + ratio_seen) ** 2
            circle = np.maximum(self.standoff_m, flyable)
            approach = LoiterGeometry(circle, self.direction,
                                      intercept_beyond_m=circle + INTERCEPT_BEYOND_TURN_RADII * self.turn_radius_m)
            loiter_errors = select_errors(approaching, approach.errors(north_m, east_m, ground_n, ground_e, seen,
                                                                 kinematics.airspeed_mps, wind_n, wind_e), loiter_errors)
        was = _flies_convoy(state.mode, state.provisional, slower)
        convoy_state = state.convoy
        outside, recaptures = state.outside_band_s, state.recaptures
        entering = convoying & ~was
        # The pattern's airspeed (with a range, commanded to the plant below) sets ρ for its geometry.
        flown = self.pattern_airspeed(estimate, convoying)
        ratio = np.clip(estimate / flown, 1e-3, 0.999)
        if state.time_s == 0.0:
            entering = convoying  # the first step: every convoying UAV starts in capture
        if np.any(entering):  # start from the exact chord angle of the speed now estimated, in capture
            u_n, u_e = velocity_through_air(seen, kinematics)
            fresh = self.convoy.start(entering.size, ratio, np.arctan2(u_e, u_n))
            convoy_state = where_state(entering, fresh, convoy_state)
            convoy_state = self.convoy.capture(convoy_state, north_m, east_m, kinematics, seen, entering)
            outside = np.where(entering, 0.0, outside)
        # Until the weave begins, its geometry follows the speed estimate (a hand-off cue's speed
        # can be metres per second off; α, q and g_e built on it would stay wrong).
        capturing = convoying & ~entering & ((convoy_state.phase == JOIN) | (convoy_state.phase == FALL_BACK))
        drifted = capturing & (np.abs(ratio - convoy_state.speed_ratio) > GEOMETRY_REFRESH_RATIO)
        if np.any(drifted):
            u_n, u_e = velocity_through_air(seen, kinematics)
            fresh = self.convoy.start(drifted.size, ratio, np.arctan2(u_e, u_n))
            convoy_state = replace(convoy_state, **{name: np.where(drifted, getattr(fresh, name), getattr(convoy_state, name))
                                                   for name in ("alpha_rad", "offset_m", "entry_gap_m",
                                                                "predicted_deviation", "speed_ratio")})
        # The regulated weave's feed-forward is the running speed estimate: a car braking for a
        # corner for a few seconds should not send the UAV into loops.
        convoy_state = replace(convoy_state, speed_ratio=np.where(convoy_state.phase >= REGULATED, ratio,
                                                                  convoy_state.speed_ratio))
        errors = loiter_errors
        if np.any(convoying):
            distance = np.hypot(north_m - seen.north_m, east_m - seen.east_m)
            coordinates = self.convoy.track_coordinates(north_m, east_m, kinematics, seen, convoy_state)
            along = coordinates[0]
            course_now = wrap_angle(kinematics.heading_rad - coordinates[2])
            lost = self._guard(convoy_state, convoying, distance, along, course_now, outside, dt_s,
                               kinematics.airspeed_mps)
            outside = np.where(convoying & (convoy_state.phase == WEAVE), lost[1], 0.0)
            if np.any(lost[0]):
                recaptures = recaptures + lost[0]
                convoy_state = self.convoy.capture(convoy_state, north_m, east_m, kinematics, seen, lost[0])
                outside = np.where(lost[0], 0.0, outside)
            convoy_errors, convoy_state = self.convoy.errors(north_m, east_m, kinematics, seen, convoy_state)
            flying = turn_radius = None
            if self.speed_range is not None:
                flying = np.clip(estimate / kinematics.airspeed_mps, 1e-3, 0.999)
                turn_radius = np.minimum(self.turn_radius_m, min_turn_radius(kinematics.airspeed_mps, kinematics.bank_limit_rad,
                                                                             kinematics.gravity_mps2))
            updated = self.convoy.update(convoy_state, convoy_errors, distance, ratio, dt_s, coordinates,
                                         kinematics.airspeed_mps, capture_speed_ratio=flying,
                                         capture_turn_radius_m=turn_radius)
            convoy_state = where_state(convoying, updated, convoy_state)
            errors = select_errors(convoying, convoy_errors, convoy_errors if loiter_errors is None else loiter_errors)
        assert errors is not None  # None only when every UAV convoys, and then set just above
        command = None
        if self.speed_range is not None:
            to_entry = np.zeros(convoying.shape)
            if np.any(convoying):
                behind = np.maximum(-convoy_state.entry_gap_m - along, 0.0)
                to_entry = np.hypot(behind, convoy_state.side * convoy_state.offset_m - coordinates[1])
                # Still turning round onto û (heading more than 90° off it), the pattern's airspeed:
                # the hand-over to JOIN predicted where that turn lands at the airspeed flown, and
                # speeding up in the turn lands it nearer the target.
                to_entry = np.where(np.abs(coordinates[2]) > 0.5 * np.pi, 0.0, to_entry)
            command = self.commanded_airspeed(flown, np.hypot(north_m - seen.north_m, east_m - seen.east_m),
                                              convoying, convoy_state.phase, to_entry)
        return errors, replace(state, mode=mode, convoy=convoy_state, speed_estimate_mps=estimate, candidate=candidate,
                               candidate_time_s=since, switches=switches, time_s=time_s, outside_band_s=outside,
                               recaptures=recaptures, provisional=provisional, smoothed_velocity_mps=smoothed,
                               decision_estimate_mps=deciding, loiter_direction=loiter_direction,
                               airspeed_command_mps=command)

    def _guard(self, convoy_state: ConvoyState, convoying: np.ndarray, distance: np.ndarray, along: np.ndarray,
               course_now: np.ndarray, outside: np.ndarray, dt_s: float,
               airspeed_mps: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """(lost, new out-of-band clock): a UAV on the pattern (weaving or settling into it) has
        lost it when it is ahead of the target or when the target has turned more than
        PATTERN_TURN_RAD from the course the pattern was captured on (the pattern is laid along
        that course); a weaving UAV also when out of its band for longer than a weave period or
        beyond FAR_LOST_FRACTION·R_d."""
        on_pattern = convoying & _on_pattern(convoy_state.phase)
        band = capture_band_fraction(self.allowed_error_fraction, convoy_state.predicted_deviation)
        # Lost means well outside the capture band: a weave disturbed by gusts is better kept than
        # recaptured (measured in light Dryden turbulence: recapturing at b lost the target).
        out = np.abs(distance - self.standoff_m) > np.maximum(GUARD_BAND_FACTOR * band, GUARD_BAND_MIN) * self.standoff_m
        weaving = convoying & (convoy_state.phase == WEAVE)
        clock = np.where(weaving & out, outside + dt_s, 0.0)
        period = 4.0 * self.turn_radius_m * convoy_state.alpha_rad / airspeed_mps  # the weave as flown now
        # Ahead means clearly ahead: where R_d is small against the weave's width (e.g. ρ = 0.3,
        # R_d = 1.2·r) the ideal weave itself comes alongside the target.
        ahead = along > AHEAD_MARGIN_TURN_RADII * self.turn_radius_m
        far = distance > FAR_LOST_FRACTION * self.standoff_m
        turned = np.abs(wrap_angle(course_now - convoy_state.reference_course_rad)) > PATTERN_TURN_RAD
        # Settling's S-turn goes out beyond the band by design: only ahead or a turned target end it.
        lost = (weaving & ((clock > period) | far)) | (on_pattern & (ahead | turned))
        return lost, clock


def _on_pattern(phase: np.ndarray) -> np.ndarray:
    """Weaving, or settling into the weave (not yet capturing)."""
    return (phase == WEAVE) | (phase == SETTLE_OUT) | (phase == SETTLE_IN)


def _flies_convoy(mode: np.ndarray, provisional: np.ndarray, slower: np.ndarray) -> np.ndarray:
    """Convoy (capture or weave): chosen, or "none" with a slower target, or auto's approach
    towards what its running estimate would choose."""
    def convoy_of(code: np.ndarray) -> np.ndarray:
        return (code == CONVOY) | ((code == NONE) & slower)

    return convoy_of(mode) | ((mode == APPROACH) & convoy_of(provisional))


