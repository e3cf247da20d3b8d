"""Foams beyond the lens, on the one engine: topology, builders, scene kinds, and the
physics each kind must show (real Evolver)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from evolver_wrap.analysis import corner_angles
from evolver_wrap.builders import build
from evolver_wrap.builders.polygons import foam_graph
from evolver_wrap.dump import film_polylines
from evolver_wrap.render import effect_blocks, render
from evolver_wrap.run import run
from evolver_wrap.scene import Scene, SceneError
from evolver_wrap.topology import Topology

SCENES = Path(__file__).resolve().parent.parent / "scenes"

#: Today's lens numbers, recorded on main at 247cae8 before the topology layer existed
#: (`evolver-wrap run scenes/standard_dry.toml`, default numerics; and the static lens).
MAIN_STATIC_HEIGHT = 0.500342117557304
# (the second-order default numerics of issue 14 with the lens's extrapolated stop rule,
# measured 2026-12-17 by bench/cost_vs_commit.py: the Aitken limit of the last three windows,
# against the theory h +0.005 %, P_d +0.006 %, phi +0.022 %. With the window rule it was
# h 0.446216160175844, phi 0.351677671671163, P_d 2.58416749128519 (h -2.2e-4, phi +8.7e-4,
# P_d -5.1e-6 relative since: the window means of a run still relaxing); before issue 14:
# h 0.446036668067633, phi 0.353218577649246, P_d 2.59048480641024)
MAIN_V2 = {"height": 0.446119093191519, "phi": 0.351983629406006,
           "drive_pressure": 2.58415434125102}


def foam(kind: str, drive: float | None = None, wet: bool = False, **kw) -> Scene:
    data: dict = {"foam": {"kind": kind, **kw}}
    if drive is not None:
        data["drive"] = {"velocity": drive}
    if wet:
        data["plateau_borders"] = {"area_ratio": 0.01, "contact_angle": 0.18}
    return Scene.from_dict(data)


# ------------------------------------------------------------------ the model (no Evolver)
def test_lens_topology_names_its_parts_and_round_trips(tmp_path):
    topo, _ = build(Scene(plateau_borders=None))
    assert topo.film("spanning").id == 1 and topo.lens.leading_film == 3
    assert topo.region("lens").kind == "bubble" and topo.bubble(1).name == "lens"
    wet, _ = build(Scene.from_toml(SCENES / "standard_wet.toml"))
    assert topo.region("driving").id == 1
    assert [b.name for b in wet.borders] == ["bulk", "spanning_wall", "upstream_wall",
                                            "downstream_wall"]
    assert wet.lens.bulk_border == wet.region("bulk").id
    assert {c.kind for c in wet.corners} == {"border_corner", "apex", "wall_contact", "fixed"}
    wet.write(tmp_path / "t.json")
    assert Topology.read(tmp_path / "t.json") == wet


def test_bamboo_and_staircase_topologies():
    bam, _ = build(foam("bamboo", bubbles=4, bubble_area=0.25))
    assert [f.name for f in bam.films] == ["driving|bubble_1", "bubble_1|bubble_2",
                                          "bubble_2|bubble_3", "bubble_3|bubble_4",
                                          "bubble_4|downstream"]
    assert all(b.area == pytest.approx(0.25, abs=1e-12) for b in bam.bubbles)
    assert not [c for c in bam.corners if c.kind == "junction"]
    st, _ = build(foam("staircase", bubbles=6, bubble_area=0.25))
    assert len(st.bubbles) == 6 and len([c for c in st.corners if c.kind == "junction"]) == 6
    assert all(b.area == pytest.approx(0.25, abs=1e-12) for b in st.bubbles)
    # every junction joins three films, every wall contact one
    assert all(len(c.films) == 3 for c in st.corners if c.kind == "junction")
    assert all(len(c.films) == 1 for c in st.corners if c.kind == "wall_contact")


def test_foam_scenes_render_only_their_blocks():
    static = render(foam("bamboo", bubbles=3, bubble_area=0.3))
    assert "procedure step()" not in static.script and "dt :=" not in static.script
    dry = render(foam("staircase", drive=1.0, bubbles=4, bubble_area=0.3))
    text = (dry.script + dry.datafile).lower()
    assert "plateau" not in text and "border" not in text
    assert "check_detach" not in dry.script  # no lens: no detachment test
    assert "detach" not in effect_blocks(foam("bamboo", drive=1.0, bubbles=2,
                                              bubble_area=0.3))
    assert "detach" in effect_blocks(Scene())


@pytest.mark.parametrize("data, key", [
    ({"foam": {"kind": "froth"}}, "foam.kind"),
    ({"foam": {"kind": "bamboo", "bubbles": 0}}, "foam.bubbles"),
    ({"foam": {"kind": "staircase", "bubbles": 6, "bubble_area": 2.0}}, "foam.bubble_area"),
    ({"foam": {"kind": "polygons"}}, "foam"),
    ({"foam": {"kind": "polygons", "bubbles": [[[0, 0], [1, 0]]]}}, r"foam.bubbles\[1\]"),
    ({"foam": {"kind": "polygons", "bubbles": [[[0, 0], [1, 0], [1, 2]]]}},
     r"foam.bubbles\[1\]"),
    ({"foam": {"kind": "bamboo"}, "lens": {"area": 0.2}}, r"\[lens\]"),
])
def test_bad_foam_scenes_are_refused_naming_the_key(data, key):
    with pytest.raises(SceneError, match=key):
        Scene.from_dict(data)


def test_polygon_foams_that_cannot_be_built_are_refused_before_evolver():
    square = [[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]]
    # a bubble touching one wall only, not enclosed: the foam does not span the channel
    with pytest.raises(SceneError, match="fill the channel"):
        render(Scene.from_dict({"foam": {"kind": "polygons", "bubbles": [square]}}))
    # four bubbles meeting at one point: a fourfold vertex
    quads = [[[x, y], [x + 0.5, y], [x + 0.5, y + 0.5], [x, y + 0.5]]
             for x in (0, 0.5) for y in (0, 0.5)]
    with pytest.raises(SceneError, match="threefold"):
        render(Scene.from_dict({"foam": {"kind": "polygons", "bubbles": quads}}))


def test_staircase_polygons_give_the_films_of_a_staircase():
    from evolver_wrap.builders.staircase import staircase_polygons

    g = foam_graph(staircase_polygons(5, 0.3, 1.0), 1.0)
    assert len(g.junctions) == 5 and len(g.wall_contacts) == 7
    assert len(g.chains) == 5 + 6  # five wall films, four spine films, two end films


# ------------------------------------------------------------------ the lens, unchanged
def test_static_lens_through_the_topology_is_todays(static_run):
    s = static_run.summary
    assert abs(s["height"] - MAIN_STATIC_HEIGHT) < 1e-9
    assert abs(s["height"] - 0.50034) < 1e-5
    topo = static_run.topology
    assert topo.kind == "lens" and s["n_bubbles"] == 1
    b = static_run.bubbles
    assert list(b.columns) == ["t", "bubble", "area", "pressure", "centroid_x", "centroid_y",
                               "n_sides", "perimeter"]
    assert abs(b["pressure"].iloc[0] - s["lens_pressure"]) < 1e-12
    assert b["n_sides"].iloc[0] == 2  # the two lens films (the wall is not a side)
    span = static_run.film("spanning")  # a dump reads back by name
    assert np.ptp(span[:, 0]) < 1e-6 and abs(span[:, 1].max() - 1.0) < 1e-12


def test_driven_lens_through_the_topology_is_todays(steady_run):
    if steady_run.scene.numerics.preset != "fast":
        pytest.skip("today's numbers were recorded at the default (fast) numerics")
    s = steady_run.summary
    assert s["status"] == "steady"
    for key, value in MAIN_V2.items():
        assert abs(s[key] / value - 1) < 1e-4, (key, s[key], value)
    # the lens moves at V_d in its steady state (mean centroid velocity of the last window)
    assert abs(s["bubble_velocity"] - 2.0) < 5e-3


# ------------------------------------------------------------------ bamboo
@pytest.mark.evolver
def test_bamboo_of_four_at_vd_1_moves_rigidly_with_pd_n_plus_1(tmp_path):
    """Straight films with 90-degree wall contacts have no curvature: each moves at
    v = Delta P / lambda, so every bubble moves at V_d and P_d = (n + 1) V_d."""
    scene = foam("bamboo", drive=1.0, bubbles=4, bubble_area=0.25).with_overrides(
        {"numerics.t_max": 0.6})
    r = run(scene, tmp_path / "bamboo", progress=False)
    s = r.summary
    assert s["status"] == "steady" and s["n_bubbles"] == 4
    assert abs(s["drive_pressure"] / 5.0 - 1) < 1e-3, s["drive_pressure"]
    assert abs(s["bubble_velocity"] - 1.0) < 1e-3, s["bubble_velocity"]
    last = r.bubbles[r.bubbles["t"] == r.bubbles["t"].max()]
    for k, p in zip(last["bubble"], last["pressure"], strict=True):
        assert abs(p - (5 - k)) < 5e-3 * 5  # bubble k: the n + 1 - k films downstream
    for pts in film_polylines(r.geometry(), by="film").values():
        assert np.ptp(pts[:, 0]) < 1e-6  # straight and vertical
    assert s["area_drift_max"] < 1e-6


# ------------------------------------------------------------------ staircase
def _laplace_errors(r) -> list[float]:
    """For every film: |Delta P - gamma kappa|, kappa from a least-squares circle through
    its points (signed: positive when the film bulges to its right)."""
    topo, d = r.topology, r.geometry()
    last = r.bubbles[r.bubbles["t"] == r.bubbles["t"].max()].set_index("bubble")
    pres = {0: 0.0, topo.driving.id: float(r.timeseries["drive_pressure"].iloc[-1])}
    pres.update({b.id: float(last.loc[b.number, "pressure"]) for b in topo.bubbles})
    errs = []
    for fid, pts in film_polylines(d, by="film").items():
        f = topo.films[fid - 1]
        chord = pts[-1] - pts[0]
        off = np.abs(chord[0] * (pts[:, 1] - pts[0, 1]) - chord[1] * (pts[:, 0] - pts[0, 0]))
        if off.max() / (chord @ chord) < 1e-9:  # straight (a circle fit is singular)
            errs.append(abs(pres[f.left] - pres[f.right]))
            continue
        a = np.column_stack([pts[:, 0], pts[:, 1], np.ones(len(pts))])
        rhs = pts[:, 0] ** 2 + pts[:, 1] ** 2
        cx, cy, c = np.linalg.lstsq(a, rhs, rcond=None)[0]
        centre = np.array([cx / 2, cy / 2])
        radius = math.sqrt(c + centre @ centre)
        mid = pts[len(pts) // 2]
        # the centre on the film's left (seen along it) <-> it bulges to its right
        side = np.sign(chord[0] * (centre - mid)[1] - chord[1] * (centre - mid)[0])
        kappa = side / radius
        errs.append(abs(pres[f.left] - pres[f.right] - f.tension * kappa))
    return errs


@pytest.mark.evolver
def test_static_staircase_of_six_obeys_plateau_and_laplace(tmp_path):
    r = run(foam("staircase", bubbles=6, bubble_area=0.25), tmp_path / "st", progress=False)
    assert r.summary["status"] == "static" and r.summary["n_bubbles"] == 6
    ang = corner_angles(r.geometry())
    junctions, walls = ang[ang["kind"] == "junction"], ang[ang["kind"] == "wall"]
    assert len(junctions) == 6 and len(walls) == 8
    assert junctions["error"].abs().max() < 0.01, junctions
    assert walls["error"].abs().max() < 0.01, walls
    errs = _laplace_errors(r)
    assert len(errs) == 6 + 5 + 2 + 0 and max(errs) < 1e-3, errs
    # the finite staircase is symmetric under the half-turn about its centre
    b = r.bubbles.set_index("bubble")["pressure"]
    assert abs(b[1] - b[6]) < 1e-4 and abs(b[2] - b[5]) < 1e-4 and abs(b[3] - b[4]) < 1e-4


# ------------------------------------------------------------------ polygons
@pytest.mark.evolver
def test_polygon_foam_of_twelve_bubbles_static(tmp_path):
    scene = Scene.from_toml(SCENES / "polygons_mixed.toml")
    areas = sorted(b.area for b in build(scene)[0].bubbles)
    assert len(areas) == 12 and areas[-1] / areas[0] > 2  # of different sizes
    r = run(scene, tmp_path / "poly", progress=False)
    assert r.summary["status"] == "static" and r.summary["n_bubbles"] == 12
    ang = corner_angles(r.geometry())
    assert ang["error"].abs().max() < 0.01, ang.sort_values("error")
    assert max(_laplace_errors(r)) < 2e-3
    b = r.bubbles
    topo = r.topology
    for num, area in zip(b["bubble"], b["area"], strict=True):
        assert abs(area - topo.bubble(int(num)).area) < 1e-9


@pytest.mark.evolver
@pytest.mark.slow
def test_polygon_foam_of_twelve_bubbles_driven(tmp_path):
    scene = Scene.from_toml(SCENES / "polygons_mixed.toml").with_overrides(
        {"drive.velocity": 1.0, "numerics.t_max": 2.0})
    r = run(scene, tmp_path / "poly", progress=False)
    s = r.summary
    assert s["status"] == "steady", s["reason"]
    assert abs(s["bubble_velocity"] - 1.0) < 2e-3
    assert s["area_drift_max"] < 1e-5
    assert abs(s["drive_rate_error"]) < 1e-6


# ------------------------------------------------------------------ driven staircase
@pytest.mark.evolver
@pytest.mark.slow
def test_driven_staircase_travels_steadily(tmp_path):
    """At V_d = 1 the six-bubble staircase settles into a shape that travels at V_d (no
    film shrinks away: no T1 is needed)."""
    scene = foam("staircase", drive=1.0, bubbles=6, bubble_area=0.25).with_overrides(
        {"numerics.t_max": 2.0})
    r = run(scene, tmp_path / "st", progress=False)
    s = r.summary
    assert s["status"] == "steady", s["reason"]
    assert abs(s["bubble_velocity"] - 1.0) < 1e-3
    assert s["area_drift_max"] < 1e-5
    shortest = r.film_lengths().iloc[-1].min()
    assert shortest > 0.1  # every film keeps a finite length


def _junctions_rel(r) -> np.ndarray:
    """Junction positions of the final dump, x relative to their mean, sorted by x."""
    v = r.geometry().vertices
    j = v.loc[v["vkind"] == 1, ["x", "y"]].to_numpy(float)
    j = j[np.argsort(j[:, 0])]
    j[:, 0] -= j[:, 0].mean()
    return j


def _pressures(r) -> dict[int, float]:
    """Every region's pressure at the run's last report, by region id; the downstream gas
    (region 0) is the reference, 0, in a static run (Evolver's Lagrange multipliers are
    relative to the region that is no body) as in a driven one (the pressure solve)."""
    topo = r.topology
    last = r.bubbles[r.bubbles["t"] == r.bubbles["t"].max()].set_index("bubble")["pressure"]
    p = {0: 0.0, topo.driving.id: float(r.timeseries["drive_pressure"].iloc[-1])}
    p.update({b.id: float(last.loc[b.number]) for b in topo.bubbles})
    return p


@pytest.mark.evolver
@pytest.mark.slow
def test_quasi_static_limit_of_a_staircase_is_linear_in_vd(tmp_path):
    """As V_d -> 0 the viscous-froth staircase passes through Evolver's energy-minimised
    equilibrium at the same areas: the difference (junction positions in the foam's frame,
    bubble pressures, the pressure jump across every film between two bubbles, the driving
    pressure) falls linearly with V_d, to a limit within the discretisation.

    Measured (default numerics): intercepts -1.7e-5 (junctions), -2.4e-4 (bubble
    pressures), -2.0e-4 (film jumps), -4.6e-6 (P_d). With the first-order corner rule
    (numerics.corner_rule = "paper": the end segment, not the end tangent, at the rule's
    angle) the pressures' limit is off by 0.0141 (film jumps 0.0041, P_d 0.0010), the
    junctions by 4.7e-4: the paper rule's steady shape differs from the minimiser's by its
    O(kappa l) end angles; neither the reference nor the pressure solve (on the minimiser's
    own shape, the first step's pressures extrapolated to V_d = 0 equal the Lagrange
    multipliers within 5e-5). See docs/foams.md."""
    base = foam("staircase", bubbles=6, bubble_area=0.25)
    static = run(base, tmp_path / "static", progress=False)
    j0 = _junctions_rel(static)
    p0 = _pressures(static)
    topo = static.topology
    # the reference: the static driving bubble, which meets the downstream gas along the
    # walls only, is at the downstream gas's pressure
    assert abs(p0[topo.driving.id]) < 1e-6, p0
    ids = [b.id for b in topo.bubbles]
    inner = [f for f in topo.films if f.left in ids and f.right in ids]
    vs = [0.05, 0.1, 0.2]
    diffs: dict[str, list[float]] = {"junction position": [], "bubble pressure": [],
                                     "film pressure jump": [], "driving pressure": []}
    for v in vs:
        r = run(base.with_overrides({"drive.velocity": v, "numerics.t_max": 3.0,
                                     "numerics.steady_tol": 2e-4}),
                tmp_path / f"v{v}", progress=False)
        assert r.summary["status"] == "steady", r.summary["reason"]
        p = _pressures(r)
        diffs["junction position"].append(float(np.abs(_junctions_rel(r) - j0).max()))
        diffs["bubble pressure"].append(max(abs(p[i] - p0[i]) for i in ids))
        diffs["film pressure jump"].append(max(
            abs((p[f.left] - p[f.right]) - (p0[f.left] - p0[f.right])) for f in inner))
        diffs["driving pressure"].append(p[topo.driving.id] - p0[topo.driving.id])
    for what, d in diffs.items():
        slope, intercept = np.polyfit(vs, d, 1)
        resid = np.asarray(d) - (slope * np.asarray(vs) + intercept)
        print(f"quasi-static: {what}: V_d {vs} difference {d}: fit {slope:.4g} V_d + "
              f"{intercept:.3g}, largest residual {np.abs(resid).max():.2g}")
        # linear in V_d: the fit's residuals are a small part of the change over the range
        assert np.abs(resid).max() < 0.02 * (d[-1] - d[0]), (what, d, resid)
        assert slope > 0
        # the V_d -> 0 limit is the minimiser's equilibrium, within the discretisation
        # (the paper corner rule's 0.014 in the pressures would fail here)
        limit = 2e-4 if what == "junction position" else 1e-3
        assert abs(intercept) < limit, (what, intercept)


# ------------------------------------------------------------------ wet foams
def _wet_checks(r, contact_angle: float) -> None:
    s = r.summary
    assert s["status"] == "steady", s["reason"]
    assert s["area_drift_max"] < 1e-4, s["area_drift_max"]
    ang = corner_angles(r.geometry(), contact_angle=contact_angle,
                        corner_rule=r.scene.numerics.corner_rule)
    assert len(ang) > 0 and ang["error"].abs().max() < 0.01, ang.sort_values("error")


@pytest.mark.evolver
@pytest.mark.slow
def test_wet_bamboo_conserves_every_region_and_keeps_its_border_angles(tmp_path):
    scene = foam("bamboo", drive=1.0, wet=True, bubbles=4, bubble_area=0.25).with_overrides(
        {"numerics.t_max": 1.5})
    r = run(scene, tmp_path / "wb", progress=False)
    _wet_checks(r, 0.18)
    assert len(r.topology.borders) == 10  # a wall border at each end of the five films


@pytest.mark.evolver
@pytest.mark.slow
def test_wet_staircase_conserves_every_region_and_keeps_its_border_angles(tmp_path):
    """Measured: area_drift_max 7.7e-5 per unit time, border angles within 1.1e-4 rad.
    (Before the minimisation went on until every wall corner is nearer theta than the
    stuck angle 0: 1.6e-4, a 2 % jump of the upstream top wall border in the first steps,
    its corner at angle 0.)"""
    scene = foam("staircase", drive=1.0, wet=True, bubbles=6, bubble_area=0.25
                 ).with_overrides({"numerics.t_max": 1.5,
                                   "plateau_borders.area_ratio": 0.005})
    r = run(scene, tmp_path / "ws", progress=False)
    _wet_checks(r, 0.18)
    assert len(r.topology.borders) == 6 + 8


# ------------------------------------------------------------------ resume, warm start
@pytest.mark.evolver
def test_foam_run_resumes_and_warm_starts_with_its_bubble_tables(tmp_path):
    from evolver_wrap.run import resume

    scene = foam("bamboo", drive=1.0, bubbles=2, bubble_area=0.3).with_overrides(
        {"numerics.t_max": 0.12, "numerics.dump_interval": 0.05})
    whole = run(scene.with_overrides({"numerics.t_max": 0.2}), tmp_path / "whole",
                progress=False)
    part = run(scene, tmp_path / "part", progress=False)
    assert part.summary["status"] == "t_max"
    resumed = resume(tmp_path / "part", t_max=0.2, progress=False)
    a, b = whole.bubbles, resumed.bubbles
    assert len(a) == len(b) and a["t"].is_monotonic_increasing
    assert np.allclose(a.to_numpy(float), b.to_numpy(float), rtol=1e-12, atol=1e-14)
    assert list(resumed.films.columns) == ["t", "film", "length"]  # long form
    assert list(resumed.film_lengths().columns) == ["driving|bubble_1", "bubble_1|bubble_2",
                                                    "bubble_2|downstream"]
    assert len(resumed.films) == len(whole.films)
    assert np.allclose(resumed.films["length"], whole.films["length"], rtol=1e-12)
    warm = run(scene.with_overrides({"drive.velocity": 1.5, "numerics.t_max": 0.1}),
               tmp_path / "warm", progress=False, warm_start=tmp_path / "whole")
    assert warm.topology == whole.topology
    assert warm.bubbles["bubble"].nunique() == 2


@pytest.mark.evolver
@pytest.mark.slow
def test_foam_sweep_with_continuation(tmp_path):
    """A sweep takes a foam scene like a lens's: a bamboo of two over V_d 0.5 and 1, the
    second run started from the first's steady state; each has P_d = (n + 1) V_d."""
    from evolver_wrap.files import read_json
    from evolver_wrap.sweep import sweep

    scene = foam("bamboo", drive=1.0, bubbles=2, bubble_area=0.3).with_overrides(
        {"numerics.t_max": 0.6})
    table = sweep(scene, {"drive.velocity": [0.5, 1.0]}, tmp_path / "sw", workers=1,
                  progress=False, continuation=True)
    assert list(table["status"]) == ["steady", "steady"]
    for v, pd_ in zip(table["drive.velocity"], table["drive_pressure"], strict=True):
        assert abs(pd_ / (3 * v) - 1) < 1e-3, (v, pd_)
    second = read_json(Path(table["run_dir"].iloc[1]) / "manifest.json")
    assert Path(second["warm_start"]["source"]).name == Path(table["run_dir"].iloc[0]).name


def test_polygons_from_a_string_model_datafile(tmp_path):
    """A 2D string-model datafile's bodies become the bubbles (here the rendered datafile
    of a bamboo: its driving bubble becomes bubble 1)."""
    (tmp_path / "foam.fe").write_text(render(foam("bamboo", bubbles=3, bubble_area=0.3))
                                      .datafile)
    (tmp_path / "s.toml").write_text('[foam]\nkind = "polygons"\nfile = "foam.fe"\n')
    topo, _ = build(Scene.from_toml(tmp_path / "s.toml"))
    areas = [b.area for b in topo.bubbles]
    assert len(areas) == 4 and areas[1:] == pytest.approx([0.3] * 3, abs=1e-12)
    (tmp_path / "bad.toml").write_text('[foam]\nkind = "polygons"\nfile = "nope.fe"\n')
    with pytest.raises(SceneError, match="nope.fe"):
        build(Scene.from_toml(tmp_path / "bad.toml"))


def test_summary_bubble_area_is_the_bubbles_or_null_with_its_mean():
    import pandas as pd

    from evolver_wrap.analysis import summarise

    def summary(scene: Scene) -> dict:
        return summarise(pd.DataFrame(), scene, "static", "", steps=0, wall_s=0, cpu_s=0)

    assert summary(foam("staircase", bubbles=4, bubble_area=0.3))["bubble_area"] == 0.3
    rnd = Scene.from_dict({"foam": {"kind": "random", "bubbles": 8, "seed": 2}})
    s = summary(rnd)
    assert s["bubble_area"] is None and "different sizes" in s["bubble_area_reason"]
    assert s["mean_bubble_area"] == pytest.approx(rnd.reference_area) and \
        s["mean_bubble_area"] != 0.25
    poly = summary(Scene.from_toml(SCENES / "polygons_mixed.toml"))
    assert poly["bubble_area"] is None
    assert poly["mean_bubble_area"] == pytest.approx(
        np.mean([b.area for b in build(Scene.from_toml(SCENES / "polygons_mixed.toml"))[0]
                 .bubbles]), rel=1e-9)
