"""The dry lens driven at V_d = 2 from rest to its steady state, against the dry-limit theory.

One run at the paper's protocol (dt 1e-5, segments 0.005-0.015, steady_tol 2e-3), shared by
all tests in this file (about a minute on this machine).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from evolver_wrap import theory
from evolver_wrap.analysis import corner_angles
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
    if steady_run.scene.numerics.preset == "fast":
        # the default: second order at the corners, no first-order time error in the steady
        # state (measured: h +0.03 %, P_d +0.007 %, phi -0.02 %)
        assert abs(s["height"] / th.height - 1) < 1e-3
        assert abs(s["drive_pressure"] / th.drive_pressure - 1) < 1e-3
        assert abs(s["phi"] / th.phi - 1) < 3e-3


def test_junction_keeps_120_degrees_while_driven(steady_run):
    films = film_polylines(steady_run.geometry(), by="film")
    t_span = films[1][1] - films[1][0]
    t_down = films[3][1] - films[3][0]
    t_up = films[2][-2] - films[2][-1]
    for a, b in [(t_span, t_down), (t_down, t_up), (t_up, t_span)]:
        cosang = a @ b / np.linalg.norm(a) / np.linalg.norm(b)
        assert abs(math.degrees(math.acos(cosang)) - 120.0) < 1.0


def test_corner_rules_hold_exactly_on_what_they_constrain(steady_run):
    """The paper's rule puts the end segments at 120 and 90 degrees; the extrapolated rule
    (the default) puts the end tangents there: segments turned back by kappa l / 2."""
    rule = steady_run.scene.numerics.corner_rule
    ang = corner_angles(steady_run.geometry(), corner_rule=rule)
    assert len(ang) == 4
    assert ang["error"].abs().max() < 1e-9, ang
    if rule == "extrapolated":  # the end segments themselves are off by O(kappa l)
        seg = corner_angles(steady_run.geometry(), corner_rule="paper")
        assert seg["error"].abs().max() > 1e-3


def test_segments_stay_in_range(steady_run):
    ts = steady_run.timeseries
    n = steady_run.scene.numerics
    # lengths are checked every step; a row is written after the move, so allow the
    # motion of one step beyond the bounds
    assert ts["seg_min_now"].min() > 0.9 * n.segment_min
    assert ts["seg_max_now"].max() < 1.1 * n.segment_max


def test_run_directory_is_complete(steady_run):
    p = steady_run.path
    for name in ("scene.toml", "foam.fe", "run.cmd", "evolver.log", "timeseries.csv",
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


def test_default_stop_rule_is_extrapolated_for_a_lens_only():
    """steady_rule "auto": a lens stops on the estimated rest (near the fold the window rule
    stops with h still relaxing, bench/near_fold.py); other foams and the paper's protocol
    keep the window rule."""
    from evolver_wrap.render import render
    from evolver_wrap.scene import DEFAULT_SCENE, Scene

    def rule(scene: Scene) -> tuple[str, bool]:
        return scene.steady_rule, "steady_rest(" in render(scene).script

    assert DEFAULT_SCENE.numerics.steady_rule == "auto"
    assert rule(DEFAULT_SCENE) == ("extrapolated", True)
    assert rule(DEFAULT_SCENE.with_overrides({"numerics.preset": "paper"})) == ("window", False)
    bamboo = Scene.from_dict({"foam": {"kind": "bamboo", "bubbles": 3, "bubble_area": 0.25},
                              "drive": {"velocity": 1.0}})
    assert rule(bamboo) == ("window", False)
    assert rule(bamboo.with_overrides({"numerics.steady_rule": "extrapolated"}))[1]
    assert not rule(DEFAULT_SCENE.with_overrides({"numerics.steady_rule": "window"}))[1]


def test_aitken_limit_of_a_geometric_approach():
    from evolver_wrap.analysis import aitken_limit

    # h_k = 0.3 + 0.01 * 0.6**k: the limit from any three consecutive terms
    h = [0.3 + 0.01 * 0.6**k for k in range(5)]
    assert aitken_limit(*h[2:5]) == pytest.approx(0.3, abs=1e-12)
    # not relaxing (r >= 1) or noise (r <= 0): the last value
    assert aitken_limit(1.0, 1.1, 1.3) == 1.3 and aitken_limit(1.0, 1.1, 1.05) == 1.05


@pytest.mark.evolver
def test_extrapolated_stop_rule_waits_near_the_fold_and_lands_on_the_long_run(tmp_path):
    """At 0.9 V_c the window rule stops with h still relaxing; the extrapolated rule stops
    when the estimated rest is below steady_tol and reports the extrapolated limit. Measured
    (fast numerics): window rule h +0.78 % at t = 2.2, extrapolated +0.509 % at t = 2.4, a
    run to t = 5 +0.508 %."""
    from evolver_wrap.run import run
    from evolver_wrap.scene import DEFAULT_SCENE

    v = round(0.9 * theory.critical_velocity(0.205).velocity, 4)
    base = DEFAULT_SCENE.with_overrides({"drive.velocity": v})
    th = theory.steady_lens(0.205, v)
    x = run(base.with_overrides({"numerics.steady_rule": "extrapolated"}), tmp_path / "x",
            progress=False).summary
    w = run(base.with_overrides({"numerics.steady_rule": "window"}), tmp_path / "w",
            progress=False).summary
    long = run(base.with_overrides({"numerics.steady_tol": 1e-12, "numerics.t_max": 4.4}),
               tmp_path / "long", progress=False).timeseries
    h_long = long[long["t"] >= 3.4]["height"].mean()
    assert x["status"] == w["status"] == "steady"
    assert x["t_end"] >= w["t_end"]
    # the extrapolated value is the long run's; the window rule's is not
    assert abs(x["height"] / h_long - 1) < 5e-4, (x["height"], h_long)
    assert abs(w["height"] / h_long - 1) > 1.5e-3, (w["height"], h_long)
    assert abs(x["height_window"] / h_long - 1) > abs(x["height"] / h_long - 1)
    # and against the theory: +0.51 % (the remaining first-order error, see validate)
    assert abs(x["height"] / th.height - 1) < abs(w["height"] / th.height - 1)
