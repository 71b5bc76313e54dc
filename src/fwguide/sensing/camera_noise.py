"""Sensor errors of camera geolocation, seeded, and their first-order propagation to a fix.

Sources (Barber et al. 2006 name attitude bias and altitude as the dominant ones):
GPS position (horizontal σ per axis, vertical σ), attitude (σ per Euler angle, plus a constant
bias per angle), gimbal angles (σ, plus bias), pixel (σ per coordinate, only where detected),
terrain height (one draw per run: a DEM's error is spatially correlated over a camera footprint).
GPS and attitude noise are white per frame when `correlation_time_s` = 0, else first-order
Gauss–Markov with that correlation time.

`fix_covariance` propagates the random parts (not the biases) through the geolocation:
Σ = J·diag(σ²)·Jᵀ, J the 3 × 11 Jacobian of the fix by central differences.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from fwguide.sensing.camera import CameraAttitude
from fwguide.sensing.geolocation import CameraFrames, Geolocator
from fwguide.sensing.pointing import INPUT_STEPS

ANGLE_NAMES = ("roll_rad", "pitch_rad", "yaw_rad", "pan_rad", "tilt_rad")


@dataclass(frozen=True)
class CameraNoise:
    position_sigma_m: float = 0.0
    vertical_sigma_m: float = 0.0
    attitude_sigma_rad: float = 0.0
    attitude_bias_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gimbal_sigma_rad: float = 0.0
    gimbal_bias_rad: tuple[float, float] = (0.0, 0.0)
    pixel_sigma_px: float = 0.0
    terrain_sigma_m: float = 0.0
    correlation_time_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("position_sigma_m", "vertical_sigma_m", "attitude_sigma_rad", "gimbal_sigma_rad",
                     "pixel_sigma_px", "terrain_sigma_m", "correlation_time_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} = {value!r}: must be finite and ≥ 0")

    def _gauss_markov(self, times: np.ndarray, sigmas: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(N, K) noise with standard deviations `sigmas` (K,) at `times` (N,)."""
        white = rng.standard_normal((times.size, sigmas.size)) * sigmas
        if self.correlation_time_s <= 0.0 or times.size < 2:
            return white
        decay = np.exp(-np.diff(times) / self.correlation_time_s)
        out = np.empty_like(white)
        out[0] = white[0]
        for k in range(1, times.size):  # sequential in time by nature; vectorised over channels
            a = decay[k - 1]
            out[k] = a * out[k - 1] + math.sqrt(1.0 - a * a) * white[k]
        return out

    def corrupt(self, frames: CameraFrames, rng: np.random.Generator) -> tuple[CameraFrames, float]:
        """(noisy frames, terrain height error) for local-NED frames."""
        if frames.geodetic:
            raise ValueError("CameraNoise.corrupt works on local-NED frames (geodetic=False)")
        count = len(frames)
        times = np.asarray(frames.time_s, dtype=float)
        sigmas = np.array([self.position_sigma_m, self.position_sigma_m, self.vertical_sigma_m]
                          + [self.attitude_sigma_rad] * 3)
        correlated = self._gauss_markov(times, sigmas, rng)
        position = frames.position + correlated[:, :3]
        biases = (*self.attitude_bias_rad, *self.gimbal_bias_rad)
        gimbal = rng.standard_normal((count, 2)) * self.gimbal_sigma_rad
        noise = np.concatenate([correlated[:, 3:], gimbal], axis=1)
        attitude = frames.attitude.shifted(**{name: noise[:, i] + biases[i] for i, name in enumerate(ANGLE_NAMES)})
        pixels = rng.standard_normal((count, 2)) * self.pixel_sigma_px
        terrain_error = float(rng.standard_normal() * self.terrain_sigma_m)
        noisy = replace(frames, position=position, attitude=attitude,
                        pixel_u=frames.pixel_u + pixels[:, 0], pixel_v=frames.pixel_v + pixels[:, 1])
        return noisy, terrain_error

    def input_sigmas(self) -> np.ndarray:
        """σ of the 11 inputs in `fix_covariance` order: position n, e, d; roll, pitch, yaw;
        pan, tilt; pixel u, v; terrain height."""
        return np.array([self.position_sigma_m, self.position_sigma_m, self.vertical_sigma_m,
                         *[self.attitude_sigma_rad] * 3, *[self.gimbal_sigma_rad] * 2,
                         self.pixel_sigma_px, self.pixel_sigma_px, self.terrain_sigma_m])


_STEPS = np.array(INPUT_STEPS)


def _perturbed(geolocator: Geolocator, frames: CameraFrames, source: int, delta: float,
               to_frame: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    count = len(frames)
    if source < 3:
        offset = np.zeros((count, 3))
        offset[:, source] = delta
        fixes = geolocator.locate(frames, position_offset_ned=offset)
    elif source < 8:
        attitude: CameraAttitude = frames.attitude.shifted(**{ANGLE_NAMES[source - 3]: delta})
        fixes = geolocator.locate(frames, attitude=attitude)
    elif source == 8:
        fixes = geolocator.locate(frames, pixel_u=frames.pixel_u + delta)
    elif source == 9:
        fixes = geolocator.locate(frames, pixel_v=frames.pixel_v + delta)
    else:
        fixes = geolocator.locate(frames, height_offset_m=delta)
    return to_frame(fixes.points), fixes.ok


def fix_covariance(geolocator: Geolocator, frames: CameraFrames, noise: CameraNoise,
                   to_frame: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """(N, 3, 3) covariance of each fix in the frame `to_frame(points)` maps fixes to (default:
    the frames' own NED), from the random input errors by first-order propagation. Rows whose
    fix fails on both sides of a perturbation get that input's column zero."""
    to_frame = (lambda points: points) if to_frame is None else to_frame
    sigmas = noise.input_sigmas()
    jacobian = np.zeros((len(frames), 3, sigmas.size))
    for source, sigma in enumerate(sigmas):
        if sigma == 0.0:
            continue
        step = _STEPS[source]
        plus, ok_plus = _perturbed(geolocator, frames, source, step, to_frame)
        minus, ok_minus = _perturbed(geolocator, frames, source, -step, to_frame)
        both = ok_plus & ok_minus
        column = np.where(both[:, None], (plus - minus) / (2.0 * step), 0.0)
        jacobian[:, :, source] = column
    return np.einsum("nik,k,njk->nij", jacobian, sigmas**2, jacobian)
