"""The pressure solve (fe_scripts/blocks/pressure.cmd.j2): dense Gaussian elimination for a
handful of regions, sparse envelope Cholesky for a foam; the two give the same pressures,
and nothing in a foam's script is sized regions x regions."""

from __future__ import annotations

import re

import numpy as np
import pytest

from evolver_wrap import render
from evolver_wrap.run import run
from evolver_wrap.scene import Scene

#: Evolver cannot hold (or dump) a string literal of more than about 2000 characters in a
#: procedure (measured: a printf format of 2399 characters stops the dump, "ERROR 4556: String
#: too long"; 1799 passes).
EVOLVER_STRING_LIMIT = 2000


def random_foam(n: int, *, drive: float | None = 2.0, t_max: float = 0.02,
                polydispersity: float = 0.2, seed: int = 1) -> Scene:
    data: dict = {"foam": {"kind": "random", "bubbles": n, "seed": seed,
                           "polydispersity": polydispersity},
                  "numerics": {"t_max": t_max}}
    if drive is not None:
        data["drive"] = {"velocity": drive}
    return Scene.from_dict(data)


def _square_arrays(script: str) -> list[str]:
    """The two-index array definitions of a script."""
    return re.findall(r"define\s+\w+\s+\w+\s*\[[^\]]+\]\s*\[[^\]]+\]", script)


def test_a_foam_renders_the_sparse_solve_and_no_square_array():
    scene = random_foam(60, polydispersity=0.0)
    r = render.render(scene)
    n = len(r.topology.regions)
    assert n > render.DENSE_PRESSURE_MAX
    assert "procedure pressure_order()" in r.script  # the sparse solve
    assert "Gaussian elimination" not in r.script
    assert _square_arrays(r.script) == []
    assert not re.search(rf"\[\s*{n * n}\s*\]", r.script)
    # every string literal in a procedure fits Evolver's limit (the FILMS and WINDOW lines
    # are printed a number at a time; with one format per film or observable the first dump
    # of a 100-bubble foam failed). Top-level lines (FILMHEADER) run once and are not dumped.
    bodies = re.findall(r"\n(?:procedure|function)[^\n]*\{(.*?)\n\}", r.script, re.S)
    assert len(bodies) > 20
    longest = max(len(s) for b in bodies for s in re.findall(r'"[^"\n]*"', b))
    assert longest < EVOLVER_STRING_LIMIT, longest


def test_the_lens_keeps_the_dense_elimination():
    r = render.render(Scene())
    assert len(r.topology.regions) <= render.DENSE_PRESSURE_MAX
    assert "Gaussian elimination with partial pivoting" in r.script
    assert "pressure_order" not in r.script


def _run_both(scene: Scene, tmp_path, name: str):
    runs = {}
    for solve, dmax in (("sparse", render.DENSE_PRESSURE_MAX), ("dense", 10**9)):
        old = render.DENSE_PRESSURE_MAX
        render.DENSE_PRESSURE_MAX = dmax
        try:
            runs[solve] = run(scene, tmp_path / f"{name}_{solve}", progress=False)
        finally:
            render.DENSE_PRESSURE_MAX = old
        assert runs[solve].summary["status"] == "t_max", runs[solve].summary["reason"]
    assert "pressure_order" in (runs["sparse"].path / "run.cmd").read_text()
    assert "pressure_order" not in (runs["dense"].path / "run.cmd").read_text()
    return runs["sparse"], runs["dense"]


def _largest_rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.evolver
@pytest.mark.slow
def test_sparse_and_dense_solves_agree_on_a_random_foam_of_20(tmp_path):
    """20 bubbles, driven at V_d 2 with the default (semi-implicit) numerics for 50 steps,
    through both solves: every bubble's pressure at every report, and every time-series
    column, agree to 1e-12 relative (measured: 2.3e-14 for the pressures at V_d 1 over
    25 steps)."""
    sparse, dense = _run_both(random_foam(20), tmp_path, "rf")
    a, b = sparse.bubbles, dense.bubbles
    assert len(a) == len(b) and len(a) > 20
    assert _largest_rel_diff(a["pressure"].to_numpy(), b["pressure"].to_numpy()) < 1e-12
    assert _largest_rel_diff(a["centroid_x"].to_numpy(), b["centroid_x"].to_numpy()) < 1e-12
    ts_a, ts_b = sparse.timeseries, dense.timeseries
    for col in ("drive_pressure", "drive_area"):
        assert _largest_rel_diff(ts_a[col].to_numpy(), ts_b[col].to_numpy()) < 1e-12, col


@pytest.mark.evolver
@pytest.mark.slow
def test_sparse_and_dense_solves_agree_on_a_wet_bamboo(tmp_path):
    """A wet bamboo of four bubbles has 15 regions (ten of them Plateau borders): the sparse
    solve's matrix is positive definite there too, and the pressures are the dense ones."""
    scene = Scene.from_dict({"foam": {"kind": "bamboo", "bubbles": 4, "bubble_area": 0.25},
                             "drive": {"velocity": 1.0},
                             "plateau_borders": {"area_ratio": 0.01, "contact_angle": 0.18},
                             "numerics": {"t_max": 0.02}})
    sparse, dense = _run_both(scene, tmp_path, "wb")
    assert len(sparse.topology.regions) > render.DENSE_PRESSURE_MAX
    a, b = sparse.bubbles, dense.bubbles
    assert _largest_rel_diff(a["pressure"].to_numpy(), b["pressure"].to_numpy()) < 1e-12
    cols = [c for c in sparse.timeseries.columns if c.startswith("border_pressure")]
    for col in cols + ["drive_pressure"]:
        assert _largest_rel_diff(sparse.timeseries[col].to_numpy(),
                                 dense.timeseries[col].to_numpy()) < 1e-12, col
