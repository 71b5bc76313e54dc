import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwguide.plants import KinematicPlant
from fwguide.plants.kinematic import RENEW_STEPS, half_turn, tan_after

from conftest import G, finite


def fly_constant_bank(plant, bank, duration, dt, heading=0.0):
    state = plant.initial_state(0.0, 0.0, heading)
    north, east = [0.0], [0.0]
    for _ in range(int(round(duration / dt))):
        state = plant.step(state, np.array([bank]), dt)
        north.append(float(state.north_m[0]))
        east.append(float(state.east_m[0]))
    return np.array(north), np.array(east), state


@pytest.mark.parametrize("bank_deg,tau", [(30.0, 0.0), (-20.0, 0.0), (10.0, 0.0)])
def test_constant_bank_closes_circle_of_physical_radius(bank_deg, tau):
    v = 20.0
    plant = KinematicPlant(v, math.radians(45.0), roll_time_constant_s=tau)
    bank = math.radians(bank_deg)
    radius = v**2 / (G * math.tan(abs(bank)))
    period = 2 * math.pi * radius / v
    dt = 0.01
    north, east, _ = fly_constant_bank(plant, bank, period, dt)
    # centre is to the right for a right bank (heading north → centre due east)
    centre_east = math.copysign(radius, bank)
    distance = np.hypot(north, east - centre_east)
    assert np.max(np.abs(distance - radius)) / radius < 1e-3
    # after one period (to the nearest step) it is back at the start
    assert math.hypot(north[-1], east[-1]) < 1e-3 * radius + v * dt


def test_lagged_bank_reaches_63_percent_after_tau():
    plant = KinematicPlant(20.0, math.radians(40.0), roll_time_constant_s=0.5)
    state = plant.initial_state(0.0, 0.0, 0.0)
    target = math.radians(30.0)
    for _ in range(50):  # 0.5 s at 0.01 s
        state = plant.step(state, np.array([target]), 0.01)
    assert math.isclose(float(state.bank_rad[0]), target * (1 - math.exp(-1)), rel_tol=1e-9)


def test_bank_rate_limit_and_bank_limit():
    plant = KinematicPlant(20.0, math.radians(30.0), bank_rate_limit_rps=math.radians(10.0))
    state = plant.initial_state(0.0, 0.0, 0.0)
    for _ in range(100):  # 1 s at 10 deg/s
        state = plant.step(state, np.array([math.radians(80.0)]), 0.01)
    assert math.isclose(math.degrees(float(state.bank_rad[0])), 10.0, rel_tol=1e-9)
    for _ in range(500):
        state = plant.step(state, np.array([math.radians(80.0)]), 0.01)
    assert math.isclose(math.degrees(float(state.bank_rad[0])), 30.0, rel_tol=1e-12)


@pytest.mark.parametrize("heading_deg,bank_deg", [(0.0, 0.0), (73.0, 0.0), (0.0, 25.0)])
def test_wind_drift_is_wind_times_time(heading_deg, bank_deg):
    wind = (3.0, -4.5)
    calm = KinematicPlant(20.0, math.radians(30.0))
    windy = KinematicPlant(20.0, math.radians(30.0), wind_north_mps=wind[0], wind_east_mps=wind[1])
    duration, dt = 37.0, 0.01
    n0, e0, _ = fly_constant_bank(calm, math.radians(bank_deg), duration, dt, math.radians(heading_deg))
    n1, e1, _ = fly_constant_bank(windy, math.radians(bank_deg), duration, dt, math.radians(heading_deg))
    assert abs((n1[-1] - n0[-1]) - wind[0] * duration) < 1e-8
    assert abs((e1[-1] - e0[-1]) - wind[1] * duration) < 1e-8


def test_batch_matches_single_uavs():
    plant = KinematicPlant(20.0, math.radians(30.0), roll_time_constant_s=0.3, wind_east_mps=2.0)
    starts = [(0.0, 0.0, 0.0), (100.0, -50.0, 2.0), (-30.0, 10.0, -1.0)]
    batch = plant.initial_state(*(np.array(c) for c in zip(*starts)))
    singles = [plant.initial_state(*s) for s in starts]
    commands = np.array([0.3, -0.2, 0.5])
    for _ in range(200):
        batch = plant.step(batch, commands, 0.01)
        singles = [plant.step(s, commands[i : i + 1], 0.01) for i, s in enumerate(singles)]
    for i, s in enumerate(singles):
        assert batch.north_m[i] == s.north_m[0] and batch.heading_rad[i] == s.heading_rad[0]


finite_coord = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
any_angle = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(finite_coord, finite_coord, any_angle, st.floats(-10.0, 10.0), st.floats(-60.0, 60.0), st.floats(-60.0, 60.0),
       st.floats(0.5, 100.0), st.floats(0.0, 2.0), st.sampled_from([None, 0.1, 2.0]))
def test_step_finite_for_any_finite_state(north, east, heading, bank_cmd, wn, we, airspeed, tau, rate):
    plant = KinematicPlant(airspeed, math.radians(35.0), roll_time_constant_s=tau, bank_rate_limit_rps=rate,
                           wind_north_mps=wn, wind_east_mps=we)
    state = plant.initial_state(north, east, heading)
    for dt in (0.001, 0.1):
        nxt = plant.step(state, np.array([bank_cmd]), dt)
        kin = plant.kinematics(nxt)
        assert finite(nxt.north_m, nxt.east_m, nxt.heading_rad, nxt.bank_rad, kin.course_rad, kin.ground_speed_mps)
        assert np.all(np.abs(nxt.bank_rad) <= math.radians(35.0) + 1e-15)
        assert np.all(nxt.heading_rad > -math.pi) and np.all(nxt.heading_rad <= math.pi)


def test_invalid_plant_parameters():
    with pytest.raises(ValueError, match="airspeed"):
        KinematicPlant(0.0, 0.5)
    with pytest.raises(ValueError, match="bank_limit"):
        KinematicPlant(20.0, math.radians(89.5))
    with pytest.raises(ValueError, match="finite"):
        KinematicPlant(20.0, 0.5).initial_state(float("nan"), 0.0, 0.0)


@pytest.mark.parametrize("angle", [0.0, -0.0, 1e-300, 1e-9, -1e-6, 3e-4, -0.01, 0.0499, -0.04999999, 0.05, -0.0501,
                                   0.3, -1.4, 3.0])
def test_half_turn_is_sin_cos_and_sinc_to_rounding(angle):
    """The step's one evaluation for its chord and both rotations: the series below |a| = 0.05,
    `compiled.sin_cos` above, each within 2 ulps of libm's sin, cos and sin/a."""
    sin_a, cos_a, sinc = half_turn(angle)
    exact_sinc = 1.0 if angle == 0.0 else math.sin(angle) / angle
    assert sin_a == pytest.approx(math.sin(angle), rel=4.5e-16, abs=1e-320)
    assert cos_a == pytest.approx(math.cos(angle), rel=4.5e-16)
    assert sinc == pytest.approx(exact_sinc, rel=4.5e-16)
    assert math.copysign(1.0, sin_a) == math.copysign(1.0, angle)


@pytest.mark.parametrize("bank", [0.0, 0.2, -0.52, 1.05, -1.3])
@pytest.mark.parametrize("change", [0.0, 1e-12, -3e-5, 2e-3, -0.0333, 0.0499, -0.06, 0.4])
def test_tan_after_continues_the_tangent(bank, change):
    """tan(φ + δ) by the addition formula from tan φ (series of tan δ below |δ| = 0.05, sin/cos of
    φ + δ by `compiled.sin_cos` above): within a few ulps of tan(φ + δ), exactly tan φ for δ = 0."""
    carried = tan_after(math.tan(bank), change, bank + change)
    assert carried == pytest.approx(math.tan(bank + change), rel=2e-15, abs=1e-300)
    if change == 0.0:
        assert carried == math.tan(bank)


def test_tan_after_gives_nan_for_nan():
    assert math.isnan(tan_after(0.3, math.nan, math.nan))
    assert math.isnan(tan_after(math.nan, 0.01, math.nan))
    # A NaN change is no small change: the tangent of the new bank, whatever came before.
    assert tan_after(0.3, math.nan, 0.5) == pytest.approx(math.tan(0.5), rel=2e-15)


@pytest.mark.parametrize("bank_limit_deg, amplitude_rad", [(45.0, 0.7), (88.9, 1.55)])
def test_carried_sin_cos_tan_stay_within_rounding_of_the_angles_over_a_renewal(bank_limit_deg, amplitude_rad):
    """A turn with the bank changing every step for RENEW_STEPS − 1 steps (just before the state
    is renewed): the carried sin ψ, cos ψ stay within 1e-14 of those of ψ, and the carried tan φ
    within 1e-14 rad of φ as an angle (its relative error grows as φ nears 90°: up to 88.9°, the
    limit the plant allows, here); at the renewal the
    count starts again."""
    plant = KinematicPlant(20.0, math.radians(bank_limit_deg), roll_time_constant_s=0.5)
    state = plant.initial_state(np.zeros(3), np.zeros(3), np.array([0.0, 2.0, -3.0]))
    commands = np.array([1.0, -1.0, 0.15]) * amplitude_rad
    for k in range(RENEW_STEPS - 1):
        state = plant.step(state, np.sin(0.02 * k) * commands, 0.01)
        carried = state.carried
        assert carried is not None and np.all(carried[3] == k + 1)
    assert np.max(np.abs(state.bank_rad)) > 0.5 * amplitude_rad  # the bank went far from level
    np.testing.assert_allclose(carried[0], np.sin(state.heading_rad), rtol=0, atol=1e-14)
    np.testing.assert_allclose(carried[1], np.cos(state.heading_rad), rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.arctan(carried[2]), state.bank_rad, rtol=0, atol=1e-14)
    if bank_limit_deg < 60.0:
        np.testing.assert_allclose(carried[2], np.tan(state.bank_rad), rtol=1e-14)
    renewed = plant.step(state, commands, 0.01).carried
    assert renewed is not None and np.all(renewed[3] == 0.0)
    # libm's tan, as `renew_at` calls it (np.tan may differ in the last bit: NumPy's AVX-512 build)
    np.testing.assert_array_equal(renewed[2], [math.tan(b) for b in plant.step(state, commands, 0.01).bank_rad])


def _step_from_the_angles(north, east, heading, bank, command, v, limit, tau, dt):
    """One step of the module docstring's scheme, every trigonometric value computed from ψ and φ
    afresh (none carried): the oracle for the plant's carried sin ψ, cos ψ, tan φ."""
    target = np.clip(command, -limit, limit)
    bank_next = target + (bank - target) * math.exp(-dt / tau)
    change = (G / v) * dt * 0.5 * (np.tan(bank) + np.tan(bank_next))
    half = 0.5 * change
    chord = v * dt * np.where(half == 0.0, 1.0, np.sin(half) / np.where(half == 0.0, 1.0, half))
    return (north + chord * np.cos(heading + half), east + chord * np.sin(heading + half), heading + change,
            bank_next)


def test_carried_step_follows_the_scheme_through_series_and_beyond_them():
    """Commands that jump (bank changes per step above 0.05 rad: tan and sin/cos by `compiled.sin_cos`) between
    stretches of small changes (the series), across two renewals: the plant stays within 1e-9 m
    and 1e-12 rad of the scheme computed from the angles every step."""
    v, limit, tau, dt = 20.0, math.radians(60.0), 0.05, 0.02
    plant = KinematicPlant(v, limit, roll_time_constant_s=tau)
    count = 4
    state = plant.initial_state(np.zeros(count), np.zeros(count), np.array([0.0, 1.0, -2.0, 3.0]))
    north, east = np.zeros(count), np.zeros(count)
    heading, bank = state.heading_rad.copy(), state.bank_rad.copy()
    rng = np.random.default_rng(4)
    large = small = 0
    for k in range(2 * RENEW_STEPS + 40):
        jump = k % 37 < 3
        command = rng.uniform(-1.2, 1.2, count) if jump else bank + rng.uniform(-0.02, 0.02, count)
        before = state.bank_rad.copy()
        state = plant.step(state, command, dt)
        changes = np.abs(state.bank_rad - before)
        large += int(np.sum(changes >= 0.05))
        small += int(np.sum((changes > 0.0) & (changes < 0.05)))
        north, east, heading, bank = _step_from_the_angles(north, east, heading, bank, command, v, limit, tau, dt)
    assert large > 20 and small > 1000  # both paths were flown
    np.testing.assert_allclose(state.bank_rad, bank, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (state.heading_rad - heading))), 0.0, atol=1e-12)
    np.testing.assert_allclose(state.north_m, north, rtol=0, atol=1e-9)
    np.testing.assert_allclose(state.east_m, east, rtol=0, atol=1e-9)


def test_the_kinematics_carry_the_plants_tan_bank_while_their_bank_is_its_own():
    """`Kinematics.tan_bank` is the tan φ the plant carried (what the compiled loop's row holds);
    a copy with another bank computes its own."""
    plant = KinematicPlant(20.0, math.radians(45.0), roll_time_constant_s=0.5)
    state = plant.initial_state(np.zeros(3), np.zeros(3), np.zeros(3))
    for k in range(40):
        state = plant.step(state, np.array([0.6, -0.4, 0.1]) * math.sin(0.1 * k), 0.01)
    kinematics = plant.kinematics(state)
    assert state.carried is not None
    np.testing.assert_array_equal(kinematics.tan_bank, state.carried[2])
    np.testing.assert_allclose(kinematics.tan_bank, np.tan(state.bank_rad), rtol=1e-14)
    banked = dataclasses.replace(kinematics, bank_rad=np.radians([20.0, -10.0, 0.0]))
    np.testing.assert_array_equal(banked.tan_bank, np.tan(np.radians([20.0, -10.0, 0.0])))
