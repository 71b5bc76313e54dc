"""Full-rate turns onto the target's track, as convoy's capture predicts them, and the errors that
make a law fly a course (`tracking.convoy`)."""

from __future__ import annotations

import numpy as np

from fwguide.messages import PathErrors


def heading_errors(wanted_course_rad: np.ndarray | float, course_error_rad: np.ndarray,
                    airspeed_mps: np.ndarray | float, along_m: np.ndarray) -> PathErrors:
    """Errors that make the path-following law fly a course (no line: cross-track 0)."""
    zeros = np.zeros_like(course_error_rad)
    return PathErrors(cross_track_m=zeros, cross_track_rate_mps=zeros,
                      along_path_speed_mps=airspeed_mps * np.cos(course_error_rad), course_error_rad=course_error_rad,
                      path_course_rad=wanted_course_rad, curvature_1pm=0.0, path_course_rate_rps=zeros,
                      along_track_m=along_m)


def predicted_along(along: np.ndarray, off_track_rad: np.ndarray, speed_ratio: np.ndarray | float,
                     radius_m: np.ndarray | float) -> np.ndarray:
    """a_pred = a + r(sin φ − ρφ): the along-track position after turning by φ onto û at the full
    rate (the turn advances r·sin φ through the air while the target gains ρ·r·φ)."""
    return along + radius_m * (np.sin(off_track_rad) - speed_ratio * off_track_rad)


def landing_lateral(lateral: np.ndarray, off_track_rad: np.ndarray, radius_m: np.ndarray | float,
                     final_turn: np.ndarray | None = None) -> np.ndarray:
    """Where a full-rate turn onto û lands across the track: y − d·r(1 − cos φ) for a turn of
    direction d (+1 right), by default the short way, d = −sgn φ: y + sgn φ·r(1 − cos φ)."""
    direction = -np.sign(off_track_rad) if final_turn is None else final_turn
    return lateral - direction * radius_m * (1.0 - np.cos(off_track_rad))
