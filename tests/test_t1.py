"""T1s: what Evolver's t1_edgeswap does on this build (measured on a four-cell cross, real
Evolver, under a second), which scenes render the t1 block, and the T1 log."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from evolver_wrap.evolver import find_binary, launch
from evolver_wrap.render import effect_blocks, render
from evolver_wrap.scene import Scene, SceneError
from evolver_wrap.t1 import parse_t1_lines, write_t1_log
from evolver_wrap.topology import Region, Topology

FIXTURES = Path(__file__).parent / "fixtures"

PROBE = """
procedure listall() {
  foreach vertex vv do printf "V %d %.9f %.9f %d\\n", vv.id, vv.x, vv.y, vv.vkind;
  foreach edge ee where ee.film > 0 do {
    printf "E %d %d %d %d", ee.id, ee.vertex[1].id, ee.vertex[2].id, ee.film;
    foreach ee.facet ff do printf " %d", ff.oid;
    printf "\\n" };
  foreach body bb do printf "B %d %.12f\\n", bb.id, bb.volume;
}
printf "STAGE start\\n"; listall();
fix vertex[2]; delete edge ee where ee.vertex[1].id == 7 and ee.vertex[2].id == 2;
unfix vertex[2];
printf "STAGE collapsed\\n"; listall();
t1_edgeswap edge where film == 1;
printf "COUNT %d\\n", t1_edgeswap_count;
printf "STAGE swapped\\n"; listall();
t1_edgeswap edge where length < 1e-6;
printf "COUNT %d\\n", t1_edgeswap_count;
quit
"""


def _stages(lines: list[str]) -> tuple[dict[str, dict], list[int]]:
    stages: dict[str, dict] = {}
    counts, cur = [], None
    for line in lines:
        w = line.split()
        if not w:
            continue
        if w[0] == "STAGE":
            cur = stages.setdefault(w[1], {"V": {}, "E": {}, "B": {}})
        elif w[0] == "COUNT":
            counts.append(int(w[1]))
        elif cur is not None and w[0] in ("V", "E", "B") and len(w) > 2:
            try:
                vals = [float(x) for x in w[1:]]
            except ValueError:
                continue
            cur[w[0]][int(vals[0])] = vals[1:]
    return stages, counts


def _film(stage: dict, film: int) -> list:
    return [(e, vals) for e, vals in stage["E"].items() if vals[2] == film]


@pytest.mark.evolver
def test_t1_edgeswap_facts_on_this_build(tmp_path):
    """The facts the t1 block relies on (see its header and docs/t1.md)."""
    shutil.copy(FIXTURES / "t1_cross.fe", tmp_path / "cross.fe")
    (tmp_path / "probe.cmd").write_text(PROBE)
    lines: list[str] = []
    launch(find_binary(), "cross.fe", "probe.cmd", tmp_path, tmp_path / "log", 60,
           on_line=lines.append)
    st, counts = _stages(lines)
    start, coll, swap = st["start"], st["collapsed"], st["swapped"]
    # the collapse: the fixed junction 2 stays put, the interior point 7 is gone, the film
    # is one edge 1 -> 2; the area under the removed point moves between bodies 1 and 3
    assert 7 not in coll["V"] and coll["V"][2][:2] == start["V"][2][:2]
    (eid, (v1, v2, film, *facets)), = _film(coll, 1)
    assert (v1, v2, film) == (1, 2, 1) and sorted(facets) == [-1, 3]
    moved = {b: coll["B"][b][0] - start["B"][b][0] for b in start["B"]}
    assert abs(moved[1] + 0.001) < 1e-9 and abs(moved[3] - 0.001) < 1e-9
    # the swap: same edge id, orientation and film attribute; ends keep ids and vkind; the
    # edge turned by +90 degrees about its midpoint, same length; its facets are now the
    # cells at its former ends (2 on the left, 4 on the right)
    (eid2, (w1, w2, film2, *facets2)), = _film(swap, 1)
    assert (eid2, w1, w2, film2) == (eid, 1, 2, 1)
    assert sorted(facets2) == [-4, 2]
    assert swap["V"][1] == pytest.approx([0.0, 0.1, 1]) and swap["V"][2] == pytest.approx(
        [0.0, -0.1, 1])
    # the swap moves area between all four cells (here 0.2 each: the straight films from
    # the fixed corners): it must be budgeted
    jumps = [swap["B"][b][0] - coll["B"][b][0] for b in coll["B"]]
    assert sorted(round(j, 9) for j in jumps) == [-0.2, -0.2, 0.2, 0.2]
    # t1_edgeswap_count is that of the last swap that swapped something: a command that
    # swaps nothing leaves it at 1 (so the block reads success off the facets instead)
    assert counts == [1, 1]


def _scene(kind: str, **kw) -> Scene:
    foam = {"staircase": {"bubbles": 3, "bubble_area": 0.3},
            "bamboo": {"bubbles": 3, "bubble_area": 0.3},
            "random": {"bubbles": 8, "seed": 2}}.get(kind, {})
    data = {"foam": {"kind": kind, **foam}, "drive": {"velocity": 1.0}, **kw}
    if kind == "lens":
        data = {"drive": {"velocity": 1.0}, **kw}
    return Scene.from_dict(data)


@pytest.mark.parametrize("kind, has_t1", [("lens", False), ("bamboo", False),
                                          ("staircase", True), ("random", True)])
def test_only_foams_that_can_rearrange_get_the_t1_block(kind, has_t1):
    assert ("t1" in effect_blocks(_scene(kind))) == has_t1
    static = Scene.from_dict({"foam": {"kind": "staircase", "bubbles": 3,
                                       "bubble_area": 0.3}})
    assert "t1" not in effect_blocks(static)


def test_t1_threshold_defaults_to_the_segment_length_and_is_rendered():
    s = _scene("staircase")
    assert s.numerics.t1_threshold == s.numerics.segment_max
    script = render(s.with_overrides({"numerics.t1_length": 0.02})).script
    assert "t1_length := 0.02" in script and "check_t1();" in script
    with pytest.raises(SceneError, match=r"numerics\.t1_length"):
        s.with_overrides({"numerics.t1_length": 0.5})


def test_t1_lines_become_rows_with_region_names(tmp_path):
    topo = Topology("staircase", regions=[Region(0, "downstream", "gas"),
                                          Region(1, "driving", "driving", 1.0),
                                          Region(2, "bubble_1", "bubble", 0.3, 1),
                                          Region(3, "bubble_2", "bubble", 0.3, 2)])
    lines = ['    printf "T1 %.10g interior ..."',  # the script's echo is not a T1
             "T1 0.25 interior 0.5 0.4 3 1 2 3 0", "T1REFUSED 0.3 film 4 valences 3 3",
             "T1 0.3 interior"]  # truncated
    rows, refused = parse_t1_lines(lines, topo)
    assert refused == 1 and len(rows) == 1
    assert rows[0]["regions_before"] == "driving|bubble_1"
    assert rows[0]["regions_after"] == "bubble_2|downstream"
    (tmp_path / "evolver.log").write_text("\n".join(lines) + "\n")
    fields = write_t1_log(tmp_path, tmp_path / "evolver.log", topo)
    assert fields["n_t1"] == 1 and fields["t_first_t1"] == 0.25
    assert (tmp_path / "t1.csv").read_text().count("\n") == 2


@pytest.mark.evolver
@pytest.mark.slow
def test_three_bubble_staircase_at_vd_15_makes_an_interior_t1(tmp_path):
    """Pushed hard (V_d = 15), the three-bubble staircase's spine film between bubbles 1
    and 2 shrinks to the threshold at t ~ 0.11 and is swapped: bubble 3 meets the driving
    bubble. Through the swap no area is lost (the moved area is budgeted), the junctions
    are back at 120 degrees by the next dump, and the swap is not undone."""
    from evolver_wrap.analysis import corner_angles
    from evolver_wrap.dump import parse_dump
    from evolver_wrap.run import run

    scene = Scene.from_dict({"foam": {"kind": "staircase", "bubbles": 3, "bubble_area": 0.3},
                             "drive": {"velocity": 15.0},
                             "numerics": {"t_max": 0.15, "dt": 2e-4, "dump_interval": 0.01}})
    r = run(scene, tmp_path / "st3", progress=False)
    s = r.summary
    assert s["status"] == "t_max" and s["n_t1"] == 1 and s["n_t1_refused"] == 0
    assert 0.09 < s["t_first_t1"] < 0.13
    import pandas as pd

    t1 = pd.read_csv(r.path / "t1.csv")
    assert t1.loc[0, "regions_before"] == "bubble_1|bubble_2"
    assert t1.loc[0, "regions_after"] == "bubble_3|driving"
    b = r.bubbles
    for _, g in b.groupby("bubble"):
        dev = (g.set_index("t")["area"] - 0.3).abs() / 0.3
        assert dev.loc[s["t_first_t1"] + 1e-2:].max() < 1e-4  # the swapped area is recovered
    after = [p for t, p in r.dumps() if t > s["t_first_t1"] + 5e-3]
    ang = corner_angles(parse_dump(after[0]))
    assert ang["error"].abs().max() < 0.01
    last = b[b["t"] == b["t"].max()].set_index("bubble")["n_sides"]
    assert last.to_dict() == {1: 2, 2: 3, 3: 4}
