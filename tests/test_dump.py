"""Tests for evolver_wrap.dump: Evolver dump files -> pandas frames.

The fixtures in tests/fixtures/dumps/ were written by Surface Evolver 2.70 itself
(see regenerate.sh there): lens_d_*.dmp by evolver-nox-d, lens_q_refined.dmp by
evolver-nox-q.  The *.checks files hold what Evolver printed about the same surfaces
(counts, body volumes, facet areas, edge lengths, attributes), so the tests are round
trips against Evolver's own numbers.
"""

from __future__ import annotations

import math
import pickle
import re
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from evolver_wrap.dump import (
    Dump,
    DumpParseError,
    body_areas,
    edge_lengths,
    facet_areas,
    film_chains,
    film_polylines,
    parse_dump,
    parse_dump_text,
)

FIXTURES = Path(__file__).parent / "fixtures" / "dumps"
DUMPS = ["lens_d_initial", "lens_d_refined", "lens_d_gaps", "lens_q_refined"]
REL = 1e-12


# ------------------------------------------------------------------ Evolver's numbers


@dataclass
class Checks:
    """Values printed by make_dumps.cmd for one dump."""

    counts: tuple[int, int, int, int] = (0, 0, 0, 0)
    total_length: float = math.nan
    total_energy: float = math.nan
    bodies: dict[int, tuple[float, float]] = field(default_factory=dict)  # volume, pressure
    facets: dict[int, float] = field(default_factory=dict)  # area
    # v1, v2, length, film, tension, fixed
    edges: dict[int, tuple[int, int, float, int, float, int]] = field(default_factory=dict)
    # x, y, vkind, fixed, on constraint 1, on constraint 2
    vertices: dict[int, tuple[float, float, int, int, int, int]] = field(default_factory=dict)


def read_checks(text: str) -> dict[str, Checks]:
    """Parse ``CHECK <tag> <what> ...`` lines into one Checks per tag."""
    out: dict[str, Checks] = {}
    for line in text.splitlines():
        if not line.startswith("CHECK "):
            continue
        _, tag, what, *f = line.split()
        c = out.setdefault(tag, Checks())
        if what == "counts":
            c.counts = tuple(int(v) for v in f)  # type: ignore[assignment]
        elif what == "total_length":
            c.total_length = float(f[0])
        elif what == "total_energy":
            c.total_energy = float(f[0])
        elif what == "body":
            c.bodies[int(f[0])] = (float(f[1]), float(f[2]))
        elif what == "facet":
            c.facets[int(f[0])] = float(f[1])
        elif what == "edge":
            c.edges[int(f[0])] = (
                int(f[1]),
                int(f[2]),
                float(f[3]),
                int(f[4]),
                float(f[5]),
                int(f[6]),
            )
        elif what == "vertex":
            c.vertices[int(f[0])] = (
                float(f[1]),
                float(f[2]),
                int(f[3]),
                int(f[4]),
                int(f[5]),
                int(f[6]),
            )
    return out


CHECKS: dict[str, Checks] = {}
for _name in ("lens_d.checks", "lens_q.checks"):
    CHECKS.update(read_checks((FIXTURES / _name).read_text()))


def assert_round_trip(dump: Dump, c: Checks) -> None:
    """The parsed dump agrees with what Evolver computed for the same surface."""
    assert (len(dump.vertices), len(dump.edges), len(dump.facets), len(dump.bodies)) == c.counts
    assert sorted(dump.vertices.index) == sorted(c.vertices)
    assert sorted(dump.edges.index) == sorted(c.edges)
    assert sorted(dump.facets.index) == sorted(c.facets)
    assert sorted(dump.bodies.index) == sorted(c.bodies)

    areas = body_areas(dump)
    for bid, (volume, _pressure) in c.bodies.items():
        assert areas[bid] == pytest.approx(volume, rel=REL)
    fa = facet_areas(dump)
    for fid, area in c.facets.items():
        assert fa[fid] == pytest.approx(area, rel=REL)

    lengths = edge_lengths(dump)
    assert lengths.sum() == pytest.approx(c.total_length, rel=REL)
    # energy = length weighted by tension, minus pressure * area of the pressure body
    for eid, (v1, v2, length, film, tension, fixed) in c.edges.items():
        row = dump.edges.loc[eid]
        assert (row["v1"], row["v2"]) == (v1, v2)
        assert lengths[eid] == pytest.approx(length, rel=REL)
        assert row["film"] == film
        assert row["tension"] == tension
        assert bool(row["fixed"]) == bool(fixed)

    for vid, (x, y, vkind, fixed, on1, on2) in c.vertices.items():
        row = dump.vertices.loc[vid]
        assert row["x"] == pytest.approx(x, rel=REL, abs=1e-13)
        assert row["y"] == pytest.approx(y, rel=REL, abs=1e-13)
        assert row["vkind"] == vkind
        assert bool(row["fixed"]) == bool(fixed)
        assert (1 in row["constraints"]) == bool(on1)
        assert (2 in row["constraints"]) == bool(on2)

    assert dump.header.total_energy == pytest.approx(c.total_energy, rel=REL)


def load(name: str) -> Dump:
    return parse_dump(FIXTURES / f"{name}.dmp")


# ------------------------------------------------------------------------ round trips


@pytest.mark.parametrize("name", DUMPS)
def test_round_trip_against_evolver(name: str) -> None:
    assert_round_trip(load(name), CHECKS[name])


@pytest.mark.parametrize("name", DUMPS)
def test_frame_layout(name: str) -> None:
    d = load(name)
    for frame in (d.vertices, d.edges, d.facets, d.bodies):
        assert frame.index.name == "id"
        assert frame.index.dtype == np.int64
    assert {"x", "y", "fixed", "constraints", "vkind", "vel"} <= set(d.vertices.columns)
    assert {"v1", "v2", "fixed", "constraints", "tension", "film", "visc"} <= set(d.edges)
    assert {"edges", "region"} <= set(d.facets.columns)
    assert {"facets", "volume", "actual_volume", "pressure", "lagrange_multiplier", "goal"} <= set(
        d.bodies.columns
    )
    assert d.vertices["vkind"].dtype == np.int64
    assert d.edges["film"].dtype == np.int64
    assert d.edges["visc"].dtype == np.float64
    assert d.vertices["fixed"].dtype == bool
    assert all(isinstance(v, tuple) and len(v) == 2 for v in d.vertices["vel"])
    assert d.vertices.loc[8, "vel"] == (0.5, -0.25)
    assert d.coords.shape == (len(d.vertices), 2)
    # every facet loop is closed: head of each edge is the tail of the next
    for loop in d.facets["edges"]:
        ends = [
            (d.edges.loc[abs(e), "v1"], d.edges.loc[abs(e), "v2"])[:: 1 if e > 0 else -1]
            for e in loop
        ]
        assert all(ends[i][1] == ends[(i + 1) % len(ends)][0] for i in range(len(ends)))


@pytest.mark.parametrize("name", DUMPS)
def test_header_and_parameters(name: str) -> None:
    d = load(name)
    h = d.header
    assert (h.model, h.space_dimension, h.surface_dimension, h.degree) == ("STRING", 2, 1, "LINEAR")
    assert h.is_dump and h.datafilename == "lens.fe"
    assert d.parameters == {"height": 1.0, "lens_area": 0.2, "drive_area": 1.4, "p_down": 0.25}
    # Evolver rewrites "y = 0" as "y" but keeps "y = height"
    assert h.constraints[1].formula == "y"
    assert h.constraints[2].formula == "y = height"
    decl = {(a.kind, a.name): (a.type, a.dims) for a in h.attributes}
    assert decl == {
        ("vertex", "vkind"): ("integer", ()),
        ("vertex", "vel"): ("real", (2,)),
        ("edge", "film"): ("integer", ()),
        ("edge", "visc"): ("real", ()),
        ("facet", "region"): ("integer", ()),
        ("body", "goal"): ("real", ()),
    }
    assert h.settings_rows["view_matrix"][2] == (0.0, 0.0, 1.0)
    assert "gv_binary off" in d.read_section


@pytest.mark.parametrize("name", DUMPS)
def test_bodies_volume_pressure(name: str) -> None:
    d = load(name)
    c = CHECKS[name]
    b = d.bodies
    # bodies 1, 2: volume constraint -> target, /*actual:*/ comment, lagrange_multiplier
    assert list(b.loc[[1, 2], "volume"]) == [1.4, 0.2]
    for bid in (1, 2):
        assert b.loc[bid, "actual_volume"] == pytest.approx(c.bodies[bid][0], rel=REL)
        assert b.loc[bid, "lagrange_multiplier"] == pytest.approx(
            c.bodies[bid][1], rel=REL, abs=1e-14
        )
        assert math.isnan(b.loc[bid, "pressure"])
    # body 3: prescribed pressure, no volume written at all
    assert b.loc[3, "pressure"] == 0.25
    assert math.isnan(b.loc[3, "volume"]) and math.isnan(b.loc[3, "actual_volume"])
    assert list(b["goal"]) == [1.4, 0.2, 0.0]
    assert list(b["facets"]) == [(1,), (2,), (3,)]
    assert b["centerofmass"].all()
    assert list(d.facets["region"]) == [1, 2, 3]


def test_edges_and_original() -> None:
    d = load("lens_d_refined")
    e = d.edges
    walls = e[e["film"] == 0]
    assert (walls["tension"] == 0).all()  # written by Evolver as "density 0"
    assert set(e.loc[e["film"] > 0, "tension"]) == {1.0}
    assert list(e.loc[[4, 7], "fixed"]) == [True, True]
    assert e.loc[1, "constraints"] == (1,) and e.loc[5, "constraints"] == (2,)
    assert e.loc[8, "visc"] == 1.5 and e.loc[11, "visc"] == 0.25
    # edges made by refinement remember their parent
    assert e.loc[16, "original"] == 8 and e.loc[23, "original"] == 15
    assert e.loc[:15, "original"].isna().all()
    # the continued face lines ("... \" + newline) were joined
    assert len(d.facets.loc[1, "edges"]) == 13
    assert d.facets.loc[2, "area"] == pytest.approx(0.2)  # %g-precision /*area*/ comment


def test_gaps_in_numbering() -> None:
    d = load("lens_d_gaps")
    assert 9 not in d.vertices.index and 16 not in d.edges.index
    assert d.vertices.index.max() == 21 and len(d.vertices) == 20
    assert all(abs(e) != 16 for loop in d.facets["edges"] for e in loop)


def test_quad_precision_dump_has_long_numbers() -> None:
    text = (FIXTURES / "lens_q_refined.dmp").read_text()
    assert re.search(r"\d\.\d{30,}", text)  # -q writes ~33 significant digits
    d = load("lens_q_refined")
    ref = load("lens_d_refined")
    # same evolution in a different precision: close, but not identical
    np.testing.assert_allclose(d.coords, ref.coords.reshape(d.coords.shape), atol=1e-9)


# ---------------------------------------------------------------------------- helpers


def test_film_polylines() -> None:
    d = load("lens_d_refined")
    chains = film_chains(d)
    assert sorted(chains) == [1, 2, 3]
    kinds = d.vertices["vkind"]
    # films 1 and 2 are consistently oriented: wall -> junction and junction -> wall
    assert kinds[chains[1][0]] == 1 and kinds[chains[1][-1]] == 3
    assert kinds[chains[2][0]] == 3 and kinds[chains[2][-1]] == 1
    # film 3 is not (edges 8->13 and 6->13): start at the end vertex with the smaller id
    assert chains[3][0] == 6 and chains[3][-1] == 8
    lines = film_polylines(d)
    lengths = edge_lengths(d)
    for film, xy in lines.items():
        assert xy.shape == (len(chains[film]), 2)
        assert xy.shape[0] == (d.edges["film"] == film).sum() + 1
        seg = np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()
        assert seg == pytest.approx(lengths[d.edges["film"] == film].sum(), rel=REL)
    np.testing.assert_allclose(lines[1][0], d.vertices.loc[2, ["x", "y"]].to_numpy(float))
    assert lines[1][0][1] == 0.0 and lines[3][0][1] == 1.0
    assert list(film_polylines(d, values=[2])) == [2]
    # walls and closing edges (film 0) form the closed outline of the channel
    assert film_chains(d, values=[0]) == {0: [1, 2, 3, 4, 5, 6, 7, 1]}
    with pytest.raises(KeyError):
        film_chains(d, by="nonexistent")


def small_dump(edges: str, vertices: str | None = None) -> str:
    vertices = vertices or "1 0 0\n2 1 0\n3 1 1\n4 0 1\n5 2 2\n"
    return (
        "string\nspace_dimension 2\ndefine edge attribute film integer\n"
        f"vertices\n{vertices}edges\n{edges}read\n"
    )


def test_film_chain_closed_and_branching() -> None:
    closed = parse_dump_text(small_dump("1 2 3 film 1\n2 1 2 film 1\n3 3 4 film 1\n4 4 1 film 1\n"))
    assert film_chains(closed) == {1: [1, 2, 3, 4, 1]}
    reversed_loop = parse_dump_text(
        small_dump("1 2 1 film 1\n2 3 2 film 1\n3 4 3 film 1\n4 1 4 film 1\n")
    )
    assert film_chains(reversed_loop) == {1: [1, 4, 3, 2, 1]}
    branch = parse_dump_text(small_dump("1 1 2 film 1\n2 2 3 film 1\n3 2 5 film 1\n"))
    with pytest.raises(ValueError, match="branch at vertex 2"):
        film_chains(branch)
    pieces = parse_dump_text(small_dump("1 1 2 film 1\n2 3 4 film 1\n"))
    with pytest.raises(ValueError, match="more than one piece"):
        film_chains(pieces)
    # consistently oriented open chain, listed out of order: follow the orientation
    chain = parse_dump_text(small_dump("1 3 4 film 2\n2 1 2 film 2\n3 2 3 film 2\n"))
    assert film_chains(chain) == {2: [1, 2, 3, 4]}
    back = parse_dump_text(small_dump("1 4 3 film 2\n2 2 1 film 2\n3 3 2 film 2\n"))
    assert film_chains(back) == {2: [4, 3, 2, 1]}


# ---------------------------------------------------------------- grammar robustness

HAND_WRITTEN = r"""// hand.dmp: Dump of structure.
// datafilename: hand.fe
// Total energy: 3.5
SPACE_DIMENSION 2
string
parameter ALPHA = 2.5e-1
Parameter beta=1D-3
define vertex attribute VKind integer
define edge attribute film integer
define edge attribute w real[3]
define facet attribute tags integer[2][2]
quantity qq info_only method edge_length
Constraint 1 nonnegative
Formula: y = 0
CONTENT
c1: 0
constraint 2 formula: y = 1   // same-line formula
VIEW_MATRIX
1 0 0
0 1 0
0 0 1
function real fun(real a) {
   return a*2;
}
Vertices /* multi-line
 comment */
1 0 0 FIXED vkind 2
2 1.0e0 0 constraints 1 vkind 1   /* trailing */
3 +1 .5 vkind 0
4 0x0 1 Constraint 2, vkind 1
Edges
1 1 2 density 0 Constraints 1 film 0 w {1, 2, 3} color RED qq
2 2 3 film 1 w 4 5 6 qq-
3 3 \
  4 film 1 w {0,0,0} original 2
4 4 1 FIXED tension 0.0 film 0 w {0,0,0} no_refine
faces
1 1 2 3 \
   4 /*area 0.75*/ tags {{1,2},{3,4}} color 3 backcolor white
BODIES
1 1 volume 0.75 /*actual: 0.75*/ lagrange_multiplier 1.5E+00 centerofmass
READ
gogo := { g 10 } /* the read section is not parsed
"""


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_hand_written_grammar(newline: str) -> None:
    d = parse_dump_text(HAND_WRITTEN.replace("\n", newline), source="hand.dmp")
    assert d.source == "hand.dmp"
    assert d.parameters == {"ALPHA": 0.25, "beta": 0.001}
    h = d.header
    assert h.model == "STRING" and h.total_energy == 3.5
    assert h.constraints[1].formula == "y = 0" and h.constraints[1].flags == ("NONNEGATIVE",)
    assert h.constraints[1].content == ("0",)
    assert h.constraints[2].formula == "y = 1"
    assert h.quantities == ["qq"]
    assert len(h.settings_rows["view_matrix"]) == 3
    v = d.vertices
    assert list(v["x"]) == [0.0, 1.0, 1.0, 0.0] and list(v["y"]) == [0.0, 0.0, 0.5, 1.0]
    assert list(v["VKind"]) == [2, 1, 0, 1]  # declared spelling, matched in any case
    assert list(v["constraints"]) == [(), (1,), (), (2,)]
    e = d.edges
    assert list(e["tension"]) == [0.0, 1.0, 1.0, 0.0]
    assert list(e["w"]) == [(1.0, 2.0, 3.0), (4.0, 5.0, 6.0), (0.0,) * 3, (0.0,) * 3]
    assert e.loc[3, ["v1", "v2"]].tolist() == [3, 4] and e.loc[3, "original"] == 2
    assert e.loc[1, "color"] == 4 and pd.isna(e.loc[2, "color"])
    assert list(e["quantities"]) == [("qq",), ("qq-",), (), ()]
    assert list(e["no_refine"]) == [False, False, False, True]
    f = d.facets
    assert f.loc[1, "edges"] == (1, 2, 3, 4)
    assert f.loc[1, "tags"] == ((1, 2), (3, 4))
    assert (f.loc[1, "color"], f.loc[1, "backcolor"]) == (3, 15)
    b = d.bodies
    assert b.loc[1, "lagrange_multiplier"] == 1.5 and b.loc[1, "actual_volume"] == 0.75
    assert body_areas(d)[1] == pytest.approx(0.75, rel=REL)
    assert d.read_section.strip().startswith("gogo")


def test_datafile_without_read_section() -> None:
    text = HAND_WRITTEN.split("READ")[0]
    with pytest.raises(DumpParseError, match="'bodies' section"):
        parse_dump_text(text)
    assert len(parse_dump_text(text, require_read=False).bodies) == 1


# ------------------------------------------------------------------ malformed input


def line_of(text: str, needle: str) -> int:
    """1-based number of the first line containing needle."""
    for i, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            return i
    raise AssertionError(needle)


def write(tmp_path: Path, text: str, name: str = "bad.dmp") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def expect_error(path: Path, line: int | None = None, match: str | None = None) -> str:
    with pytest.raises(DumpParseError) as info:
        parse_dump(path)
    err = info.value
    msg = str(err)
    assert str(path) in msg
    m = re.search(r"line (\d+)", msg)
    assert m is not None, msg
    assert int(m.group(1)) == err.line
    if line is not None:
        assert err.line == line, msg
    if match is not None:
        assert re.search(match, msg), msg
    return msg


REFINED = (FIXTURES / "lens_d_refined.dmp").read_text()
READ_AT = REFINED.index("\nread\n")


def cut_offsets() -> list[int]:
    """Line starts and mid-line positions all over the part before 'read'."""
    starts = [0] + [m.end() for m in re.finditer("\n", REFINED[:READ_AT])]
    offsets = set()
    for a, b in zip(starts, [*starts[1:], READ_AT], strict=True):
        offsets.update({a, (a + b) // 2, max(a, b - 2)})
    offsets.update({READ_AT, READ_AT + 3})  # just before 'read', and "rea"
    return sorted(offsets)


def test_truncated_everywhere_raises(tmp_path: Path) -> None:
    for offset in cut_offsets():
        text = REFINED[:offset]
        path = write(tmp_path, text, f"cut{offset}.dmp")
        msg = expect_error(path)
        line = int(re.search(r"line (\d+)", msg).group(1))  # type: ignore[union-attr]
        assert 1 <= line <= max(1, text.count("\n") + 1), (offset, msg)


def test_truncated_specific_places(tmp_path: Path) -> None:
    # file ends after a complete edge line: reported at the last line, names the section
    cut = REFINED.index("\n", REFINED.index(" 12      11   18")) + 1
    expect_error(
        write(tmp_path, REFINED[:cut]),
        line=line_of(REFINED, " 12      11   18"),
        match=r"end of file in the 'edges' section.*'faces'",
    )
    # line cut after the first coordinate of vertex 8
    start = REFINED.index("\n  8 ") + 1
    cut = start + len("  8                1.5")
    expect_error(
        write(tmp_path, REFINED[:cut]),
        line=line_of(REFINED, "  8       "),
        match="expected 2 numeric coordinates for vertex 8, got 1",
    )
    # (where the file is cut: marker and characters kept past it, error message)
    cuts = [
        ("vel {0.5,", len("vel {0.5,"), r"unterminated '\{'"),  # inside an array value
        ("/*actual: 0.19", 9, r"unterminated /\* comment"),  # inside body 2's comment
        ("volume 1.4", len("volume"), "expected a number after 'volume' in body 1"),
        ("PARAMETER lens_area", len("PARAMETER lens_area"),
         "expected a value for PARAMETER lens_area"),  # in the top section
    ]
    for marker, keep, match in cuts:
        cut = REFINED.index(marker) + keep
        expect_error(write(tmp_path, REFINED[:cut]), line=line_of(REFINED, marker), match=match)
    cut = REFINED.index("vertices ")
    expect_error(write(tmp_path, REFINED[:cut]), match="top section.*'vertices'")
    # in the continuation line of a face
    cut = REFINED.index("               -15 6 7") + len("               -15 6")
    expect_error(write(tmp_path, REFINED[:cut]), match="'faces' section")


def replace_line(text: str, needle: str, old: str, new: str) -> tuple[str, int]:
    lines = text.split("\n")
    n = line_of(text, needle)
    assert old in lines[n - 1]
    lines[n - 1] = lines[n - 1].replace(old, new, 1)
    return "\n".join(lines), n


@pytest.mark.parametrize(
    ("needle", "old", "new", "match"),
    [
        # a garbage coordinate
        (" 10   1.32299097076713", "1.32299097076713", "1.3229x9", r"coordinates for vertex 10"),
        (" 10   1.32299097076713", "0.337026300269442", "abc", r"got 1, then 'abc'"),
        # too many coordinates
        (" 10   1.32299097076713", " vkind", " 0.5 vkind", r"expected 2 numeric coord.*got 3"),
        # an edge referring to a missing vertex
        (" 17      15   10", "15   10", "15   99", r"edge 17 refers to vertex 99"),
        (" 17      15   10", "15   10     original 9", "15", r"expected 2 vertex ids"),
        (" 17      15   10", "original 9", "original", r"expected an integer after 'original'"),
        (" 17      15   10", "visc 1.5", "visc one", r"expected a number for attribute 'visc'"),
        (" 17      15   10", "film 1", "film 1.5", r"expected an integer for attribute 'film'"),
        (" 17      15   10", "film 1", "flim 1", r"unexpected token 'flim' in edge 17"),
        (" 17      15   10", " 17 ", " 16 ", r"duplicate edge id 16"),
        ("vel {0.5,-0.25}", "{0.5,-0.25}", "{0.5}", r"shape \[2\].*shape \[1\]"),
        ("  2       2  volume 0.2", "2  volume", "7  volume", r"body 2 refers to facet 7"),
        ("  2       2  volume 0.2", "  2       2", "  x       2", r"expected a positive body"),
        ("  1   1 8 16 9", "16 9", "16 0", r"facet id 0|edge id 0"),
        ("SPACE_DIMENSION 2", "2", "two", r"expected an integer after SPACE_DIMENSION"),
        ("define vertex attribute vel", "real[2]", "real[n]", r"array dimension"),
        ("PARAMETER p_down", "0.25", "1/4", r"numeric value for PARAMETER p_down"),
        ("bodies  /* facets */", "bodies", "edges", r"unexpected section keyword 'edges'"),
    ],
)
def test_malformed_line(tmp_path: Path, needle: str, old: str, new: str, match: str) -> None:
    text, n = replace_line(REFINED, needle, old, new)
    expect_error(write(tmp_path, text), line=n, match=match)


def test_error_in_continued_line_reports_physical_line(tmp_path: Path) -> None:
    text, n = replace_line(REFINED, "               -9 -16 -8", "-16", "-99")
    msg = expect_error(write(tmp_path, text), line=n, match="facet 2 refers to edge 99")
    assert "-99" in msg  # the offending line is quoted


def test_error_is_value_error_and_picklable() -> None:
    with pytest.raises(ValueError) as info:
        parse_dump_text("string\nvertices\n1 0\nread\n", source="mem.dmp")
    err = info.value
    assert isinstance(err, DumpParseError)
    assert (err.source, err.line) == ("mem.dmp", 3)
    assert str(err).startswith("mem.dmp, line 3: expected 3 numeric coordinates for vertex 1")
    again = pickle.loads(pickle.dumps(err))
    assert str(again) == str(err) and again.line == 3


# ------------------------------------------------------------------ the real Evolver

EVOLVER_BINARIES = ["evolver-nox-d", "evolver-nox-ld", "evolver-nox-q", "evolver"]


def find_evolver() -> str | None:
    for name in EVOLVER_BINARIES:
        path = shutil.which(name)
        if path:
            return path
    return None


def test_regenerate_with_real_evolver(tmp_path: Path) -> None:
    evolver = find_evolver()
    if evolver is None:
        pytest.skip(f"no Surface Evolver binary on PATH (looked for {EVOLVER_BINARIES})")
    for name in ("lens.fe", "make_dumps.cmd"):
        shutil.copy(FIXTURES / name, tmp_path / name)
    (tmp_path / "stub.cmd").write_text('prefix := "run"\nread "make_dumps.cmd"\nquit\n')
    proc = subprocess.run(
        [evolver, "-x", "-f", "stub.cmd", "lens.fe"],
        cwd=tmp_path,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    checks = read_checks(proc.stdout)
    assert sorted(checks) == ["run_gaps", "run_initial", "run_refined"]
    for tag, c in checks.items():
        assert_round_trip(parse_dump(tmp_path / f"{tag}.dmp"), c)
