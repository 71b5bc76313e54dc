"""Aircraft the JSBSim plant knows: flight envelope and inner-loop gains, per aircraft.

Gains were tuned on this machine with `fwguide identify` and the step tests of
tests/plants/test_jsbsim.py (bank: t63 and overshoot; altitude: deviation in a 30° turn; airspeed:
deviation in a 30° turn). Signs are JSBSim's: positive aileron rolls right, positive elevator
pitches nose down, positive rudder yaws nose left (see docs/jsbsim.md).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class AircraftModel:
    name: str
    description: str
    airspeed_range_mps: tuple[float, float]
    cruise_airspeed_mps: float
    max_bank_deg: float
    min_altitude_m: float
    # bank hold (aileron, per rad / per rad/s / per rad·s)
    bank_kp: float
    bank_kd: float
    bank_ki: float
    bank_integrator_band_rad: float
    # altitude hold: climb-rate command k_h (1/s) limited to ±climb_limit, then elevator
    altitude_gain_per_s: float
    climb_limit_mps: float
    climb_kp: float
    climb_ki: float
    pitch_rate_kd: float
    turn_elevator: float
    # airspeed hold (throttle per m/s)
    speed_kp: float
    speed_ki: float
    # rudder from sideslip (per rad) and its integral
    sideslip_kp: float
    sideslip_ki: float
    # total energy control, with an airspeed range (inner_loops): speed error → acceleration
    # command (1/s, limited to ±m/s²), throttle per rad of specific energy rate error and its integral
    energy_speed_gain_per_s: float
    energy_max_acceleration_mps2: float
    energy_throttle_kp: float
    energy_throttle_ki: float


AIRCRAFT: dict[str, AircraftModel] = {
    "c172x": AircraftModel(
        name="c172x", description="Cessna 172 (JSBSim's c172x), cruise ≈ 50 m/s",
        airspeed_range_mps=(35.0, 60.0), cruise_airspeed_mps=50.0, max_bank_deg=45.0, min_altitude_m=100.0,
        bank_kp=2.0, bank_kd=0.4, bank_ki=1.0, bank_integrator_band_rad=0.1,
        altitude_gain_per_s=0.3, climb_limit_mps=5.0, climb_kp=0.1, climb_ki=0.05, pitch_rate_kd=0.5,
        turn_elevator=0.3, speed_kp=0.1, speed_ki=0.03, sideslip_kp=3.0, sideslip_ki=1.0,
        energy_speed_gain_per_s=0.5, energy_max_acceleration_mps2=1.5, energy_throttle_kp=3.0, energy_throttle_ki=0.5,
    ),
    "J3Cub": AircraftModel(
        name="J3Cub", description="Piper J-3 Cub (JSBSim's J3Cub), cruise ≈ 30 m/s",
        airspeed_range_mps=(22.0, 40.0), cruise_airspeed_mps=30.0, max_bank_deg=45.0, min_altitude_m=100.0,
        bank_kp=2.0, bank_kd=0.4, bank_ki=1.0, bank_integrator_band_rad=0.1,
        altitude_gain_per_s=0.3, climb_limit_mps=3.0, climb_kp=0.1, climb_ki=0.05, pitch_rate_kd=0.5,
        turn_elevator=0.6, speed_kp=0.1, speed_ki=0.03, sideslip_kp=3.0, sideslip_ki=1.0,
        energy_speed_gain_per_s=0.5, energy_max_acceleration_mps2=1.5, energy_throttle_kp=3.0, energy_throttle_ki=0.5,
    ),
}
