"""Exact answers for the example models (examples/models/, docs/models.md): the catenoid
between two coaxial rings and the sphere of a given volume. Lengths in the datafiles' units.
"""

from __future__ import annotations

import math

from scipy.optimize import brentq

#: The largest half-separation over ring radius with a catenoid: x* tanh(x*) = 1 gives
#: h/R = 1 / sinh(x*) = 0.6627434...
CATENOID_LIMIT = 0.6627434193491815


def catenoid_neck(radius: float, half_height: float) -> float:
    """The neck radius ``a`` of the stable catenoid ``r = a cosh(z/a)`` through two rings
    of ``radius`` at ``z = +-half_height``: the larger root of ``a cosh(h/a) = R``.
    Raises ValueError when ``h/R`` exceeds :data:`CATENOID_LIMIT` (no catenoid: the film
    splits into two discs)."""
    if not (radius > 0 and half_height > 0):
        raise ValueError("radius and half_height must be > 0")
    if half_height / radius > CATENOID_LIMIT:
        raise ValueError(f"h/R = {half_height / radius:g} > {CATENOID_LIMIT:.6f}: no catenoid")
    # a cosh(h/a) - R is positive at a = R and has its minimum at a = h / x*
    x_star = 1.199678640257734
    a_min = half_height / x_star
    return brentq(lambda a: a * math.cosh(half_height / a) - radius, a_min, radius,
                  xtol=1e-15, rtol=1e-15)


def catenoid_area(radius: float, half_height: float) -> float:
    """Area of the stable catenoid between the rings (the film only, not the discs):
    ``2 pi a (h + (a/2) sinh(2h/a))``."""
    a = catenoid_neck(radius, half_height)
    return 2 * math.pi * a * (half_height + 0.5 * a * math.sinh(2 * half_height / a))


def sphere_area(volume: float) -> float:
    """``4 pi r^2`` of the sphere of ``volume``."""
    r = (3 * volume / (4 * math.pi)) ** (1 / 3)
    return 4 * math.pi * r * r
