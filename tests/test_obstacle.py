"""A fixed circular obstacle in the foam (``[obstacle] x, y, radius``, issue 13): the
bubbles built round it, exact areas through the circle's content integral, the force of
the foam on it (docs/obstacle.md)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from evolver_wrap.builders import build
from evolver_wrap.builders.obstacle import OBSTACLE, Disc
from evolver_wrap.render import effect_blocks, render
from evolver_wrap.scene import Scene, SceneError

SCENES = Path(__file__).resolve().parents[1] / "scenes"
SYMMETRIC = SCENES / "obstacle_symmetric.toml"


def random_with_obstacle(**ob) -> Scene:
    return Scene.from_dict({"foam": {"kind": "random", "bubbles": 40, "length": 2.0,
                                     "seed": 1},
                            "obstacle": {"x": 1.0, "y": 0.5, "radius": 0.2, **ob}})


# ---------------------------------------------------------------- scene
@pytest.mark.parametrize("ob, key", [
    ({"radius": 0.5}, r"obstacle\.radius .*in \(0, 0\.45\]"),
    ({"y": 0.02}, r"obstacle\.y .*in \(0\.05, 0\.95\)"),
    ({"y": 0.8, "radius": 0.2}, r"obstacle\.radius .*in \(0, 0\.15\]"),
    ({"x": 0.1}, r"obstacle\.x .*in \[0\.25, 1\.75\]"),
    ({"radius": -0.1}, r"obstacle\.radius"),
])
def test_an_obstacle_off_the_channel_is_refused_with_its_range(ob, key):
    with pytest.raises(SceneError, match=key):
        random_with_obstacle(**ob)


def test_an_obstacle_needs_its_three_keys_and_a_foam_that_can_hold_it():
    with pytest.raises(SceneError, match=r"obstacle\.radius"):
        Scene.from_dict({"foam": {"kind": "random", "bubbles": 40, "length": 2.0},
                         "obstacle": {"x": 1.0, "y": 0.5}})
    with pytest.raises(SceneError, match=r"\[obstacle\]: only for foam\.kind"):
        Scene.from_dict({"foam": {"kind": "bamboo"},
                         "obstacle": {"x": 1.0, "y": 0.5, "radius": 0.1}})
    with pytest.raises(SceneError, match=r"dry foams only"):
        Scene.from_dict({"foam": {"kind": "random", "bubbles": 40, "length": 2.0},
                         "obstacle": {"x": 1.0, "y": 0.5, "radius": 0.1},
                         "plateau_borders": {"area_ratio": 0.01}})


def test_scenes_without_an_obstacle_keep_their_dict_and_one_with_it_round_trips():
    plain = Scene.from_dict({"foam": {"kind": "random", "bubbles": 40, "length": 2.0}})
    assert "obstacle" not in plain.to_dict()
    s = random_with_obstacle()
    assert s.to_dict()["obstacle"] == {"x": 1.0, "y": 0.5, "radius": 0.2}
    assert s.hash() != plain.hash()
    import tomllib

    again = Scene.from_dict(tomllib.loads(s.to_toml()))
    assert again == s and again.hash() == s.hash()


# ---------------------------------------------------------------- builder
def _facet_area_with_content(m, loop, disc: Disc) -> float:
    """Evolver's string-model area of an open facet: -integral(y dx) over its edges plus
    c1(E) - c1(S) of constraint 5 at its open ends (the rule measured on this build, see
    test_evolver_areas_are_the_exact_areas)."""
    a = 0.0
    for e in loop:
        ed = m.edges[abs(e) - 1]
        p, q = (ed["v1"], ed["v2"]) if e > 0 else (ed["v2"], ed["v1"])
        (x0, y0), (x1, y1) = m.xy(p), m.xy(q)
        a -= 0.5 * (y0 + y1) * (x1 - x0)
    first, last = loop[0], loop[-1]
    s = m.edges[abs(first) - 1]["v1" if first > 0 else "v2"]
    e = m.edges[abs(last) - 1]["v2" if last > 0 else "v1"]
    if s != e:
        def c1(v: int) -> float:
            x, y = m.xy(v) - [disc.x, disc.y]
            th = m.vertices[v - 1]["oref"]
            th += math.atan2(math.cos(th) * y - math.sin(th) * x,
                             math.cos(th) * x + math.sin(th) * y)
            return disc.y * x + x * y / 2 - disc.r**2 / 2 * th
        a += c1(e) - c1(s)
    return a


def test_the_random_foam_is_built_round_the_obstacle_with_exact_areas():
    scene = random_with_obstacle()
    disc = Disc(1.0, 0.5, 0.2)
    topo, m = build(scene)
    areas = np.array([b.area for b in topo.bubbles])
    assert len(areas) == 40
    assert abs(areas.sum() - (2.0 - math.pi * 0.2**2)) < 1e-9  # the channel less the disc
    rho = [math.dist(m.xy(v["id"]), (disc.x, disc.y)) for v in m.vertices]
    assert min(rho) > disc.r - 1e-12  # nothing inside the obstacle
    contacts = [c for c in topo.corners if c.wall == OBSTACLE]
    assert len(contacts) >= 3
    assert all(c.kind == "wall_contact" and c.angle == pytest.approx(math.pi / 2)
               for c in contacts)
    assert all(abs(math.dist(m.xy(c.vertex), (disc.x, disc.y)) - disc.r) < 1e-12
               for c in contacts)
    # one region (the wrap region) carries the 2 pi jump of the contacts' angle
    wraps = [b for b in m.bodies if "volconst" in b]
    assert len(wraps) == 1 and wraps[0]["volconst"] == pytest.approx(-math.pi * disc.r**2)
    # Evolver's area rule on the mesh as built gives every region its target area
    for b in m.bodies:
        got = _facet_area_with_content(m, m.facets[b["facet"] - 1], disc)
        assert got + b.get("volconst", 0.0) == pytest.approx(b["area"], abs=1e-12)
    open_ = [b for b in m.bodies if _is_open(m, m.facets[b["facet"] - 1])]
    assert len(open_) == len(contacts)  # one arc per region on the obstacle


def _is_open(m, loop) -> bool:
    s = m.edges[abs(loop[0]) - 1]["v1" if loop[0] > 0 else "v2"]
    e = m.edges[abs(loop[-1]) - 1]["v2" if loop[-1] > 0 else "v1"]
    return s != e


def test_an_obstacle_too_small_to_meet_two_films_is_refused():
    with pytest.raises(SceneError, match="obstacle"):
        build(random_with_obstacle(radius=0.01))


def test_the_symmetric_polygon_foam_has_four_contacts_on_the_obstacle():
    scene = Scene.from_toml(SYMMETRIC)
    topo, m = build(scene)
    contacts = [c for c in topo.corners if c.wall == OBSTACLE]
    assert len(contacts) == 4
    # the exact areas: the quadrant bubbles lose a quarter of the disc each
    quad = (0.4 * 0.5) - math.pi * 0.2**2 / 4
    assert sorted(b.area for b in topo.bubbles)[:4] == pytest.approx([quad] * 4, abs=1e-12)


def test_obstacle_code_is_rendered_only_for_a_scene_with_one():
    with_ob = random_with_obstacle().with_overrides({"drive.velocity": 1.0})
    plain = Scene.from_dict({"foam": {"kind": "random", "bubbles": 40, "length": 2.0},
                             "drive": {"velocity": 1.0}})
    assert "obstacle" in effect_blocks(with_ob)
    assert "obstacle" not in effect_blocks(plain)
    r_ob, r_plain = render(with_ob), render(plain)
    assert "constraint 5" in r_ob.datafile and "constraint 5" not in r_plain.datafile
    assert "place_obstacle_contacts" in r_ob.script
    assert "obstacle" not in r_plain.script and "on_constraint 5" not in r_plain.script
    cols = [o.name for o in r_ob.topology.observables if o.column]
    assert {"obstacle_force_x", "obstacle_force_y"} <= set(cols)


# ---------------------------------------------------------------- real Evolver
@pytest.fixture(scope="module")
def static_random(tmp_path_factory):
    from evolver_wrap.run import run

    return run(random_with_obstacle(), tmp_path_factory.mktemp("ob_static"), progress=False)


@pytest.mark.evolver
@pytest.mark.slow
def test_evolver_areas_are_the_exact_areas(static_random):
    """Evolver's content integral on constraint 5 (open facets, one volconst) holds every
    bubble at its exact area (the channel less the disc) through the minimisation."""
    b = static_random.bubbles
    target = {r.number: r.area for r in static_random.topology.bubbles}
    rel = (b["area"] - b["bubble"].map(target)).abs() / b["bubble"].map(target)
    assert rel.max() < 1e-8  # measured 3.4e-13


@pytest.mark.evolver
@pytest.mark.slow
def test_a_static_random_foam_balances_the_force_on_the_obstacle(static_random):
    """Momentum balance of the static foam: the obstacle's force is P_d H in x (the fixed
    end takes the rest) and the walls' in y, measured independently on the final dump."""
    from evolver_wrap.obstacle import static_balance

    d = static_random.geometry()
    p = {int(k): float(v) for k, v in d.bodies["lagrange_multiplier"].items()}
    bal = static_balance(d, p, (1.0, 0.5, 0.2), 1.0)
    ts = static_random.timeseries.iloc[-1]
    assert bal["obstacle_x"] == pytest.approx(ts["obstacle_force_x"], abs=1e-9)
    assert bal["obstacle_y"] == pytest.approx(ts["obstacle_force_y"], abs=1e-9)
    assert abs(ts["obstacle_force_y"]) > 0.1  # a random foam does push the obstacle ...
    assert abs(bal["residual_x"]) < 1e-3  # ... and balances it: measured 1.4e-6
    assert abs(bal["residual_y"]) < 1e-3  # measured 8.0e-5
    assert static_random.summary["obstacle_drag"] == pytest.approx(ts["obstacle_force_x"])


@pytest.mark.evolver
@pytest.mark.slow
def test_a_symmetric_static_foam_exerts_no_force(tmp_path):
    from evolver_wrap.run import run

    r = run(Scene.from_toml(SYMMETRIC), tmp_path / "sym", progress=False)
    ts = r.timeseries.iloc[-1]
    # zero to 1e-5 of a film tension: the static minimisation with an obstacle is gradient
    # steps only (minimise block), which stall at this level (1.6e-10 with the Newton
    # polish, which wrecks other foams round an obstacle; 32 rounds instead of 16: the same)
    assert abs(ts["obstacle_force_x"]) < 1e-5  # measured 3.7e-12
    assert abs(ts["obstacle_force_y"]) < 1e-5  # measured 1.24e-6
    assert abs(ts["drive_pressure"]) < 1e-5  # fore-aft symmetry: P_d = 0; measured 7.1e-7


@pytest.mark.evolver
@pytest.mark.slow
def test_a_driven_symmetric_foam_drags_the_obstacle_downstream(tmp_path):
    """V_d = 1: a positive drag, no lift (up-down symmetry), areas kept, contacts on the
    circle, up to just before the first T1 at the obstacle (t = 0.0956: the upstream
    junction reaches it; past it: tests/test_obstacle_t1.py)."""
    from evolver_wrap.run import run

    scene = Scene.from_toml(SYMMETRIC).with_overrides({"drive.velocity": 1.0,
                                                      "numerics.t_max": 0.095})
    r = run(scene, tmp_path / "symd", progress=False)
    s, ts = r.summary, r.timeseries
    assert s["obstacle_drag"] > 1.0  # measured 1.45 over [0, 0.096]
    assert ts["obstacle_force_x"].iloc[-1] > ts["obstacle_force_x"].iloc[5] > 0
    # no lift but the static start's asymmetry (1.2e-6, see above) grown: measured 4.9e-6
    assert abs(s["obstacle_lift"]) < 5e-5
    assert s["area_drift_max"] < 1e-4  # measured 6.4e-6
    d = r.geometry()
    on = [v for v, c in d.vertices["constraints"].items() if OBSTACLE in c]
    rho = np.hypot(d.vertices.loc[on, "x"] - 1.0, d.vertices.loc[on, "y"] - 0.5)
    assert np.abs(rho - 0.2).max() < 1e-12


def _exact_centroids(r) -> dict[int, tuple[float, float]]:
    """Each bubble's centroid from the final dump, its facet closed along the obstacle's
    arc (clockwise from its end E to its start S, 2000 points)."""
    d, cx, cy, rad = r.geometry(), 1.0, 0.5, 0.2
    e, xy = d.edges, d.vertices[["x", "y"]]
    out = {}
    for reg in r.topology.bubbles:
        pts = []
        for f in d.bodies.loc[reg.id, "facets"]:
            loop = list(d.facets.loc[abs(int(f)), "edges"])
            pts += [xy.loc[int(e.loc[abs(k), "v1" if k > 0 else "v2"])].to_numpy(float)
                    for k in loop]
            end = xy.loc[int(e.loc[abs(loop[-1]), "v2" if loop[-1] > 0 else "v1"])]
            end = end.to_numpy(float)
            pts.append(end)
            if np.linalg.norm(end - pts[0]) > 1e-12:
                te = math.atan2(end[1] - cy, end[0] - cx)
                dth = (te - math.atan2(pts[0][1] - cy, pts[0][0] - cx)) % (2 * math.pi)
                pts += [np.array([cx + rad * math.cos(t), cy + rad * math.sin(t)])
                        for t in np.linspace(te, te - dth, 2001)[1:-1]]
        p = np.array(pts)
        x, y = p[:, 0], p[:, 1]
        x1, y1 = np.roll(x, -1), np.roll(y, -1)
        cr = x * y1 - x1 * y
        a = cr.sum() / 2
        out[reg.number] = (((x + x1) * cr).sum() / (6 * a), ((y + y1) * cr).sum() / (6 * a))
    return out


@pytest.mark.evolver
@pytest.mark.slow
def test_bubble_centroids_include_their_arcs_on_the_obstacle(static_random):
    b = static_random.bubbles
    b = b[b["t"] == b["t"].max()].set_index("bubble")
    exact = _exact_centroids(static_random)
    err = max(max(abs(gx - b.loc[k, "centroid_x"]), abs(gy - b.loc[k, "centroid_y"]))
              for k, (gx, gy) in exact.items())
    assert err < 1e-7  # measured 1.4e-9 (the check's 2000-point arcs)
