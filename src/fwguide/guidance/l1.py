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

from fwguide.frames import wrap_angle
from fwguide.guidance.base import GuidanceLaw, law_param
from fwguide.messages import PathErrors
from fwguide.messages import Kinematics

CAPTURE_SINE = 0.7071
INTEGRATOR_WINDOW_RAD = math.radians(5.0)
INTEGRATOR_LIMIT_RAD = 0.1
INDECISION_RAD = 0.9 * math.pi
LOOKAHEAD_POINT_M = 100.0  # ArduPilot's update_path: the next waypoint 100 m ahead on a line


@dataclass(frozen=True)
class L1Law(GuidanceLaw):
    name = "l1"
    summary = "ArduPilot L1 controller: period/damping, 45° capture, cross-track integrator, loiter law"

    period_s: float = law_param(17.0, key="period_s", gt=0.0, doc="T: L1 period (ArduPilot NAVL1_PERIOD), s")
    damping: float = law_param(0.75, key="damping", gt=0.0, le=2.0, doc="ζ: L1 damping (NAVL1_DAMPING)")
    integrator_gain: float = law_param(
        0.02, key="xtrack_i_gain", ge=0.0, doc="cross-track integrator gain (NAVL1_XTRACK_I), 1/s",
    )

    def initial_memory(self, count: int) -> np.ndarray:
        return np.zeros((2, count))

    def command(self, errors: PathErrors, kinematics: Kinematics, memory: np.ndarray | None,
                dt_s: float) -> tuple[np.ndarray, np.ndarray]:
        assert memory is not None, "L1Law.command needs the memory of initial_memory()"
        integrator, last_nu = memory
        ground_speed = kinematics.ground_speed_mps
        # ArduPilot falls back to the nose direction below 0.1 m/s or when moving backwards.
        backwards = np.abs(wrap_angle(kinematics.course_rad - kinematics.heading_rad)) >= 0.5 * math.pi
        slow = (ground_speed < 0.1) | backwards
        course_error = np.where(slow, wrap_angle(kinematics.heading_rad - errors.path_course_rad), errors.course_error_rad)
        speed = np.where(slow, 0.1, ground_speed)
        l1 = self.damping * self.period_s * speed / math.pi
        k_l1 = 4.0 * self.damping * self.damping
        curved = np.abs(errors.curvature_1pm) > 0.0
        if np.ndim(curved) == 0:
            if curved:
                acceleration, nu, integrator = self._loiter(errors, kinematics, speed, course_error, l1, k_l1, last_nu, integrator)
            else:
                acceleration, nu, integrator = self._line(errors, kinematics, speed, course_error, l1, k_l1, last_nu, integrator, dt_s)
        else:
            a_line, nu_line, i_line = self._line(errors, kinematics, speed, course_error, l1, k_l1, last_nu, integrator, dt_s)
            a_loit, nu_loit, i_loit = self._loiter(errors, kinematics, speed, course_error, l1, k_l1, last_nu, integrator)
            acceleration = np.where(curved, a_loit, a_line)
            nu = np.where(curved, nu_loit, nu_line)
            integrator = np.where(curved, i_loit, i_line)
        limit = kinematics.bank_limit_rad
        bank = np.clip(np.arctan(acceleration / kinematics.gravity_mps2), -limit, limit)
        return bank, np.stack([np.broadcast_to(integrator, bank.shape), np.broadcast_to(nu, bank.shape)])

    def _indecision(self, nu: np.ndarray, last_nu: np.ndarray, target_off_nose: np.ndarray) -> np.ndarray:
        hold = (np.abs(nu) > INDECISION_RAD) & (np.abs(last_nu) > INDECISION_RAD) & (target_off_nose > 2.0 * math.pi / 3.0) & (nu * last_nu < 0.0)
        return np.where(hold, last_nu, nu)

    def _line(self, errors: PathErrors, kinematics: Kinematics, speed: np.ndarray, course_error: np.ndarray,
              l1: np.ndarray, k_l1: float, last_nu: np.ndarray, integrator: np.ndarray,
              dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        nu2 = -course_error
        nu1 = -np.arcsin(np.clip(errors.cross_track_m / np.maximum(l1, 0.1), -CAPTURE_SINE, CAPTURE_SINE))
        if self.integrator_gain > 0.0:
            active = np.abs(nu1) < INTEGRATOR_WINDOW_RAD
            integrator = np.where(active, np.clip(integrator + nu1 * self.integrator_gain * dt_s,
                                                  -INTEGRATOR_LIMIT_RAD, INTEGRATOR_LIMIT_RAD), integrator)
            nu1 = nu1 + integrator
        else:
            integrator = np.zeros_like(nu1)
        nu = nu1 + nu2
        target_bearing = errors.path_course_rad + np.arctan2(-errors.cross_track_m, LOOKAHEAD_POINT_M)
        nu = self._indecision(nu, last_nu, np.abs(wrap_angle(target_bearing - kinematics.heading_rad)))
        last = nu
        nu = np.clip(nu, -0.5 * math.pi, 0.5 * math.pi)
        return k_l1 * speed * speed / l1 * np.sin(nu), last, integrator

    def _loiter(self, errors: PathErrors, kinematics: Kinematics, speed: np.ndarray, course_error: np.ndarray,
                l1: np.ndarray, k_l1: float, last_nu: np.ndarray,
                integrator: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # Rows of a mixed batch that are straight are evaluated here too (and discarded by the
        # caller): a tiny stand-in curvature keeps their arithmetic finite.
        kappa = np.where(np.abs(errors.curvature_1pm) > 0.0, errors.curvature_1pm, 1e-12)
        direction = np.sign(kappa)
        radius = 1.0 / np.abs(kappa)
        distance = radius - direction * errors.cross_track_m
        # clockwise tangential speed and inbound radial speed, from the path errors
        along = speed * np.cos(course_error)
        across = speed * np.sin(course_error)
        tangential_cw = direction * along
        inbound = direction * across
        speed = np.maximum(speed, 1.0)
        nu = np.arctan2(tangential_cw, inbound)
        target_bearing = errors.path_course_rad - direction * 0.5 * math.pi  # towards the centre
        nu = self._indecision(nu, last_nu, np.abs(wrap_angle(target_bearing - kinematics.heading_rad)))
        last = nu
        nu = np.clip(nu, -0.5 * math.pi, 0.5 * math.pi)
        capture = k_l1 * speed * speed / l1 * np.sin(nu)
        omega = 2.0 * math.pi / self.period_s
        radial_error = distance - radius
        pd = radial_error * omega * omega + (-inbound) * 2.0 * self.damping * omega
        tangent = tangential_cw * direction
        pd = np.where((inbound < 0.0) & (tangent < 0.0), np.maximum(pd, 0.0), pd)
        centripetal = tangent * tangent / np.maximum(0.5 * radius, distance)
        # A circle that moves (loiter about a moving target, `tracking.loiter`) turns the path's
        # course faster or slower than a fixed one of its radius (`PathErrors.moving_path_rate_rps`),
        # which ArduPilot's fixed-circle centripetal term does not see (measured on a loiter at
        # ρ = 0.3, R = 2.2·r: the distance swung ±8.7 % of R without it, ±0.03 % with it).
        circle = direction * (pd + centripetal) + speed * errors.moving_path_rate_rps
        use_capture = (radial_error > 0.0) & (direction * capture < direction * circle)
        return np.where(use_capture, capture, circle), last, np.zeros_like(nu) + integrator
