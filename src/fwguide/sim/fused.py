"""The engine's fused fast path: smc-dubins on a line on the kinematic plant, one compiled loop.

NumPy spends most of a step making temporaries: ~250 array passes per step for this combination,
each cheap, together 1.2 ms for 10 000 UAVs. This module runs the same step — kinematics, line
errors (2.22), the Dubins surface (2.63)–(2.71) with its chord band, the turn-direction latch and
decision, the reaching law, course rate → bank (1.21), the plant step (1.19)–(1.21) with lag, rate
limit and steady wind, the metrics and the path progress — per UAV in one numba kernel, UAVs in
parallel over the cores (`prange`), many steps per call. It is a transcription of the NumPy code
(guidance/smc.py, guidance/base.py, plants/kinematic.py, paths/line.py, sim/metrics.py), kept
formula for formula so both agree to rounding (tested: tests/sim/test_fused.py); the NumPy code is the
reference and runs every step the engine records, the first step and the last.

Used by `sim.engine.simulate` when `supports(...)` holds and numba is importable; set
FWGUIDE_FUSED=0 to turn it off.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from types import ModuleType
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

numba: ModuleType | None
try:  # numba is a dependency, but the engine must still run where it cannot be imported
    import numba
except ImportError:  # pragma: no cover
    numba = None

from fwguide.guidance.smc import CHORD_BAND_FRACTION, SURFACE_TURN_FRACTION, TURN_GRID, DubinsSMC
from fwguide.paths.line import LinePath
from fwguide.messages import UAVState
from fwguide.plants.kinematic import KinematicPlant
from fwguide.sim.metrics import SIDE_NOISE_M

if TYPE_CHECKING:
    from fwguide.guidance.base import GuidanceLaw
    from fwguide.sensing.navigation import NavigationNoise
    from fwguide.sim.engine import ProgressAccumulator
    from fwguide.sim.metrics import MetricsAccumulator

TWO_PI = 2.0 * math.pi


def supports(plant: object, path: object, law: GuidanceLaw, navigation: NavigationNoise | None) -> bool:
    if numba is None or os.environ.get("FWGUIDE_FUSED", "1") == "0":
        return False
    # At constant airspeed only: the fused step keeps v_a a parameter, not a state.
    if type(plant) is not KinematicPlant or plant.turbulence is not None or navigation is not None \
            or plant.variable_airspeed:
        return False
    if type(path) is not LinePath or type(law) is not DubinsSMC:
        return False
    scalars = (law.course_gain_per_s, law.reaching_fraction, law.dubins_radius_m, law.roll_time_constant_s,
               plant.roll_time_constant_s, plant.bank_rate_limit_rps, plant.gravity_mps2)
    return all(v is None or np.ndim(v) == 0 for v in scalars)


def limit_threads(count: int) -> None:
    """Threads of the fused loop in this process (a sweep worker already has a core of its own)."""
    if numba is not None:
        numba.set_num_threads(max(1, min(int(count), numba.config.NUMBA_NUM_THREADS)))


def run_steps(plant: KinematicPlant, path: LinePath, law: DubinsSMC, state: UAVState, memory: np.ndarray,
              metrics: MetricsAccumulator, progress: ProgressAccumulator, first_step: int, stop_step: int,
              dt_s: float) -> UAVState:
    """Advance `state` from step `first_step` to `stop_step` (exclusive), updating `memory`,
    `metrics` (MetricsAccumulator) and `progress` (ProgressAccumulator) as the NumPy engine does;
    returns the new state. Needs the accumulators' previous values (the engine's first step)."""
    count = state.count

    def full(value: np.ndarray | float) -> np.ndarray:
        return np.ascontiguousarray(np.broadcast_to(np.asarray(value, dtype=float), (count,)))

    north, east, heading, bank = (np.array(a, dtype=float) for a in (state.north_m, state.east_m, state.heading_rad,
                                                                      state.bank_rad))
    previous_bank = np.array(metrics.previous_bank, dtype=float)
    previous_cmd = np.array(metrics.previous_bank_cmd, dtype=float)
    previous_along = np.array(progress.previous, dtype=float)
    total = np.array(np.broadcast_to(progress.total, (count,)), dtype=float)
    entered = metrics.entered.astype(np.float64)
    # Kinematics.still_air: scalar zero wind (arrays of zeros take the general formulas, as there)
    still = all(np.ndim(w) == 0 and w == 0.0 for w in (plant.wind_north_mps, plant.wind_east_mps))
    _fused_kernel(north, east, heading, bank, memory, still,
           full(plant.airspeed_mps), full(plant.bank_limit_rad), full(plant.wind_north_mps), full(plant.wind_east_mps),
           float(plant.gravity_mps2), float(plant.roll_time_constant_s),
           -1.0 if plant.bank_rate_limit_rps is None else float(plant.bank_rate_limit_rps),
           float(path.north_m), float(path.east_m), math.sin(path.course_rad), math.cos(path.course_rad),
           float(law.course_gain_per_s), float(law.reaching_fraction),
           -1.0 if law.dubins_radius_m is None else float(law.dubins_radius_m),
           float(law.roll_time_constant_s or 0.0), SURFACE_TURN_FRACTION, CHORD_BAND_FRACTION, TURN_GRID,
           float(metrics.reach_band_m), float(metrics.steady_start_s), metrics.last_outside_s, entered,
           metrics.max_after_entry, metrics.start_side, metrics.overshoot_m, metrics.steady_sum_sq,
           metrics.max_abs_bank, metrics.bank_variation, metrics.bank_cmd_variation, metrics.effort,
           previous_bank, previous_cmd, previous_along, total, int(first_step), int(stop_step), float(dt_s))
    metrics.entered = entered > 0.5
    metrics.all_entered = bool(metrics.entered.all())
    metrics.sides_decided = bool(np.all(metrics.start_side != 0.0))
    steps = np.arange(first_step, stop_step)
    metrics.steady_samples += int(np.sum(steps * dt_s >= metrics.steady_start_s - 1e-9 * dt_s))
    metrics.final_time_s = (stop_step - 1) * dt_s
    metrics.previous_bank, metrics.previous_bank_cmd = previous_bank, previous_cmd
    progress.previous, progress.total = previous_along, total
    return UAVState(north, east, heading, bank, state.altitude_m, None)


_F = TypeVar("_F", bound=Callable[..., Any])


def _njit(function: _F) -> _F:
    assert numba is not None
    return numba.njit(cache=True, fastmath=False, nogil=True)(function)


CHORD_ANGLE = math.acos(1.0 - CHORD_BAND_FRACTION)
"""arccos(1 − b/r) of the Dubins surface's chord band, a compile-time constant of the kernel."""


if numba is not None:  # the compiled functions, cached on disk by numba


    @_njit
    def sign(x: float) -> float:
        return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)

    @_njit
    def wrap(x: float) -> float:
        if -math.pi < x <= math.pi:
            return x
        w = x - TWO_PI * math.ceil((x - math.pi) * (1.0 / TWO_PI))
        if w <= -math.pi or w > math.pi:
            w -= TWO_PI * math.ceil((w - math.pi) * (1.0 / TWO_PI))
            if w <= -math.pi:
                w += TWO_PI
        return w

    @_njit
    def sin_cos(x: float) -> tuple[float, float]:
        t = math.tan(0.5 * x)
        t2 = t * t
        inv = 1.0 / (1.0 + t2)
        return 2.0 * t * inv, (1.0 - t2) * inv

    @_njit
    def sinc_half(h: float) -> float:
        h2 = h * h
        if h2 < 1e-4:
            return 1.0 - h2 * (1.0 / 6.0) * (1.0 - h2 * (1.0 / 20.0))
        if h2 < 0.09:
            return 1.0 - h2 * (1.0 / 6.0 - h2 * (1.0 / 120.0 - h2 * (1.0 / 5040.0 - h2 * (1.0 / 362880.0))))
        return 1.0 if h == 0.0 else math.sin(h) / h

    @_njit
    def surface(y: float, r: float, band_fraction: float) -> tuple[float, float]:
        band = band_fraction * r
        abs_y = abs(y)
        if abs_y < band:  # the chord: no arccos, no root (where a settled UAV always is)
            chord = -CHORD_ANGLE / band
            return chord * y, chord
        e1 = min(abs_y, r)
        offset = math.copysign(math.acos(1.0 - e1 / r), -y)
        slope = -1.0 / math.sqrt(max(e1 * (2.0 * r - e1), 1e-18 * r * r))
        if abs_y >= r:
            slope = 0.0
        return offset, slope

    @_njit
    def rotate(s: float, c: float, angle: float) -> tuple[float, float]:
        """(sin, cos) of x + angle from those of x: small angles by series, exact to rounding."""
        a2 = angle * angle
        if a2 < 2.5e-3:
            sa = angle * (1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0 * (1.0 - a2 / 72.0))))
            ca = 1.0 - a2 / 2.0 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0 * (1.0 - a2 / 56.0 * (1.0 - a2 / 90.0))))
        else:
            sa, ca = math.sin(angle), math.cos(angle)
        return s * ca + c * sa, c * ca - s * sa

    @_njit
    def mirror_branch(y: float, r: float) -> float:
        return sign(y) * math.acos(min(max(1.0 - abs(y) / r, -1.0), 1.0))

    @_njit
    def ride_time(y: float, r: float, v: float) -> float:
        a = abs(y)
        return (r * math.acos(1.0 - min(a, r) / r) + max(a - r, 0.0)) / v

    @_njit
    def decide(s: float, y0: float, chi0: float, offset: float, radius: float, speed: float, dubins_r: float,
               band_fraction: float, grid: np.ndarray) -> float:
        best_time, best = np.inf, 0.0
        n = grid.size
        for direction in (1.0, -1.0):
            s_start = s - TWO_PI * direction if sign(s) == direction else s
            first = n - 1
            for j in range(n):
                y_arc = y0 + direction * radius * (math.cos(chi0) - math.cos(chi0 + direction * grid[j]))
                s_arc = s_start + direction * grid[j] - (surface(y_arc, dubins_r, band_fraction)[0] - offset)
                if direction * s_arc >= 0.0:
                    first = j
                    break
            y_first = y0 + direction * radius * (math.cos(chi0) - math.cos(chi0 + direction * grid[first]))
            time = grid[first] * radius / speed + ride_time(y_first, dubins_r, speed)
            if time < best_time:
                best, best_time = direction, time
            final = -direction
            if sign(y0) == final and final * chi0 > final * mirror_branch(y0, radius):
                for j in range(n):
                    y_arc = y0 + direction * radius * (math.cos(chi0) - math.cos(chi0 + direction * grid[j]))
                    if abs(y_arc) <= 2.0 * radius and sign(y_arc) == final:
                        branch = mirror_branch(y_arc, radius)
                        if direction * (wrap(chi0 + direction * grid[j]) - branch) >= 0.0:
                            time = (grid[j] + TWO_PI - abs(branch)) * radius / speed
                            if time < best_time:
                                best, best_time = 2.0 * direction, time
                            break
        return best

    @numba.njit(cache=True, fastmath=False, parallel=True)
    def _fused_kernel(north: np.ndarray, east: np.ndarray, heading: np.ndarray, bank: np.ndarray, memory: np.ndarray,
                      still: bool, airspeed: np.ndarray, bank_limit: np.ndarray, wind_n: np.ndarray, wind_e: np.ndarray,
                      g: float, tau_plant: float, rate_limit: float, line_n: float, line_e: float, sin_p: float,
                      cos_p: float, gain: float, reach_fraction: float, dubins_radius: float, tau_law: float,
                      turn_fraction: float, band_fraction: float, grid: np.ndarray, reach_band: float,
                      steady_start: float, last_outside: np.ndarray, entered: np.ndarray, max_after_entry: np.ndarray,
                      start_side: np.ndarray, overshoot: np.ndarray, steady_sum_sq: np.ndarray,
                      max_abs_bank: np.ndarray, bank_variation: np.ndarray, bank_cmd_variation: np.ndarray,
                      effort: np.ndarray, previous_bank: np.ndarray, previous_cmd: np.ndarray,
                      previous_along: np.ndarray, total: np.ndarray, first_step: int, stop_step: int,
                      dt: float) -> None:
        # Hoisted: the lag's decay per step, which of the bank updates the plant makes, and
        # every per-UAV constant (ω_max, r_min, the surface's r, tan φ_max).
        lagged = tau_plant > 0.0 or rate_limit > 0.0
        decay = math.exp(-dt / tau_plant) if tau_plant > 0.0 else 0.0
        count = north.size
        omega_a, r_min_a, r_d_a, tan_limit_a = np.empty(count), np.empty(count), np.empty(count), np.empty(count)
        # sin/cos of the heading are carried from step to step by the turn (rotate), the tangent
        # of the bank likewise; re-derived from ψ and φ every 256 steps so rounding cannot build up.
        sh_a, ch_a, tan_b_a = np.empty(count), np.empty(count), np.empty(count)
        turn_per_tan_a, step_length_a = np.empty(count), np.empty(count)
        for i in range(count):
            turn_per_tan_a[i] = g / airspeed[i] * dt
            step_length_a[i] = airspeed[i] * dt
            tan_limit_a[i] = math.tan(bank_limit[i])
            omega_a[i] = g * tan_limit_a[i] / airspeed[i]
            r_min_a[i] = airspeed[i] / omega_a[i]
            r_d_a[i] = dubins_radius if dubins_radius > 0.0 else r_min_a[i] / turn_fraction
        # Blocks of UAVs step together (step-major inside a block): one UAV's step is a long chain
        # of dependent operations, and interleaving independent UAVs lets the CPU overlap them.
        block = 32
        # numba is not None in this block; mypy does not carry that narrowing into the function.
        for b in numba.prange((count + block - 1) // block):  # type: ignore[union-attr]
            lo, hi = b * block, min(b * block + block, count)
            for k in range(first_step, stop_step):
                renew = (k - first_step) % 256 == 0
                for i in range(lo, hi):
                    v, limit, wn, we = airspeed[i], bank_limit[i], wind_n[i], wind_e[i]
                    omega, tan_limit, r_min, r_d = omega_a[i], tan_limit_a[i], r_min_a[i], r_d_a[i]
                    n_i, e_i, h_i, b_i, m = north[i], east[i], heading[i], bank[i], memory[i]
                    if renew:
                        sh, ch = sin_cos(h_i)
                        tan_b = math.tan(b_i)
                    else:
                        sh, ch, tan_b = sh_a[i], ch_a[i], tan_b_a[i]
                    t = k * dt
                    gn = v * ch + wn
                    ge = v * sh + we
                    d_n, d_e = n_i - line_n, e_i - line_e
                    cross_rate = ge * cos_p - gn * sin_p
                    along_rate = gn * cos_p + ge * sin_p
                    chi_e = math.atan2(cross_rate, along_rate)
                    if chi_e == -math.pi:
                        chi_e = math.pi
                    y = d_e * cos_p - d_n * sin_p
                    along = d_n * cos_p + d_e * sin_p
                    # the law (SlidingModeLaw.command with the Dubins surface)
                    offset, slope = surface(y, r_d, band_fraction)
                    s = wrap(chi_e - offset)
                    if abs(m) == 2.0:
                        branch = mirror_branch(y, r_min)
                        if sign(m) * (chi_e - branch) >= 0.0 or abs(y) > 2.0 * r_min:
                            m = -sign(m)
                    if abs(s) < 0.25 * math.pi and abs(m) == 1.0:
                        m = 0.0
                    if abs(s) > 0.5 * math.pi and m == 0.0:
                        m = decide(s, y, chi_e, offset, r_min, v, r_d, band_fraction, grid)
                    reach = reach_fraction * omega
                    feed_forward = min(max(slope * cross_rate, -omega), omega)
                    if abs(m) == 1.0 and sign(s) == m:
                        s = s - TWO_PI * m
                    along_nose = v if still else v + wn * ch + we * sh
                    speed2 = v * v if still else gn * gn + ge * ge
                    equivalent = feed_forward
                    if tau_law > 0.0:
                        s = s + tau_law * (g * tan_b * along_nose / max(speed2, 1e-9) - equivalent)
                    course_rate = equivalent - min(max(gain * s, -reach), reach)
                    if abs(m) == 2.0:
                        course_rate = sign(m) * reach
                    nose = along_nose if still else max(along_nose, 0.1 * v)
                    tan_cmd = course_rate * speed2 / (g * nose)
                    cmd = min(max(math.atan(tan_cmd), -limit), limit)
                    # metrics (MetricsAccumulator.update) and progress
                    abs_y = abs(y)
                    if abs_y > reach_band:
                        last_outside[i] = t
                    else:
                        entered[i] = 1.0
                    max_after_entry[i] = max(max_after_entry[i], abs_y * entered[i])
                    if start_side[i] == 0.0 and abs_y > SIDE_NOISE_M:
                        start_side[i] = sign(y)
                    if y * start_side[i] < 0.0:
                        overshoot[i] = max(overshoot[i], abs_y)
                    if t >= steady_start - 1e-9 * dt:
                        steady_sum_sq[i] += y * y
                    max_abs_bank[i] = max(max_abs_bank[i], abs(b_i))
                    bank_variation[i] += abs(b_i - previous_bank[i])
                    bank_cmd_variation[i] += abs(cmd - previous_cmd[i])
                    previous_bank[i], previous_cmd[i] = b_i, cmd
                    effort[i] += b_i * b_i
                    total[i] += along - previous_along[i]
                    previous_along[i] = along
                    # the plant (KinematicPlant.step); the command is within ±φ_max already
                    turn_per_tan = turn_per_tan_a[i]
                    if lagged:
                        nxt = cmd + (b_i - cmd) * decay if tau_plant > 0.0 else cmd
                        if rate_limit > 0.0:
                            change = rate_limit * dt
                            nxt = b_i + min(max(nxt - b_i, -change), change)
                        tan_next = math.tan(nxt)
                        heading_change = turn_per_tan * 0.5 * (tan_b + tan_next)
                    else:
                        nxt = cmd
                        # tan(clip(atan(x), ±φ_max)) = clip(x, ±tan φ_max), without the round trip
                        tan_next = min(max(tan_cmd, -tan_limit), tan_limit)
                        heading_change = turn_per_tan * tan_next
                    half = 0.5 * heading_change
                    chord = step_length_a[i] * sinc_half(half)
                    sm, cm = rotate(sh, ch, half)
                    n_i = n_i + chord * cm + wn * dt
                    e_i = e_i + chord * sm + we * dt
                    h_i = wrap(h_i + heading_change)
                    sh, ch = rotate(sh, ch, heading_change)
                    b_i = nxt
                    tan_b = tan_next
                    north[i], east[i], heading[i], bank[i], memory[i] = n_i, e_i, h_i, b_i, m
                    sh_a[i], ch_a[i], tan_b_a[i] = sh, ch, tan_b
