"""Random foams: a seeded Voronoi foam filling the channel 0 <= y <= H, 0 <= x <= length.

The bubble centres are drawn uniformly (``numpy.random.default_rng(seed)``, so a seed gives
the same foam on every machine) and moved a few times to their cells' centroids (Lloyd's
iteration), which spreads them evenly and avoids very short films. The cells are the
Voronoi cells of the centres together with their mirror images in the four sides of the
rectangle, so they tile the rectangle exactly, and every film meets a wall, the upstream
boundary x = 0 and the downstream one x = length at right angles. The driving bubble lies
upstream of x = 0 and the downstream gas beyond x = length (the general polygons builder
adds them).

Bubble areas: with ``polydispersity`` p > 0 areas are drawn from a lognormal law of
relative standard deviation p, scaled so that they add up to the rectangle's area, and the
cells are power cells (a weighted Voronoi diagram, still straight-sided and convex) whose
weights are adjusted until each cell has its drawn area. The bubbles' target areas are
the cells' areas as built (after the short films are removed), and Evolver's minimisation
relaxes the straight-sided start to equilibrium at them.

Bubbles are numbered from upstream (by the x of their centre).

With an ``[obstacle]`` the bubbles are built round it: no centre inside the disc, every
cell is clipped by the disc (its arc stands as a chord between the two points where the
cell's sides cross the circle, see :mod:`.obstacle`), the Lloyd centroids and the power
weights use the clipped cells' exact areas, and a short film at the obstacle is removed by
the same T1 as at a wall (the new side is a piece of the obstacle's circle).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..geometry import Mesh
from ..topology import Topology
from .foam import build_polygons
from .obstacle import Disc, clip, disc_of, exact_area

if TYPE_CHECKING:
    from ..scene import Scene

Point = tuple[float, float]

#: Lloyd iterations applied to the random centres, and power-weight updates in each.
LLOYD_ITERATIONS = 40
WEIGHT_ITERATIONS = 4
#: No film of the start is shorter than this many longest segments (shorter ones are
#: removed by a T1 before meshing).
SHORTEST_FILM_SEGMENTS = 3.0


def _cells(centres: np.ndarray, length: float, width: float,
           weights: np.ndarray | None = None, disc: Disc | None = None) -> list[np.ndarray]:
    """The power (weighted Voronoi) cells of ``centres`` clipped to the rectangle (by
    mirroring), each an (n, 2) array of its corners, counter-clockwise; weights 0 give the
    Voronoi cells. A cell is the set of points x with |x - c_i|^2 - w_i smallest; its
    corners are the duals of the lower convex hull of the lifted centres
    (c_i, |c_i|^2 - w_i). With an obstacle ``disc`` each cell is clipped by it. Raises
    ValueError for a cell that vanished or that the disc cannot clip (see :func:`clip`)."""
    out = []
    for i, c in enumerate(_power_cells(centres, length, width, weights)):
        if c is None:
            raise ValueError(f"bubble {i + 1} has no cell (weights too uneven)")
        if disc is not None:
            try:
                c = clip(c, disc)
            except ValueError as exc:
                raise ValueError(f"bubble {i + 1}: {exc}") from exc
        out.append(c)
    return out


def power_corners(pts: np.ndarray, weights: np.ndarray, n: int) -> list[list[np.ndarray]]:
    """The corners of the power cells of the first ``n`` of the points ``pts`` (weights
    ``weights``; the others are their images): a cell is the set of points x with
    |x - c_i|^2 - w_i smallest, its corners the duals of the lower convex hull of the lifted
    points (c_i, |c_i|^2 - w_i). Unordered, one list per cell."""
    from scipy.spatial import ConvexHull

    k = (pts ** 2).sum(axis=1) - weights
    hull = ConvexHull(np.column_stack([pts, k]))
    lower = hull.simplices[hull.equations[:, 2] < 0]
    a, b, c = pts[lower[:, 0]], pts[lower[:, 1]], pts[lower[:, 2]]
    # equal power distances: 2 (b - a) . x = k_b - k_a, 2 (c - a) . x = k_c - k_a
    m = 2 * np.stack([b - a, c - a], axis=1)
    rhs = np.column_stack([k[lower[:, 1]] - k[lower[:, 0]], k[lower[:, 2]] - k[lower[:, 0]]])
    dual = np.linalg.solve(m, rhs[:, :, None])[:, :, 0]
    corners: list[list[np.ndarray]] = [[] for _ in range(n)]
    for simplex, corner in zip(lower, dual, strict=True):
        for i in simplex:
            if i < n:
                corners[i].append(corner)
    return corners


def _power_cells(centres: np.ndarray, length: float, width: float,
                 weights: np.ndarray | None = None) -> list[np.ndarray | None]:
    """The power cells of :func:`_cells`, not clipped by an obstacle; None for a cell that
    vanished (fewer than three corners: its weight too small beside its neighbours')."""
    n = len(centres)
    w = np.zeros(n) if weights is None else weights
    x, y = centres[:, 0], centres[:, 1]
    pts = np.vstack([centres, np.column_stack([-x, y]), np.column_stack([2 * length - x, y]),
                     np.column_stack([x, -y]), np.column_stack([x, 2 * width - y])])
    corners = power_corners(pts, np.tile(w, 5), n)
    out: list[np.ndarray | None] = []
    for i in range(n):
        if len(corners[i]) < 3:
            out.append(None)
            continue
        c = np.unique(np.round(np.array(corners[i]), 12), axis=0)
        c[:, 0] = np.clip(c[:, 0], 0.0, length)
        c[:, 1] = np.clip(c[:, 1], 0.0, width)
        mid = c.mean(axis=0)
        out.append(c[np.argsort(np.arctan2(c[:, 1] - mid[1], c[:, 0] - mid[0]))])
    return out


def _area_centroid(p: np.ndarray) -> tuple[float, np.ndarray]:
    x, y = p[:, 0], p[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    a = 0.5 * cross.sum()
    return a, np.array([((x + x1) * cross).sum(), ((y + y1) * cross).sum()]) / (6 * a)


def _seeded_start(n: int, length: float, width: float, seed: int, polydispersity: float,
                  disc: Disc | None) -> tuple[np.ndarray, np.ndarray]:
    """The seed's bubble centres (uniform in the rectangle, none inside the obstacle) and
    target areas (lognormal of that spread, filling what the obstacle leaves)."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform([0.0, 0.0], [length, width], size=(n, 2))
    total = length * width - (0.0 if disc is None else math.pi * disc.r**2)
    targets = _lognormal_areas(n, total, polydispersity, seed)
    return _outside(centres, disc), targets


def random_cells(n: int, length: float, width: float, seed: int,
                 polydispersity: float = 0.0, disc: Disc | None = None) -> list[np.ndarray]:
    """The n cells of a seeded foam of the rectangle, upstream first (ordered by centroid
    x): Lloyd-relaxed Voronoi cells, or with ``polydispersity`` > 0 power cells whose
    weights are adjusted until each cell has its target area (lognormal, of that relative
    spread, seeded), the centres still moved to their cells' centroids. With an obstacle
    ``disc`` the cells are clipped by it and no centre lies inside it."""
    centres, targets = _seeded_start(n, length, width, seed, polydispersity, disc)
    weights = np.zeros(n)
    step = 0.5 / 3.0  # dA/dw is about 3 for a hexagonal cell: half a Newton step
    for it in range(LLOYD_ITERATIONS):
        cells = _cells(centres, length, width, weights, disc)
        if targets is not None and it >= LLOYD_ITERATIONS // 3:  # once spread evenly
            for _ in range(WEIGHT_ITERATIONS):
                areas = np.array([_area_centroid(c)[0] if disc is None
                                  else exact_area(c, disc, width) for c in cells])
                trial = weights + step * (targets - areas)
                try:
                    cells = _cells(centres, length, width, trial - trial.mean(), disc)
                except ValueError:  # a cell vanished: smaller steps
                    step *= 0.5
                    continue
                weights = trial - trial.mean()
        centres = _outside(np.array([_area_centroid(c)[1] for c in cells]), disc)
    cells = _cells(centres, length, width, weights, disc)
    return sorted(cells, key=lambda c: _area_centroid(c)[1][0])


#: A centre inside the obstacle is moved out radially to this many radii.
OUTSIDE_RADII = 1.1


def _outside(centres: np.ndarray, disc: Disc | None) -> np.ndarray:
    """The centres, those inside the obstacle moved out to OUTSIDE_RADII of its centre."""
    if disc is None:
        return centres
    d = centres - [disc.x, disc.y]
    rho = np.hypot(d[:, 0], d[:, 1])
    move = rho < OUTSIDE_RADII * disc.r
    if move.any():
        rho_safe = np.where(rho > 0, rho, 1.0)
        unit = np.where((rho > 0)[:, None], d / rho_safe[:, None], [1.0, 0.0])
        centres = centres.copy()
        centres[move] = np.array([disc.x, disc.y]) + OUTSIDE_RADII * disc.r * unit[move]
    return centres


def _lognormal_areas(n: int, total: float, polydispersity: float, seed: int
                     ) -> np.ndarray | None:
    """n areas of relative standard deviation ``polydispersity`` adding up to ``total``
    (None for 0: the Voronoi cells' own)."""
    if polydispersity == 0:
        return None
    rng = np.random.default_rng([seed, 1])
    s = math.sqrt(math.log(1 + polydispersity**2))
    draw = rng.lognormal(-0.5 * s * s, s, size=n)
    return draw * total / draw.sum()


def _pos(cell: list[Point], p: Point) -> int:
    return cell.index(p)


def _has_side(cell: list[Point], a: Point, b: Point) -> bool:
    if a not in cell or b not in cell:
        return False
    i, j = cell.index(a), cell.index(b)
    return abs(i - j) in (1, len(cell) - 1)


def _short_film(cells: list[list[Point]], width: float, shortest: float,
                disc: Disc | None = None) -> tuple[Point, Point] | None:
    """The shortest film (a side two cells share, not on a wall or the obstacle) below
    ``shortest``."""
    best, found = shortest, None
    for c in cells:
        for a, b in zip(c, c[1:] + c[:1], strict=True):
            if a[1] == b[1] and a[1] in (0.0, width):
                continue  # a wall piece
            if disc is not None and disc.on(a, width) and disc.on(b, width):
                continue  # an arc of the obstacle
            d = math.dist(a, b)
            if d < best:
                best, found = d, (a, b)
    return found


def remove_short_films(cells: list[list[Point]], length: float, width: float,
                       shortest: float, disc: Disc | None = None) -> list[list[Point]]:
    """T1s on the Voronoi start until no film is shorter than ``shortest``: each short film
    between cells A and B, with cells C and D at its ends, is replaced by a film of length
    1.5 ``shortest`` between C and D, across the old one (at a wall, C is the wall and the
    new film is the piece of wall D now touches). The driving bubble and the downstream gas
    take part as cells, so a film of the upstream or downstream boundary is treated alike.
    A film ending on the obstacle ``disc`` is treated as at a wall: the new side is a piece
    of the circle."""

    def on_obstacle(p: Point) -> bool:
        return disc is not None and disc.on(p, width)

    up = [(0.0, width), (-1.0, width), (-1.0, 0.0)] + sorted(
        {p for c in cells for p in c if p[0] == 0.0}, key=lambda p: p[1])
    down = [(length, 0.0), (length + 1.0, 0.0), (length + 1.0, width)] + sorted(
        {p for c in cells for p in c if p[0] == length}, key=lambda p: -p[1])
    foam = [up, down, *cells]
    corners = {(0.0, 0.0), (0.0, width), (length, 0.0), (length, width)}
    for _ in range(20 * len(cells)):
        film = _short_film(foam[2:], width, shortest, disc)
        if film is None:
            return foam[2:]
        u, v = film
        if u in corners or v in corners:
            raise ValueError(f"a film of length {math.dist(u, v):.3g} ends at a corner of "
                             "the foam")
        if v[1] in (0.0, width) or on_obstacle(v):
            u, v = v, u  # u on a wall or the obstacle, if either end is
        a_cell, b_cell = [c for c in foam if _has_side(c, u, v)]
        ends = [c for c in foam if u in c and c is not a_cell and c is not b_cell]
        d_cell = next(c for c in foam if v in c and c is not a_cell and c is not b_cell)
        ax, ay = _area_centroid(np.array(a_cell))[1]
        m = 0.5 * (np.array(u) + np.array(v))
        t = (np.array(v) - np.array(u)) / math.dist(u, v)
        n = np.array([-t[1], t[0]])
        if np.dot(n, [ax - m[0], ay - m[1]]) < 0:
            n = -n  # towards A
        half = 0.75 * shortest
        if u[1] in (0.0, width):  # a wall T1: the new side lies on the wall
            sx = math.copysign(1.0, ax - u[0])
            p, q = (u[0] + sx * half, u[1]), (u[0] - sx * half, u[1])
        elif disc is not None and on_obstacle(u):  # the same on the obstacle's circle
            th = disc.angle(u)
            sx = math.copysign(1.0, -math.sin(th) * (ax - u[0]) + math.cos(th) * (ay - u[1]))
            p, q = disc.point(th + sx * half / disc.r), disc.point(th - sx * half / disc.r)
        else:
            p, q = tuple(m + half * n), tuple(m - half * n)
        p, q = (float(p[0]), float(p[1])), (float(q[0]), float(q[1]))
        # in C and D the corner splits in two: p on A's side, q on B's
        splits = []
        for cell, w in [(c, u) for c in ends] + [(d_cell, v)]:
            i = _pos(cell, w)
            splits.append((cell, w, [p, q] if _has_side(a_cell, cell[i - 1], w) else [q, p]))
        for cell, new in ((a_cell, p), (b_cell, q)):
            i, j = _pos(cell, u), _pos(cell, v)
            keep = [x for k, x in enumerate(cell) if k not in (i, j)]
            keep.insert(min(i, j) if abs(i - j) == 1 else len(keep), new)
            cell[:] = keep
        for cell, w, pair in splits:
            i = _pos(cell, w)
            cell[i:i + 1] = pair
    raise ValueError("the Voronoi start keeps making short films")


def _segments_cross(p: Point, q: Point, r: Point, s: Point) -> bool:
    """Whether the segments pq and rs cross at a point inside both."""
    def side(a: Point, b: Point, c: Point) -> float:
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return (side(p, q, r) * side(p, q, s) < 0) and (side(r, s, p) * side(r, s, q) < 0)


def start_defects(cells: list[list[Point]], length: float, width: float, shortest: float
                  ) -> list[str]:
    """What makes the polygon start unfit for Evolver: a corner outside the rectangle (on
    the wrong side of a wall's one-sided constraint), a polygon that is not simple or has no
    area, a film shorter than ``shortest``. Empty for a good start."""
    out = []
    tol = 1e-9 * width
    for k, c in enumerate(cells, 1):
        for x, y in c:
            if not (-tol <= x <= length + tol and -tol <= y <= width + tol):
                out.append(f"bubble {k} has a corner ({x:.4g}, {y:.4g}) outside the channel")
        xs, ys = np.array(c).T
        if np.dot(xs, np.roll(ys, -1)) - np.dot(np.roll(xs, -1), ys) <= 0:
            out.append(f"bubble {k} is not counter-clockwise or has no area")
        sides = list(zip(c, c[1:] + c[:1], strict=True))
        n = len(sides)
        for i in range(n):
            for j in range(i + 2, n - (i == 0)):
                if _segments_cross(*sides[i], *sides[j]):
                    out.append(f"bubble {k} is not a simple polygon (sides {i} and {j} cross)")
    film = _short_film(cells, width, shortest * (1 - 1e-9))
    if film is not None:
        out.append(f"a film of length {math.dist(*film):.3g} < {shortest:.3g}")
    return out


def shortest_side(cells: list[np.ndarray]) -> float:
    """The shortest side of any cell (a Voronoi film, or a piece of wall or boundary)."""
    return min(float(np.min(np.hypot(*(np.roll(c, -1, axis=0) - c).T))) for c in cells)


def _relaxed(n: int, length: float, width: float, seed: int, polydispersity: float,
             disc: Disc | None) -> tuple[np.ndarray, np.ndarray]:
    """The centres and power weights of :func:`random_cells`'s iteration (the same draws
    and steps), carried through where a cell vanishes or the obstacle cannot clip it (such
    a cell's centroid and area are taken unclipped; a vanished one keeps its centre and
    counts no area), for :func:`mended_cells` to mend."""
    centres, targets = _seeded_start(n, length, width, seed, polydispersity, disc)
    weights = np.zeros(n)
    step = 0.5 / 3.0

    def measure(cs: list[np.ndarray | None], c0: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        areas, mids = np.zeros(n), c0.copy()
        for i, c in enumerate(cs):
            if c is None:
                continue
            if disc is not None:
                try:
                    areas[i] = exact_area(clip(c, disc), disc, width)
                    mids[i] = _area_centroid(clip(c, disc))[1]
                    continue
                except ValueError:
                    pass
            areas[i], mids[i] = _area_centroid(c)
        return areas, mids

    for it in range(LLOYD_ITERATIONS):
        cells = _power_cells(centres, length, width, weights)
        if targets is not None and it >= LLOYD_ITERATIONS // 3:
            for _ in range(WEIGHT_ITERATIONS):
                areas = measure(cells, centres)[0]
                trial = weights + step * (targets - areas)
                trial_cells = _power_cells(centres, length, width, trial - trial.mean())
                if any(c is None for c in trial_cells):
                    step *= 0.5
                    continue
                cells, weights = trial_cells, trial - trial.mean()
        centres = _outside(measure(cells, centres)[1], disc)
    return centres, weights


#: Starts :func:`mended_cells` tries (each mended from a random move of every centre of
#: the last) before it gives up.
MEND_STARTS = 3


def mended_cells(n: int, length: float, width: float, seed: int, polydispersity: float,
                 disc: Disc | None, shortest: float) -> list[np.ndarray]:
    """The cells of a seeded foam with no defect (:mod:`.mending`): the relaxed power
    cells, their centres moved locally until no film is shorter than ``shortest`` and the
    obstacle clips every cell it meets into one piece; upstream first. Raises
    :class:`Unbuildable` with the defect that stayed."""
    from .mending import mend

    centres, weights = _relaxed(n, length, width, seed, polydispersity, disc)
    rng = np.random.default_rng([seed, 2])
    size = math.sqrt(length * width / n)  # about a bubble's diameter

    def cells_of(c: np.ndarray, w: np.ndarray) -> list[np.ndarray | None]:
        return _power_cells(_outside(c, disc), length, width, w - w.mean())

    for attempt in range(MEND_STARTS):
        if attempt:
            centres = centres + rng.normal(0.0, 0.1 * size, size=centres.shape)
        centres, weights, found = mend(centres, weights, cells_of, length, width, shortest,
                                       disc, rng, RANDOM_MOVE_SIZE * size)
        if not found.defects:
            cells = [c for c in found.cells if c is not None]
            return sorted(cells, key=lambda c: _area_centroid(c)[1][0])
    raise Unbuildable(found.defects[0].kind, found.defects[0].describe(shortest))


#: Size of the mending's random moves, in units of the mean bubble diameter.
RANDOM_MOVE_SIZE = 0.25


class Unbuildable(ValueError):
    """No start free of defects was found: ``kind`` of the defect that stayed (see
    :class:`.mending.Defect`), ``text`` its description."""

    def __init__(self, kind: str, text: str) -> None:
        super().__init__(text)
        self.kind, self.text = kind, text


def _first_start(f: object, length: float, width: float, shortest: float,
                 disc: Disc | None) -> list[list[Point]] | None:
    """The start as random foams were first built (:func:`random_cells`, the T1s of
    :func:`remove_short_films`), or None where that fails: kept so that every seed that
    built then builds the same foam now."""
    try:
        cells = random_cells(f.bubbles, length, width, f.seed, f.polydispersity, disc)
        polys = [[(float(x), float(y)) for x, y in c] for c in cells]
        polys = remove_short_films(polys, length, width, shortest, disc)
    except Exception:  # noqa: BLE001 - any failure of that surgery: mend instead
        return None
    return None if start_defects(polys, length, width, shortest) else polys


def _refusal(scene: Scene, exc: Unbuildable, shortest: float) -> str:
    """Why a random foam cannot be built, in the scene's keys and their ranges."""
    from ..scene import RANDOM_MEAN_AREA, RANDOM_POLYDISPERSITY, random_length

    f, h = scene.foam, scene.channel.width
    seg = scene.numerics.segment_max
    if exc.kind == "short":
        lo, hi = RANDOM_MEAN_AREA
        return (f"foam.length: the random start of seed {f.seed} keeps {exc.text} "
                f"(3 numerics.segment_max = {shortest:.3g}): its bubbles (mean area "
                f"{random_length(f, h) * h / f.bubbles:.3g}, foam.polydispersity "
                f"{f.polydispersity:g}) are too small for this mesh; make them larger "
                f"(foam.length up to {hi * h * f.bubbles:g} for {f.bubbles} bubbles), less "
                f"polydisperse (foam.polydispersity in [{RANDOM_POLYDISPERSITY[0]:g}, "
                f"{f.polydispersity:g})) or the mesh finer (numerics.segment_max < {seg:g})")
    ob = scene.obstacle
    assert ob is not None
    top = min(ob.y, h - ob.y) - 0.05 * h
    return (f"obstacle.radius: the random start of seed {f.seed} cannot be built round the "
            f"obstacle ({exc.text}); change obstacle.radius (allowed in "
            f"[{shortest / 2:.3g}, {top:.3g}] here) or foam.bubbles")


#: Side of a regular hexagon of unit area: a bubble of area A has films of about this
#: times sqrt(A).
HEXAGON_SIDE = math.sqrt(2 / (3 * math.sqrt(3)))


def _check_fits(scene: Scene, length: float, shortest: float, disc: Disc | None) -> None:
    """Refuse (naming the key and its range) a foam that no start can fit to the mesh: an
    obstacle narrower than the shortest film, or bubbles whose mean film (a hexagon's
    side) is shorter than it."""
    from ..scene import SceneError

    f, h = scene.foam, scene.channel.width
    if disc is not None and disc.r < shortest / 2:
        raise SceneError(f"obstacle.radius = {disc.r:g} is too small for this mesh: allowed "
                         f">= {shortest / 2:.3g}, so that the obstacle is at least as wide "
                         f"as the shortest film of the start (3 numerics.segment_max = "
                         f"{shortest:.3g})")
    hole = 0.0 if disc is None else math.pi * disc.r**2
    mean = (length * h - hole) / f.bubbles
    if HEXAGON_SIDE * math.sqrt(mean) < shortest:
        need = (f.bubbles * (shortest / HEXAGON_SIDE) ** 2 + hole) / h
        raise SceneError(
            f"foam.length = {length:g} is too short for this mesh: {f.bubbles} bubbles of "
            f"mean area {mean:.3g} have films of about {HEXAGON_SIDE * math.sqrt(mean):.3g}, "
            f"below the shortest the start allows (3 numerics.segment_max = {shortest:.3g});"
            f" allowed foam.length >= {need:.3g} for {f.bubbles} bubbles (or a smaller "
            "numerics.segment_max)")


def build(scene: Scene) -> tuple[Topology, Mesh]:
    """A random foam's topology and mesh. The seed's start as first built where that is
    sound; else the same seed's cells mended (:func:`mended_cells`). Refused (SceneError
    naming the key) only where no sound start is found."""
    from ..scene import SceneError, random_length

    f, width = scene.foam, scene.channel.width
    length = random_length(f, width)
    disc = disc_of(scene)
    shortest = SHORTEST_FILM_SEGMENTS * scene.numerics.segment_max
    _check_fits(scene, length, shortest, disc)
    polys = _first_start(f, length, width, shortest, disc)
    if polys is not None:
        try:
            return build_polygons(scene, polys, "random")
        except SceneError:
            pass  # the first start's graph is unsound: mend it
    try:
        cells = mended_cells(f.bubbles, length, width, f.seed, f.polydispersity, disc,
                             shortest)
    except Unbuildable as exc:
        raise SceneError(_refusal(scene, exc, shortest)) from None
    polys = [[(float(x), float(y)) for x, y in c] for c in cells]
    defects = start_defects(polys, length, width, shortest)
    if defects:  # not expected of mended cells: refuse rather than hand Evolver a bad start
        raise SceneError(f"foam.seed: the start of seed {f.seed} is unfit for Evolver "
                         f"({'; '.join(defects[:3])}): choose another seed")
    return build_polygons(scene, polys, "random")
