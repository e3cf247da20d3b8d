"""The topology of a foam in a channel: regions, films, corners, observables, stop tests.

This is the one description every layer reads instead of lens constants. A builder
(:mod:`evolver_wrap.builders`) makes it together with the initial mesh; rendering takes the
film and region tables, the report columns, the steady-state observables and the
detachment test from it; the wrapper stores it in the run directory as ``topology.json``,
so that a dump reads back by name (``topo.film("spanning")``, ``topo.bubble(7)``,
``topo.region("bulk")``).

Conventions (as everywhere in the package):

* Region 0 is the downstream gas (pressure 0, not an Evolver body); every other region is
  an Evolver body with id 1..n (``pres[id]``, ``body[id].volume`` in the scripts).
* A film is an oriented curve; ``left`` and ``right`` are the regions on its two sides
  seen along its orientation, its pressure jump is P_left - P_right and it moves along its
  right-hand normal when that jump is positive.
* Kinds of region: ``bubble`` (a bubble of the foam, numbered 1..n_bubbles from
  upstream), ``driving`` (the driving bubble, whose area grows at V_d H), ``border`` (a
  Plateau border), ``gas`` (the downstream gas). Kinds of film: ``film`` (tension 1) and
  ``interface`` (a Plateau-border interface, tension gamma_PB).
* Kinds of corner and their rules: ``junction`` (three films, weighted Fermat point:
  120 degrees dry), ``border_corner`` (a film and two border interfaces: 2 theta between
  the interfaces), ``apex`` (the same at a wall border), ``wall_contact`` (a curve ending
  on a wall: 90 degrees dry, theta wet), ``fixed`` (the driving bubble's fixed corners).
  Corners are the vertices whose ``vkind`` is not 0; their ids are the vertex ids of the
  initial mesh (a topology change renumbers them, so nothing downstream relies on them
  beyond the initial state).

Nothing here is a fixed array: films, regions and corners are lists that a topology
change (a T1) may edit, and the scripts read their sizes from these lists when rendered.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .boundaries import VK, Boundary, boundary_from_dict, channel_boundaries
from .files import atomic_write_json

#: Region 0: the downstream gas, at pressure 0 (not an Evolver body).
OUTSIDE = 0
#: The far side of a wall (a wall piece's right-hand region).
NO_REGION = -1

REGION_KINDS = ("bubble", "driving", "border", "gas")
FILM_KINDS = ("film", "interface")
CORNER_KINDS = ("junction", "border_corner", "apex", "wall_contact", "fixed")
#: vkind of each corner kind in the datafile (0 is an interior film point).
VKIND = {"junction": VK.junction, "border_corner": VK.junction, "wall_contact": VK.wall_contact,
         "fixed": VK.fixed, "apex": VK.apex}
CORNER_RULES = {
    "junction": "weighted Fermat point of its three neighbours (tensions 1, 1, 1: 120 deg)",
    "border_corner": "weighted Fermat point (tensions 1, gamma_PB, gamma_PB: 2 theta "
                     "between the border interfaces)",
    "apex": "weighted Fermat point (tensions 1, gamma_PB, gamma_PB)",
    "wall_contact": "slides on its wall so its curve leaves the wall at wpsi (90 deg dry, "
                    "the contact angle theta wet)",
    "fixed": "fixed (the driving bubble's upstream corners)",
}


@dataclass(frozen=True)
class Region:
    """A region of the channel: ``id`` 0 is the downstream gas, else an Evolver body id."""

    id: int
    name: str
    kind: str
    area: float = 0.0  #: target area (0 for the downstream gas)
    number: int = 0  #: a bubble's number (1..n from upstream); 0 for other kinds


@dataclass(frozen=True)
class Film:
    """A film or Plateau-border interface: an edge group (``film`` attribute = ``id``)
    between the regions on its ``left`` and ``right``."""

    id: int
    name: str
    left: int
    right: int
    tension: float = 1.0
    kind: str = "film"


@dataclass(frozen=True)
class Corner:
    """A corner vertex of the initial mesh: its kind, rule and the films it joins."""

    vertex: int
    kind: str
    films: tuple[int, ...] = ()
    #: the constraint a wall contact sits on: 1 (y = 0), 2 (y = H), 5 (an obstacle's
    #: circle, builders/obstacle.py); else 0
    wall: int = 0
    angle: float | None = None  #: wpsi of a wall contact (radians), the rule's angle

    @property
    def rule(self) -> str:
        return CORNER_RULES[self.kind]


@dataclass(frozen=True)
class Observable:
    """A scalar the script measures at every report: ``expr`` is an Evolver expression.

    ``steady``: part of the steady-state test (window means; the change is taken relative
    to ``max(|mean|, scale)``, so a quantity near 0 is judged on the scale given).
    """

    name: str
    expr: str
    fmt: str = "%.15g"
    steady: bool = False
    scale: float = 0.0
    column: bool = True  #: a column of timeseries.csv (else only judged by the stop rule)


@dataclass(frozen=True)
class LensTest:
    """The lens's detachment test: the leading (downstream) lens film, and (wet) the bulk
    border and the leading wall border whose touching also means detached."""

    leading_film: int
    spanning_film: int
    bulk_border: int = 0
    leading_border: int = 0


@dataclass
class Topology:
    """Regions, films, corners and what the scene reports and stops on."""

    kind: str
    regions: list[Region] = field(default_factory=list)
    films: list[Film] = field(default_factory=list)
    corners: list[Corner] = field(default_factory=list)
    observables: list[Observable] = field(default_factory=list)
    lens: LensTest | None = None
    #: the constraints of the datafile and what each is to the foam (boundaries.py): the
    #: channel's walls, with the obstacle's circle when there is one
    boundaries: list[Boundary] = field(default_factory=lambda: channel_boundaries(False))

    # ------------------------------------------------------------------ lookups
    def region(self, name: str) -> Region:
        """The region called ``name`` ("driving", "lens", "bulk", "bubble_7", ...)."""
        for r in self.regions:
            if r.name == name:
                return r
        raise KeyError(f"no region {name!r}; regions: {[r.name for r in self.regions]}")

    def bubble(self, number: int) -> Region:
        """Bubble ``number`` (1..n_bubbles, numbered from upstream)."""
        for r in self.bubbles:
            if r.number == number:
                return r
        raise KeyError(f"no bubble {number}; bubbles 1..{len(self.bubbles)}")

    def film(self, name: str) -> Film:
        for f in self.films:
            if f.name == name:
                return f
        raise KeyError(f"no film {name!r}; films: {[f.name for f in self.films]}")

    def region_by_id(self, rid: int) -> Region:
        for r in self.regions:
            if r.id == rid:
                return r
        raise KeyError(f"no region with id {rid}")

    @property
    def bodies(self) -> list[Region]:
        """Regions that are Evolver bodies (all but the downstream gas), by id."""
        return sorted((r for r in self.regions if r.id > 0), key=lambda r: r.id)

    @property
    def bubbles(self) -> list[Region]:
        return sorted((r for r in self.regions if r.kind == "bubble"), key=lambda r: r.number)

    @property
    def borders(self) -> list[Region]:
        return [r for r in self.bodies if r.kind == "border"]

    @property
    def driving(self) -> Region:
        return next(r for r in self.regions if r.kind == "driving")

    @property
    def wet(self) -> bool:
        return bool(self.borders)

    def films_of(self, rid: int) -> list[Film]:
        """The films (and interfaces) bounding region ``rid``."""
        return [f for f in self.films if rid in (f.left, f.right)]

    def check(self) -> None:
        """Consistency: body ids 1..n, known kinds, films between known regions."""
        ids = [r.id for r in self.bodies]
        if ids != list(range(1, len(ids) + 1)):
            raise ValueError(f"body ids must be 1..{len(ids)}, got {ids}")
        known = {r.id for r in self.regions} | {OUTSIDE}
        for r in self.regions:
            if r.kind not in REGION_KINDS:
                raise ValueError(f"region {r.name}: unknown kind {r.kind!r}")
        fids = [f.id for f in self.films]
        if fids != list(range(1, len(fids) + 1)):
            raise ValueError(f"film ids must be 1..{len(fids)}, got {fids}")
        for f in self.films:
            if f.left not in known or f.right not in known or f.left == f.right:
                raise ValueError(f"film {f.name}: regions {f.left}/{f.right} not valid")
        for c in self.corners:
            if c.kind not in CORNER_KINDS:
                raise ValueError(f"corner at vertex {c.vertex}: unknown kind {c.kind!r}")

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "regions": [asdict(r) for r in self.regions],
            "films": [asdict(f) for f in self.films],
            "corners": [{**asdict(c), "films": list(c.films), "rule": c.rule}
                        for c in self.corners],
            "observables": [asdict(o) for o in self.observables],
            "lens": asdict(self.lens) if self.lens else None,
            "boundaries": [b.to_dict() for b in self.boundaries],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Topology:
        corners = [Corner(vertex=c["vertex"], kind=c["kind"], films=tuple(c["films"]),
                          wall=c.get("wall", 0), angle=c.get("angle")) for c in d["corners"]]
        return cls(kind=d["kind"], regions=[Region(**r) for r in d["regions"]],
                   films=[Film(**f) for f in d["films"]], corners=corners,
                   observables=[Observable(**o) for o in d["observables"]],
                   lens=LensTest(**d["lens"]) if d.get("lens") else None,
                   boundaries=[boundary_from_dict(b) for b in d["boundaries"]]
                   if "boundaries" in d else _boundaries_of_old(d))

    def write(self, path: Path) -> None:
        atomic_write_json(path, self.to_dict())

    @classmethod
    def read(cls, path: Path) -> Topology:
        return cls.from_dict(json.loads(Path(path).read_text()))


def _boundaries_of_old(d: dict[str, Any]) -> list[Boundary]:
    """A topology.json written before boundaries were listed: the channel's, with the
    obstacle's when a wall contact sits on its circle."""
    obstacle = channel_boundaries(True)[-2].constraint
    return channel_boundaries(any(c.get("wall") == obstacle for c in d["corners"]))
