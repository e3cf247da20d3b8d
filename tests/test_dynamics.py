"""The dry lens driven at V_d = 2 from rest to its steady state, against the dry-limit theory.

One run at the paper's protocol (dt 1e-5, segments 0.005-0.015, steady_tol 2e-3), shared by
all tests in this file (about a minute on this machine).
"""

from __future__ import annotations

import math

import numpy as np

from evolver_wrap import theory
from evolver_wrap.dump import film_polylines


def test_reaches_steady_state(steady_run):
    s = steady_run.summary
    assert s["status"] == "steady", s
    assert 0.5 < s["t_end"] < 3.0


def test_areas_conserved(steady_run):
    s = steady_run.summary
    assert abs(s["lens_area_drift"]) < 1e-3
    ts = steady_run.timeseries
    assert np.max(np.abs(ts["lens_area"] / ts["lens_area"].iloc[0] - 1)) < 1e-3
    # the driving bubble grows at V_d H = 2
    assert abs(s["drive_rate_error"]) < 2e-3


def test_steady_state_matches_dry_limit_theory(steady_run):
    s = steady_run.summary
    th = theory.steady_lens(0.205, 2.0)
    # the values computed independently for the issue
    assert abs(th.height - 0.4461) < 1e-4 and abs(th.drive_pressure - 2.584) < 1e-3
    assert abs(s["height"] / th.height - 1) < 5e-3
    assert abs(s["drive_pressure"] / th.drive_pressure - 1) < 5e-3
    assert abs(s["phi"] / th.phi - 1) < 2e-2


def test_junction_keeps_120_degrees_while_driven(steady_run):
    films = film_polylines(steady_run.geometry(), by="film")
    t_span = films[1][1] - films[1][0]
    t_down = films[3][1] - films[3][0]
    t_up = films[2][-2] - films[2][-1]
    for a, b in [(t_span, t_down), (t_down, t_up), (t_up, t_span)]:
        cosang = a @ b / np.linalg.norm(a) / np.linalg.norm(b)
        assert abs(math.degrees(math.acos(cosang)) - 120.0) < 1.0


def test_segments_stay_in_range(steady_run):
    ts = steady_run.timeseries
    n = steady_run.scene.numerics
    # lengths are checked every step; a row is written after the move, so allow the
    # motion of one step beyond the bounds
    assert ts["seg_min_now"].min() > 0.9 * n.segment_min
    assert ts["seg_max_now"].max() < 1.1 * n.segment_max


def test_run_directory_is_complete(steady_run):
    p = steady_run.path
    for name in ("scene.toml", "lens.fe", "run.cmd", "evolver.log", "timeseries.csv",
                 "summary.json", "manifest.json"):
        assert (p / name).exists(), name
    m = steady_run.manifest
    assert m["status"] == "steady" and m["scene_hash"] == steady_run.scene.hash()
    assert "Surface Evolver" in m["evolver_banner"]
    kinds = {d.name.split("_")[0] for _, d in steady_run.dumps()}
    assert {"initial", "t", "final"} <= kinds
    cols = set(steady_run.timeseries.columns)
    assert {"t", "height", "phi", "drive_pressure", "lens_area", "lens_pressure",
            "n_vertices"} <= cols
