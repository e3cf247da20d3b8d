"""A fixed circular obstacle inside a foam: clipping cells by the disc, and its mesh.

The obstacle is a disc of centre c = (x, y) and radius r. It is not a region: the gas of
the bubbles around it is bounded by it. In the datafile it is constraint 5 (the circle,
with a content integral) and constraint 6 (one-sided: every film point stays outside).

Contacts: a film ending on the obstacle ends at a wall contact (``vkind`` 2, corner kind
``wall_contact``) on constraint 5, with ``wpsi`` = pi/2: the film leaves the obstacle along
its normal (90 degrees, the dry contact rule). The same representation as a wall contact
(the constraint it sits on names the boundary), so code written for "the boundary a
contact sits on" applies.

Areas. A bubble touching the obstacle has no edges along it: its facet is an open chain of
film edges from the contact where it leaves the obstacle (S) round to the contact where it
arrives (E), and the arc from E back to S (clockwise about c: the disc is on the right of a
region's counter-clockwise boundary) is supplied by Evolver's constraint content, which in
the string model is evaluated at the vertices on the constraint: a facet gets c1(E) - c1(S)
added to its area -integral(y dx) (measured on this build, tests/test_obstacle.py). With
Theta the contact's angle about c,

    c1 = c_y (x - c_x) + (x - c_x)(y - c_y) / 2 - r^2 Theta / 2,

the exact -integral(y dx) along the arc, so every area is exact (no chord error). Theta is
continuous: each contact carries ``oref``, the angle it is unwrapped about (Theta = oref +
the angle from oref to the contact, in (-pi, pi]), reset to Theta whenever the contact
moves. Going clockwise round the obstacle from the first contact the Theta decrease by the
arcs between contacts; the last arc (back to the first contact) closes with a jump of
2 pi, so the one region on it (the *wrap* region) gets 2 pi r^2 / 2 too much: its body
carries ``volconst`` = -pi r^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..boundaries import OBSTACLE as OBSTACLE_BOUNDARY
from ..boundaries import OUTSIDE_OBSTACLE
from ..geometry import Mesh
from ..topology import Observable

#: Constraint ids of the obstacle's circle (contacts) and of its one-sided outside (films).
OBSTACLE = OBSTACLE_BOUNDARY.constraint
OBSTACLE_OUTSIDE = OUTSIDE_OBSTACLE.constraint
#: A point closer than this (times H) to the circle is on it.
ON_CIRCLE = 1e-7

Point = tuple[float, float]


@dataclass(frozen=True)
class Disc:
    """The obstacle's geometry: centre and radius (units of H)."""

    x: float
    y: float
    r: float

    def on(self, p: Point, width: float = 1.0) -> bool:
        return abs(math.hypot(p[0] - self.x, p[1] - self.y) - self.r) < ON_CIRCLE * width

    def inside(self, p: Point) -> bool:
        return math.hypot(p[0] - self.x, p[1] - self.y) < self.r

    def angle(self, p: Point) -> float:
        return math.atan2(p[1] - self.y, p[0] - self.x)

    def point(self, theta: float) -> Point:
        return (self.x + self.r * math.cos(theta), self.y + self.r * math.sin(theta))

    def segment_area(self, a: Point, b: Point) -> float:
        """Area between the chord a-b and the arc from a clockwise to b (the part of the
        disc's outside a region going a -> b along the chord would miss)."""
        return 0.5 * self.r**2 * (self.arc(a, b) - math.sin(self.arc(a, b)))

    def arc(self, a: Point, b: Point) -> float:
        """Clockwise angle from a to b about the centre, in (0, 2 pi]."""
        d = (self.angle(a) - self.angle(b)) % (2 * math.pi)
        return d if d > 0 else 2 * math.pi


def disc_of(scene: object) -> Disc | None:
    ob = getattr(scene, "obstacle", None)
    return None if ob is None else Disc(ob.x, ob.y, ob.radius)


def clip(cell: np.ndarray, disc: Disc) -> np.ndarray:
    """A convex cell (counter-clockwise corners) minus the disc: its corners outside the
    disc and the points where its sides cross the circle, counter-clockwise; the arc the
    disc takes out is the chord between two consecutive circle points (the cell goes round
    the disc clockwise there). Raises ValueError if the disc lies inside the cell (a hole)
    or cuts it in two, or if the cell lies inside the disc."""
    pts = [tuple(map(float, p)) for p in cell]
    n = len(pts)
    out: list[Point] = []
    crossings = 0
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        a_in = disc.inside(a)
        if not a_in:
            out.append(a)
        for s in _crossings(a, b, disc):
            out.append((a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])))
            crossings += 1
    if crossings == 0:
        if all(disc.inside(p) for p in pts):
            raise ValueError("a cell lies inside the obstacle")
        if _contains(pts, (disc.x, disc.y)):
            raise ValueError("the obstacle lies inside one cell (no film would meet it)")
        return np.array(pts)
    if crossings != 2:
        raise ValueError("the obstacle cuts a cell in two")
    return np.array(out)


def _crossings(a: Point, b: Point, disc: Disc) -> list[float]:
    """Parameters s in (0, 1] where a + s (b - a) crosses the circle, in order."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    fx, fy = a[0] - disc.x, a[1] - disc.y
    qa, qb, qc = dx * dx + dy * dy, 2 * (fx * dx + fy * dy), fx * fx + fy * fy - disc.r**2
    disc2 = qb * qb - 4 * qa * qc
    if disc2 <= 0 or qa == 0:
        return []
    sq = math.sqrt(disc2)
    return [s for s in sorted(((-qb - sq) / (2 * qa), (-qb + sq) / (2 * qa)))
            if 0 < s <= 1]


def _contains(poly: list[Point], p: Point) -> bool:
    """A convex counter-clockwise polygon contains p."""
    return all((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0
               for a, b in zip(poly, poly[1:] + poly[:1], strict=True))


def exact_area(poly: list[Point] | np.ndarray, disc: Disc | None, width: float = 1.0
               ) -> float:
    """Area of a counter-clockwise cell whose sides between two consecutive points on the
    circle stand for arcs of the obstacle (the chord area less the circular segments)."""
    pts = [tuple(map(float, p)) for p in poly]
    a = 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1)
                  in zip(pts, pts[1:] + pts[:1], strict=True))
    if disc is None:
        return a
    for p, q in zip(pts, pts[1:] + pts[:1], strict=True):
        if disc.on(p, width) and disc.on(q, width):
            a -= disc.segment_area(p, q)
    return a


def obstacle_regions(xy: list[Point], contacts: set[int],
                     sides: list[tuple[int, int, int]]) -> list[tuple[int, int, int]]:
    """The regions along the obstacle: (E, S, region) for each run of obstacle sides of one
    region from the contact E where it arrives to the contact S where it leaves (points on
    the circle between them are arc points, not corners)."""
    nxt = {u: (v, r) for u, v, r in sides}
    out = []
    for e in sorted(u for u in nxt if u in contacts):
        v, r = nxt[e]
        while v not in contacts:
            v, r2 = nxt[v]
            if r2 != r:
                raise ValueError(f"the obstacle's side changes region at {xy[v]}")
        out.append((e, v, r))
    return out


def add_obstacle(m: Mesh, disc: Disc, pieces: list[tuple[int, int, int]]) -> int:
    """Give the mesh its obstacle: for each (E, S, region) of ``pieces`` (mesh vertex ids)
    an open side of the region's facet from E to S (no edges: the content integral closes
    it), each contact's ``oref`` (its unwrapped angle, see the module doc) and the wrap
    region's ``volconst``. Returns the wrap region's id (the caller sets its volconst once
    the bodies exist)."""
    if len(pieces) < 2:
        raise ValueError(f"{len(pieces)} film(s) meet the obstacle: it needs at least 2 "
                         "(a larger obstacle or smaller bubbles)")
    start = {e: (s, r) for e, s, r in pieces}
    first = max(start, key=lambda v: disc.angle(tuple(m.xy(v))))
    theta = disc.angle(tuple(m.xy(first)))
    v, wrap = first, 0
    for _ in pieces:  # clockwise round the obstacle from the first contact
        m.vertices[v - 1]["oref"] = theta
        s, r = start[v]
        a, b = tuple(m.xy(v)), tuple(m.xy(s))
        m._sides.setdefault(r, []).append((v, s, []))
        theta -= disc.arc(a, b)
        if s == first:
            wrap = r
        v = s
    if v != first or not wrap:
        raise ValueError("the obstacle's contacts do not go round it once")
    return wrap


def open_facets(m: Mesh, pieces: list[tuple[int, int, int]]) -> None:
    """Evolver wants a facet's edges head to tail, with at most one gap, between its last
    edge and its first: each region on the obstacle gets its loop started at the contact
    S where it leaves the obstacle (so it ends at E). A region with two arcs on the
    obstacle would need two facets: refused."""
    seen: set[int] = set()
    for _, s, r in pieces:
        if r in seen:
            raise ValueError(f"region {r} touches the obstacle twice (not supported)")
        seen.add(r)
        body = next(b for b in m.bodies if b["id"] == r)
        loop = m.facets[body["facet"] - 1]
        tails = [m.edges[abs(e) - 1]["v1" if e > 0 else "v2"] for e in loop]
        k = tails.index(s)
        loop[:] = loop[k:] + loop[:k]


def wrap_volconst(disc: Disc) -> float:
    """The wrap region's volconst: its content counts the 2 pi jump of Theta (r^2 pi)."""
    return -math.pi * disc.r**2


def obstacle_observables() -> list[Observable]:
    """The time-series columns of the force of the foam on the obstacle (+x downstream;
    fe_scripts/blocks/obstacle.cmd.j2)."""
    return [Observable("obstacle_force_x", "obstacle_force_x()"),
            Observable("obstacle_force_y", "obstacle_force_y()")]
