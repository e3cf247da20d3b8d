"""The bamboo foam: n bubbles in a row, each spanning the channel (n + 1 straight films).

Bubble k occupies x in [(k - 1) w, k w] with w = A / H; its films are vertical and meet
both walls at 90 degrees, so the static foam is already in equilibrium (all pressures
equal). Driven at V_d, each straight film carries Delta P = lambda V_d, so the driving
pressure is (n + 1) V_d exactly.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..geometry import Mesh
from ..topology import Topology
from .foam import build_polygons

if TYPE_CHECKING:
    from ..scene import Scene


def bamboo_polygons(n: int, area: float, width: float) -> list[list[tuple[float, float]]]:
    """The n rectangles of a bamboo foam of bubble area ``area`` (upstream first)."""
    w = area / width
    return [[((k - 1) * w, 0.0), (k * w, 0.0), (k * w, width), ((k - 1) * w, width)]
            for k in range(1, n + 1)]


def build(scene: Scene) -> tuple[Topology, Mesh]:
    f = scene.foam
    return build_polygons(scene, bamboo_polygons(f.bubbles, f.bubble_area,
                                                 scene.channel.width), "bamboo")
