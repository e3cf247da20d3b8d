"""Plateau borders for a polygon foam (the paper's wet rules at every vertex).

Every junction of the dry foam becomes a bulk Plateau border: three corners on its films at
distance r/sqrt(3) from the junction, joined by border interfaces (tension gamma_PB,
circular arcs of radius r bulging towards the junction), each interface between the border
and the bubble between its two films. Every wall contact becomes a wall border: an apex on
the film at distance r from the wall and two quarter circles of radius r down to wall
corners at x -/+ r, each between the border and the bubble on its side (the ideal shape,
zero contact angle). The wall under a wall border has tension -gamma/2, so that Evolver's
minimisation itself sets gamma_PB cos(theta) = gamma/2 at its corners; in the dynamics the
wall corners follow the contact-angle rule (``wpsi``: theta and pi - theta on y = 0,
-theta and theta - pi on y = H). All borders have the same radius r, set by the bulk
border's area ``area_ratio * A`` (A: the bubble area of a bamboo or staircase, the mean
bubble area of a polygon foam), as for the lens.

Region ids: the driving bubble 1, bubbles 2..n+1, then the bulk borders (``junction_<k>``,
by junction position) and the wall borders (``bottom_wall_<k>``, ``top_wall_<k>``, by x).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import (
    APEX,
    BOTTOM,
    JUNCTION,
    NO_REGION,
    TOP,
    WALL_BORDER_COEFF,
    WALL_CONTACT,
    Mesh,
    arc,
    border_radius,
    border_tension,
    closing_walls,
    segments,
    set_area_as_built,
)
from ..topology import Film, Region
from .polygons import (
    DRIVING,
    UPSTREAM_LENGTH,
    FoamGraph,
    _error,
    _polyline,
    film_table,
    region_names,
)

if TYPE_CHECKING:
    from ..scene import Scene


def _trim(pts: np.ndarray, d0: float, d1: float) -> np.ndarray:
    """The part of a polyline between arc length d0 from its start and d1 from its end."""
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    if d0 + d1 >= 0.8 * total:
        raise ValueError
    def at(d: float) -> np.ndarray:
        return np.array([np.interp(d, s, pts[:, 0]), np.interp(d, s, pts[:, 1])])
    inner = [p for p, si in zip(pts, s, strict=True) if d0 < si < total - d1]
    return np.array([at(d0), *inner, at(total - d1)])


def _concave(p: np.ndarray, q: np.ndarray, towards: np.ndarray, r: float,
             segment: float) -> np.ndarray:
    """Arc of radius r from p to q bulging towards the point ``towards``."""
    chord = q - p
    half = 0.5 * float(np.linalg.norm(chord))
    mid = 0.5 * (p + q)
    away = mid - towards
    if not np.linalg.norm(away) > 1e-12 * max(half, 1e-300):
        # the border's corner lies on the chord between the other two: a flat border
        raise _error(f"a Plateau border of radius {r:.3g} would be flat at "
                     f"({mid[0]:.3g}, {mid[1]:.3g}): two of its films meet in a straight "
                     "line there (as on the driving bubble's straight side of a random "
                     "foam); this wet foam cannot be built yet (plateau_borders: dry only)")
    away /= np.linalg.norm(away)
    rr = max(r, half * 1.0001)
    centre = mid + away * math.sqrt(rr * rr - half * half)
    a0 = math.atan2(*(p - centre)[::-1])
    a1 = math.atan2(*(q - centre)[::-1])
    da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
    return arc(centre, rr, a0, a0 + da, segments(rr * abs(da), segment))


def wet_mesh(g: FoamGraph, scene: Scene, segment: float, n_bubbles: int
             ) -> tuple[Mesh, list[Film], list[Region]]:
    """Mesh, films (films then border interfaces) and border regions of a wet foam."""
    width = scene.channel.width
    pb = scene.plateau_borders
    r = border_radius(pb.area_ratio, scene.reference_area)
    gpb = border_tension(pb.contact_angle)
    th = pb.contact_angle
    rho = r / math.sqrt(3.0)
    names = region_names(n_bubbles)
    m = Mesh()
    # --- films (dry polylines), trimmed at both ends
    chains, films = film_table(g, names)
    polylines = []
    for c, film in zip(chains, films, strict=True):
        name = film.name
        pts = _polyline(g, c.points, segment)
        d0 = r if c.points[0] in g.wall_contacts else rho
        d1 = r if c.points[-1] in g.wall_contacts else rho
        try:
            polylines.append(_trim(pts, d0, d1))
        except ValueError:
            raise _error(f"Plateau borders of radius {r:.3g} do not fit on the film {name} "
                         "(lower plateau_borders.area_ratio)") from None
    # --- regions of the borders
    junctions = sorted(g.junctions, key=lambda v: g.xy[v])
    walls = {w: sorted((v for v, ww in g.wall_contacts.items() if ww == w),
                       key=lambda v: g.xy[v][0]) for w in (BOTTOM, TOP)}
    next_id = n_bubbles + 2
    borders: list[Region] = []
    border_of: dict[int, int] = {}
    a_bulk = pb.area_ratio * scene.reference_area
    a_wall = WALL_BORDER_COEFF * r * r
    for k, v in enumerate(junctions, 1):
        borders.append(Region(next_id, f"junction_{k}", "border", a_bulk))
        border_of[v] = next_id
        next_id += 1
    for w, label in ((BOTTOM, "bottom_wall"), (TOP, "top_wall")):
        for k, v in enumerate(walls[w], 1):
            borders.append(Region(next_id, f"{label}_{k}", "border", a_wall))
            border_of[v] = next_id
            next_id += 1
    # --- film ends at the borders: (film index, which end) for every corner
    ends: dict[int, list[tuple[int, int]]] = {}
    for i, c in enumerate(chains):
        ends.setdefault(c.points[0], []).append((i, 0))
        ends.setdefault(c.points[-1], []).append((i, -1))
    end_vertex: dict[tuple[int, int], int] = {}
    interfaces: list[tuple[np.ndarray, int, int, int, int]] = []  # pts, v0, v1, left, right
    walls_pieces: list[tuple[int, int, int, float, int]] = []  # v0, v1, left, tension, wall
    corners_x: dict[int, tuple[int, int]] = {}  # wall contact -> (left corner, right corner)
    for v in junctions:
        j = np.array(g.xy[v])
        arms = []
        for i, e in ends[v]:
            p = polylines[i][0 if e == 0 else -1]
            vid = m.add_vertex(*p, JUNCTION)
            end_vertex[(i, e)] = vid
            c = chains[i]
            # regions seen walking away from the junction along the film
            left, right = (c.left, c.right) if e == 0 else (c.right, c.left)
            arms.append((math.atan2(p[1] - j[1], p[0] - j[0]), vid, p, left, right))
        arms.sort()
        for a, b in zip(arms, arms[1:] + arms[:1], strict=True):
            if a[3] != b[4]:
                raise _error(f"junction at ({j[0]:.4g}, {j[1]:.4g}): films out of order")
            interfaces.append((_concave(a[2], b[2], j, r, segment), a[1], b[1],
                               border_of[v], a[3]))
    for w in (BOTTOM, TOP):
        y_wall, sign = (0.0, 1.0) if w == BOTTOM else (width, -1.0)
        for v in walls[w]:
            (i, e), = ends[v]
            x = g.xy[v][0]
            apex = m.add_vertex(x, y_wall + sign * r, APEX)
            end_vertex[(i, e)] = apex
            polylines[i][0 if e == 0 else -1] = m.xy(apex)
            wl = m.add_vertex(x - r, y_wall, WALL_CONTACT, constraint=w,
                              wpsi=th if w == BOTTOM else -th)
            wr = m.add_vertex(x + r, y_wall, WALL_CONTACT, constraint=w,
                              wpsi=math.pi - th if w == BOTTOM else th - math.pi)
            corners_x[v] = (wl, wr)
            c = chains[i]
            # walking towards the wall, the film's left is on +x at the bottom, -x at the top
            toward_left, toward_right = (c.left, c.right) if e == -1 else (c.right, c.left)
            plus_x, minus_x = ((toward_left, toward_right) if w == BOTTOM
                               else (toward_right, toward_left))
            n = segments(r * math.pi / 2, segment)
            cl, cr = (x - r, y_wall + sign * r), (x + r, y_wall + sign * r)
            b = border_of[v]
            if w == BOTTOM:
                interfaces.append((arc(cr, r, -math.pi / 2, -math.pi, n), wr, apex, b, plus_x))
                interfaces.append((arc(cl, r, 0.0, -math.pi / 2, n), apex, wl, b, minus_x))
                walls_pieces.append((wl, wr, b, -0.5, w))
            else:
                interfaces.append((arc(cl, r, math.pi / 2, 0.0, n), wl, apex, b, minus_x))
                interfaces.append((arc(cr, r, math.pi, math.pi / 2, n), apex, wr, b, plus_x))
                walls_pieces.append((wr, wl, b, -0.5, w))
    # --- curves: films, then interfaces (film ids after the films)
    for i, (f, pts) in enumerate(zip(films, polylines, strict=True)):
        m.add_curve(pts, end_vertex[(i, 0)], end_vertex[(i, -1)], f.left, f.right, film=f)
    for pts, v0, v1, left, right in interfaces:
        f = Film(len(films) + 1, f"{names.get(left) or _bname(borders, left)}|"
                 f"{names.get(right) or _bname(borders, right)}", left, right, gpb,
                 "interface")
        films.append(f)
        pts = pts.copy()
        pts[0], pts[-1] = m.xy(v0), m.xy(v1)
        m.add_curve(pts, v0, v1, left, right, film=f)
    for v0, v1, left, ten, w in walls_pieces:
        m.add_curve(np.array([m.xy(v0), m.xy(v1)]), v0, v1, left, NO_REGION, tension=ten,
                    constraint=w)
    for w, pieces in ((BOTTOM, g.bottom_regions), (TOP, g.top_regions)):
        for a, b, region in pieces:
            # bottom (+x): from a's right corner to b's left; top (-x): a's left to b's right
            v0 = corners_x[a][1] if w == BOTTOM else corners_x[a][0]
            v1 = corners_x[b][0] if w == BOTTOM else corners_x[b][1]
            if (m.xy(v1)[0] - m.xy(v0)[0]) * (1 if w == BOTTOM else -1) <= 0:
                raise _error(f"wall Plateau borders of radius {r:.3g} overlap on the wall "
                             f"y = {m.xy(v0)[1]:g} (lower plateau_borders.area_ratio)")
            m.add_curve(np.array([m.xy(v0), m.xy(v1)]), v0, v1, region, NO_REGION,
                        constraint=w)
    x0 = min(x for x, _ in g.xy) - UPSTREAM_LENGTH * width
    first_bottom = corners_x[walls[BOTTOM][0]][0]
    first_top = corners_x[walls[TOP][0]][0]
    closing_walls(m, x0, width, first_bottom, first_top, DRIVING)
    areas = {DRIVING: 0.0, **g.areas, **{b.id: b.area for b in borders}}
    # the bubbles keep their polygon areas: the borders take their liquid from them
    m.close_regions(areas)
    set_area_as_built(m, DRIVING)
    return m, films, borders


def _bname(borders: list[Region], rid: int) -> str:
    return next(b.name for b in borders if b.id == rid)
