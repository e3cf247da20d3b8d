"""The implicit block's walk along each film (implicit.cmd): a chain it cannot hold stops
the run cleanly, naming the film, instead of on Evolver's array bound (issue 13: the
staircase at a quarter of the default mesh once stopped with "Array index 20001 of ord_v
exceeds 20000" with 2068 vertices; on the current code that run goes to t_max, see
docs/t1.md)."""

from __future__ import annotations

import pytest

from evolver_wrap import render
from evolver_wrap.evolver import SimulationFailed
from evolver_wrap.run import run
from evolver_wrap.scene import Scene


@pytest.mark.evolver
def test_a_film_walk_longer_than_the_point_arrays_stops_the_run_naming_the_film(
        tmp_path, monkeypatch):
    monkeypatch.setattr(render, "IMPLICIT_MAX_POINTS", 4)  # every film has more points
    scene = Scene.from_dict({"drive": {"velocity": 1.0},
                             "numerics": {"method": "implicit", "t_max": 0.002}})
    with pytest.raises(SimulationFailed, match=r"implicit_film_walk_film_\d+"):
        run(scene, tmp_path / "lens", progress=False)
