"""Inner (stabilising) loops for the JSBSim plant, vectorised over N aircraft.

- Bank hold (aileron): δa = δa_trim + k_p·(φ_c − φ) − k_d·p + k_i·∫(φ_c − φ); the integrator runs
  only within `bank_integrator_band_rad` of the command and while the aileron is not saturated in
  the direction it would push (anti-windup); it absorbs the propeller's rolling torque.
- Altitude hold (elevator, positive = nose down): climb-rate command
  ḣ_c = sat(k_h·(h_c − h), ±ḣ_max), then δe = δe_trim − k_v·(ḣ_c − ḣ) − k_vi·∫(ḣ_c − ḣ) + k_q·q
  − k_turn·(1/cos φ − 1), the last term the extra lift a banked turn needs.
- Airspeed hold (throttle): PI on true airspeed, clipped to [0, 1], integrator frozen at the stops.
- With an airspeed range (the airspeed is a command), three changes make the loops hold any speed
  of the range, not only the one they were trimmed at:
  - a trim schedule (JSBSim's trims in level flight and in a level turn at speeds across the
    range) replaces the single trim and k_turn: the elevator's at the measured airspeed (the pitch
    that holds level flight at the speed flown), the throttle's at the commanded one (the power the
    new speed needs), both at the bank flown;
  - total energy control (TECS, Lambregts 1983; ArduPilot's and PX4's speed/height loop) replaces
    the two separate PIs: with V̇_c = sat(k_V·(V_c − V), ±a_max), the throttle's PI closes the
    specific total-energy rate error (ḣ_c − ḣ)/V + (V̇_c − V̇)/g, the elevator's climb-rate loop the
    balance (ḣ_c − ḣ) − V·(V̇_c − V̇)/g;
  - the bank gains scale with (V_cruise/V)² (clipped to 0.5–2), 1/q̄, V_cruise the plant's airspeed_mps.
- Rudder: δr = δr_trim − k_β·β − k_βi·∫β, driving sideslip to zero (a coordinated turn, and
  straight flight at zero bank despite propeller yaw).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwguide.frames import GRAVITY_MPS2
from fwguide.plants.aircraft import AircraftModel


AIRSPEED_RATE_FILTER_S = 0.3
"""Time constant of the first-order filter on the differenced true airspeed (V̇)."""


@dataclass(frozen=True)
class InnerLoopState:
    """Per aircraft (N,): trim surface positions (N, 4: aileron, elevator, rudder, throttle) and
    the integrators."""

    trims: np.ndarray
    bank_integral: np.ndarray
    climb_integral: np.ndarray
    speed_integral: np.ndarray
    sideslip_integral: np.ndarray
    schedule: TrimSchedule | None = None
    previous_airspeed_mps: np.ndarray | None = None
    airspeed_rate_mps2: np.ndarray | None = None


@dataclass(frozen=True)
class TrimSchedule:
    """Trims at increasing true airspeeds (K,): elevator and throttle (K,) each in level flight and
    in a level turn at `turn_bank_rad`; between, the turn's share scales with 1/cos φ − 1 (the
    extra lift, and so the extra induced drag, a turn needs)."""

    airspeed_mps: np.ndarray
    elevator: np.ndarray
    throttle: np.ndarray
    turn_elevator: np.ndarray
    turn_throttle: np.ndarray
    turn_bank_rad: float
    reference_airspeed_mps: float
    """The plant's cruise: the bank gains are scaled by (this/V)²."""

    def _turn_share(self, bank_rad: np.ndarray) -> np.ndarray:
        return (1.0 / np.maximum(np.cos(bank_rad), 0.3) - 1.0) / (1.0 / np.cos(self.turn_bank_rad) - 1.0)

    def elevator_at(self, airspeed_mps: np.ndarray, bank_rad: np.ndarray) -> np.ndarray:
        level = np.interp(airspeed_mps, self.airspeed_mps, self.elevator)
        turn = np.interp(airspeed_mps, self.airspeed_mps, self.turn_elevator)
        return level + (turn - level) * self._turn_share(bank_rad)

    def throttle_at(self, airspeed_mps: np.ndarray | float, bank_rad: np.ndarray) -> np.ndarray:
        level = np.interp(airspeed_mps, self.airspeed_mps, self.throttle)
        turn = np.interp(airspeed_mps, self.airspeed_mps, self.turn_throttle)
        return level + (turn - level) * self._turn_share(bank_rad)


@dataclass(frozen=True)
class InnerLoops:
    model: AircraftModel

    def initial(self, trims: np.ndarray, schedule: TrimSchedule | None = None) -> InnerLoopState:
        zeros = np.zeros(trims.shape[0])
        return InnerLoopState(np.asarray(trims, dtype=float), zeros, zeros.copy(), zeros.copy(), zeros.copy(),
                              schedule)

    def update(self, state: InnerLoopState, dt_s: float, *, bank_cmd: np.ndarray, bank: np.ndarray, roll_rate: np.ndarray,
               pitch_rate: np.ndarray, yaw_rate: np.ndarray, altitude_cmd: np.ndarray, altitude: np.ndarray,
               climb_rate: np.ndarray, airspeed_cmd: np.ndarray | float, airspeed: np.ndarray,
               sideslip: np.ndarray) -> tuple[np.ndarray, InnerLoopState]:
        """((N, 4) surface commands aileron, elevator, rudder, throttle; new state)."""
        m = self.model
        trims = state.trims
        throttle_trim = trims[:, 3]
        turn = m.turn_elevator * (1.0 / np.maximum(np.cos(bank), 0.3) - 1.0)
        elevator_trim = trims[:, 1] - turn
        if state.schedule is not None:
            elevator_trim = state.schedule.elevator_at(airspeed, bank)
            throttle_trim = state.schedule.throttle_at(airspeed_cmd, bank)
        bank_error = bank_cmd - bank
        gain = 1.0
        if state.schedule is not None:
            # Scaled with 1/q̄ the bank gains keep the loop's bandwidth across the range (unscaled,
            # J3Cub at 22.4 m/s hung at 41° for a 30° command); at the plant's cruise they are the
            # constant-airspeed gains, so the τ_φ identified there still describes the loop.
            gain = np.clip((state.schedule.reference_airspeed_mps / np.maximum(airspeed, 1.0)) ** 2, 0.5, 2.0)
        aileron_free = trims[:, 0] + gain * (m.bank_kp * bank_error - m.bank_kd * roll_rate)
        aileron = aileron_free + m.bank_ki * state.bank_integral
        saturated = ((aileron >= 1.0) & (bank_error > 0)) | ((aileron <= -1.0) & (bank_error < 0))
        near = np.abs(bank_error) < m.bank_integrator_band_rad
        bank_integral = np.where(near & ~saturated, state.bank_integral + bank_error * dt_s, state.bank_integral)
        aileron = np.clip(aileron_free + m.bank_ki * bank_integral, -1.0, 1.0)

        climb_cmd = np.clip(m.altitude_gain_per_s * (altitude_cmd - altitude), -m.climb_limit_mps, m.climb_limit_mps)
        climb_error = climb_cmd - climb_rate
        speed_error = airspeed_cmd - airspeed
        previous = airspeed if state.previous_airspeed_mps is None else state.previous_airspeed_mps
        rate = np.zeros_like(airspeed) if state.airspeed_rate_mps2 is None else state.airspeed_rate_mps2
        rate = rate + dt_s / (AIRSPEED_RATE_FILTER_S + dt_s) * ((airspeed - previous) / dt_s - rate)
        if state.schedule is None:
            pitch_error, power_error, power_kp, power_ki = climb_error, speed_error, m.speed_kp, m.speed_ki
        else:
            # Total energy control: the throttle closes the specific total-energy rate error
            # (ḣ/V + V̇/g), the elevator its balance (ḣ/V − V̇/g), here as the climb rate it asks of
            # the climb-rate loop. Below the speed of least power, throttle-for-speed and
            # elevator-for-height fight each other (measured on J3Cub at 22–24 m/s: ±2 m/s of
            # speed in alternating 30° turns); coupled, they hold it within 0.4 m/s.
            acceleration_cmd = np.clip(m.energy_speed_gain_per_s * speed_error, -m.energy_max_acceleration_mps2,
                                       m.energy_max_acceleration_mps2)
            speed = np.maximum(airspeed, 1.0)
            acceleration_error = acceleration_cmd - rate
            power_error = climb_error / speed + acceleration_error / GRAVITY_MPS2
            pitch_error = climb_error - speed * acceleration_error / GRAVITY_MPS2
            power_kp, power_ki = m.energy_throttle_kp, m.energy_throttle_ki
        elevator_free = elevator_trim - m.climb_kp * pitch_error + m.pitch_rate_kd * pitch_rate
        elevator = elevator_free - m.climb_ki * state.climb_integral
        saturated = ((elevator <= -1.0) & (pitch_error > 0)) | ((elevator >= 1.0) & (pitch_error < 0))
        climb_integral = np.where(saturated, state.climb_integral, state.climb_integral + pitch_error * dt_s)
        elevator = np.clip(elevator_free - m.climb_ki * climb_integral, -1.0, 1.0)

        throttle = throttle_trim + power_kp * power_error + power_ki * state.speed_integral
        saturated = ((throttle >= 1.0) & (power_error > 0)) | ((throttle <= 0.0) & (power_error < 0))
        speed_integral = np.where(saturated, state.speed_integral, state.speed_integral + power_error * dt_s)
        throttle = np.clip(throttle_trim + power_kp * power_error + power_ki * speed_integral, 0.0, 1.0)

        sideslip_integral = state.sideslip_integral + sideslip * dt_s
        rudder = np.clip(trims[:, 2] - m.sideslip_kp * sideslip - m.sideslip_ki * sideslip_integral, -1.0, 1.0)
        commands = np.stack([aileron, elevator, rudder, throttle], axis=-1)
        return commands, InnerLoopState(trims, bank_integral, climb_integral, speed_integral, sideslip_integral,
                                        state.schedule, airspeed, rate)
