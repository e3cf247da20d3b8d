"""The general builder: a foam given as bubble polygons filling the channel across.

Each bubble is a polygon (corners in any orientation). Sides that two bubbles share become
films between them; sides on a wall are wall pieces; the unshared sides form the foam's
upstream boundary (a film against the driving bubble) and its downstream boundary (a film
against the downstream gas). Films run from corner to corner: a corner is a vertex where
three films meet (a junction) or where a film meets a wall (a wall contact); the polygon
vertices in between are interior points of the film. The driving bubble fills the channel
from x_min - ``UPSTREAM_LENGTH`` (a fixed end) to the foam.

The initial films are the polygons' straight sides; Evolver's minimisation then finds the
equilibrium at the polygons' areas (120 degrees at junctions, 90 degrees at the walls).

Bubbles are numbered as given (bubble k is the k-th polygon; body id k + 1, the driving
bubble is body 1). Region names: ``driving``, ``bubble_<k>``, ``downstream``; films are
named ``<left>|<right>`` from the region names. Plateau borders (wet scenes) are added by
:mod:`evolver_wrap.builders.wet`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import (
    BOTTOM,
    JUNCTION,
    NO_REGION,
    TOP,
    WALL_CONTACT,
    Mesh,
    closing_walls,
    line,
    set_area_as_built,
)
from ..topology import OUTSIDE, Film, Observable, Region, Topology
from .common import channel_observables, corners_of
from .obstacle import (
    OBSTACLE,
    Disc,
    add_obstacle,
    exact_area,
    obstacle_regions,
    open_facets,
    wrap_volconst,
)

if TYPE_CHECKING:
    pass

DRIVING = 1
#: Length of the driving bubble ahead of the foam (units of H).
UPSTREAM_LENGTH = 1.0
#: Corners closer than this (times H) are the same point.
SNAP = 1e-7

Point = tuple[float, float]


def _error(msg: str) -> Exception:
    from ..scene import SceneError

    return SceneError(f"foam: {msg}")


@dataclass
class FilmChain:
    """A film of the polygon foam: its corner-to-corner polyline and its two regions."""

    points: list[int]  # polygon-vertex ids, first and last are corners
    left: int
    right: int


@dataclass
class FoamGraph:
    """The polygon foam reduced to its films, corners and wall pieces."""

    xy: list[Point]  # polygon vertices (snapped, deduplicated)
    chains: list[FilmChain]
    wall_contacts: dict[int, int]  # vertex -> wall (BOTTOM/TOP)
    junctions: list[int]
    bottom_regions: list[tuple[int, int, int]]  # (contact a, contact b, region) along y = 0
    top_regions: list[tuple[int, int, int]]  # (contact a, contact b, region) along y = H
    areas: dict[int, float]  # region id -> polygon area (exact: arcs of an obstacle counted)
    # (contact E, contact S, region) along an obstacle (see builders/obstacle.py)
    obstacle_regions: list[tuple[int, int, int]] = field(default_factory=list)
    disc: Disc | None = None


def region_of_bubble(k: int) -> int:
    """Body id of bubble k (1-based): the driving bubble is body 1."""
    return k + 1


def foam_graph(polygons: list[list[Point]], width: float, disc: Disc | None = None
               ) -> FoamGraph:
    """Films, junctions and wall contacts of bubbles given as polygons (see module doc);
    with an obstacle ``disc``, corners on its circle are contacts on it and a bubble's
    sides between two of them stand for arcs of the obstacle."""
    tol = SNAP * width
    xy: list[Point] = []
    index: dict[tuple[int, int], int] = {}

    def vid(p: Point) -> int:
        x, y = p
        if abs(y) < 1e3 * tol:
            y = 0.0
        if abs(y - width) < 1e3 * tol:
            y = width
        key = (round(x / tol), round(y / tol))
        if key not in index:
            index[key] = len(xy)
            xy.append((x, y))
        return index[key]

    on_wall = {}  # vertex -> wall
    directed: dict[tuple[int, int], int] = {}
    areas: dict[int, float] = {}
    for k, poly in enumerate(polygons, 1):
        pts = [vid(p) for p in poly]
        pts = [p for i, p in enumerate(pts) if p != pts[i - 1]]
        if len(pts) < 3:
            raise _error(f"bubble {k} has fewer than 3 distinct corners")
        a = _area([xy[p] for p in pts])
        if a < 0:
            pts.reverse()
        areas[region_of_bubble(k)] = (abs(a) if disc is None  # (an obstacle's arcs counted)
                                      else exact_area([xy[p] for p in pts], disc, width))
        for u, v in zip(pts, pts[1:] + pts[:1], strict=True):
            if (u, v) in directed:
                raise _error(f"bubbles {directed[(u, v)] - 1} and {k} overlap (both have the "
                             f"side {_fmt(xy[u])} -> {_fmt(xy[v])})")
            directed[(u, v)] = region_of_bubble(k)
    for v, (_, y) in enumerate(xy):
        if y == 0.0:
            on_wall[v] = BOTTOM
        elif y == width:
            on_wall[v] = TOP
        elif disc is not None and disc.on((_, y), width):
            on_wall[v] = OBSTACLE
    # classify sides: shared (film), on a wall, or the foam's boundary
    pieces: list[tuple[int, int, int, int]] = []  # (u, v, left, right)
    boundary: dict[int, tuple[int, int]] = {}  # u -> (v, region) of unshared sides
    wall_side: dict[int, list[tuple[int, int, int]]] = {BOTTOM: [], TOP: [], OBSTACLE: []}
    for (u, v), r in directed.items():
        if (v, u) in directed:
            if r < directed[(v, u)]:
                pieces.append((u, v, r, directed[(v, u)]))
        elif u in on_wall and on_wall.get(v) == on_wall[u]:
            wall_side[on_wall[u]].append((u, v, r))
        else:
            if u in boundary:
                raise _error(f"the foam's boundary branches at {_fmt(xy[u])}")
            boundary[u] = (v, r)
    # the boundary: one path from the top wall down to the bottom (upstream, against the
    # driving bubble) and one from the bottom up to the top (downstream)
    paths = []
    starts = [u for u in boundary if u in on_wall]
    for u in starts:
        path, cur = [u], u
        while True:
            nxt, r = boundary.pop(cur)
            pieces_r = r
            path.append(nxt)
            pieces.append((cur, nxt, pieces_r, -2))  # right side set below
            cur = nxt
            if cur in on_wall:
                break
            if cur not in boundary:
                raise _error(f"the foam's boundary stops at {_fmt(xy[cur])}")
        paths.append(path)
    if boundary:
        u = next(iter(boundary))
        raise _error(f"the foam has a hole or a loose piece (boundary through {_fmt(xy[u])}): "
                     "the bubbles must fill the channel across, from wall to wall")
    ups = [p for p in paths if on_wall[p[0]] == TOP and on_wall[p[-1]] == BOTTOM]
    downs = [p for p in paths if on_wall[p[0]] == BOTTOM and on_wall[p[-1]] == TOP]
    if len(ups) != 1 or len(downs) != 1 or len(paths) != 2:
        raise _error("the bubbles must fill the channel across: one boundary from wall to "
                     f"wall upstream and one downstream (found {len(paths)} boundary pieces; "
                     "bubbles touching only one wall must be enclosed by other bubbles)")
    up_sides = set(zip(ups[0], ups[0][1:], strict=False))
    pieces = [(u, v, left, (DRIVING if (u, v) in up_sides else OUTSIDE) if right == -2
               else right) for u, v, left, right in pieces]
    # the film graph: corners are vertices on walls or of degree 3
    incident: dict[int, list[int]] = {}
    for i, (u, v, _, _) in enumerate(pieces):
        incident.setdefault(u, []).append(i)
        incident.setdefault(v, []).append(i)
    junctions, contacts = [], {}
    for v, its in sorted(incident.items()):
        deg = len(its)
        if v in on_wall:
            if deg != 1:
                raise _error(f"{deg} films meet the wall at {_fmt(xy[v])}: a wall contact "
                             "takes one film")
            contacts[v] = on_wall[v]
        elif deg == 3:
            junctions.append(v)
        elif deg != 2:
            raise _error(f"{deg} films meet at {_fmt(xy[v])}: junctions of a dry foam are "
                         "threefold (move the corners apart)")
    corners = set(junctions) | set(contacts)
    chains, used = [], set()
    for c in sorted(corners):
        for i in incident[c]:
            if i in used:
                continue
            pts, cur, left, right = [c], c, None, None
            j = i
            while True:
                used.add(j)
                u, v, lft, rgt = pieces[j]
                nxt, lr = (v, (lft, rgt)) if u == cur else (u, (rgt, lft))
                if left is None:
                    left, right = lr
                elif lr != (left, right):
                    raise _error(f"the film through {_fmt(xy[cur])} changes sides")
                pts.append(nxt)
                cur = nxt
                if cur in corners:
                    break
                j = next(k for k in incident[cur] if k != j)
            chains.append(FilmChain(pts, left, right))
    if len(used) != len(pieces):
        raise _error("a closed film with no junction (a bubble inside another)")
    bottom = _wall_regions(xy, contacts, wall_side[BOTTOM], BOTTOM)
    top = _wall_regions(xy, contacts, wall_side[TOP], TOP)
    around = []
    if disc is not None:
        try:
            around = obstacle_regions(xy, set(contacts), wall_side[OBSTACLE])
        except (KeyError, ValueError) as exc:
            raise _error(f"the bubbles do not close round the obstacle ({exc})") from exc
    return FoamGraph(xy, chains, contacts, junctions, bottom, top, areas, around, disc)


def _wall_regions(xy: list[Point], contacts: dict[int, int],
                  sides: list[tuple[int, int, int]], wall: int) -> list[tuple[int, int, int]]:
    """The bubbles on a wall between consecutive wall contacts (in the direction that
    keeps them on the left: +x on the bottom wall, -x on the top)."""
    cs = sorted((v for v, w in contacts.items() if w == wall), key=lambda v: xy[v][0])
    if wall == TOP:
        cs.reverse()
    out = []
    for a, b in zip(cs, cs[1:], strict=False):
        mid = 0.5 * (xy[a][0] + xy[b][0])
        owner = [r for u, v, r in sides if min(xy[u][0], xy[v][0]) <= mid
                 <= max(xy[u][0], xy[v][0])]
        if len(owner) != 1:
            raise _error(f"no single bubble on the wall y = {xy[a][1]:g} between x = "
                         f"{xy[a][0]:.4g} and {xy[b][0]:.4g}")
        out.append((a, b, owner[0]))
    return out


def _area(pts: list[Point]) -> float:
    return 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1)
                     in zip(pts, pts[1:] + pts[:1], strict=True))


def _fmt(p: Point) -> str:
    return f"({p[0]:.4g}, {p[1]:.4g})"


def region_names(n_bubbles: int) -> dict[int, str]:
    names = {OUTSIDE: "downstream", DRIVING: "driving"}
    names.update({region_of_bubble(k): f"bubble_{k}" for k in range(1, n_bubbles + 1)})
    return names


def _rank(region: int) -> float:
    """Upstream order of a region: the driving bubble, bubbles 1..n, the downstream gas."""
    return 0 if region == DRIVING else math.inf if region == OUTSIDE else region


def oriented(chain: FilmChain) -> FilmChain:
    """The film's orientation: the region further upstream (the driving bubble, else the
    lower-numbered bubble) on its left, like the lens's spanning film."""
    if _rank(chain.left) > _rank(chain.right):
        return FilmChain(chain.points[::-1], chain.right, chain.left)
    return chain


def film_table(g: FoamGraph, names: dict[int, str]) -> tuple[list[FilmChain], list[Film]]:
    """The foam's films, oriented (see :func:`oriented`), ordered from upstream and named
    ``<left>|<right>`` (``#2``, ... for a second film between the same two regions)."""
    chains = sorted((oriented(c) for c in g.chains),
                    key=lambda c: (_rank(c.left), _rank(c.right), g.xy[c.points[0]][1]))
    films: list[Film] = []
    seen: dict[str, int] = {}
    for c in chains:
        name = f"{names[c.left]}|{names[c.right]}"
        seen[name] = seen.get(name, 0) + 1
        if seen[name] > 1:
            name = f"{name}#{seen[name]}"
        films.append(Film(len(films) + 1, name, c.left, c.right))
    return chains, films


def dry_mesh(g: FoamGraph, width: float, segment: float, n_bubbles: int
             ) -> tuple[Mesh, list[Film]]:
    """The mesh of a dry polygon foam: films subdivided into segments of about
    ``segment``, wall pieces between the wall contacts, the driving bubble's closed end."""
    m = Mesh()
    names = region_names(n_bubbles)
    vmap: dict[int, int] = {}
    for v in sorted(set(g.junctions) | set(g.wall_contacts)):
        x, y = g.xy[v]
        if v in g.wall_contacts:
            wall = g.wall_contacts[v]
            vmap[v] = m.add_vertex(x, y, WALL_CONTACT, constraint=wall,
                                   wpsi=-math.pi / 2 if wall == TOP else math.pi / 2)
        else:
            vmap[v] = m.add_vertex(x, y, JUNCTION)
    chains, films = film_table(g, names)
    for c, film in zip(chains, films, strict=True):
        pts = _polyline(g, c.points, segment)
        m.add_curve(pts, vmap[c.points[0]], vmap[c.points[-1]], c.left, c.right, film=film)
    for wall, pieces in ((BOTTOM, g.bottom_regions), (TOP, g.top_regions)):
        for a, b, r in pieces:
            m.add_curve(np.array([m.xy(vmap[a]), m.xy(vmap[b])]), vmap[a], vmap[b], r,
                        NO_REGION, constraint=wall)
    first_bottom = min((v for v, w in g.wall_contacts.items() if w == BOTTOM),
                       key=lambda v: g.xy[v][0])
    first_top = min((v for v, w in g.wall_contacts.items() if w == TOP),
                    key=lambda v: g.xy[v][0])
    x0 = min(x for x, _ in g.xy) - UPSTREAM_LENGTH * width
    closing_walls(m, x0, width, vmap[first_bottom], vmap[first_top], DRIVING)
    areas = {DRIVING: 0.0, **g.areas}
    wrap = 0
    if g.disc is not None:
        try:
            wrap = add_obstacle(m, g.disc, [(vmap[e], vmap[s], r)
                                            for e, s, r in g.obstacle_regions])
        except ValueError as exc:
            raise _error(str(exc)) from exc
    m.close_regions(areas)
    if wrap:
        try:
            open_facets(m, [(vmap[e], vmap[s], r) for e, s, r in g.obstacle_regions])
        except ValueError as exc:
            raise _error(str(exc)) from exc
        next(b for b in m.bodies if b["id"] == wrap)["volconst"] = wrap_volconst(g.disc)
    set_area_as_built(m, DRIVING)
    return m, films


def _polyline(g: FoamGraph, points: list[int], segment: float) -> np.ndarray:
    """The film's polygon vertices, each side cut into segments of about ``segment``."""
    out = [np.array(g.xy[points[0]])]
    for u, v in zip(points, points[1:], strict=False):
        out.extend(line(np.array(g.xy[u]), np.array(g.xy[v]), segment)[1:])
    return np.array(out)


def foam_topology(kind: str, m: Mesh, films: list[Film], n_bubbles: int,
                  borders: list[Region]) -> Topology:
    """Regions (areas as built), films, corners and the observables of a foam: the
    driving bubble's pressure and area, the borders', and for the steady state every
    bubble's pressure and centroid height and its centroid's x relative to the foam's."""
    body_area = {b["id"]: b["area"] for b in m.bodies}
    names = region_names(n_bubbles)
    regions = [Region(OUTSIDE, names[OUTSIDE], "gas"),
               Region(DRIVING, names[DRIVING], "driving", body_area[DRIVING])]
    regions += [Region(region_of_bubble(k), names[region_of_bubble(k)], "bubble",
                       body_area[region_of_bubble(k)], number=k)
                for k in range(1, n_bubbles + 1)]
    regions += borders
    drive, rest = channel_observables(DRIVING, borders)
    steady = []
    for k in range(1, n_bubbles + 1):
        r = region_of_bubble(k)
        steady += [Observable(f"pressure_bubble_{k}", f"pres[{r}]", steady=True, scale=1.0,
                              column=False),
                   Observable(f"y_bubble_{k}", f"bub_cy[{r}]", steady=True, scale=1.0,
                              column=False),
                   Observable(f"x_rel_bubble_{k}", f"bub_cx[{r}] - foam_cx", steady=True,
                              scale=1.0, column=False)]
    drive = [Observable(drive[0].name, drive[0].expr, steady=True, scale=1.0), drive[1]]
    topo = Topology(kind, regions=regions, films=films, corners=corners_of(m, films),
                    observables=[*drive, *rest, *steady])
    topo.check()
    return topo
