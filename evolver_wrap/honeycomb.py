"""The dry hexagonal foam under quasi-static simple shear, exactly (Princen 1983).

All bubbles of a honeycomb have the same area and the same pressure, so under a homogeneous
strain its films stay straight and its junctions at 120 degrees (Princen, J. Colloid
Interface Sci. 91:160, 1983, for the 2D hexagonal model). One bubble fills a primitive
cell of the lattice; its three films join a junction A to three images of the other
junction, at A + r + t_k with t_k in {0, -a1, a2 - a1} (a1, a2 the lattice vectors, sheared
affinely). The equilibrium r minimises the films' length |r + t_0| + |r + t_1| + |r + t_2|:
the Fermat-Torricelli point of the triangle t_0 t_1 t_2, whose total distance E obeys
E^2 = (a^2 + b^2 + c^2) / 2 + 2 sqrt(3) S (a, b, c its sides, S its area, kept by the
shear). So the energy per bubble is E(strain) in closed form, the shear stress is
(1/A) dE/d(strain), and the first T1 comes where an angle of the triangle reaches 120
degrees: the film opposite shrinks to nothing there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .builders.periodic import hexagon_side


@dataclass(frozen=True)
class HoneycombState:
    strain: float
    energy: float  #: film length per bubble
    stress_xy: float  #: (1/A) dE/d(strain)
    films: tuple[float, float, float]  #: the three films' lengths


def _triangle(bubble_area: float, strain: float, orientation: float) -> np.ndarray:
    """The points t_0, t_1, t_2 (rows) of the sheared lattice."""
    side = hexagon_side(bubble_area)
    a1 = np.array([math.sqrt(3.0) * side, 0.0])
    a2 = np.array([math.sqrt(3.0) / 2 * side, 1.5 * side])
    th = math.radians(orientation)
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    shear = np.array([[1.0, strain], [0.0, 1.0]])
    m = shear @ rot
    return np.array([np.zeros(2), -(m @ a1), m @ (a2 - a1)])


def state(bubble_area: float, strain: float, orientation: float = 0.0) -> HoneycombState:
    """The relaxed honeycomb at ``strain`` (before its first T1), and its stress."""
    def energy(eps: float) -> float:
        t = _triangle(bubble_area, eps, orientation)
        a, b, c = (float(np.linalg.norm(t[i] - t[j])) for i, j in ((1, 2), (0, 2), (0, 1)))
        u, w = t[1] - t[0], t[2] - t[0]
        s = 0.5 * abs(float(u[0] * w[1] - u[1] * w[0]))
        return math.sqrt((a * a + b * b + c * c) / 2 + 2 * math.sqrt(3.0) * s)

    h = 1e-6
    stress = (energy(strain + h) - energy(strain - h)) / (2 * h) / bubble_area
    return HoneycombState(strain, energy(strain), stress, film_lengths(bubble_area, strain,
                                                                      orientation))


def film_lengths(bubble_area: float, strain: float, orientation: float = 0.0
                 ) -> tuple[float, float, float]:
    """The three films' lengths: distances from the Fermat point to the triangle's corners
    (Weiszfeld's iteration from the centroid; 0 for a film that has shrunk away)."""
    t = _triangle(bubble_area, strain, orientation)
    x = t.mean(axis=0)
    for _ in range(2000):
        d = np.linalg.norm(t - x, axis=1)
        if d.min() < 1e-14:
            break
        x_new = (t / d[:, None]).sum(axis=0) / (1 / d).sum()
        if np.linalg.norm(x_new - x) < 1e-15:
            x = x_new
            break
        x = x_new
    d = np.linalg.norm(t - x, axis=1)
    return (float(d[0]), float(d[1]), float(d[2]))


def first_t1_strain(bubble_area: float, orientation: float = 0.0, sign: float = 1.0) -> float:
    """The strain (of the sign given) at which an angle of the triangle reaches 120 degrees:
    the honeycomb's first T1 under quasi-static simple shear."""
    def worst(eps: float) -> float:
        t = _triangle(bubble_area, eps, orientation)
        out = 0.0
        for i in range(3):
            u, w = t[(i + 1) % 3] - t[i], t[(i + 2) % 3] - t[i]
            out = max(out, math.acos(np.clip(u @ w / np.linalg.norm(u) / np.linalg.norm(w),
                                             -1, 1)))
        return out - 2 * math.pi / 3

    lo, hi = 0.0, sign * 0.05
    while worst(hi) < 0:
        lo, hi = hi, hi + sign * 0.05
        if abs(hi) > 10:
            raise ValueError("no T1 below strain 10")
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if worst(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)
