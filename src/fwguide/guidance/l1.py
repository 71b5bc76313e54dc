"""ArduPilot's L1 controller (libraries/AP_L1_Control), Park–Deyst–How's law as it flies on
ArduPlane, re-derived here on the path errors.

Parametrised by period T and damping ζ: L₁ = ζ·T·v_g/π and K_L1 = 4ζ², so the lateral
acceleration K_L1·v_g²·sin ν / L₁ = (4πζ/T)·v_g·sin ν.

Lines. ν = ν₁ + ν₂ with ν₂ the angle of the ground velocity to the track (−χ_e) and
ν₁ = −asin(sat(y_e/L₁, sin 45°)) (the capture-angle limit of 45°). A cross-track integrator
adds ∫ gain·ν₁ dt to ν₁ while |ν₁| < 5°, clipped to ±0.1 rad. ν is held at its previous sign
when both are beyond 0.9π, the sign flipped and the UAV points more than 120° from the
look-ahead point ("prevent indecision"); then ν is clipped to ±90°.

Orbits (κ ≠ 0: radius 1/|κ|, direction sgn κ). Capture: ν is the angle of the ground velocity to
the inbound radial, a_cap = K_L1·v_g²·sin ν / L₁. Circle: PD on the radial error,
a_PD = ω²·(d − R) + 2ζω·ḋ with ω = 2π/T (not allowed to turn the wrong way when flying
outbound and backwards), plus the centripetal term v_t²/max(R/2, d), signed by direction; on a moving circle (loiter about
a moving target) also v_g·χ̇_moving (`PathErrors.moving_path_rate_rps`), the path's turn rate
beyond that of a fixed circle of its radius; it is zero on every fixed path.
Capture is used outside the circle while it demands the tighter turn; the circle law otherwise.

Bank: φ = atan(a/g), clipped to ±φ_max (ArduPilot's nav_roll_cd at zero pitch).
Memory per UAV: (cross-track integrator, previous ν).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fwguide.compiled import (
    COS_HEADING,
    COURSE_ERROR,
    CROSS_TRACK,
    CURVATURE,
    GROUND_EAST,
    GROUND_NORTH,
    HEADING,
    MOVING_PATH_RATE,
    PATH_COURSE,
    SIN_HEADING,
    asin,
    atan2,
    njit,
    sign,
    sin_cos,
    wrap_by_selects,
)
from fwguide.guidance.base import (
    GuidanceLaw,
    KernelParameters,
    bank_for_acceleration,
    ground_speed_squared_at,
    law_param,
)

CAPTURE_SINE = 0.7071
INTEGRATOR_WINDOW_RAD = math.radians(5.0)
INTEGRATOR_LIMIT_RAD = 0.1
INDECISION_RAD = 0.9 * math.pi
LOOKAHEAD_POINT_M = 100.0  # ArduPilot's update_path: the next waypoint 100 m ahead on a line


@njit
def may_be_indecisive(nu: float, last_nu: float) -> bool:
    """Both ν beyond 0.9π and the sign flipped: the part of `indecision`'s test that needs no
    look-ahead bearing."""
    return abs(nu) > INDECISION_RAD and abs(last_nu) > INDECISION_RAD and nu * last_nu < 0.0


@njit
def indecision(nu: float, last_nu: float, target_off_nose_rad: float) -> float:
    """ArduPilot's "prevent indecision": ν keeps its previous sign when both are beyond 0.9π, the
    sign flipped and the look-ahead point is more than 120° off the nose."""
    if may_be_indecisive(nu, last_nu) and target_off_nose_rad > 2.0 * math.pi / 3.0:
        return last_nu
    return nu


@njit
def l1_command(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, i: int,
               dt_s: float) -> tuple[float, float]:
    """(bank command, no airspeed command) of UAV i, the line or the loiter law by the path's
    curvature (module docstring). p rows: T, ζ, integrator gain; memory rows: the cross-track
    integrator, the previous ν."""
    period, damping, integrator_gain = p[0, i], p[1, i], p[2, i]
    integrator, last_nu = memory[0, i], memory[1, i]
    heading = kinematics[HEADING, i]
    path_course, path_error = errors[PATH_COURSE, i], errors[COURSE_ERROR, i]
    y, kappa = errors[CROSS_TRACK, i], errors[CURVATURE, i]
    ground_speed = math.sqrt(ground_speed_squared_at(kinematics, i))
    along_nose = kinematics[GROUND_NORTH, i] * kinematics[COS_HEADING, i] \
        + kinematics[GROUND_EAST, i] * kinematics[SIN_HEADING, i]
    backwards = ground_speed < 0.1 or along_nose <= 0.0
    nose_error = wrap_by_selects(heading - path_course)
    course_error = nose_error if backwards else path_error
    speed = 0.1 if backwards else ground_speed
    l1 = damping * period * speed / math.pi
    k_l1 = 4.0 * damping * damping
    loiter = abs(kappa) > 0.0
    # The loiter law (every value computed: the choice is a select, so a pass of it vectorises)
    direction = sign(kappa)
    radius = 1.0 / abs(kappa)
    distance = radius - direction * y
    sin_error, cos_error = sin_cos(course_error)
    tangential_cw = direction * speed * cos_error
    inbound = direction * speed * sin_error
    loiter_speed = max(speed, 1.0)
    loiter_nu = atan2(tangential_cw, inbound)
    # The line law
    nu1 = -asin(min(max(y / max(l1, 0.1), -CAPTURE_SINE), CAPTURE_SINE))
    in_window = abs(nu1) < INTEGRATOR_WINDOW_RAD
    stepped = min(max(integrator + nu1 * integrator_gain * dt_s, -INTEGRATOR_LIMIT_RAD), INTEGRATOR_LIMIT_RAD)
    line_integrator = (stepped if in_window else integrator) if integrator_gain > 0.0 else 0.0
    line_nu = (nu1 + line_integrator if integrator_gain > 0.0 else nu1) - course_error
    nu = loiter_nu if loiter else line_nu
    target_bearing = path_course - direction * 0.5 * math.pi if loiter else path_course + atan2(-y, LOOKAHEAD_POINT_M)
    off_nose = abs(wrap_by_selects(target_bearing - heading))
    nu = indecision(nu, last_nu, off_nose)
    last_nu = nu
    nu = min(max(nu, -0.5 * math.pi), 0.5 * math.pi)
    sin_nu = sin_cos(nu)[0]
    speed = loiter_speed if loiter else speed
    capture = k_l1 * speed * speed / l1 * sin_nu
    omega = 2.0 * math.pi / period
    radial_error = distance - radius
    pd = radial_error * omega * omega + (-inbound) * 2.0 * damping * omega
    tangent = tangential_cw * direction
    pd = max(pd, 0.0) if (inbound < 0.0 and tangent < 0.0) else pd
    centripetal = tangent * tangent / max(0.5 * radius, distance)
    circle = direction * (pd + centripetal) + speed * errors[MOVING_PATH_RATE, i]
    use_capture = radial_error > 0.0 and direction * capture < direction * circle
    acceleration = (capture if use_capture else circle) if loiter else capture
    memory[0, i], memory[1, i] = (integrator if loiter else line_integrator), last_nu
    return bank_for_acceleration(acceleration, kinematics, i), math.nan


@njit
def l1_commands(p: np.ndarray, memory: np.ndarray, errors: np.ndarray, kinematics: np.ndarray, dt_s: float,
                bank_out: np.ndarray, airspeed_out: np.ndarray) -> None:
    for i in range(bank_out.size):
        bank_out[i], airspeed_out[i] = l1_command(p, memory, errors, kinematics, i, dt_s)


@dataclass(frozen=True)
class L1Law(GuidanceLaw):
    name = "l1"
    summary = "ArduPilot L1 controller: period/damping, 45° capture, cross-track integrator, loiter law"
    kernel = "l1"
    kernel_loop = l1_commands
    memory_rows = 2

    period_s: float = law_param(17.0, key="period_s", gt=0.0, doc="T: L1 period (ArduPilot NAVL1_PERIOD), s")
    damping: float = law_param(0.75, key="damping", gt=0.0, le=2.0, doc="ζ: L1 damping (NAVL1_DAMPING)")
    integrator_gain: float = law_param(
        0.02, key="xtrack_i_gain", ge=0.0, doc="cross-track integrator gain (NAVL1_XTRACK_I), 1/s",
    )

    def initial_memory(self, count: int) -> np.ndarray:
        return np.zeros((2, count))

    def kernel_parameters(self) -> KernelParameters:
        return self.period_s, self.damping, self.integrator_gain
