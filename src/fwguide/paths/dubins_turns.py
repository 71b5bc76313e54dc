"""The shortest Dubins path between two poses: what a route flies where a fillet of the turn
radius does not fit (a "bulb" turn that joins the next leg at its start, on its course).

A pose is (north, east, course χ); a Dubins car moves forward at constant speed with turn radius
at least r. Dubins (1957): the shortest path is one of six words, CSC (RSR, RSL, LSR, LSL) or
CCC (RLR, LRL), with arcs of radius exactly r. Each word is solved here geometrically, on its
turning circles, and the shortest that exists wins.

Conventions (the package's): χ clockwise from north; a right turn (R, direction +1) increases χ
and has curvature +1/r. The right-hand normal of course χ is n(χ) = (−sin χ, cos χ), so the
centre of the turning circle of direction d at pose p is c = p + d·r·n(χ).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fwguide.paths.dubins import TWO_PI, Segment


@dataclass(frozen=True)
class Pose:
    north_m: float
    east_m: float
    course_rad: float


@dataclass(frozen=True)
class DubinsPath:
    start: Pose
    segments: tuple[Segment, Segment, Segment]
    radius_m: float

    @property
    def word(self) -> str:
        """"RSL", "LRL", ...: the turn of each segment (S for a straight)."""
        return "".join("S" if s.direction == 0 else ("R" if s.direction > 0 else "L") for s in self.segments)

    @property
    def length_m(self) -> float:
        return sum(s.length(self.radius_m) for s in self.segments)

    def end(self) -> Pose:
        """The pose the path ends in (what it was planned to reach, up to rounding)."""
        pose = self.start
        for segment in self.segments:
            pose = advance(pose, segment, self.radius_m)
        return pose


def advance(pose: Pose, segment: Segment, radius_m: float) -> Pose:
    """The pose after flying `segment` from `pose`."""
    chi = pose.course_rad
    if segment.direction == 0:
        return Pose(pose.north_m + segment.amount * math.cos(chi), pose.east_m + segment.amount * math.sin(chi), chi)
    d = segment.direction
    centre_n, centre_e = _centre(pose, d, radius_m)
    end = chi + d * segment.amount
    # the pose is at c − d·r·n(χ); n(χ) = (−sin χ, cos χ)
    return Pose(centre_n - d * radius_m * -math.sin(end), centre_e - d * radius_m * math.cos(end), end)


def _centre(pose: Pose, direction: int, radius_m: float) -> tuple[float, float]:
    chi = pose.course_rad
    return pose.north_m + direction * radius_m * -math.sin(chi), pose.east_m + direction * radius_m * math.cos(chi)


def _turn(chi_from: float, chi_to: float, direction: int) -> float:
    """The angle in [0, 2π) turned from χ_from to χ_to in `direction`."""
    angle = math.fmod(direction * (chi_to - chi_from), TWO_PI)
    angle = angle + TWO_PI if angle < 0.0 else angle
    # a whole turn by rounding is no turn
    return 0.0 if TWO_PI - angle < 1e-12 else angle


def _csc(start: Pose, end: Pose, d1: int, d2: int, r: float) -> DubinsPath | None:
    """Arc d1 onto the tangent common to the two turning circles, straight, arc d2."""
    c1n, c1e = _centre(start, d1, r)
    c2n, c2e = _centre(end, d2, r)
    dn, de = c2n - c1n, c2e - c1e
    distance = math.hypot(dn, de)
    bearing = math.atan2(de, dn)
    if d1 == d2:
        straight, course = distance, bearing  # outer tangent, parallel to the centres' line
    else:
        # inner tangent: c2 − c1 = L·u(ψ) − 2·d1·r·n(ψ), so bearing = ψ + atan2(−2·d1·r, L)
        if distance < 2.0 * r:
            return None
        straight = math.sqrt(max(distance * distance - 4.0 * r * r, 0.0))
        course = bearing + math.atan2(2.0 * d1 * r, straight)
    segments = (Segment(d1, _turn(start.course_rad, course, d1)), Segment(0, straight),
                Segment(d2, _turn(course, end.course_rad, d2)))
    return DubinsPath(start, segments, r)


def _ccc(start: Pose, end: Pose, d: int, r: float) -> list[DubinsPath]:
    """Arc d, arc −d on a circle tangent to both turning circles, arc d (both such circles)."""
    c1n, c1e = _centre(start, d, r)
    c3n, c3e = _centre(end, d, r)
    dn, de = c3n - c1n, c3e - c1e
    distance = math.hypot(dn, de)
    if distance > 4.0 * r or distance < 1e-12:
        return []
    half = 0.5 * distance
    height = math.sqrt(max(4.0 * r * r - half * half, 0.0))
    un, ue = dn / distance, de / distance
    found = []
    for side in (1.0, -1.0):
        c2n = c1n + half * un - side * height * ue
        c2e = c1e + half * ue + side * height * un
        # contact points halfway between the centres; the course there: d·(c − p) is r·n(χ)
        p12n, p12e = 0.5 * (c1n + c2n), 0.5 * (c1e + c2e)
        p23n, p23e = 0.5 * (c2n + c3n), 0.5 * (c2e + c3e)
        chi12 = math.atan2(d * (c1e - p12e), d * (c1n - p12n)) - 0.5 * math.pi
        chi23 = math.atan2(d * (c3e - p23e), d * (c3n - p23n)) - 0.5 * math.pi
        segments = (Segment(d, _turn(start.course_rad, chi12, d)), Segment(-d, _turn(chi12, chi23, -d)),
                    Segment(d, _turn(chi23, end.course_rad, d)))
        found.append(DubinsPath(start, segments, r))
    return found


def shortest_dubins(start: Pose, end: Pose, radius_m: float) -> DubinsPath:
    """The shortest of the six Dubins words from `start` to `end` with turn radius `radius_m`."""
    if not radius_m > 0.0:
        raise ValueError(f"radius_m must be > 0, got {radius_m!r}")
    candidates: list[DubinsPath] = []
    for d1 in (1, -1):
        for d2 in (1, -1):
            path = _csc(start, end, d1, d2, radius_m)
            if path is not None:
                candidates.append(path)
        candidates.extend(_ccc(start, end, d1, radius_m))
    # An outer-tangent CSC always exists, so `candidates` is never empty.
    return min(candidates, key=lambda p: p.length_m)
