"""The boundaries of a foam and the kinds of its vertices: one definition for every layer.

Every number the Evolver datafile and scripts use to name a boundary (a constraint id) or
a kind of vertex (the ``vkind`` attribute) is defined here, once. Builders place vertices
and curves on these constraints, the templates receive them by name (``vk.junction``,
``con.obstacle``, the list ``boundaries``), and the readers of dumps (obstacle forces,
plots) look them up here. No template holds a literal id.

A :class:`Boundary` is one constraint of the datafile: its ``kind`` says what it is to the
foam (a ``wall`` that films end on, an ``obstacle`` they end on, or a ``one_sided`` limit
that keeps film points inside the domain), its ``contact`` the rule a curve ending on it
obeys (:data:`CONTACT_RULES`). Periodic edges and moving walls are further kinds of the
same record: a builder that makes them adds its boundary to the list.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any


@dataclass(frozen=True)
class VertexKinds:
    """``vkind`` of each kind of vertex in the datafile. New vertices made by ``refine`` get
    0, which is right: they are always interior points of a curve."""

    interior: int = 0
    junction: int = 1  #: three films: a (weighted) Fermat point; also a border corner
    wall_contact: int = 2  #: a curve's end on a wall or the obstacle: slides on it
    fixed: int = 3  #: the driving bubble's fixed upstream corners
    apex: int = 4  #: a wall Plateau border's corner off the wall

    def items(self) -> dict[str, int]:
        return asdict(self)


#: The one set of vertex kinds.
VK = VertexKinds()

BOUNDARY_KINDS = ("wall", "obstacle", "one_sided", "periodic", "moving_wall")
CONTACT_RULES = {
    "wall_angle": "a contact slides on the wall so its curve leaves it at wpsi (90 deg dry, "
                  "the contact angle theta wet)",
    "obstacle_angle": "a contact slides on the circle so its curve leaves it at wpsi "
                      "(90 deg: along the normal)",
    "none": "no curve ends on it (a one-sided limit for film points)",
}


@dataclass(frozen=True)
class Boundary:
    """One constraint of the datafile and what it is to the foam."""

    name: str  #: "bottom", "top", "above_bottom", ...: ``con.<name>`` in the templates
    kind: str  #: one of BOUNDARY_KINDS
    constraint: int  #: the datafile's constraint id
    formula: str  #: the constraint's level set, Evolver syntax
    contact: str = "none"  #: the rule of a curve ending on it (CONTACT_RULES)
    sense: str = ""  #: "nonnegative" / "nonpositive" for a one-sided constraint
    note: str = ""  #: the comment written beside it in the datafile

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


#: The channel's walls y = 0 and y = H and their one-sided limits for film points.
BOTTOM = Boundary("bottom", "wall", 1, "y = 0", "wall_angle", note="the lens's wall")
TOP = Boundary("top", "wall", 2, "y = channel_width", "wall_angle", note="the far wall")
ABOVE_BOTTOM = Boundary("above_bottom", "one_sided", 3, "y = 0", sense="nonnegative")
BELOW_TOP = Boundary("below_top", "one_sided", 4, "y = channel_width", sense="nonpositive")
#: The obstacle's circle (its contacts slide on it; a content integral gives the areas,
#: builders/obstacle.py) and its one-sided limit (film points stay outside the disc).
OBSTACLE = Boundary("obstacle", "obstacle", 5, "(x - ob_x)^2 + (y - ob_y)^2 = ob_r^2",
                    "obstacle_angle")
OUTSIDE_OBSTACLE = Boundary("outside_obstacle", "one_sided", 6,
                            "(x - ob_x)^2 + (y - ob_y)^2 = ob_r^2", sense="nonnegative")

CHANNEL = (BOTTOM, TOP, ABOVE_BOTTOM, BELOW_TOP)
WITH_OBSTACLE = (OBSTACLE, OUTSIDE_OBSTACLE)


def channel_boundaries(obstacle: bool) -> list[Boundary]:
    """The boundaries of a channel, with the obstacle's when there is one."""
    return [*CHANNEL, *(WITH_OBSTACLE if obstacle else ())]


class Constraints:
    """The constraint ids by boundary name, for the templates: ``con.bottom``,
    ``con.obstacle``; ``con.film_limits`` the one-sided constraints every film point
    carries (``constraints 3 4 6``)."""

    def __init__(self, boundaries: list[Boundary]):
        self.boundaries = list(boundaries)
        self._ids = {b.name: b.constraint for b in boundaries}
        ids = [b.constraint for b in boundaries]
        if len(set(ids)) != len(ids):
            raise ValueError(f"boundaries share a constraint id: {ids}")

    def __getattr__(self, name: str) -> int:
        try:
            return self._ids[name]
        except KeyError:
            raise AttributeError(f"no boundary {name!r}; boundaries: {list(self._ids)}") from None

    def __contains__(self, name: str) -> bool:
        return name in self._ids

    @property
    def film_limits(self) -> str:
        return " ".join(str(b.constraint) for b in self.boundaries if b.kind == "one_sided")

    @property
    def walls(self) -> list[int]:
        """The constraints a curve may end on (walls and the obstacle)."""
        return [b.constraint for b in self.boundaries if b.contact != "none"]


def boundary_from_dict(d: dict[str, Any]) -> Boundary:
    return Boundary(**d)
