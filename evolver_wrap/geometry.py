"""Mesh primitives shared by the scene builders: vertices, edges, facets and bodies.

Conventions: channel walls at y=0 and y=H (boundaries.BOTTOM, TOP); flow in +x. The
driving bubble is closed upstream by a fixed vertical edge.

A mesh is built from *curves*: films (tension 1), Plateau-border interfaces (tension
gamma_PB) and wall pieces (not films). Every curve is oriented and knows the region on its
left and on its right; the right-hand normal of a film decides the sign of its motion in the
pressure solve, and each region's facet is assembled from the curves that bound it. Which
curves there are is the builders' business (:mod:`evolver_wrap.builders`); the regions and
films they name are a :class:`~evolver_wrap.topology.Topology`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .boundaries import BOTTOM as BOTTOM_WALL
from .boundaries import TOP as TOP_WALL
from .boundaries import VK
from .topology import Film

#: Area of the static dry lens divided by h^2 (two 60-degree circular arcs on the wall).
LENS_AREA_COEFF = 4.0 * math.pi / 9.0 - 1.0 / math.sqrt(3.0)
#: Area of a bulk / wall Plateau border divided by r^2 (paper, "Wet two-dimensional foams").
BULK_BORDER_COEFF = math.sqrt(3.0) - math.pi / 2.0
WALL_BORDER_COEFF = 0.5 * (4.0 - math.pi)

# Vertex kinds (``vkind`` in the datafile) and the walls' constraint ids, by their names in
# the one definition (boundaries.py).
INTERIOR, JUNCTION, WALL_CONTACT, FIXED_CORNER, APEX = (
    VK.interior, VK.junction, VK.wall_contact, VK.fixed, VK.apex)

NO_REGION = -1  # the far side of a wall
BOTTOM, TOP = BOTTOM_WALL.constraint, TOP_WALL.constraint  # the walls y=0 and y=H


def static_height(area: float) -> float:
    """Height h0 of the static dry lens of the given area (exact circular arcs)."""
    return math.sqrt(area / LENS_AREA_COEFF)


def border_radius(area_ratio: float, lens_area: float) -> float:
    """Radius r of a bulk Plateau border of area ``area_ratio * lens_area``."""
    return math.sqrt(area_ratio * lens_area / BULK_BORDER_COEFF)


def border_tension(contact_angle: float) -> float:
    """gamma_PB / gamma from cos(theta) = gamma / (2 gamma_PB)."""
    return 1.0 / (2.0 * math.cos(contact_angle))


@dataclass
class Mesh:
    """Vertices, edges, facets and bodies, numbered from 1 as Evolver wants them."""

    vertices: list[dict] = field(default_factory=list)
    edges: list[dict] = field(default_factory=list)
    facets: list[list[int]] = field(default_factory=list)
    bodies: list[dict] = field(default_factory=list)
    #: a periodic foam's cell (builders/periodic.py: Cell); None in a channel
    cell: object | None = None
    # directed edge loops per region, filled by add_curve
    _sides: dict[int, list[tuple[int, int, list[int]]]] = field(default_factory=dict)

    def add_vertex(self, x: float, y: float, kind: int = INTERIOR, constraint: int | None = None,
                   fixed: bool = False, wpsi: float = 0.0) -> int:
        self.vertices.append(
            {"id": len(self.vertices) + 1, "x": float(x), "y": float(y), "kind": kind,
             "constraint": constraint, "fixed": fixed, "wpsi": wpsi}
        )
        return len(self.vertices)

    def xy(self, vid: int) -> np.ndarray:
        v = self.vertices[vid - 1]
        return np.array([v["x"], v["y"]])

    def add_curve(self, points: np.ndarray, v_start: int, v_end: int, left: int, right: int,
                  *, film: Film | None = None, tension: float = 0.0,
                  constraint: int | None = None, fixed: bool = False) -> list[int]:
        """Add a curve through ``points`` (end points are the vertices given) with edges
        oriented start -> end; ``film`` None makes it a wall piece (film 0)."""
        ids = [v_start]
        for x, y in points[1:-1]:
            ids.append(self.add_vertex(x, y, constraint=constraint))
        ids.append(v_end)
        fid = film.id if film else 0
        ten = film.tension if film else tension
        edges = []
        for a, b in zip(ids, ids[1:], strict=False):
            self.edges.append({"id": len(self.edges) + 1, "v1": a, "v2": b, "film": fid,
                               "tension": ten, "constraint": constraint, "fixed": fixed})
            edges.append(len(self.edges))
        if left > 0:
            self._sides.setdefault(left, []).append((v_start, v_end, edges))
        if right > 0:
            self._sides.setdefault(right, []).append(
                (v_end, v_start, [-e for e in reversed(edges)]))
        return edges

    def close_regions(self, areas: dict[int, float]) -> None:
        """Chain each region's directed curves into one counter-clockwise facet and make
        the bodies with the target areas given."""
        for region in sorted(self._sides):
            pieces = list(self._sides[region])
            start, end, loop = pieces.pop(0)
            while end != start:
                nxt = next((p for p in pieces if p[0] == end), None)
                if nxt is None:
                    raise ValueError(f"region {region}: boundary does not close at vertex {end}")
                pieces.remove(nxt)
                loop = loop + nxt[2]
                end = nxt[1]
            if pieces:
                raise ValueError(f"region {region}: {len(pieces)} curves left over")
            self.facets.append(loop)
            self.bodies.append({"id": region, "facet": len(self.facets), "area": areas[region]})


def arc(center: tuple[float, float] | np.ndarray, radius: float, a0: float, a1: float,
         n: int) -> np.ndarray:
    t = np.linspace(a0, a1, n + 1)
    return np.column_stack([center[0] + radius * np.cos(t), center[1] + radius * np.sin(t)])


def line(p: np.ndarray, q: np.ndarray, segment: float) -> np.ndarray:
    n = segments(float(np.linalg.norm(q - p)), segment)
    s = np.linspace(0.0, 1.0, n + 1)[:, None]
    return (1 - s) * p + s * q


def segments(length: float, target: float) -> int:
    return max(2, math.ceil(length / target))


def polygon_area(points: np.ndarray) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def set_area_as_built(m: Mesh, region: int) -> None:
    """A region's target area is its area as built (the driving bubble: the minimiser
    keeps it)."""
    body = next(b for b in m.bodies if b["id"] == region)
    body["area"] = facet_area(m, m.facets[body["facet"] - 1])


def facet_area(m: Mesh, loop: list[int]) -> float:
    pts = []
    for e in loop:
        edge = m.edges[abs(e) - 1]
        pts.append(m.xy(edge["v1"] if e > 0 else edge["v2"]))
    return polygon_area(np.array(pts))


def closing_walls(m: Mesh, x0: float, width: float, bottom_first: int, top_last: int,
                  driving: int, bottom_region: int | None = None) -> None:
    """The driving bubble's upstream walls: fixed corners at x0 and the fixed end edge;
    the bottom wall piece runs from x0 to ``bottom_first`` (below ``bottom_region``,
    default the driving bubble), the top one from ``top_last`` back to x0."""
    bottom_region = driving if bottom_region is None else bottom_region
    c_bl = m.add_vertex(x0, 0.0, FIXED_CORNER, constraint=BOTTOM, fixed=True)
    c_tl = m.add_vertex(x0, width, FIXED_CORNER, constraint=TOP, fixed=True)
    m.add_curve(np.array([m.xy(c_bl), m.xy(bottom_first)]), c_bl, bottom_first, bottom_region,
                NO_REGION, constraint=BOTTOM)
    m.add_curve(np.array([m.xy(top_last), m.xy(c_tl)]), top_last, c_tl, driving, NO_REGION,
                constraint=TOP)
    m.add_curve(np.array([m.xy(c_tl), m.xy(c_bl)]), c_tl, c_bl, driving, NO_REGION, fixed=True)
