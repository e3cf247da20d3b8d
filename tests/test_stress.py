"""Stress matrix: hard but legal scenes with the real Evolver. Each one either reaches its
documented physical outcome or stops with a clear, specific status (never NaN, a hang or a
raw Evolver error). Outcomes, numbers and the physics limits found: docs/stability.md.

Near the critical velocity (dry: the theory's fold V_c = 4.0518 for A_b = 0.205; wet,
A_PB/A_b = 0.01, theta = 0.18: V_cw = 2.69, the midpoint of the bracket measured at these
numerics, steady at 2.625 (t = 4.0), still undecided at 2.69 (t = 6), detached at 2.75
(t = 5.06)), and extreme scenes: the paper's smallest and largest lenses at 0.95 of their
critical velocity, tiny and large borders, both ends of the contact-angle range, very fine
and very coarse segments, a long run.

All default cases run in one module fixture, two Evolver processes at a time. Cases marked
slow run with ``pytest -m slow``: the same categories to longer times, and the explicit
scheme's steady and detaching runs near the critical velocity (the default suite keeps the
explicit scheme's creep at 0.99 V_c, dry and wet, and the default protocol's steady and
detaching runs near V_c, the fast_* cases).

Regenerate the table of docs/stability.md (every case, slow ones too):
``.venv/bin/python tests/test_stress.py --out /tmp/stress --table docs/stability_table.md``.
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.optimize import brentq

from evolver_wrap import theory
from evolver_wrap.evolver import EvolverError
from evolver_wrap.run import Run, run
from evolver_wrap.scene import DEFAULT_SCENE, Scene, SceneError

#: These cases are about the explicit scheme (the paper's protocol); the default protocol's
#: own cases are the fast_* ones.
PAPER = {"numerics.preset": "paper"}
COARSE = {**PAPER, "numerics.segment_min": 0.01, "numerics.segment_max": 0.03,
          "numerics.dt": 4e-5}
WET = {"plateau_borders.area_ratio": 0.01, "plateau_borders.contact_angle": 0.18}
VC_DRY = theory.critical_velocity(0.205).velocity  # 4.0518
#: wet critical velocity at COARSE numerics (measured bracket [2.625, 2.75], see above)
VC_WET = 2.69


@dataclass(frozen=True)
class Case:
    name: str
    overrides: dict[str, Any]
    note: str
    slow: bool = False
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def scene(self) -> Scene:
        return DEFAULT_SCENE.with_overrides(self.overrides)


def _case(name: str, note: str, *parts: dict[str, Any], slow: bool = False,
          **extra: Any) -> Case:
    merged: dict[str, Any] = {}
    for p in parts:
        merged.update(p)
    return Case(name, merged, note, slow, extra)


def _v(v: float, t_max: float) -> dict[str, Any]:
    return {"drive.velocity": round(v, 4), "numerics.t_max": t_max}


CASES = [
    # ---- near and above the critical velocity
    _case("dry_0.95Vc", "steady; height vs theory", COARSE, _v(0.95 * VC_DRY, 4.0),
          slow=True),
    _case("dry_0.99Vc", "at the fold: slow creep, t_max", COARSE, _v(0.99 * VC_DRY, 3.0)),
    _case("dry_1.05Vc", "detached", COARSE, _v(1.05 * VC_DRY, 4.0), slow=True),
    _case("wet_0.95Vc", "steady", COARSE, WET, _v(0.95 * VC_WET, 5.0), slow=True),
    _case("wet_0.99Vc", "at the fold: slow creep, t_max", COARSE, WET, _v(0.99 * VC_WET, 2.0)),
    _case("wet_1.05Vc", "detached: bulk border meets the downstream wall border", COARSE, WET,
          _v(1.05 * VC_WET, 6.0), slow=True),
    # ---- extreme but legal scenes
    _case("small_lens_0.95Vc", "A_b 0.074 (paper's smallest), steady", COARSE,
          {"lens.area": 0.074}, _v(0.95 * theory.critical_velocity(0.074).velocity, 4.0),
          slow=True),
    _case("large_lens_0.95Vc", "A_b 0.295 (paper's largest), steady", COARSE,
          {"lens.area": 0.295}, _v(0.95 * theory.critical_velocity(0.295).velocity, 4.0),
          slow=True),
    _case("tiny_borders", "A_PB/A_b 0.001 (segments <= r pi/6 = 0.0187)", WET,
          {"plateau_borders.area_ratio": 0.001, **PAPER, "numerics.segment_min": 0.006,
           "numerics.segment_max": 0.018, "numerics.dt": 1.6e-5}, _v(2.0, 0.3)),
    _case("large_borders", "A_PB/A_b 0.04 (largest that fits: 0.042)", COARSE, WET,
          {"plateau_borders.area_ratio": 0.04}, _v(2.0, 0.5)),
    _case("theta_max", "contact angle 1.0 (top of the range)", COARSE, WET,
          {"plateau_borders.contact_angle": 1.0}, _v(2.0, 0.5)),
    _case("theta_min", "contact angle 0.1 (bottom of the range)", COARSE, WET,
          {"plateau_borders.contact_angle": 0.1}, _v(2.0, 0.1)),
    _case("theta_below_range", "contact angle 0.05: refused (both schemes fail there)",
          COARSE, WET, {"plateau_borders.contact_angle": 0.05}, _v(2.0, 0.1)),
    _case("fine_segments", "segments 0.0025-0.0075, dt 3e-6",
          {**PAPER, "numerics.segment_min": 0.0025, "numerics.segment_max": 0.0075,
           "numerics.dt": 3e-6},
          _v(2.0, 0.015)),
    _case("coarse_segments", "segments 0.04-0.12 (~5 per lens film), dt 6e-4",
          {**PAPER, "numerics.segment_min": 0.04, "numerics.segment_max": 0.12,
           "numerics.dt": 6e-4},
          _v(2.0, 5.0)),
    _case("long_t10", "t = 10, segments 0.02-0.06, dt 1.6e-4 (steady rule off)",
          {**PAPER, "numerics.segment_min": 0.02, "numerics.segment_max": 0.06,
           "numerics.dt": 1.6e-4, "numerics.steady_tol": 1e-9}, _v(2.0, 10.0)),
    # ---- slow: the same categories, longer
    _case("dry_0.99Vc_long", "at the fold, to t = 8", COARSE, _v(0.99 * VC_DRY, 8.0),
          slow=True),
    _case("wet_0.99Vc_long", "at the fold, to t = 6", COARSE, WET, _v(0.99 * VC_WET, 6.0),
          slow=True),
    _case("long_t10_coarse", "t = 10 at COARSE numerics (steady rule off)", COARSE,
          {"numerics.steady_tol": 1e-9}, _v(2.0, 10.0), slow=True),
    _case("long_t10_wet", "wet, t = 10 at COARSE numerics (steady rule off)", COARSE, WET,
          {"numerics.steady_tol": 1e-9}, _v(2.0, 10.0), slow=True),
    # the default protocol (fast: implicit step, graded mesh) near and above critical
    _case("fast_dry_0.95Vc", "default numerics: steady; height vs theory", _v(0.95 * VC_DRY, 6.0)),
    _case("fast_dry_1.05Vc", "default numerics: detached", _v(1.05 * VC_DRY, 5.0)),
    _case("fast_wet_2.3", "default numerics: steady below the wet V_c", WET, _v(2.3, 5.0)),
    _case("fast_wet_3.0", "default numerics: detached above the wet V_c", WET, _v(3.0, 5.0)),
]
BY_NAME = {c.name: c for c in CASES}


def run_case(case: Case, root: Path) -> dict[str, Any]:
    """Run one case; the summary (or the refusal / exception) as a dict."""
    out = root / case.name
    try:
        r = run(case.scene, out, overwrite=True, progress=False)
    except SceneError as exc:
        return {"status": "refused", "reason": str(exc)}
    except EvolverError as exc:
        s = dict(Run(out).summary)
        s["exception"] = type(exc).__name__
        s["run"] = Run(out)
        return s
    s = dict(r.summary)
    s["run"] = r
    return s


def run_cases(cases: list[Case], root: Path, workers: int = 2) -> dict[str, dict[str, Any]]:
    """Longest first, two Evolver processes at a time."""
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = {c.name: pool.submit(run_case, c, root)
                   for c in sorted(cases, key=_cost, reverse=True)}
        return {c.name: futures[c.name].result() for c in cases}


def _cost(case: Case) -> float:
    """Rough CPU cost: steps times points (about 1/segment_min), wet lenses twice."""
    try:
        n = case.scene.numerics
    except SceneError:
        return 0.0  # refused before running: costs nothing
    return n.t_max / n.dt / n.segment_min * (2.0 if case.scene.wet else 1.0)


def theory_velocity_at_height(area: float, height: float) -> float:
    """The V_d at which the dry theory's steady lens has this height (stable branch)."""
    vc = theory.critical_velocity(area).velocity

    def f(v: float) -> float:
        return theory.steady_lens(area, v).height - height

    return float(brentq(f, 0.05 * vc, 0.999 * vc, xtol=1e-6))


def _slope(ts, t0: float, t1: float, col: str = "height") -> float:
    w = ts[(ts["t"] >= t0) & (ts["t"] <= t1)]
    return float(np.polyfit(w["t"], w[col], 1)[0])


def _border_dev(ts) -> dict[str, tuple[float, float, float]]:
    """Per border: (95th percentile, max, final) of |A/A0 - 1|."""
    out = {}
    for c in [c for c in ts.columns if c.startswith("border_area_")]:
        dev = np.abs(ts[c].to_numpy() / ts[c].iloc[0] - 1)
        out[c] = (float(np.percentile(dev, 95)), float(dev.max()), float(dev[-1]))
    return out


# ------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def matrix(tmp_path_factory) -> dict[str, dict[str, Any]]:
    cases = [c for c in CASES if not c.slow]
    return run_cases(cases, tmp_path_factory.mktemp("stress"))


@pytest.fixture(scope="module")
def slow_matrix(request, tmp_path_factory) -> dict[str, dict[str, Any]]:
    if "slow" not in (request.config.option.markexpr or ""):
        pytest.skip("slow stress cases: run with -m slow")
    cases = [c for c in CASES if c.slow]
    return run_cases(cases, tmp_path_factory.mktemp("stress_slow"))


def _common(s: dict[str, Any]) -> None:
    """Every case: a clean status, finite values, the lens area kept."""
    assert s["status"] in ("steady", "detached", "t_max"), s
    for key in ("height", "phi", "drive_pressure"):
        assert s[key] is not None and math.isfinite(s[key]), (key, s)
    assert abs(s["lens_area_drift"]) < 1e-4, s


# ------------------------------------------------------------------ near critical


@pytest.mark.evolver
@pytest.mark.slow
def test_dry_below_critical_is_steady_at_the_theory_height(slow_matrix):
    s = slow_matrix["dry_0.95Vc"]
    _common(s)
    assert s["status"] == "steady" and s["t_end"] < 4.0, s
    # compare in velocity (near the fold dh/dV is steep): the theory's V at the simulated
    # steady height is within 2 % of V_d (measured -1.5 % at these numerics)
    v_star = theory_velocity_at_height(0.205, s["height"])
    assert abs(v_star / s["velocity"] - 1) < 0.02, (v_star, s)
    assert "t_detached" not in s


@pytest.mark.evolver
def test_dry_at_the_fold_creeps_without_detaching(matrix):
    s = matrix["dry_0.99Vc"]
    _common(s)
    assert s["status"] == "t_max", s  # neither steady nor detached by t = 3
    fold = theory.critical_velocity(0.205)
    h99 = theory.steady_lens(0.205, s["velocity"]).height
    # still above the fold height, below the static lens; relaxation slows down
    assert 0.9 * fold.height < s["height"] < 1.1 * h99, (s["height"], fold.height, h99)
    ts = s["run"].timeseries
    early, late = _slope(ts, 0.5, 1.0), _slope(ts, 2.5, 3.0)
    assert early < late < 0 and abs(late) < 0.3 * abs(early), (early, late)


@pytest.mark.evolver
@pytest.mark.slow
def test_dry_above_critical_detaches_with_the_time_recorded(slow_matrix):
    s = slow_matrix["dry_1.05Vc"]
    _common(s)
    assert s["status"] == "detached", s
    assert 1.5 < s["t_detached"] < 3.5 and s["t_detached"] == s["t_end"], s  # measured 2.485
    assert s["detach_test"] == "leading_film_vanished"
    assert s["leading_film_length"] < 3 * 0.01  # detach_length = 3 segment_min
    assert s["height"] < 0.05  # the junction is down at the wall


@pytest.mark.slow
def test_wet_below_critical_is_steady(slow_matrix):
    # slow (about 60 CPU s); the default suite covers wet near-critical runs with 0.99 and
    # 1.05 V_cw. Measured: steady at t = 3.0, height 0.3529
    s = slow_matrix["wet_0.95Vc"]
    _common(s)
    assert s["status"] == "steady", s
    # between the steady heights measured at 2.5 (0.3655) and 2.625 (0.3313)
    assert 0.3313 < s["height"] < 0.3655, s
    assert s["border_area_drift"] < 1e-3


@pytest.mark.evolver
def test_wet_at_the_fold_creeps_without_detaching(matrix):
    s = matrix["wet_0.99Vc"]
    _common(s)
    assert s["status"] == "t_max", s
    # h(t = 2) is between the runs at 2.625 (0.3436) and 2.75 (0.3065) at t = 2
    assert 0.3065 < s["height"] < 0.3436, s
    ts = s["run"].timeseries
    early, late = _slope(ts, 0.5, 1.0), _slope(ts, 1.5, 2.0)
    assert early < late < 0 and abs(late) < 0.5 * abs(early), (early, late)
    assert s["border_area_drift"] < 1e-3


@pytest.mark.evolver
@pytest.mark.slow
def test_wet_above_critical_detaches_when_the_borders_meet(slow_matrix):
    s = slow_matrix["wet_1.05Vc"]
    _common(s)
    assert s["status"] == "detached", s
    assert 2.0 < s["t_detached"] < 4.5, s  # measured 3.25 at V_d = 2.82
    assert s["detach_test"] in ("leading_film_vanished", "borders_touch")
    assert s["detach_gap"] < 3 * 0.01
    assert s["border_area_drift"] < 1e-3
    # the bulk border is down by the downstream wall border, not at the wall itself
    assert s["height"] > 0.05, s


@pytest.mark.evolver
def test_default_protocol_near_and_above_critical(matrix):
    # measured: steady at t = 2.8 with the theory's V at the simulated height 0.42 % below
    # V_d (the coarse explicit runs above: 1.5 %); detached at t = 2.80
    s = matrix["fast_dry_0.95Vc"]
    _common(s)
    assert s["status"] == "steady", s
    v_star = theory_velocity_at_height(0.205, s["height"])
    assert abs(v_star / s["velocity"] - 1) < 0.01, (v_star, s)
    s = matrix["fast_dry_1.05Vc"]
    _common(s)
    assert s["status"] == "detached" and 1.5 < s["t_detached"] < 4.0, s
    assert s["detach_test"] == "leading_film_vanished"
    # wet: steady at 2.3 (t = 2.4), detached at 3.0 (t = 1.92)
    s = matrix["fast_wet_2.3"]
    _common(s)
    assert s["status"] == "steady" and s["border_area_drift"] < 1e-3, s
    s = matrix["fast_wet_3.0"]
    _common(s)
    assert s["status"] == "detached" and 1.0 < s["t_detached"] < 3.0, s
    assert s["detach_test"] in ("leading_film_vanished", "borders_touch")
    assert s["height"] > 0.05, s


# ------------------------------------------------------------------ extremes


@pytest.mark.evolver
@pytest.mark.slow
@pytest.mark.parametrize("name,area", [("small_lens_0.95Vc", 0.074),
                                       ("large_lens_0.95Vc", 0.295)])
def test_smallest_and_largest_lens_are_steady_near_their_critical_velocity(slow_matrix, name,
                                                                           area):
    s = slow_matrix[name]
    _common(s)
    assert s["status"] == "steady", s
    v_star = theory_velocity_at_height(area, s["height"])
    assert abs(v_star / s["velocity"] - 1) < 0.03, (v_star, s)


@pytest.mark.evolver
@pytest.mark.parametrize("name", ["tiny_borders", "large_borders", "theta_max", "theta_min"])
def test_extreme_borders_and_contact_angles_run_and_keep_their_areas(matrix, name):
    s = matrix[name]
    _common(s)
    assert s["status"] == "t_max", s
    dev = _border_dev(s["run"].timeseries)
    for col, (p95, mx, final) in dev.items():
        # single samples after a remesh may be off by one step's sweep (relatively more for
        # tiny borders); no drift and no lasting error
        assert p95 < 1e-2 and mx < 0.05 and final < 2e-3, (col, dev[col])
    ts = s["run"].timeseries
    assert ts["height"].iloc[-1] < ts["height"].iloc[0]  # the lens is driven and deforms


def test_largest_allowed_border_range_end_is_refused_before_running():
    # 0.05 is the top of the area_ratio range, but borders of that size never fit under a
    # lens: r/h = sqrt(5.07 A_PB/A_b) must stay below 0.8/sqrt(3), i.e. A_PB/A_b < 0.042
    for area in (0.074, 0.205, 0.295):
        with pytest.raises(SceneError, match=r"plateau_borders\.area_ratio.*fit"):
            DEFAULT_SCENE.with_overrides({**WET, "lens.area": area,
                                          "plateau_borders.area_ratio": 0.05})


def test_contact_angle_below_the_range_is_refused_before_running(tmp_path):
    # theta = 0.05 (the old bottom of the range): the explicit scheme wobbled the lens area by
    # 1e-4 at dt 1e-5, failed its area guard at 5e-6 and mesh_oscillation at 2e-5 and 4e-5;
    # the default protocol failed mesh_oscillation at t = 0.008. Now refused, naming the range
    # (before Evolver starts: this test needs no binary)
    s = run_case(BY_NAME["theta_below_range"], tmp_path)
    assert s["status"] == "refused", s
    assert "plateau_borders.contact_angle" in s["reason"] and "[0.1, 1.0]" in s["reason"]


@pytest.mark.evolver
def test_fine_segments_stay_in_range_and_conserve_area(matrix):
    s = matrix["fine_segments"]
    _common(s)
    assert s["status"] == "t_max"
    ts = s["run"].timeseries
    assert ts["seg_max_now"].max() <= 0.0075 * 1.0001
    assert ts["seg_min_now"].min() >= 0.0025 * 0.5  # a corner segment may sit below min
    assert abs(s["lens_area_drift"]) < 1e-5 and s["n_vertices"] > 300


@pytest.mark.evolver
def test_coarse_segments_hold_the_theory_height_but_stay_too_noisy_for_the_steady_rule(matrix):
    s = matrix["coarse_segments"]
    _common(s)
    # remeshing noise with ~5 segments per lens film moves the window means by 0.2-1 %,
    # more than steady_tol = 2e-3: the run ends t_max, near the theory's height
    assert s["status"] == "t_max", s
    ts = s["run"].timeseries
    last = ts[ts["t"] > 4.0]
    h_theory = theory.steady_lens(0.205, 2.0).height
    assert abs(last["height"].mean() / h_theory - 1) < 0.03, (last["height"].mean(), h_theory)
    assert last["height"].std() < 0.01 * h_theory
    assert ts["n_vertices"].max() < 40


@pytest.mark.evolver
def test_long_run_has_no_drift_and_no_vertex_growth(matrix):
    s = matrix["long_t10"]
    _common(s)
    assert s["status"] == "t_max" and s["t_end"] == pytest.approx(10.0, abs=1e-3), s
    assert abs(s["lens_area_drift"]) < 1e-5 and abs(s["drive_rate_error"]) < 1e-3
    ts = s["run"].timeseries
    mid = ts[(ts["t"] > 2) & (ts["t"] < 5)]
    late = ts[ts["t"] > 7]
    assert late["n_vertices"].max() <= 1.15 * mid["n_vertices"].mean()
    assert abs(late["height"].mean() / mid["height"].mean() - 1) < 0.01
    assert abs(_slope(ts, 5.0, 10.0)) < 1e-3  # steady: no creep of the height


# ------------------------------------------------------------------ slow


@pytest.mark.slow
def test_slow_fold_runs_still_do_not_detach(slow_matrix):
    for name in ("dry_0.99Vc_long", "wet_0.99Vc_long"):
        s = slow_matrix[name]
        _common(s)
        assert s["status"] in ("t_max", "steady"), s


@pytest.mark.slow
@pytest.mark.parametrize("name", ["long_t10_coarse", "long_t10_wet"])
def test_slow_long_runs_have_no_drift_and_no_vertex_growth(slow_matrix, name):
    s = slow_matrix[name]
    _common(s)
    assert s["status"] == "t_max" and abs(s["lens_area_drift"]) < 1e-5, s
    ts = s["run"].timeseries
    mid, late = ts[(ts["t"] > 2) & (ts["t"] < 5)], ts[ts["t"] > 7]
    assert late["n_vertices"].max() <= 1.15 * mid["n_vertices"].mean()
    if "border_area_drift" in s:
        assert s["border_area_drift"] < 1e-4


# ------------------------------------------------------------------ the table


def table(results: dict[str, dict[str, Any]]) -> str:
    """Markdown table of docs/stability.md."""
    rows = ["| case | numerics | outcome | t_end | t_detached | lens area drift "
            "| border drift | height | notes |", "|" + "---|" * 9]
    for name, s in results.items():
        c = BY_NAME[name]
        n = c.scene.numerics
        num = f"seg {n.segment_min:g}-{n.segment_max:g}, dt {n.dt:g}"
        status = s["status"] + (f" ({s['reason']})" if s["status"] in ("failed", "refused")
                                else "")
        rows.append("| {} | {} | {} | {} | {} | {} | {} | {} | {} |".format(
            name, num, status, _fmt(s.get("t_end")), _fmt(s.get("t_detached")),
            _fmt(s.get("lens_area_drift"), "%.1e"), _fmt(s.get("border_area_drift"), "%.1e"),
            _fmt(s.get("height"), "%.4f"), c.note))
    return "\n".join(rows) + "\n"


def _fmt(v: Any, spec: str = "%g") -> str:
    return "—" if v is None else spec % v


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True, help="where the runs go")
    p.add_argument("--table", type=Path, default=None, help="write the markdown table here")
    p.add_argument("--only", nargs="*", default=None, help="case names")
    args = p.parse_args()
    cases = [c for c in CASES if args.only is None or c.name in args.only]
    results = run_cases(cases, args.out)
    text = table(results)
    print(text)
    if args.table:
        args.table.write_text(text)


if __name__ == "__main__":
    main()
