"""Every seed builds where the foam fits (issue 25): a random foam whose first start is
unsound (a film too short, a polygon crossing itself, an obstacle cutting a cell) is
mended by the builder; a foam that cannot fit is refused naming the key; ``evolver-wrap
render`` writes what a run would start from."""

from __future__ import annotations

import re

import numpy as np
import pytest

from evolver_wrap import cli
from evolver_wrap.builders import build, random_foam
from evolver_wrap.builders.mending import survey
from evolver_wrap.builders.obstacle import disc_of
from evolver_wrap.render import DATAFILE, SCRIPT, TOPOLOGY_FILE, render
from evolver_wrap.run import run
from evolver_wrap.scene import Scene, SceneError

#: What a message must not hold: Python's own words for a failure.
EXCEPTION_TEXT = re.compile(r"unpack|expected \d|got \d|Traceback|Error\b|StopIteration|"
                            r"object|NoneType|index out of range|KeyError")


def issue_foam(seed: int, **foam: object) -> Scene:
    """40 bubbles, polydispersity 0.4, length 2, disc (1.4, 0.5) r 0.15: seeds 1-10 once
    built for 1, 4, 7 and 10 only."""
    return Scene.from_dict({"foam": {"kind": "random", "bubbles": 40, "length": 2.0,
                                     "polydispersity": 0.4, "seed": seed, **foam},
                            "obstacle": {"x": 1.4, "y": 0.5, "radius": 0.15}})


def _films_ok(scene: Scene) -> None:
    """The built start: no film (nor an arc on the obstacle) shorter than the builder's
    shortest, every bubble there."""
    topo, m = build(scene)
    assert len(topo.bubbles) == scene.foam.bubbles
    shortest = random_foam.SHORTEST_FILM_SEGMENTS * scene.numerics.segment_max
    lengths: dict[int, float] = {}
    for e in m.edges:
        if e["film"] > 0:
            lengths[e["film"]] = lengths.get(e["film"], 0.0) + float(
                np.hypot(*(np.array(m.xy(e["v2"])) - m.xy(e["v1"]))))
    assert min(lengths.values()) >= shortest * (1 - 1e-9)


@pytest.mark.parametrize("seed", range(1, 11))
def test_the_ten_seeds_of_the_obstacle_foam_all_build(seed):
    _films_ok(issue_foam(seed))


def test_a_mended_seed_gives_the_same_foam_every_time():
    a, b = build(issue_foam(3))[1], build(issue_foam(3))[1]
    assert [(v["x"], v["y"]) for v in a.vertices] == [(v["x"], v["y"]) for v in b.vertices]
    c = build(issue_foam(5))[1]
    assert [(v["x"], v["y"]) for v in a.vertices] != [(v["x"], v["y"]) for v in c.vertices]


def test_a_seed_that_built_first_time_keeps_its_start(monkeypatch):
    """Seed 1 builds from its first start: the mending is not called."""
    def never(*a, **k):
        raise AssertionError("mended a start that was sound")

    monkeypatch.setattr(random_foam, "mended_cells", never)
    build(issue_foam(1))


def test_a_failing_first_start_of_any_kind_is_mended(monkeypatch):
    """Whatever the first start's surgery raises, the seed is mended (no exception text
    reaches the user)."""
    for exc in (ValueError("not enough values to unpack (expected 2, got 1)"),
                StopIteration(), IndexError("list index out of range")):
        def boom(*a, _exc=exc, **k):
            raise _exc

        monkeypatch.setattr(random_foam, "remove_short_films", boom)
        _films_ok(Scene.from_dict({"foam": {"kind": "random", "bubbles": 20, "seed": 1}}))


def test_mended_cells_have_no_defect():
    scene = issue_foam(3)
    disc = disc_of(scene)
    shortest = random_foam.SHORTEST_FILM_SEGMENTS * scene.numerics.segment_max
    cells = random_foam.mended_cells(40, 2.0, 1.0, 3, 0.4, disc, shortest)
    assert len(cells) == 40
    polys = [[(float(x), float(y)) for x, y in c] for c in cells]
    assert random_foam.start_defects(polys, 2.0, 1.0, shortest) == []
    power = random_foam._power_cells(np.array([[0.5, 0.5], [1.5, 0.5]]), 2.0, 1.0)
    assert survey(power, 2.0, 1.0, shortest, None).defects == []  # two halves: sound


@pytest.mark.parametrize("change, key", [
    ({"numerics": {"segment_max": 0.06}}, r"foam\.length = 2 is too short .*allowed "
                                         r"foam\.length >= "),
    ({"obstacle": {"x": 1.4, "y": 0.5, "radius": 0.01}}, r"obstacle\.radius = 0\.01 .*"
                                                          r"allowed >= 0\.018"),
])
def test_a_foam_that_cannot_fit_is_refused_naming_the_key(change, key):
    d = issue_foam(3).to_dict()
    for section, values in change.items():
        d[section] = {**d.get(section, {}), **values}
    with pytest.raises(SceneError, match=key) as err:
        build(Scene.from_dict(d))
    assert not EXCEPTION_TEXT.search(str(err.value)), str(err.value)


def test_a_foam_the_mending_cannot_fix_is_refused_in_the_scenes_terms(monkeypatch):
    def stuck(*a, **k):
        raise random_foam.Unbuildable("short", "a film of length 0.01 < 0.036 near (1, 0.5)")

    monkeypatch.setattr(random_foam, "_first_start", lambda *a, **k: None)
    monkeypatch.setattr(random_foam, "mended_cells", stuck)
    with pytest.raises(SceneError) as err:
        build(issue_foam(3))
    msg = str(err.value)
    assert msg.startswith("foam.length:") and "foam.polydispersity in [0, 0.4)" in msg
    assert "numerics.segment_max" in msg and not EXCEPTION_TEXT.search(msg)

    def cut(*a, **k):
        raise random_foam.Unbuildable("cut", "the obstacle cuts bubble 4 in two")

    monkeypatch.setattr(random_foam, "mended_cells", cut)
    with pytest.raises(SceneError, match=r"obstacle\.radius: .*allowed in \[0\.018, 0\.45\]"):
        build(issue_foam(3))


# ------------------------------------------------------------------ evolver-wrap render
def _scene_file(tmp_path, seed: int = 3):
    path = tmp_path / "foam.toml"
    path.write_text(issue_foam(seed).to_toml())
    return path


def test_render_writes_the_three_files_without_evolver(tmp_path, capsys):
    out = tmp_path / "rendered"
    assert cli.main(["render", str(_scene_file(tmp_path)), "--out", str(out),
                     "--set", "foam.seed=5"]) == 0
    said = capsys.readouterr().out
    for name in (DATAFILE, SCRIPT, TOPOLOGY_FILE):
        assert (out / name).stat().st_size > 0
        assert f"wrote {out / name}" in said
    assert "obstacle" in (out / DATAFILE).read_text()


def test_render_refuses_a_bad_scene_as_a_run_does(tmp_path, capsys):
    scene = str(_scene_file(tmp_path))
    bad = ["--set", "obstacle.radius=0.01"]
    assert cli.main(["render", scene, "--out", str(tmp_path / "r"), *bad]) == 2
    said = capsys.readouterr().err
    assert "obstacle.radius = 0.01 is too small" in said and not EXCEPTION_TEXT.search(said)
    assert not (tmp_path / "r").exists()
    assert cli.main(["run", scene, "--out", str(tmp_path / "run"), "--no-plot", *bad]) == 2
    assert capsys.readouterr().err == said


@pytest.mark.evolver
def test_a_mended_obstacle_foam_starts_and_moves(tmp_path):
    """Seed 3 of the obstacle foam (once refused: a film of length 0.0107) relaxes to
    equilibrium and is pushed a few steps without a failure."""
    scene = issue_foam(3).with_overrides({"drive.velocity": 1.0, "numerics.t_max": 0.004})
    r = run(scene, tmp_path / "run", progress=False)
    s = r.summary
    assert s["status"] == "t_max" and s["n_bubbles"] == 40
    # the largest relative area drift per unit time, over the first 10 steps (seeds 3,
    # 6, 9 pushed to t = 0.1 measured 7e-3 to 1.1e-2, seeds 2, 5, 8 2e-5 to 1.6e-4)
    assert s["area_drift_max"] < 0.02


def test_a_wet_random_foam_is_refused_in_words_not_with_a_python_error():
    """Its borders on the driving bubble's straight side would be flat (a known limit of
    the wet builder): refused naming the section, no exception text."""
    scene = Scene.from_dict({"foam": {"kind": "random", "bubbles": 12, "seed": 3},
                             "drive": {"velocity": 2.0},
                             "plateau_borders": {"area_ratio": 0.001, "contact_angle": 0.1}})
    with pytest.raises(SceneError, match="would be flat") as exc:
        render(scene)
    assert "NaN" not in str(exc.value) and "convert" not in str(exc.value)
