"""Full-rate turns onto the target's track, as convoy's capture predicts them, and the errors that
make a law fly a course (`tracking.convoy`): scalar kernels of one UAV."""

from __future__ import annotations

import math

import numpy as np

from fwguide.compiled import (ALONG_PATH_SPEED, ALONG_TRACK, ALONG_TRACK_ERROR, COURSE_ERROR, CROSS_TRACK,
                              CROSS_TRACK_RATE, CURVATURE, MOVING_PATH_RATE, PATH_COURSE, PATH_COURSE_RATE, njit, sign)


@njit
def heading_errors_at(wanted_course_rad: float, course_error_rad: float, airspeed_mps: float, along_m: float,
                      errors: np.ndarray, i: int) -> None:
    """Column i of an ERROR_ROWS block: errors that make the path-following law fly a course (no
    line: cross-track 0)."""
    errors[CROSS_TRACK, i] = 0.0
    errors[CROSS_TRACK_RATE, i] = 0.0
    errors[ALONG_PATH_SPEED, i] = airspeed_mps * math.cos(course_error_rad)
    errors[COURSE_ERROR, i] = course_error_rad
    errors[PATH_COURSE, i] = wanted_course_rad
    errors[CURVATURE, i] = 0.0
    errors[PATH_COURSE_RATE, i] = 0.0
    errors[ALONG_TRACK, i] = along_m
    errors[ALONG_TRACK_ERROR, i] = 0.0
    errors[MOVING_PATH_RATE, i] = 0.0


@njit
def predicted_along_at(along: float, off_track_rad: float, speed_ratio: float, radius_m: float) -> float:
    """a_pred = a + r(sin φ − ρφ): the along-track position after turning by φ onto û at the full
    rate (the turn advances r·sin φ through the air while the target gains ρ·r·φ)."""
    return along + radius_m * (math.sin(off_track_rad) - speed_ratio * off_track_rad)


@njit
def landing_lateral_at(lateral: float, off_track_rad: float, radius_m: float, direction: float) -> float:
    """Where a full-rate turn onto û of direction d (+1 right) lands across the track:
    y − d·r(1 − cos φ)."""
    return lateral - direction * radius_m * (1.0 - math.cos(off_track_rad))


@njit
def short_turn(off_track_rad: float) -> float:
    """The short way onto û: d = −sgn φ (0 on it)."""
    return -sign(off_track_rad)
