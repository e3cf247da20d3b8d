"""The static dry lens from Evolver's own minimisation (paper: equilibrium before driving)."""

from __future__ import annotations

import math

import numpy as np

from evolver_wrap.dump import film_polylines
from evolver_wrap.geometry import static_height


def _unit(v):
    return v / np.linalg.norm(v)


def test_static_height_and_lens_pressure(static_run):
    s = static_run.summary
    assert s["status"] == "static"
    # exact circular arcs: A_b = 0.818914 h^2 -> h = 0.50033
    assert abs(static_height(0.205) - 0.50033) < 1e-5
    assert abs(s["height"] - 0.50033) < 3e-4
    assert abs(s["lens_pressure"] - math.sqrt(3) / (2 * s["height"])) < 1e-3
    assert abs(s["drive_pressure"]) < 1e-6  # straight spanning film: no pressure jump
    assert abs(s["lens_area"] - 0.205) < 1e-9


def test_static_angles_120_at_junction_90_at_walls(static_run):
    films = film_polylines(static_run.geometry(), by="film")
    # each film's tangent leaving the junction (film 1 and 3 start there, film 2 ends there)
    t_span = _unit(films[1][1] - films[1][0])
    t_down = _unit(films[3][1] - films[3][0])
    t_up = _unit(films[2][-2] - films[2][-1])
    for a, b in [(t_span, t_down), (t_down, t_up), (t_up, t_span)]:
        angle = math.degrees(math.acos(np.clip(a @ b, -1, 1)))
        assert abs(angle - 120.0) < 1.0, angle
    # 90 degrees at the walls: the end segments are vertical
    for seg in (films[1][-2:], films[2][:2], films[3][-2:]):
        t = _unit(seg[1] - seg[0])
        assert abs(t[0]) < math.sin(math.radians(1.0))
