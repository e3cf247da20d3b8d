"""Mending a random foam's start: what is wrong with a set of power cells, and local moves
of their centres that put it right.

A random foam (:mod:`.random_foam`) is the power diagram of seeded centres, clipped by the
rectangle and by an obstacle. Evolver needs a start with every film at least ``shortest``
long, every bubble one simple polygon, and an obstacle that each bubble touching it
touches along one arc. A seed's Lloyd-relaxed cells can break this in a few ways, each
named by a :class:`Defect`:

* ``short``: a film (a side two cells share, or a cell's side on the upstream or the
  downstream boundary x = 0, x = length) shorter than ``shortest``, or an arc of the
  obstacle whose chord is (two films meeting it that close), or a cell touching a wall, a
  boundary or the obstacle at one point (two films ending at one contact);
* ``cut``: the obstacle cuts a cell in two (it spans the cell, wall to wall of it);
* ``hole``: the obstacle lies inside one cell (no film would meet it);
* ``inside``: a cell lies inside the obstacle;
* ``crossed``: a film crosses the obstacle (the two cells on it would share one chord,
  which cannot say which of them has which arc);
* ``vanished``: a cell has no area (its power weight too small beside its neighbours').

The start stays a power diagram throughout: its cells are convex, tile the rectangle, and
change topology by themselves as centres move (a T1 is a centre crossing a circumcircle),
so no polygon surgery is needed. :func:`mend` removes the defects one at a time, worst
first: for each it tries a few deterministic moves of the centres involved (for a short
film between A and B with C and D at its ends: A and B towards the film, which lengthens
it, or C and D towards it, which swaps it for a film between C and D; for an obstacle
inside one cell or a film across it: the nearest other centres moved towards the
obstacle, so that a junction falls inside it; for a cut cell: the cell's centre moved
away from the obstacle, or its neighbours' towards it) and keeps the best one if it
leaves the start better, else a random move of the same centres drawn from a generator
seeded by the foam's seed. The result depends on the seed only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .obstacle import Disc, clip

Point = tuple[float, float]

#: Rounds of :func:`mend` (one defect handled per round) before it gives up.
MEND_ROUNDS = 300
#: Fractions of the distance to the film's midpoint by which centres are moved.
MOVE_FRACTIONS = (0.15, 0.35, 0.6)
#: Random moves per round, and their size in units of the mean bubble diameter.
RANDOM_MOVES = 2
RANDOM_MOVE_SIZE = 0.25
#: Centres are kept this far (units of H) inside the rectangle.
CENTRE_MARGIN = 1e-3
#: Corners closer than this (units of H) are one point when films are matched.
MATCH = 1e-9
#: Defect kinds that leave no start at all (counted before the short films).
STRUCTURAL = ("vanished", "inside", "hole", "cut", "crossed")


@dataclass(frozen=True)
class Defect:
    """One thing wrong with a start: its kind (see the module doc), the cells involved
    (0-based indices of the centres; a short film's owners first), a point where it is
    (a short film's midpoint, the obstacle's centre), a short film's length and how many
    cells it lies between."""

    kind: str
    cells: tuple[int, ...]
    where: Point
    length: float = 0.0
    owners: int = 1  #: how many of ``cells`` a short film lies between (1 on x = 0, length)

    def describe(self, shortest: float) -> str:
        """The defect in a user's words (bubbles numbered from 1, as the centres are)."""
        x, y = self.where
        if self.kind == "short":
            return (f"a film of length {self.length:.3g} < {shortest:.3g} near "
                    f"({x:.3g}, {y:.3g})")
        k = self.cells[0] + 1
        return {"vanished": f"bubble {k} has no area",
                "inside": f"bubble {k} lies inside the obstacle",
                "hole": "the obstacle lies inside one bubble (no film would meet it)",
                "cut": f"the obstacle cuts bubble {k} in two",
                "crossed": f"the film between bubbles {k} and {self.cells[1] + 1} crosses "
                           "the obstacle"}[self.kind]


@dataclass
class Survey:
    """The cells of a set of centres (None where a cell vanished; a cell the obstacle
    cannot clip is left unclipped) and what is wrong with them, worst first."""

    cells: list[np.ndarray | None]
    defects: list[Defect]

    @property
    def score(self) -> tuple[int, int, float]:
        """Smaller is better: the structural defects, the short films, and by how much
        the short films fall short in all."""
        structural = sum(d.kind in STRUCTURAL for d in self.defects)
        short = [d for d in self.defects if d.kind == "short"]
        return structural, len(short), sum(-d.length for d in short)


def _key(p: Point) -> tuple[int, int]:
    return round(p[0] / MATCH), round(p[1] / MATCH)


def _clip_defect(cell: np.ndarray, disc: Disc) -> str:
    """Why ``clip`` refuses a cell: it lies inside the disc, holds it, or is cut by it."""
    pts = [tuple(map(float, p)) for p in cell]
    if all(disc.inside(p) for p in pts):
        return "inside"
    inside = all((b[0] - a[0]) * (disc.y - a[1]) - (b[1] - a[1]) * (disc.x - a[0]) >= 0
                 for a, b in zip(pts, pts[1:] + pts[:1], strict=True))
    return "hole" if inside else "cut"


def survey(power: list[np.ndarray | None], length: float, width: float, shortest: float,
           disc: Disc | None) -> Survey:
    """The defects of the power cells ``power`` (not yet clipped by the obstacle)."""
    cells: list[np.ndarray | None] = []
    defects: list[Defect] = []
    where_disc: Point = (disc.x, disc.y) if disc is not None else (0.0, 0.0)
    for i, c in enumerate(power):
        if c is None:
            defects.append(Defect("vanished", (i,), where_disc))
            cells.append(None)
            continue
        if disc is not None:
            try:
                c = clip(c, disc)
            except ValueError:
                defects.append(Defect(_clip_defect(c, disc), (i,), where_disc))
        cells.append(c)
    # films: sides two cells share, and the cells' sides on x = 0 and x = length
    sides: dict[frozenset[tuple[int, int]], list[tuple[int, Point, Point]]] = {}
    at: dict[tuple[int, int], set[int]] = {}
    arcs: list[tuple[int, Point, Point]] = []
    point: dict[tuple[int, int], Point] = {}
    for i, c in enumerate(cells):
        if c is None:
            continue
        pts = [(float(x), float(y)) for x, y in c]
        for a, b in zip(pts, pts[1:] + pts[:1], strict=True):
            at.setdefault(_key(a), set()).add(i)
            point[_key(a)] = a
            if a[1] == b[1] and a[1] in (0.0, width):
                continue  # a wall piece
            if disc is not None and disc.on(a, width) and disc.on(b, width):
                arcs.append((i, a, b))  # an arc of the obstacle (as its chord)
                continue
            sides.setdefault(frozenset((_key(a), _key(b))), []).append((i, a, b))
    chords: dict[frozenset[tuple[int, int]], list[int]] = {}
    for i, a, b in arcs:
        chords.setdefault(frozenset((_key(a), _key(b))), []).append(i)
    for (i, a, b), owners in zip(arcs, (chords[frozenset((_key(a), _key(b)))] for _, a, b
                                        in arcs), strict=True):
        if len(owners) > 1 and i == owners[0]:  # a straight film across the obstacle
            mid = (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]))
            defects.append(Defect("crossed", tuple(owners), mid))
    short = []
    for owners in [*sides.values(), *([a] for a in arcs)]:
        i, a, b = owners[0]
        boundary = a[0] == b[0] and a[0] in (0.0, length)
        arc = disc is not None and disc.on(a, width) and disc.on(b, width)
        if len(owners) == 1 and not boundary and not arc:
            continue  # not a film (a side the obstacle's clipping left unmatched)
        d = math.dist(a, b)
        if d < shortest:
            own = tuple(o[0] for o in owners)
            ends = sorted((at.get(_key(a), set()) | at.get(_key(b), set())) - set(own))
            mid = (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]))
            short.append(Defect("short", own + tuple(ends), mid, d, len(own)))
    # a cell touching a wall, a boundary or the obstacle at one point only: two films end
    # at one contact there (a film of no length between the cells beside it)
    for k, owners_at in at.items():
        p = point[k]
        edge = (p[1] in (0.0, width) or p[0] in (0.0, length)
                or (disc is not None and disc.on(p, width)))
        corner = p[0] in (0.0, length) and p[1] in (0.0, width)
        if edge and len(owners_at) >= 3 and not corner:
            short.append(Defect("short", tuple(sorted(owners_at)), p, 0.0, len(owners_at)))
    defects += sorted(short, key=lambda d: d.length)
    return Survey(cells, defects)


def _towards(centres: np.ndarray, cells: tuple[int, ...], p: Point, f: float) -> np.ndarray:
    out = centres.copy()
    for i in cells:
        out[i] = out[i] + f * (np.asarray(p) - out[i])
    return out


def _radial(centres: np.ndarray, i: int, o: Point, distance: float) -> np.ndarray:
    """Centre i moved along the line from ``o`` to ``distance`` from it."""
    out = centres.copy()
    d = out[i] - o
    rho = float(np.hypot(*d))
    unit = d / rho if rho > 0 else np.array([1.0, 0.0])
    out[i] = np.asarray(o) + distance * unit
    return out


def _moves(d: Defect, centres: np.ndarray, weights: np.ndarray, disc: Disc | None
           ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Deterministic candidate moves (centres, weights) for one defect."""
    out: list[tuple[np.ndarray, np.ndarray]] = []
    if d.kind == "short":
        owners, ends = d.cells[:d.owners], d.cells[d.owners:]
        for f in MOVE_FRACTIONS:
            out.append((_towards(centres, owners, d.where, f), weights))
            if ends:
                out.append((_towards(centres, ends, d.where, f), weights))
        return out
    i = d.cells[0]
    if d.kind == "vanished":
        for w in (float(np.median(weights)), float(weights.max())):
            ww = weights.copy()
            ww[i] = w
            out.append((centres, ww))
        return out
    assert disc is not None
    o = (disc.x, disc.y)
    rho = float(np.hypot(*(centres[i] - o)))
    if d.kind in ("hole", "crossed"):  # a junction into the disc: a neighbour closer
        near = [int(k) for k in np.argsort(np.hypot(*(centres - o).T))
                if k not in d.cells][:3]
        for j in near:
            for f in (0.3, 0.6):
                out.append((_towards(centres, (j,), o, f), weights))
        for j in d.cells:
            out.append((_towards(centres, (j,), o, 0.3), weights))
    elif d.kind == "cut":
        for s in (1.3, 1.7, 2.2):
            out.append((_radial(centres, i, o, s * max(rho, disc.r)), weights))
        near = [int(k) for k in np.argsort(np.hypot(*(centres - o).T)) if k != i][:4]
        for j in near:
            out.append((_towards(centres, (j,), o, 0.3), weights))
    elif d.kind == "inside":
        for s in (1.3, 1.8):
            out.append((_radial(centres, i, o, s * disc.r), weights))
        ww = weights.copy()
        ww[i] = float(np.median(weights))
        out.append((centres, ww))
    return out


def mend(centres: np.ndarray, weights: np.ndarray,
         cells_of: Callable[[np.ndarray, np.ndarray], list[np.ndarray | None]],
         length: float, width: float, shortest: float, disc: Disc | None,
         rng: np.random.Generator, step: float, rounds: int = MEND_ROUNDS
         ) -> tuple[np.ndarray, np.ndarray, Survey]:
    """Move centres (and power weights) until the start has no defect, or ``rounds`` are
    spent: returns the best centres and weights found and their survey. ``cells_of``
    gives the power cells of centres and weights; ``step`` is the size of the random
    moves (units of H); ``rng`` draws them."""

    def look(c: np.ndarray, w: np.ndarray) -> Survey:
        return survey(cells_of(c, w), length, width, shortest, disc)

    cur = (centres, weights, look(centres, weights))
    best = cur
    margin = CENTRE_MARGIN * width  # a centre on a side would be its own mirror image
    lo, hi = np.array([margin, margin]), np.array([length - margin, width - margin])
    for _ in range(rounds):
        if not cur[2].defects:
            return cur
        d = cur[2].defects[0]
        trials = _moves(d, cur[0], cur[1], disc)
        movable = [i for i in d.cells if i < len(centres)]
        for _ in range(RANDOM_MOVES):
            c = cur[0].copy()
            c[movable] += rng.normal(0.0, step, size=(len(movable), 2))
            trials.append((c, cur[1]))
        trials = [(np.clip(c, lo, hi), w) for c, w in trials]
        looked = [(c, w, look(c, w)) for c, w in trials]
        pick = min(looked, key=lambda t: t[2].score)
        # the best move if it helps, else the first random one (to leave a dead end)
        cur = pick if pick[2].score < cur[2].score else looked[-RANDOM_MOVES]
        if cur[2].score < best[2].score:
            best = cur
    return best
