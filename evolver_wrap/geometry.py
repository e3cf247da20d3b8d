"""Initial geometry of the lens, dry or wet: vertices, edges, facets and bodies.

Conventions: channel walls at y=0 (the lens's wall) and y=H; flow in +x. The lens sits on
y=0 centred on x=0 with its triple junction J at (0, h0); the spanning film runs from J up to
the far wall; the driving bubble is closed upstream by a fixed vertical edge at
x = -``upstream_length``.

A mesh is built from *curves*: films (tension 1), Plateau-border interfaces (tension
gamma_PB) and wall pieces (not films). Every curve is oriented and knows the region on its
left and on its right; the right-hand normal of a film decides the sign of its motion in the
pressure solve, and each region's facet is assembled from the curves that bound it.

The dry starting shape is the exact static lens (two circular arcs of radius 2h/sqrt(3) with
centres on the wall, meeting the vertical spanning film at 120 degrees). The wet one
decorates each vertex with a Plateau border of the ideal (zero contact angle) shape; in both
cases Evolver's minimisation then finds the equilibrium at the prescribed areas.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: Area of the static dry lens divided by h^2 (two 60-degree circular arcs on the wall).
LENS_AREA_COEFF = 4.0 * math.pi / 9.0 - 1.0 / math.sqrt(3.0)
#: Area of a bulk / wall Plateau border divided by r^2 (paper, "Wet two-dimensional foams").
BULK_BORDER_COEFF = math.sqrt(3.0) - math.pi / 2.0
WALL_BORDER_COEFF = 0.5 * (4.0 - math.pi)

# Vertex kinds (``vkind`` in the datafile). New vertices made by ``refine`` get 0, which is
# right: they are always interior points of a curve.
INTERIOR, JUNCTION, WALL_CONTACT, FIXED_CORNER, APEX = 0, 1, 2, 3, 4

# Regions: 0 is the downstream gas (pressure 0); the others are Evolver body ids.
OUTSIDE, DRIVING, LENS = 0, 1, 2
NO_REGION = -1  # the far side of a wall
BOTTOM, TOP = 1, 2  # constraint ids of the walls y=0 and y=H


def static_height(area: float) -> float:
    """Height h0 of the static dry lens of the given area (exact circular arcs)."""
    return math.sqrt(area / LENS_AREA_COEFF)


def border_radius(area_ratio: float, lens_area: float) -> float:
    """Radius r of a bulk Plateau border of area ``area_ratio * lens_area``."""
    return math.sqrt(area_ratio * lens_area / BULK_BORDER_COEFF)


def border_tension(contact_angle: float) -> float:
    """gamma_PB / gamma from cos(theta) = gamma / (2 gamma_PB)."""
    return 1.0 / (2.0 * math.cos(contact_angle))


@dataclass(frozen=True)
class Film:
    """A film or Plateau-border interface: an edge group between two regions."""

    id: int
    name: str
    left: int
    right: int
    tension: float = 1.0


@dataclass(frozen=True)
class Border:
    """A Plateau border: its body id, name (column suffix) and target area."""

    region: int
    name: str
    area: float


@dataclass
class Mesh:
    """Vertices, edges, facets and bodies, numbered from 1 as Evolver wants them."""

    vertices: list[dict] = field(default_factory=list)
    edges: list[dict] = field(default_factory=list)
    facets: list[list[int]] = field(default_factory=list)
    bodies: list[dict] = field(default_factory=list)
    films: list[Film] = field(default_factory=list)
    borders: list[Border] = field(default_factory=list)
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


def _arc(center: tuple[float, float] | np.ndarray, radius: float, a0: float, a1: float,
         n: int) -> np.ndarray:
    t = np.linspace(a0, a1, n + 1)
    return np.column_stack([center[0] + radius * np.cos(t), center[1] + radius * np.sin(t)])


def _line(p: np.ndarray, q: np.ndarray, segment: float) -> np.ndarray:
    n = _segments(float(np.linalg.norm(q - p)), segment)
    s = np.linspace(0.0, 1.0, n + 1)[:, None]
    return (1 - s) * p + s * q


def _segments(length: float, target: float) -> int:
    return max(2, math.ceil(length / target))


def _polygon_area(points: np.ndarray) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


DRY_FILMS = (
    Film(1, "spanning", DRIVING, OUTSIDE),
    Film(2, "upstream", DRIVING, LENS),
    Film(3, "downstream", OUTSIDE, LENS),
)


def _closing_walls(m: Mesh, x0: float, width: float, bottom_first: int, top_last: int,
                   bottom_region: int = DRIVING) -> None:
    """The driving bubble's upstream walls: fixed corners at x0 and the fixed end edge."""
    c_bl = m.add_vertex(x0, 0.0, FIXED_CORNER, constraint=BOTTOM, fixed=True)
    c_tl = m.add_vertex(x0, width, FIXED_CORNER, constraint=TOP, fixed=True)
    m.add_curve(np.array([m.xy(c_bl), m.xy(bottom_first)]), c_bl, bottom_first, bottom_region,
                NO_REGION, constraint=BOTTOM)
    m.add_curve(np.array([m.xy(top_last), m.xy(c_tl)]), top_last, c_tl, DRIVING, NO_REGION,
                constraint=TOP)
    m.add_curve(np.array([m.xy(c_tl), m.xy(c_bl)]), c_tl, c_bl, DRIVING, NO_REGION, fixed=True)


def dry_lens_mesh(area: float, width: float, segment: float,
                  upstream_length: float = 1.0) -> Mesh:
    """Mesh of the static dry lens with segments of about ``segment`` length.

    Films: 1 spanning (J -> far wall, driving bubble on its left), 2 upstream lens film
    (foot A -> J, driving bubble left, lens right), 3 downstream lens film (J -> foot B,
    downstream gas left, lens right).
    """
    h = static_height(area)
    radius = 2.0 * h / math.sqrt(3.0)
    foot = h / math.sqrt(3.0)  # feet at x = -foot (A) and x = +foot (B)
    m = Mesh(films=list(DRY_FILMS))
    span, up, down = m.films
    j = m.add_vertex(0.0, h, JUNCTION)
    # wall contacts: the film leaves the wall at 90 degrees (wpsi: angle of its tangent)
    t = m.add_vertex(0.0, width, WALL_CONTACT, constraint=TOP, wpsi=-math.pi / 2)
    a = m.add_vertex(-foot, 0.0, WALL_CONTACT, constraint=BOTTOM, wpsi=math.pi / 2)
    b = m.add_vertex(foot, 0.0, WALL_CONTACT, constraint=BOTTOM, wpsi=math.pi / 2)
    n_arc = _segments(radius * math.pi / 3.0, segment)
    m.add_curve(_line(np.array([0.0, h]), np.array([0.0, width]), segment), j, t, DRIVING,
                OUTSIDE, film=span)
    m.add_curve(_arc((foot, 0.0), radius, math.pi, 2 * math.pi / 3, n_arc), a, j, DRIVING,
                LENS, film=up)
    m.add_curve(_arc((-foot, 0.0), radius, math.pi / 3, 0.0, n_arc), j, b, OUTSIDE, LENS,
                film=down)
    m.add_curve(np.array([m.xy(a), m.xy(b)]), a, b, LENS, NO_REGION, constraint=BOTTOM)
    _closing_walls(m, -upstream_length, width, a, t)
    m.close_regions({DRIVING: 0.0, LENS: area})
    _set_driving_area(m)
    return m


def wet_lens_mesh(area: float, width: float, segment: float, area_ratio: float,
                  contact_angle: float, upstream_length: float = 1.0) -> Mesh:
    """Mesh of the wet lens: a bulk Plateau border at the junction and a wall border at
    each of the three wall contacts, every border of the ideal shape for radius r with
    bulk area ``area_ratio * area`` (wall borders then have area (4 - pi)/2 r^2).

    Curves 1-3 are the films as in the dry lens, now ending at border corners (kind 1 at
    the bulk border, kind 4 at a wall border's apex). Curves 4-12 are border interfaces of
    tension gamma_PB, each with its border on the left; wall corners (kind 2) carry
    ``wpsi``, the angle its interface must leave the wall at: theta (bottom wall, upstream
    corner), pi - theta (bottom, downstream), -theta and theta - pi (top).
    """
    h = static_height(area)
    radius = 2.0 * h / math.sqrt(3.0)
    foot = h / math.sqrt(3.0)
    r = border_radius(area_ratio, area)
    gpb = border_tension(contact_angle)
    if r > 0.8 * foot or h + r / math.sqrt(3.0) > width - 1.5 * r:
        raise ValueError(f"Plateau borders of radius {r:.3g} do not fit the lens")
    bulk, top, upb, downb = 3, 4, 5, 6
    films = list(DRY_FILMS) + [
        Film(4, "bulk_outside", bulk, OUTSIDE, gpb),
        Film(5, "bulk_driving", bulk, DRIVING, gpb),
        Film(6, "bulk_lens", bulk, LENS, gpb),
        Film(7, "top_driving", top, DRIVING, gpb),
        Film(8, "top_outside", top, OUTSIDE, gpb),
        Film(9, "upstream_lens", upb, LENS, gpb),
        Film(10, "upstream_driving", upb, DRIVING, gpb),
        Film(11, "downstream_outside", downb, OUTSIDE, gpb),
        Film(12, "downstream_lens", downb, LENS, gpb),
    ]
    m = Mesh(films=films)
    f = {fl.id: fl for fl in films}
    a_bulk = area_ratio * area
    a_wall = WALL_BORDER_COEFF * r * r
    m.borders = [Border(bulk, "bulk", a_bulk), Border(top, "spanning_wall", a_wall),
                 Border(upb, "upstream_wall", a_wall), Border(downb, "downstream_wall", a_wall)]

    # --- bulk border around J: corners at distance r/sqrt(3) along the film directions
    jx, jy = 0.0, h
    rho = r / math.sqrt(3.0)
    c_span = m.add_vertex(jx, jy + rho, JUNCTION)
    # the lens arcs near J: points at distance rho from J along each arc
    dphi = 2.0 * math.asin(rho / (2.0 * radius))  # arc angle subtended by chord rho
    up_at_j = 2 * math.pi / 3 - 0.0  # angle of J on the upstream arc (centre (+foot, 0))
    down_at_j = math.pi / 3
    c_up_xy = np.array([foot + radius * math.cos(up_at_j + dphi),
                        radius * math.sin(up_at_j + dphi)])
    c_down_xy = np.array([-foot + radius * math.cos(down_at_j - dphi),
                          radius * math.sin(down_at_j - dphi)])
    c_up = m.add_vertex(*c_up_xy, JUNCTION)
    c_down = m.add_vertex(*c_down_xy, JUNCTION)

    def concave(p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Arc of radius r from p to q bulging towards J (an ideal border side)."""
        chord = q - p
        half = 0.5 * float(np.linalg.norm(chord))
        mid = 0.5 * (p + q)
        away = mid - np.array([jx, jy])
        away /= np.linalg.norm(away)
        rr = max(r, half * 1.0001)
        centre = mid + away * math.sqrt(rr * rr - half * half)
        a0 = math.atan2(*(p - centre)[::-1])
        a1 = math.atan2(*(q - centre)[::-1])
        da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
        n = _segments(rr * abs(da), segment)
        return _arc(centre, rr, a0, a0 + da, n)

    m.add_curve(concave(m.xy(c_down), m.xy(c_span)), c_down, c_span, bulk, OUTSIDE, film=f[4])
    m.add_curve(concave(m.xy(c_span), m.xy(c_up)), c_span, c_up, bulk, DRIVING, film=f[5])
    m.add_curve(concave(m.xy(c_up), m.xy(c_down)), c_up, c_down, bulk, LENS, film=f[6])

    # --- wall borders: apex at distance r from the wall above/below the contact
    def wall_border(x: float, y_wall: float, sign: int, region: int, left_film: Film,
                    right_film: Film) -> tuple[int, int, int]:
        """Apex, left and right wall corners of a border centred at x on the wall y_wall;
        sign = +1 for the bottom wall (border above it), -1 for the top wall."""
        apex = m.add_vertex(x, y_wall + sign * r, APEX)
        wall = BOTTOM if sign > 0 else TOP
        th = contact_angle
        wl = m.add_vertex(x - r, y_wall, WALL_CONTACT, constraint=wall,
                          wpsi=th if sign > 0 else -th)
        wr = m.add_vertex(x + r, y_wall, WALL_CONTACT, constraint=wall,
                          wpsi=math.pi - th if sign > 0 else th - math.pi)
        # quarter circles centred at (x -/+ r, y_wall + sign r)
        cl = (x - r, y_wall + sign * r)
        cr = (x + r, y_wall + sign * r)
        n = _segments(r * math.pi / 2, segment)
        if sign > 0:  # bottom: right corner -> apex (left of the border) ... see docs
            m.add_curve(_arc(cr, r, -math.pi / 2, -math.pi, n), wr, apex, region,
                        right_film.right, film=right_film)
            m.add_curve(_arc(cl, r, 0.0, -math.pi / 2, n), apex, wl, region,
                        left_film.right, film=left_film)
        else:  # top: left corner -> apex -> right corner
            m.add_curve(_arc(cl, r, math.pi / 2, 0.0, n), wl, apex, region,
                        left_film.right, film=left_film)
            m.add_curve(_arc(cr, r, math.pi, math.pi / 2, n), apex, wr, region,
                        right_film.right, film=right_film)
        return apex, wl, wr

    t_apex, t_l, t_r = wall_border(0.0, width, -1, top, f[7], f[8])
    a_apex, a_l, a_r = wall_border(-foot, 0.0, 1, upb, f[10], f[9])
    b_apex, b_l, b_r = wall_border(foot, 0.0, 1, downb, f[12], f[11])

    # --- films between the borders
    span, up, down = f[1], f[2], f[3]
    m.add_curve(_line(m.xy(c_span), m.xy(t_apex), segment), c_span, t_apex, DRIVING, OUTSIDE,
                film=span)
    a0 = math.pi - math.asin(r / radius)
    n_up = _segments(radius * abs(up_at_j + dphi - a0), segment)
    pts = _arc((foot, 0.0), radius, a0, up_at_j + dphi, n_up)
    pts[0] = m.xy(a_apex)
    m.add_curve(pts, a_apex, c_up, DRIVING, LENS, film=up)
    b0 = math.asin(r / radius)
    pts = _arc((-foot, 0.0), radius, down_at_j - dphi, b0, n_up)
    pts[-1] = m.xy(b_apex)
    m.add_curve(pts, c_down, b_apex, OUTSIDE, LENS, film=down)

    # --- walls; the pieces under the wall borders have tension -gamma/2 so that the
    # minimiser itself keeps gamma_PB cos(theta) = gamma/2 at the wall corners
    def wall(p: int, q: int, left: int, tension: float = 0.0, constraint: int = BOTTOM):
        m.add_curve(np.array([m.xy(p), m.xy(q)]), p, q, left, NO_REGION, tension=tension,
                    constraint=constraint)

    wall(a_l, a_r, upb, -0.5)
    wall(a_r, b_l, LENS)
    wall(b_l, b_r, downb, -0.5)
    wall(t_r, t_l, top, -0.5, TOP)
    _closing_walls(m, -upstream_length, width, a_l, t_l)

    # areas: the lens and borders as prescribed; the driving bubble as built
    areas = {LENS: area, bulk: a_bulk, top: a_wall, upb: a_wall, downb: a_wall, DRIVING: 0.0}
    m.close_regions(areas)
    _set_driving_area(m)
    return m


def _set_driving_area(m: Mesh) -> None:
    """The driving bubble's target area is its area as built (the minimiser keeps it)."""
    body = next(b for b in m.bodies if b["id"] == DRIVING)
    body["area"] = _facet_area(m, m.facets[body["facet"] - 1])


def _facet_area(m: Mesh, loop: list[int]) -> float:
    pts = []
    for e in loop:
        edge = m.edges[abs(e) - 1]
        pts.append(m.xy(edge["v1"] if e > 0 else edge["v2"]))
    return _polygon_area(np.array(pts))
