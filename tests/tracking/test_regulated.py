"""Convoy's gap-regulated weave (tracking.regulated): its pieces worked by hand, and the pattern
flown from the reference setup through a U-turn and a 90° corner without a camera."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwguide.experiments.thesis.reference_tracking import AIRSPEED_MPS as V
from fwguide.experiments.thesis.reference_tracking import BANK_LIMIT_RAD, reference_radius_m
from fwguide.guidance.smc import DubinsSMC
from fwguide.plants import KinematicPlant
from fwguide.sim.tracking import simulate_tracking
from fwguide.targets import route
from fwguide.tracking import regulated
from fwguide.tracking.convoy_state import CIRCLING, FALL_BACK, REGULATED, WEAVE
from fwguide.tracking.modes import TrackingController

from conftest import finite

R = reference_radius_m()
regulated.chord_angle_for_ratio(np.array([0.5]))  # compiled (or loaded) here, not inside hypothesis's 200 ms deadline


@given(ratio=st.floats(math.sin(regulated.ALPHA_MAX_RAD) / regulated.ALPHA_MAX_RAD + 1e-3, 0.999))
def test_chord_angle_inverts_sin_alpha_over_alpha(ratio):
    alpha = regulated.chord_angle_for_ratio(np.array([ratio]))[0]
    assert math.sin(alpha) / alpha == pytest.approx(ratio, abs=2e-4)


def test_chord_angle_is_clamped_to_the_arcs_range():
    alpha = regulated.chord_angle_for_ratio(np.array([-0.5, 0.0, 1.0, 1.5]))
    assert alpha[0] == alpha[1] == pytest.approx(regulated.ALPHA_MAX_RAD)
    assert alpha[2] == alpha[3] == pytest.approx(regulated.ALPHA_MIN_RAD)


def test_reference_gap_lies_on_the_standoff_circle_outside_the_weaves_middle():
    standoff, width = 150.0, 40.0
    y = np.array([0.0, 20.0, 90.0, 149.0, 400.0])
    gap = regulated.reference_gap(y, standoff, width)
    held = math.sqrt(standoff**2 - width**2 / 2)  # |y| < q/√2: the weave's mean square offset
    assert gap[0] == pytest.approx(held) and gap[1] == pytest.approx(held)
    assert gap[2] == pytest.approx(math.sqrt(standoff**2 - 90.0**2))
    floor = regulated.REFERENCE_GAP_MIN_FRACTION * standoff
    assert gap[3] == pytest.approx(floor) and gap[4] == pytest.approx(floor)


def test_commanded_ratio_is_the_feed_forward_at_zero_error_and_faster_when_behind():
    rho = np.array([0.7, 0.7, 0.7])
    ratio = regulated.commanded_ratio(np.array([0.0, 10.0, -10.0]), np.zeros(3), rho, V)
    assert ratio[0] == pytest.approx(0.7)
    assert ratio[1] == pytest.approx(0.7 + regulated.GAP_GAIN_PER_S * 10.0 / V)
    assert ratio[2] == pytest.approx(0.7 - regulated.GAP_GAIN_PER_S * 10.0 / V)
    far = regulated.commanded_ratio(np.array([1e4, -1e4]), np.zeros(2), np.array([0.7, 0.7]), V)
    assert far[0] == pytest.approx(math.sin(regulated.ALPHA_MIN_RAD) / regulated.ALPHA_MIN_RAD)
    assert far[1] == pytest.approx(math.sin(regulated.ALPHA_MAX_RAD) / regulated.ALPHA_MAX_RAD)


def test_closing_on_the_target_starts_the_weave_early():
    # Flying straight along û at 20 m/s behind a 14 m/s target closes at 6 m/s.
    error = regulated.anticipated_error(np.array([30.0, 30.0]), np.array([0.0, math.radians(80.0)]),
                                        np.array([0.7, 0.7]), V)
    assert error[0] == pytest.approx(30.0 - regulated.APPROACH_LEAD_S * 6.0)
    assert error[1] == 30.0  # falling back (cos 80° < 0.7): no lead


def test_course_error_turns_through_the_track_direction_not_backwards():
    deg = np.radians
    # heading 100° right of û, wanted −115°: the arc turns left through 0, not 145° through ±180°.
    error = regulated.course_error(deg(np.array([100.0])), deg(np.array([-115.0])))
    assert error[0] == pytest.approx(regulated.HANDED_ERROR_MAX_RAD)  # positive: turn left, held inside 90°
    # heading −175°, wanted 175°: a 10° correction the short way.
    small = regulated.course_error(deg(np.array([-175.0])), deg(np.array([175.0])))
    assert small[0] == pytest.approx(deg(10.0))
    # within ±80° errors pass through unchanged
    assert regulated.course_error(deg(np.array([30.0])), deg(np.array([-20.0])))[0] == pytest.approx(deg(50.0))


def test_heading_sign_flips_past_the_track_with_hysteresis():
    sign = np.array([1.0, 1.0, -1.0, -1.0])
    lateral = np.array([1.0, 3.0, -1.0, -3.0])
    assert regulated.next_sign(sign, lateral).tolist() == [1.0, -1.0, -1.0, 1.0]


def test_integral_weighs_the_distance_error_by_the_gap_and_is_clamped():
    # 150 m behind, on the track, 15 m too far: ∂R/∂g = 1.
    one = regulated.next_integral(np.zeros(1), np.array([-165.0]), np.zeros(1), 150.0, V, 0.5)
    assert one[0] == pytest.approx(7.5)
    beside = regulated.next_integral(np.zeros(1), np.array([0.0]), np.array([200.0]), 150.0, V, 0.5)
    assert beside[0] == 0.0  # abeam: the gap does not change the distance
    limit = regulated.INTEGRAL_LIMIT_FRACTION * V / regulated.GAP_INTEGRAL_GAIN_PER_S2
    assert regulated.next_integral(np.array([limit]), np.array([-400.0]), np.zeros(1), 150.0, V, 1.0)[0] == limit


def test_phases_circle_a_slow_target_and_weave_again_once_it_speeds_up():
    standoff = 2.1 * R
    weaving = np.full(2, float(regulated.WEAVING))
    new, _, circulation = regulated.next_phase(weaving, np.ones(2), np.ones(2), np.array([-150.0, -150.0]),
                                               np.array([10.0, 5.0]), np.array([-0.5, 0.0]), np.array([0.2, 0.7]),
                                               standoff, R)
    assert new.tolist() == [regulated.CIRCLING, regulated.WEAVING]
    assert circulation[0] == 1.0  # south of a northbound target, heading north-west: clockwise
    back, sign, _ = regulated.next_phase(np.array([float(regulated.CIRCLING)]), np.ones(1), np.ones(1),
                                         np.array([-100.0]), np.array([40.0]), np.zeros(1), np.array([0.7]),
                                         standoff, R)
    assert back[0] == regulated.WEAVING and sign[0] == -1.0  # right of the track: heads left, for it


def test_fits_where_the_weave_is_narrow_against_the_standoff():
    assert regulated.fits(0.7, R, 2.1 * R) and not regulated.fits(0.55, R, 1.4 * R)


def _fly_route(pattern, waypoints, speed, duration, start):
    plant = KinematicPlant(V, BANK_LIMIT_RAD, roll_time_constant_s=0.3, bank_rate_limit_rps=math.radians(60.0))
    target = route(0.0, 0.0, waypoints, [speed])
    controller = TrackingController("convoy", 2.1 * R, R, V, convoy_pattern=pattern)
    return simulate_tracking(plant, DubinsSMC(dubins_radius_m=R), controller, target,
                             plant.initial_state(np.array([start[0]]), np.array([start[1]]), np.array([0.0])),
                             duration_s=duration, dt_s=0.05, record_every=10)


@pytest.mark.parametrize("waypoints", [[[2000.0, 0.0], [2000.0, 5000.0]], [[2000.0, 0.0], [-3000.0, 0.0]]],
                         ids=["turn90", "uturn"])
@pytest.mark.parametrize("start", [(-300.0, -150.0), (-600.0, 200.0), (100.0, 300.0)],
                         ids=["behind", "far-behind", "ahead"])
def test_regulated_convoy_holds_through_a_corner_and_a_u_turn(waypoints, start):
    """From behind, far behind and ahead of a 14 m/s car (ρ = 0.7, R_d = 2.1·r, roll lag 0.3 s):
    after capture never beyond 2·R_d, the mean distance within 5 % of R_d from two periods after
    the manoeuvre, and no recapture — the regulated weave follows the car round."""
    standoff, speed = 2.1 * R, 14.0
    result = _fly_route("regulated", waypoints, speed, 2000.0 / speed + 250.0, start)
    t, distance = result.time_s, result.column("distance_m")
    m = result.metrics
    capture = float(m["capture_time_s"][0])
    assert math.isfinite(capture) and capture < 2000.0 / speed
    assert finite(result.trace["bank_rad"])
    after = t >= capture
    assert distance[after].max() <= 2.0 * standoff
    period = float(m["pattern_period_s"][0])
    turn_end = 2000.0 / speed + 15.0  # braking, the turn and speeding up again take < 15 s
    steady = (t >= turn_end + 2.0 * period) & (t <= t[-1] - 20.0)
    assert abs(distance[steady].mean() / standoff - 1.0) <= 0.05
    before = (t >= max(capture, 2.0 * period)) & (t < 2000.0 / speed - 10.0)
    assert abs(distance[before].mean() / standoff - 1.0) <= 0.05
    assert m["recaptures"][0] == 0.0
    phases = result.column("convoy_phase")
    handed = int(np.argmax(phases == REGULATED))
    assert phases[handed] == REGULATED and set(np.unique(phases[handed:])) <= {REGULATED, CIRCLING}


def test_the_thesis_pattern_is_still_flown_on_request():
    result = _fly_route("thesis", [[3000.0, 0.0]], 14.0, 200.0, (-300.0, -150.0))
    phases = result.column("convoy_phase")
    assert set(np.unique(phases)) <= {WEAVE, 1.0, FALL_BACK, 3.0, 4.0, 5.0}
    assert REGULATED not in phases


@pytest.mark.parametrize("start", [(-300.0, -150.0), (-1800.0, 400.0), (250.0, 0.0), (0.0, 320.0)],
                         ids=["behind", "far-behind", "ahead", "beside"])
def test_convoy_circles_a_target_slow_enough_to_circle_from_wherever_capture_is(start):
    """A 6 m/s car (ρ = 0.3, R_d = 2.1·r ≥ r(1.35)²) in convoy mode: the capture hands over to the
    circle at once, from behind, far behind, ahead and beside, and never flies the thesis's
    S-turn; after capture never beyond 2·R_d, and within 10 % of R_d over the last 100 s."""
    standoff = 2.1 * R
    result = _fly_route("regulated", [[5000.0, 0.0]], 6.0, 300.0, start)
    phases = result.column("convoy_phase")
    assert phases[-1] == CIRCLING
    assert not np.isin(phases, [WEAVE, 3.0, 4.0]).any()  # no thesis weave, no S-turn
    capture = float(result.metrics["capture_time_s"][0])
    assert math.isfinite(capture) and result.metrics["recaptures"][0] == 0.0
    t, distance = result.time_s, result.column("distance_m") / standoff
    assert distance[t >= capture].max() <= 2.0
    last = distance[t >= t[-1] - 100.0]
    assert last.min() >= 0.9 and last.max() <= 1.1
    assert finite(result.trace["bank_rad"])


def test_the_thesis_pattern_does_not_circle_a_slow_target():
    phases = _fly_route("thesis", [[5000.0, 0.0]], 6.0, 150.0, (-300.0, -150.0)).column("convoy_phase")
    assert CIRCLING not in phases and REGULATED not in phases


def test_capture_circling_sense_follows_the_uav_round_the_target():
    # South-west of a northbound target (ρ = 0.3), heading north-east, the UAV passes south-east
    # of it: anticlockwise (−1); heading north-west it passes west and north: clockwise (+1).
    sense = regulated.circling_sense(np.array([-100.0, -100.0]), np.array([-50.0, -50.0]),
                                     np.array([0.8, -0.8]), 0.3)
    assert sense.tolist() == [-1.0, 1.0]
    assert regulated.can_circle(0.3, 2.1 * R, R) and not regulated.can_circle(0.5, 2.1 * R, R)
