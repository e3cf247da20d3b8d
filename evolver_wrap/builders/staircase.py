"""The staircase: n bubbles in two rows (Green, Grassia, Lue & Embley 2009; Torres-Ulloa &
Grassia 2022), each touching one wall.

Junctions J_1..J_n zig-zag about the channel's centre line, J_k at x = k s (s = A / H),
low (y = H/2 - d) for odd k and high (H/2 + d) for even k, with 2 d = s tan 30 deg so that
the spine films J_k J_{k+1} leave every junction at 30 degrees to the axis. From each
junction a straight film runs to the nearer wall (down from a low junction, up from a high
one), so each junction has 120 degrees between its films and each wall film meets its wall
at 90 degrees. The interior bubbles, between two wall films of the same wall, have area
s H = A exactly. At each end of the staircase the third film of the end junction runs to
the opposite wall; its wall end is placed so that the end bubble has area A too (the
minimiser then curves it to meet the wall at 90 degrees).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..geometry import Mesh
from ..topology import Topology
from .foam import build_polygons

if TYPE_CHECKING:
    from ..scene import Scene

Point = tuple[float, float]


def _area(pts: list[Point]) -> float:
    return 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1)
                     in zip(pts, pts[1:] + pts[:1], strict=True))


def _end_bubble(fixed: list[Point], wall_y: float, area: float, x_guess: float,
                outward: float) -> list[Point]:
    """The polygon ``fixed`` closed by a wall point (x, wall_y) inserted first, with x
    chosen so that the polygon has area ``area`` (the signed area is linear in x; its
    sign is the one it has with the wall point far out, in the direction ``outward``)."""
    def a(x: float) -> float:
        return _area([(x, wall_y), *fixed])
    sign = math.copysign(1.0, a(x_guess + 10.0 * outward))
    a0, a1 = a(x_guess), a(x_guess + 1.0)
    x = x_guess + (sign * area - a0) / (a1 - a0)
    return [(x, wall_y), *fixed]


def staircase_polygons(n: int, area: float, width: float) -> list[list[Point]]:
    """The bubbles of an n-bubble staircase, upstream first."""
    s = area / width
    d = 0.5 * s * math.tan(math.pi / 6)
    h = width

    def j(k: int) -> Point:
        return (k * s, 0.5 * h - d if k % 2 else 0.5 * h + d)

    def foot(k: int) -> Point:  # the wall end of J_k's wall film
        return (k * s, 0.0 if k % 2 else h)

    polys: list[list[Point]] = []
    # upstream end: a top bubble closed by J_1's third film, up to the top wall
    polys.append(_end_bubble([j(1), j(2), foot(2)], h, area, s, -1.0))
    for k in range(1, n - 1):  # the bubble between the wall films of J_k and J_{k+2}
        polys.append([foot(k), foot(k + 2), j(k + 2), j(k + 1), j(k)] if k % 2
                     else [foot(k), j(k), j(k + 1), j(k + 2), foot(k + 2)])
    # downstream end: J_n's third film runs to the wall opposite to J_n's own
    wall = h if n % 2 else 0.0
    polys.append(_end_bubble([foot(n - 1), j(n - 1), j(n)], wall, area, n * s, 1.0))
    polys.sort(key=lambda p: sum(x for x, _ in p) / len(p))
    return polys


def build(scene: Scene) -> tuple[Topology, Mesh]:
    f = scene.foam
    return build_polygons(scene, staircase_polygons(f.bubbles, f.bubble_area,
                                                    scene.channel.width), "staircase")
