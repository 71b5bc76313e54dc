"""Routes a fixed wing can fly: waypoints and loiter orbits joined by straight legs, with a
flyable turn at every corner (the `waypoints` and `mission` path types).

The rule, in order along the route (docs/missions.md):
1. **Legs.** Consecutive waypoints are joined by straight legs. A loiter orbit (centre, radius R,
   direction, turns) is entered and left on the tangent lines from the neighbouring waypoints (or
   orbits), so the join is smooth; the orbit is flown from its entry point for its whole turns and
   on to its exit point.
2. **Fillets where they fit.** At a waypoint where the course changes by Δ, a fillet (an arc of the
   turn radius r tangent to both legs) starts d = r·tan(|Δ|/2) before the waypoint and ends d
   after it. It is used when d fits in what is left of the leg before the waypoint (after that
   leg's own fillet at its start) and in the leg after it, and |Δ| ≤ 120° (beyond, the fillet
   passes more than r from its waypoint: r·(sec(Δ/2) − 1)).
3. **A Dubins turn where a fillet does not fit** — a leg shorter than its fillets, survey lanes
   closer than 2·r, a turn sharper than 120°: the leg is flown to its waypoint,
   then the shortest Dubins path of radius r (dubins_turns) from the waypoint on the old course
   to the next leg's start on its course: a "bulb" back onto the same waypoint. The next leg is
   then flown whole. Where the next leg is too short to be flown between two turns — shorter
   than 2·r, and its far corner cannot take a fillet either (the short leg between survey
   lanes) — the turn goes past
   it instead: from the waypoint on the old course to the far waypoint on the course of the leg
   after (the bulb turn from lane to lane). Every waypoint is still passed.
4. Where no tangent to an orbit exists (a waypoint inside the circle, overlapping orbits) a Dubins
   path joins the two poses instead.

Every piece (leg, turn, loiter) is recorded with its length, and a turn with its angle, whether a
fillet fits, what was planned and its extra length against the corner of the straight legs: a
fillet's r·|Δ| − 2·d (≤ 0, it cuts the corner), a Dubins turn's length less the straight it
replaces (a leg it goes past; the corner itself has none).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fwguide.paths.curve import SAMPLE_SPACING_M, SampledCurve
from fwguide.paths.dubins_turns import TWO_PI, DubinsPath, Pose, advance, shortest_dubins

MAX_CURVE_SAMPLES = 2_000_000
"""A sampled curve has at most this many samples (16 MB an array): the 0.5 m spacing widens for a
path longer than 1000 km, so a 10 000-leg route of 1000 km legs stays bounded in memory and time."""
MAX_ORBIT_TURNS = 1000.0
MAX_FILLET_TURN_RAD = 2.0 * math.pi / 3.0
"""A fillet passes r·(sec(Δ/2) − 1) from its waypoint: at most r up to 120°, beyond it grows
without bound (3.7 km at 177° for r = 100 m). Sharper corners get a Dubins turn."""


@dataclass(frozen=True)
class RoutePoint:
    north_m: float
    east_m: float


@dataclass(frozen=True)
class RouteOrbit:
    """A loiter: `turns` whole (or fractional) turns of radius `radius_m` about the centre;
    direction +1 clockwise seen from above, −1 counter-clockwise."""

    north_m: float
    east_m: float
    radius_m: float
    direction: int = 1
    turns: float = 1.0

    def __post_init__(self) -> None:
        if not self.radius_m > 0.0:
            raise ValueError(f"orbit radius must be > 0, got {self.radius_m!r}")
        if self.direction not in (1, -1):
            raise ValueError(f"orbit direction must be +1 or -1, got {self.direction!r}")
        if not 0.0 <= self.turns <= MAX_ORBIT_TURNS:
            raise ValueError(f"orbit turns {self.turns!r}: allowed 0 to {MAX_ORBIT_TURNS:g}")


RouteNode = RoutePoint | RouteOrbit


@dataclass(frozen=True)
class RoutePiece:
    """One row of legs.csv's plan part. `start_arc_m`/`end_arc_m` locate it on the sampled curve."""

    kind: str  # "leg", "turn" or "loiter"
    length_m: float
    start_arc_m: float = 0.0
    end_arc_m: float = 0.0
    turn_angle_rad: float | None = None
    fillet_fits: bool | None = None
    planned_turn: str | None = None
    extra_length_m: float | None = None
    node: int | None = None
    """The route node the piece belongs to (a turn's waypoint, a loiter's orbit, a leg's end)."""


@dataclass(frozen=True)
class _Line:
    start: tuple[float, float]
    end: tuple[float, float]
    node: int


@dataclass(frozen=True)
class _Orbit:
    orbit: RouteOrbit
    entry_bearing: float
    sweep: float
    node: int

    def pose_at(self, bearing: float) -> Pose:
        o = self.orbit
        return Pose(o.north_m + o.radius_m * math.cos(bearing), o.east_m + o.radius_m * math.sin(bearing),
                    bearing + o.direction * 0.5 * math.pi)


@dataclass(frozen=True)
class _Connector:
    path: DubinsPath
    node: int


@dataclass(frozen=True)
class Route:
    """A planned route: its nodes, the sampled curve and the pieces along it."""

    curve: SampledCurve
    pieces: tuple[RoutePiece, ...]
    turn_radius_m: float
    loop: bool
    nodes: tuple[RouteNode, ...] = field(default=())

    @property
    def extra_length_m(self) -> float:
        """Σ of every turn's extra length (module docstring)."""
        return float(sum(p.extra_length_m or 0.0 for p in self.pieces if p.kind == "turn"))


def _tangent(a: tuple[float, float], radius_a: float, direction_a: int, b: tuple[float, float], radius_b: float,
             direction_b: int) -> tuple[float, tuple[float, float], tuple[float, float]] | None:
    """The line leaving circle a (centre, radius, direction; radius 0 for a point) and joining
    circle b, both in their directions: (course ψ, leave point, join point), or None.

    A point T on a circle of direction λ flown on course ψ has its centre at T + λ·R·n(ψ); with
    T_b − T_a = L·u(ψ): c_b − c_a = L·u(ψ) − k·n(ψ), k = λ_a·R_a − λ_b·R_b, so L = √(D² − k²) and
    ψ = bearing(c_b − c_a) + atan2(k, L)."""
    dn, de = b[0] - a[0], b[1] - a[1]
    distance = math.hypot(dn, de)
    k = direction_a * radius_a - direction_b * radius_b
    if distance * distance - k * k <= 1e-9:
        return None
    length = math.sqrt(distance * distance - k * k)
    course = math.atan2(de, dn) + math.atan2(k, length)
    normal = (-math.sin(course), math.cos(course))
    leave = (a[0] - direction_a * radius_a * normal[0], a[1] - direction_a * radius_a * normal[1])
    join = (b[0] - direction_b * radius_b * normal[0], b[1] - direction_b * radius_b * normal[1])
    return course, leave, join


def _circle(node: RouteNode) -> tuple[tuple[float, float], float, int]:
    if isinstance(node, RouteOrbit):
        return (node.north_m, node.east_m), node.radius_m, node.direction
    return (node.north_m, node.east_m), 0.0, 1


def _bearing(a: tuple[float, float], b: tuple[float, float], fallback: float = 0.0) -> float:
    dn, de = b[0] - a[0], b[1] - a[1]
    return math.atan2(de, dn) if math.hypot(dn, de) > 1e-9 else fallback


def _joins(nodes: list[RouteNode], loop: bool) -> list[tuple[float, tuple[float, float], tuple[float, float]] | None]:
    """For each consecutive pair (i, i+1) (and the closing pair of a loop): its tangent line, or
    None where there is none (a connector is planned there)."""
    pairs = len(nodes) if loop else len(nodes) - 1
    joins = []
    for i in range(pairs):
        a, b = nodes[i], nodes[(i + 1) % len(nodes)]
        ca, ra, la = _circle(a)
        cb, rb, lb = _circle(b)
        joins.append(_tangent(ca, ra, la, cb, rb, lb))
    return joins


def _skeleton(nodes: list[RouteNode], loop: bool, radius_m: float) -> list[_Line | _Orbit | _Connector]:
    """Legs, orbits and connectors in flying order (corners between legs come later)."""
    joins = _joins(nodes, loop)
    count = len(nodes)

    def incoming(i: int) -> int | None:
        return (i - 1) % count if (i > 0 or loop) else None

    def outgoing(i: int) -> int | None:
        return i if (i < count - 1 or loop) else None

    def arriving(i: int) -> float | None:
        """The course the route arrives at point node i on, if a leg arrives there."""
        into = incoming(i)
        join = joins[into] if into is not None else None
        return join[0] if join is not None else None

    # Each orbit's entry and exit bearing (from its centre), from the joins on either side.
    bearings: dict[int, tuple[float, float]] = {}
    for i, node in enumerate(nodes):
        if not isinstance(node, RouteOrbit):
            continue
        centre = (node.north_m, node.east_m)
        into, out = incoming(i), outgoing(i)
        entry = exit_ = None
        if into is not None:
            join = joins[into]
            previous = _circle(nodes[into])[0]
            ahead = arriving(into) if isinstance(nodes[into], RoutePoint) else None
            entry = _bearing(centre, join[2]) if join is not None else \
                _bearing(centre, previous, ahead if ahead is not None else 0.0)
        if out is not None:
            join = joins[out]
            following = _circle(nodes[(i + 1) % count])[0]
            exit_ = _bearing(centre, join[1]) if join is not None else _bearing(centre, following)
        entry = exit_ if entry is None else entry
        exit_ = entry if exit_ is None else exit_
        bearings[i] = (entry if entry is not None else 0.0, exit_ if exit_ is not None else 0.0)

    def orbit_element(i: int) -> _Orbit:
        orbit = nodes[i]
        assert isinstance(orbit, RouteOrbit)
        entry, exit_ = bearings[i]
        # the whole (or fractional) turns, then on to the exit point
        after = entry + orbit.direction * TWO_PI * orbit.turns
        arc = math.fmod(orbit.direction * (exit_ - after), TWO_PI) % TWO_PI
        arc = 0.0 if TWO_PI - arc < 1e-12 else arc
        return _Orbit(orbit, entry, TWO_PI * orbit.turns + arc, i)

    def pose_leaving(i: int) -> Pose:
        node = nodes[i]
        if isinstance(node, RouteOrbit):
            element = orbit_element(i)
            return element.pose_at(element.entry_bearing + node.direction * element.sweep)
        course = arriving(i)
        if course is None:  # the route's start: towards what follows
            out = outgoing(i)
            nxt = _circle(nodes[(i + 1) % count])[0] if out is not None else (node.north_m, node.east_m)
            course = _bearing((node.north_m, node.east_m), nxt)
        return Pose(node.north_m, node.east_m, course)

    def pose_joining(j: int, arriving_course: float) -> Pose:
        node = nodes[j]
        if isinstance(node, RouteOrbit):
            return orbit_element(j).pose_at(bearings[j][0])
        out = outgoing(j)
        if out is not None and joins[out] is not None:
            course = joins[out][0]  # type: ignore[index]  # checked just above
        elif out is not None:
            course = _bearing((node.north_m, node.east_m), _circle(nodes[(j + 1) % count])[0], arriving_course)
        else:
            course = arriving_course
        return Pose(node.north_m, node.east_m, course)

    elements: list[_Line | _Orbit | _Connector] = []
    pairs = len(joins)
    for i in range(count):
        if isinstance(nodes[i], RouteOrbit):
            elements.append(orbit_element(i))
        if i >= pairs:
            break
        j = (i + 1) % count
        join = joins[i]
        if join is not None:
            if math.hypot(join[2][0] - join[1][0], join[2][1] - join[1][1]) > 1e-9:
                elements.append(_Line(join[1], join[2], j))
        else:
            start = pose_leaving(i)
            connector = shortest_dubins(start, pose_joining(j, start.course_rad), radius_m)
            if connector.length_m > 1e-9:  # a loop of one loiter joins itself
                elements.append(_Connector(connector, j))
    return elements


@dataclass
class _Sampler:
    """Dense samples (north, east, course, curvature) of straight lines and arcs, kept as NumPy
    chunks (a 2-million-sample route is four 16 MB arrays, not lists of Python floats)."""

    spacing: float
    north: list[np.ndarray] = field(default_factory=list)
    east: list[np.ndarray] = field(default_factory=list)
    course: list[np.ndarray] = field(default_factory=list)
    curvature: list[np.ndarray] = field(default_factory=list)
    count: int = 0

    def add(self, north: np.ndarray, east: np.ndarray, course: np.ndarray, curvature: np.ndarray) -> None:
        self.north.append(np.asarray(north, dtype=float))
        self.east.append(np.asarray(east, dtype=float))
        self.course.append(np.asarray(course, dtype=float))
        self.curvature.append(np.asarray(curvature, dtype=float))
        self.count += int(np.size(north))

    def line(self, start: np.ndarray | tuple[float, float], heading: float, length: float) -> None:
        steps = np.arange(0.0, length, self.spacing)
        self.add(start[0] + steps * math.cos(heading), start[1] + steps * math.sin(heading),
                 np.full(steps.size, heading), np.zeros(steps.size))

    def arc(self, start: np.ndarray | tuple[float, float], heading: float, delta: float, radius: float) -> None:
        sign = 1.0 if delta > 0 else -1.0
        length = radius * abs(delta)
        step = min(self.spacing, 0.05 * radius) if self.spacing > SAMPLE_SPACING_M else self.spacing
        steps = np.arange(0.0, length, step)
        angle = heading + sign * steps / radius
        centre = (start[0] - sign * radius * math.sin(heading), start[1] + sign * radius * math.cos(heading))
        self.add(centre[0] + sign * radius * np.sin(angle), centre[1] - sign * radius * np.cos(angle), angle,
                 np.full(steps.size, sign / radius))

    def point(self, north: float, east: float, course: float, curvature: float) -> None:
        self.add(np.array([north]), np.array([east]), np.array([course]), np.array([curvature]))

    def first(self) -> tuple[float, float, float, float]:
        chunk = next(k for k, c in enumerate(self.north) if c.size)
        return (float(self.north[chunk][0]), float(self.east[chunk][0]), float(self.course[chunk][0]),
                float(self.curvature[chunk][0]))

    def dubins(self, path: DubinsPath) -> Pose:
        pose = path.start
        for segment in path.segments:
            if segment.direction == 0:
                self.line((pose.north_m, pose.east_m), pose.course_rad, segment.amount)
            else:
                self.arc((pose.north_m, pose.east_m), pose.course_rad, segment.direction * segment.amount,
                         path.radius_m)
            pose = advance(pose, segment, path.radius_m)
        return pose


@dataclass(frozen=True)
class _CornerPlan:
    trim_start: np.ndarray
    trim_end: np.ndarray
    turns: dict[int, DubinsPath | None]
    """Per corner (the element before it): None for a fillet, else the Dubins turn."""
    angles: dict[int, float]
    replaced_m: dict[int, float]
    """The straight a Dubins turn flies instead of (a skipped leg's length; 0 at a corner)."""
    skipped: set[int]


def _plan_corners(elements: list[_Line | _Orbit | _Connector], corner_after: dict[int, tuple[float, float]],
                  line_index: dict[int, int], lengths: np.ndarray, ends: np.ndarray, courses: np.ndarray, r: float,
                  loop: bool) -> _CornerPlan:
    """Rules 2 and 3 of the module docstring, greedily along the route; a loop's closing corner
    last (it trims the first leg's start, and is never part of a skip)."""
    count = len(elements)
    closing = count - 1 if loop else None
    trim_start, trim_end = np.zeros(len(lengths)), np.zeros(len(lengths))
    turns: dict[int, DubinsPath | None] = {}
    angles: dict[int, float] = {}
    replaced: dict[int, float] = {}
    skipped: set[int] = set()

    def leg(i: int) -> int:
        return line_index[id(elements[i % count])]

    def fits(i: int) -> bool:
        delta, trim = corner_after[i]
        ka, kb = leg(i), leg(i + 1)
        return (abs(delta) <= MAX_FILLET_TURN_RAD + 1e-12 and trim <= lengths[ka] - trim_start[ka] + 1e-9
                and trim <= lengths[kb] - trim_end[kb] + 1e-9)

    def pose(k: int, course_of: int) -> Pose:
        return Pose(float(ends[k][0]), float(ends[k][1]), float(courses[course_of]))

    for i in sorted(corner_after, key=lambda i: (i == closing, i)):
        if i in turns:
            continue  # taken by the turn before it
        delta, trim = corner_after[i]
        ka, kb = leg(i), leg(i + 1)
        if fits(i):
            turns[i] = None
            trim_end[ka], trim_start[kb] = trim, trim
            continue
        following = i + 1
        if (following in corner_after and following != closing and i != closing and trim_end[kb] == 0.0
                and lengths[kb] < 2.0 * r and not fits(following)):
            # leg kb is too short to fly between its two turns: one turn past it, onto the leg after
            kc = leg(following + 1)
            turns[i] = shortest_dubins(pose(ka, ka), pose(kb, kc), r)
            turns[following] = None  # no piece of its own
            angles[i] = delta + corner_after[following][0]  # both turns' sense: a lane change is ±180°
            replaced[i] = float(lengths[kb])
            skipped.add(kb)
            continue
        turns[i] = shortest_dubins(pose(ka, ka), pose(ka, kb), r)
        angles[i], replaced[i] = delta, 0.0
    return _CornerPlan(trim_start, trim_end, turns, angles, replaced, skipped)


def plan_route(nodes: list[RouteNode], turn_radius_m: float, loop: bool = False) -> Route:
    """The flyable route through `nodes` with turns of radius `turn_radius_m` (module docstring)."""
    if not turn_radius_m > 0.0:
        raise ValueError(f"turn radius must be > 0, got {turn_radius_m!r}")
    if len(nodes) < 2 and not (nodes and isinstance(nodes[0], RouteOrbit)):
        raise ValueError("a route needs at least 2 waypoints (or one loiter)")
    nodes = list(nodes)
    if loop and len(nodes) > 2 and isinstance(nodes[0], RoutePoint) and nodes[-1] == nodes[0]:
        nodes = nodes[:-1]  # a closed list of a loop: its last point is its first
    for a, b in zip(nodes, nodes[1:] + (nodes[:1] if loop else [])):
        if isinstance(a, RoutePoint) and isinstance(b, RoutePoint) and (a.north_m, a.east_m) == (b.north_m, b.east_m):
            raise ValueError("two consecutive waypoints coincide")
    r = float(turn_radius_m)
    elements = _skeleton(list(nodes), loop, r)
    if not elements:
        raise ValueError("the route has no length")
    lines = [e for e in elements if isinstance(e, _Line)]
    starts = np.array([line.start for line in lines], dtype=float).reshape(-1, 2)
    ends = np.array([line.end for line in lines], dtype=float).reshape(-1, 2)
    legs = ends - starts
    lengths = np.hypot(legs[:, 0], legs[:, 1])
    courses = np.arctan2(legs[:, 1], legs[:, 0])
    line_index = {id(line): k for k, line in enumerate(lines)}
    # Corners: consecutive elements that are both legs meet at a waypoint.
    count = len(elements)
    corner_after: dict[int, tuple[float, float]] = {}  # element index → (Δ, fillet trim)
    corners = 0  # straight-through waypoints too: the sample spacing counts them
    for i in range(count if loop else count - 1):
        before, after = elements[i], elements[(i + 1) % count]
        if isinstance(before, _Line) and isinstance(after, _Line) and (i + 1 < count or loop):
            corners += 1
            delta = math.remainder(courses[line_index[id(after)]] - courses[line_index[id(before)]], TWO_PI)
            if abs(delta) > 1e-12:  # a waypoint the route goes straight through has no turn
                corner_after[i] = (delta, r * math.tan(abs(delta) / 2.0))
    plan = _plan_corners(elements, corner_after, line_index, lengths, ends, courses, r, loop)
    total = float(np.sum(lengths)) + r * TWO_PI * corners
    total += sum(e.orbit.radius_m * e.sweep for e in elements if isinstance(e, _Orbit))
    total += sum(e.path.length_m for e in elements if isinstance(e, _Connector))
    total += sum(t.length_m for t in plan.turns.values() if t is not None)
    if total - r * TWO_PI * corners <= 1e-6:
        raise ValueError("the route has no length (a loiter of no turns alone?)")
    sampler = _Sampler(max(SAMPLE_SPACING_M, total / MAX_CURVE_SAMPLES))
    marks: list[tuple[int, RoutePiece]] = []
    trim_start, trim_end = plan.trim_start, plan.trim_end
    for i, element in enumerate(elements):
        if isinstance(element, _Line):
            k = line_index[id(element)]
            if k in plan.skipped:
                continue  # flown by the turn before it (rule 3)
            unit = legs[k] / lengths[k]
            flown = lengths[k] - trim_start[k] - trim_end[k]
            marks.append((sampler.count, RoutePiece("leg", float(flown), node=element.node)))
            sampler.line(starts[k] + unit * trim_start[k], courses[k], flown)
            if i in corner_after:
                delta, trim = corner_after[i]
                turn = plan.turns[i]
                if turn is None:
                    piece = RoutePiece("turn", r * abs(delta), turn_angle_rad=delta, fillet_fits=True,
                                       planned_turn="fillet", extra_length_m=r * abs(delta) - 2.0 * trim,
                                       node=element.node)
                    marks.append((sampler.count, piece))
                    sampler.arc(ends[k] - unit * trim_end[k], courses[k], delta, r)
                else:
                    angle, replaced = plan.angles[i], plan.replaced_m[i]
                    piece = RoutePiece("turn", turn.length_m, turn_angle_rad=angle, fillet_fits=False,
                                       planned_turn=f"dubins {turn.word}", extra_length_m=turn.length_m - replaced,
                                       node=element.node)
                    marks.append((sampler.count, piece))
                    sampler.dubins(turn)
        elif isinstance(element, _Orbit):
            orbit = element.orbit
            start = element.pose_at(element.entry_bearing)
            marks.append((sampler.count, RoutePiece("loiter", orbit.radius_m * element.sweep, node=element.node)))
            sampler.arc((start.north_m, start.east_m), start.course_rad, orbit.direction * element.sweep,
                        orbit.radius_m)
        else:
            path = element.path
            delta = math.remainder(path.end().course_rad - path.start.course_rad, TWO_PI)
            marks.append((sampler.count, RoutePiece("turn", path.length_m, turn_angle_rad=delta, fillet_fits=False,
                                                         planned_turn=f"dubins {path.word}",
                                                         extra_length_m=path.length_m, node=element.node)))
            sampler.dubins(path)
    _close(sampler, elements, loop, ends, courses, line_index)
    curve, arc = _curve(sampler, loop)
    bounds = [m for m, _ in marks] + [len(arc) - 1]
    pieces = tuple(RoutePiece(p.kind, p.length_m, float(arc[min(bounds[n], len(arc) - 1)]),
                              float(arc[min(bounds[n + 1], len(arc) - 1)]), p.turn_angle_rad, p.fillet_fits,
                              p.planned_turn, p.extra_length_m, p.node)
                   for n, (_, p) in enumerate(marks))
    return Route(curve, pieces, r, loop, tuple(nodes))


def _close(sampler: _Sampler, elements: list[_Line | _Orbit | _Connector], loop: bool, ends: np.ndarray,
           courses: np.ndarray, line_index: dict[int, int]) -> None:
    """The last sample: the route's end (open) or its first sample again, one period on (a loop)."""
    if loop:
        sampler.point(*sampler.first())
        return
    last = elements[-1]
    if isinstance(last, _Line):
        k = line_index[id(last)]
        sampler.point(float(ends[k][0]), float(ends[k][1]), float(courses[k]), 0.0)
        return
    if isinstance(last, _Orbit):
        pose = last.pose_at(last.entry_bearing + last.orbit.direction * last.sweep)
        curvature = last.orbit.direction / last.orbit.radius_m
    else:
        pose, curvature = last.path.end(), 0.0
    sampler.point(pose.north_m, pose.east_m, pose.course_rad, curvature)


def _curve(sampler: _Sampler, loop: bool) -> tuple[SampledCurve, np.ndarray]:
    """The SampledCurve of the samples (consecutive duplicates dropped) and the arc length of
    every sample before the drop (where the pieces' marks point)."""
    course = np.unwrap(np.concatenate(sampler.course))
    north, east = np.concatenate(sampler.north), np.concatenate(sampler.east)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(north), np.diff(east)))])
    keep = np.concatenate([[True], np.diff(arc) > 1e-9])
    curve = SampledCurve(arc[keep], north[keep], east[keep], course[keep], np.concatenate(sampler.curvature)[keep], loop,
                         "waypoints")
    return curve, arc
