"""Rendering: a scene pulls in only the effect blocks it calls for."""

from __future__ import annotations

from evolver_wrap.effects import EFFECTS, stepped
from evolver_wrap.render import effect_blocks, render
from evolver_wrap.scene import DEFAULT_SCENE, Scene

STEPPING_MARKERS = ["procedure step()", "solve_pressures", "move_films", "place_junctions",
                    "place_wall_contacts", "dt :=", "run_dynamics", "record_sweep"]


def test_static_scene_renders_no_viscous_stepping():
    r = render(Scene(drive=None))
    for marker in STEPPING_MARKERS:
        assert marker not in r.script, marker
    assert "vfilm" not in r.datafile  # no stepping work attributes either
    assert "minimise()" in r.script
    assert effect_blocks(Scene(drive=None)) == ["globals", "lens_shape", "report", "dump",
                                                "regrid", "minimise"]


def test_dynamic_scene_renders_every_stepping_block():
    r = render(DEFAULT_SCENE)
    for marker in STEPPING_MARKERS:
        assert marker in r.script, marker
    for block in (e.name for e in EFFECTS if e.needed is stepped):
        assert f"//   - {block}" in r.script


def test_dry_scene_renders_no_plateau_border_code():
    for scene in (DEFAULT_SCENE, Scene(drive=None)):
        r = render(scene)
        text = (r.script + r.datafile).lower()
        assert "plateau" not in text and "border" not in text


def test_scene_values_reach_the_script():
    s = DEFAULT_SCENE.with_overrides({"numerics.dt": 1.2e-5, "drive.velocity": 3.25})
    r = render(s)
    assert "dt := 1.2e-05" in r.script or "dt := 1.2000000000000002e-05" in r.script
    assert "drive_velocity := 3.25" in r.script


def test_only_an_implicit_scene_renders_the_implicit_solve():
    explicit = render(DEFAULT_SCENE.with_overrides({"numerics.preset": "paper"}))
    implicit = render(DEFAULT_SCENE.with_overrides({"numerics.preset": "fast"}))
    for marker in ("implicit_response", "tri_c", "nxtv", "itau"):
        assert marker not in explicit.script + explicit.datafile, marker
        assert marker in implicit.script + implicit.datafile, marker
    assert "//   - implicit" in implicit.script
    assert "implicit_theta := 0.5" in implicit.script
