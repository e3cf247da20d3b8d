"""Initial geometry of the dry lens: vertices, edges, facets and bodies for the datafile.

Conventions: channel walls at y=0 (the lens's wall) and y=H; flow in +x. The lens sits on
y=0 centred on x=0, the triple junction J starts at (0, h0), the spanning film runs from J
straight up to the top wall, and the driving bubble is closed upstream by a fixed vertical
edge at x = -``upstream_length``.

The starting shape is the exact static dry lens (two circular arcs of radius 2h/sqrt(3)
with centres on the wall, meeting the vertical spanning film at 120 degrees), so Evolver's
minimisation only polishes it.

Film orientation (fixed, because the right-hand normal of each film decides which region
lies on which side; see ``fe_scripts/blocks/pressure.cmd.j2``):

==========  =====================  ===============  ================
film id     name                   left region      right region
==========  =====================  ===============  ================
1           spanning film  J -> T  driving bubble   downstream gas
2           upstream lens film A->J driving bubble  lens
3           downstream lens film J->B downstream gas lens
==========  =====================  ===============  ================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: Area of the static dry lens divided by h^2 (two 60-degree circular arcs on the wall).
LENS_AREA_COEFF = 4.0 * math.pi / 9.0 - 1.0 / math.sqrt(3.0)

# Vertex kinds (``vkind`` attribute in the datafile). New vertices made by ``refine`` get 0,
# which is right: they are always interior film points.
INTERIOR, JUNCTION, WALL_CONTACT, FIXED_CORNER = 0, 1, 2, 3

# Region ids: 0 is the downstream gas (pressure 0); the others are Evolver body ids.
OUTSIDE, DRIVING, LENS = 0, 1, 2


def static_height(area: float) -> float:
    """Height h0 of the static dry lens of the given area (exact circular arcs)."""
    return math.sqrt(area / LENS_AREA_COEFF)


@dataclass(frozen=True)
class Film:
    """A film (or, in wet scenes, a Plateau-border interface) between two regions."""

    id: int
    name: str
    left: int
    right: int
    tension: float = 1.0


@dataclass
class Mesh:
    """Vertices, edges, facets and bodies, numbered from 1 as Evolver wants them."""

    vertices: list[dict] = field(default_factory=list)
    edges: list[dict] = field(default_factory=list)
    facets: list[list[int]] = field(default_factory=list)
    bodies: list[dict] = field(default_factory=list)
    films: list[Film] = field(default_factory=list)

    def add_vertex(self, x: float, y: float, kind: int = INTERIOR, constraint: int | None = None,
                   fixed: bool = False) -> int:
        self.vertices.append(
            {"id": len(self.vertices) + 1, "x": x, "y": y, "kind": kind,
             "constraint": constraint, "fixed": fixed}
        )
        return len(self.vertices)

    def add_edge(self, v1: int, v2: int, film: int = 0, tension: float = 1.0,
                 constraint: int | None = None, fixed: bool = False) -> int:
        self.edges.append(
            {"id": len(self.edges) + 1, "v1": v1, "v2": v2, "film": film, "tension": tension,
             "constraint": constraint, "fixed": fixed}
        )
        return len(self.edges)

    def add_polyline(self, points: np.ndarray, v_start: int, v_end: int, film: int,
                     tension: float = 1.0) -> list[int]:
        """Add the interior points of ``points`` and the edges joining v_start..v_end."""
        ids = [v_start]
        for x, y in points[1:-1]:
            ids.append(self.add_vertex(float(x), float(y)))
        ids.append(v_end)
        pairs = zip(ids, ids[1:], strict=False)
        return [self.add_edge(a, b, film=film, tension=tension) for a, b in pairs]


def _arc(center: tuple[float, float], radius: float, a0: float, a1: float,
         n: int) -> np.ndarray:
    t = np.linspace(a0, a1, n + 1)
    return np.column_stack([center[0] + radius * np.cos(t), center[1] + radius * np.sin(t)])


def _segments(length: float, target: float) -> int:
    return max(2, math.ceil(length / target))


def dry_lens_mesh(area: float, width: float, segment: float,
                  upstream_length: float = 1.0) -> Mesh:
    """Mesh of the static dry lens with segments of about ``segment`` length.

    Constraint 1 is the wall y=0, constraint 2 the wall y=width.
    """
    h = static_height(area)
    radius = 2.0 * h / math.sqrt(3.0)
    foot = h / math.sqrt(3.0)  # feet at x = -foot (A) and x = +foot (B)
    x0 = -upstream_length
    m = Mesh(films=[
        Film(1, "spanning", DRIVING, OUTSIDE),
        Film(2, "upstream", DRIVING, LENS),
        Film(3, "downstream", OUTSIDE, LENS),
    ])
    j = m.add_vertex(0.0, h, JUNCTION)
    t = m.add_vertex(0.0, width, WALL_CONTACT, constraint=2)
    a = m.add_vertex(-foot, 0.0, WALL_CONTACT, constraint=1)
    b = m.add_vertex(foot, 0.0, WALL_CONTACT, constraint=1)
    c_bl = m.add_vertex(x0, 0.0, FIXED_CORNER, constraint=1, fixed=True)
    c_tl = m.add_vertex(x0, width, FIXED_CORNER, constraint=2, fixed=True)

    n_arc = _segments(radius * math.pi / 3.0, segment)
    n_span = _segments(width - h, segment)
    span = np.column_stack([np.zeros(n_span + 1), np.linspace(h, width, n_span + 1)])
    # upstream film A -> J: arc centred at (+foot, 0) from angle pi to 2pi/3
    up = _arc((foot, 0.0), radius, math.pi, 2.0 * math.pi / 3.0, n_arc)
    # downstream film J -> B: arc centred at (-foot, 0) from angle pi/3 to 0
    down = _arc((-foot, 0.0), radius, math.pi / 3.0, 0.0, n_arc)

    e_span = m.add_polyline(span, j, t, film=1)
    e_up = m.add_polyline(up, a, j, film=2)
    e_down = m.add_polyline(down, j, b, film=3)
    # zero-tension walls that close the bubbles' loops, and the fixed upstream end
    w_lens = m.add_edge(a, b, tension=0.0, constraint=1)
    w_bottom = m.add_edge(c_bl, a, tension=0.0, constraint=1)
    w_top = m.add_edge(t, c_tl, tension=0.0, constraint=2)
    w_left = m.add_edge(c_tl, c_bl, tension=0.0, fixed=True)

    # facets as counter-clockwise edge loops (negative id = edge traversed backwards)
    m.facets.append([w_bottom, *e_up, *e_span, w_top, w_left])  # driving bubble
    m.facets.append([w_lens, *[-e for e in reversed(e_down)], *[-e for e in reversed(e_up)]])
    drive_area = upstream_length * width + 0.0
    # the driving bubble loses the half of the lens upstream of x=0
    drive_area -= area / 2.0
    m.bodies.append({"id": DRIVING, "facet": 1, "area": drive_area})
    m.bodies.append({"id": LENS, "facet": 2, "area": area})
    return m
