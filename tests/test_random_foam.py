"""Random foams (``[foam] kind = "random"``): a seeded, reproducible Voronoi-type start
filling the channel, relaxed to equilibrium by Evolver's minimisation."""

from __future__ import annotations

import numpy as np
import pytest

from evolver_wrap.analysis import corner_angles
from evolver_wrap.builders import build, random_foam
from evolver_wrap.builders.random_foam import (
    SHORTEST_FILM_SEGMENTS,
    random_cells,
    remove_short_films,
    start_defects,
)
from evolver_wrap.run import run
from evolver_wrap.scene import Scene, SceneError


def random_scene(**kw) -> Scene:
    return Scene.from_dict({"foam": {"kind": "random", **kw}})


def test_same_seed_same_foam_and_another_seed_another():
    a = random_cells(15, 1.5, 1.0, seed=7, polydispersity=0.2)
    b = random_cells(15, 1.5, 1.0, seed=7, polydispersity=0.2)
    c = random_cells(15, 1.5, 1.0, seed=8, polydispersity=0.2)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(x.shape == y.shape and np.allclose(x, y) for x, y in zip(a, c, strict=True))


def test_the_foam_fills_the_channel_with_no_short_film():
    scene = random_scene(bubbles=30, seed=3, polydispersity=0.25, length=3.0)
    topo, m = build(scene)
    assert len(topo.bubbles) == 30
    areas = np.array([b.area for b in topo.bubbles])
    assert abs(areas.sum() - 3.0) < 1e-9  # the rectangle 0 <= x <= 3, 0 <= y <= 1
    assert 0.1 < areas.std() / areas.mean() < 0.4  # polydisperse
    xs = [m.xy(v["id"])[0] for v in m.vertices if v["kind"] != 3]
    assert min(xs) > -0.05 and max(xs) < 3.05
    shortest = SHORTEST_FILM_SEGMENTS * scene.numerics.segment_max
    lengths = {}
    for e in m.edges:
        if e["film"] > 0:
            lengths[e["film"]] = lengths.get(e["film"], 0.0) + float(
                np.hypot(*(np.array(m.xy(e["v2"])) - m.xy(e["v1"]))))
    assert min(lengths.values()) >= shortest * (1 - 1e-9)
    # bubbles are numbered from upstream
    assert topo.bubbles[0].number == 1


@pytest.mark.parametrize("foam, key", [
    ({"bubbles": 1}, "foam.bubbles"),
    ({"bubbles": 20, "length": 0.05}, "foam.length"),
    ({"bubbles": 20, "polydispersity": 0.8}, "foam.polydispersity"),
    ({"bubbles": 20, "seed": -3}, "foam.seed"),
    ({"bubbles": 20, "bubble_area": 0.1}, "foam.bubble_area"),
])
def test_bad_random_foams_are_refused_naming_the_key(foam, key):
    with pytest.raises(SceneError, match=key.replace(".", r"\.")):
        random_scene(**foam)
    with pytest.raises(SceneError, match=r"foam\.seed"):
        Scene.from_dict({"foam": {"kind": "bamboo", "seed": 2}})


@pytest.mark.evolver
def test_random_foam_of_twenty_relaxes_to_plateau_equilibrium(tmp_path):
    scene = random_scene(bubbles=20, seed=1, polydispersity=0.2)
    r = run(scene, tmp_path / "random", progress=False)
    s = r.summary
    assert s["status"] == "static" and s["n_bubbles"] == 20
    ang = corner_angles(r.geometry())
    assert len(ang) > 30
    assert ang["error"].abs().max() < 0.03, ang.sort_values("error")  # 120 and 90 degrees
    topo, b = r.topology, r.bubbles
    for num, area in zip(b["bubble"], b["area"], strict=True):
        assert abs(area - topo.bubble(int(num)).area) < 1e-7


def _film_segment_lengths(dump) -> np.ndarray:
    v, e = dump.vertices, dump.edges
    films = e[e["film"] > 0]
    a, b = v.loc[films["v1"]], v.loc[films["v2"]]
    return np.hypot(a["x"].to_numpy() - b["x"].to_numpy(), a["y"].to_numpy() - b["y"].to_numpy())


@pytest.mark.evolver
@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 6])
def test_random_foams_of_twenty_five_relax_in_place(tmp_path, seed):
    """Seeds 2 and 6 once had their start thrown hundreds of H away: the Newton polish
    stepped uphill (at a saddle of Hessian index 2, seed 2; through the one-sided wall
    constraints, seed 6), then blew up."""
    scene = random_scene(bubbles=25, seed=seed, polydispersity=0.2)
    r = run(scene, tmp_path / f"random_{seed}", progress=False)
    assert r.summary["status"] == "static"
    d = r.geometry()
    assert _film_segment_lengths(d).max() < scene.channel.width
    length = 0.1 * 25  # the foam fills 0 <= x <= 2.5
    assert d.vertices["x"].min() >= -1.0 - 1e-9  # the driving bubble's fixed end
    assert d.vertices["x"].max() < length + 0.5
    ang = corner_angles(d)
    assert ang["error"].abs().max() < 0.03, ang.sort_values("error")  # 120 and 90 degrees
    topo, b = r.topology, r.bubbles
    for num, area in zip(b["bubble"], b["area"], strict=True):
        assert abs(area - topo.bubble(int(num)).area) < 1e-7


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_starts_of_twenty_five_bubbles_are_sound(seed):
    scene = random_scene(bubbles=25, seed=seed, polydispersity=0.2)
    shortest = SHORTEST_FILM_SEGMENTS * scene.numerics.segment_max
    cells = random_cells(25, 2.5, 1.0, seed, 0.2)
    polys = remove_short_films([[(float(x), float(y)) for x, y in c] for c in cells],
                               2.5, 1.0, shortest)
    assert start_defects(polys, 2.5, 1.0, shortest) == []


def test_an_unsound_start_is_refused_before_evolver(monkeypatch):
    square = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    assert start_defects([square], 1.0, 1.0, 0.1) == []
    bow_tie = [(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)]
    assert any("not a simple polygon" in d for d in start_defects([bow_tie], 1.0, 1.0, 0.1))
    below = [(0.0, 0.0), (0.5, -0.01), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    assert any("outside the channel" in d for d in start_defects([below], 1.0, 1.0, 0.1))
    halves = [[(0.0, 0.0), (0.5, 0.0), (0.5, 0.5), (0.5, 0.55), (0.5, 1.0), (0.0, 1.0)],
              [(0.5, 0.0), (1.0, 0.0), (1.0, 0.5), (0.5, 0.55), (0.5, 0.5)],
              [(1.0, 0.5), (1.0, 1.0), (0.5, 1.0), (0.5, 0.55)]]
    assert any("a film of length" in d for d in start_defects(halves, 1.0, 1.0, 0.1))
    monkeypatch.setattr(random_foam, "remove_short_films", lambda *a: [bow_tie])
    # an unsound first start is mended (tests/test_seeds.py); a mended one still checked
    monkeypatch.setattr(random_foam, "mended_cells", lambda *a: [np.array(bow_tie)])
    with pytest.raises(SceneError, match=r"foam\.seed.*unfit for Evolver"):
        build(random_scene(bubbles=25, seed=1, polydispersity=0.2))
