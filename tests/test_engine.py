"""The engine's seams: boundaries and vertex kinds from one definition, effects from one
registry, one output protocol (no Evolver binary needed)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from evolver_wrap.boundaries import VK, Constraints, channel_boundaries
from evolver_wrap.render import TEMPLATE_DIRS, render
from evolver_wrap.scene import Scene
from evolver_wrap.topology import Topology

#: a literal vertex kind or constraint id where the one definition's name belongs
LITERAL = re.compile(r"vkind\s*(==|!=|:=)\s*\d|\bvkind \d|on_constraint \d|constraints? \d"
                     r"|cc == [1-9]")


def _templates() -> list[Path]:
    return sorted(p for d in TEMPLATE_DIRS for p in d.rglob("*.j2"))


def test_no_literal_constraint_ids_or_vertex_kinds_in_templates():
    hits = [f"{p.name}:{i}: {line.strip()}" for p in _templates()
            for i, line in enumerate(p.read_text().splitlines(), 1) if LITERAL.search(line)]
    assert not hits, "\n".join(hits)


def test_the_datafile_takes_its_constraints_from_the_boundaries():
    scene = Scene.from_dict({"foam": {"kind": "random", "bubbles": 12, "seed": 2},
                             "obstacle": {"x": 0.6, "y": 0.5, "radius": 0.15},
                             "drive": {"velocity": 1.0}})
    r = render(scene)
    names = [b.name for b in r.topology.boundaries]
    assert names == ["bottom", "top", "above_bottom", "below_top", "obstacle",
                     "outside_obstacle"]
    declared = [int(m) for m in re.findall(r"^constraint (\d+)", r.datafile, re.M)]
    assert declared == [b.constraint for b in r.topology.boundaries]
    con = Constraints(r.topology.boundaries)
    assert f"constraints {con.film_limits} " in r.datafile
    assert con.film_limits == "3 4 6" and con.walls == [1, 2, 5]
    # the obstacle's contacts are found by its constraint's id in the scripts
    assert f"on_constraint {con.obstacle}" in r.script


def test_constraint_ids_are_unique_and_named():
    con = Constraints(channel_boundaries(False))
    assert (con.bottom, con.top) == (1, 2)
    assert "obstacle" not in con
    with pytest.raises(AttributeError, match="no boundary 'obstacle'"):
        _ = con.obstacle
    b = channel_boundaries(False)
    with pytest.raises(ValueError, match="share a constraint id"):
        Constraints([*b, b[0]])
    assert VK.items() == {"interior": 0, "junction": 1, "wall_contact": 2, "fixed": 3,
                          "apex": 4}


def test_old_topology_json_reads_with_the_channel_boundaries(tmp_path):
    """A topology.json written before boundaries were listed reads back with the channel's
    (and the obstacle's, when a contact sits on it)."""
    scene = Scene.from_dict({"foam": {"kind": "random", "bubbles": 12, "seed": 2},
                             "obstacle": {"x": 0.6, "y": 0.5, "radius": 0.15}})
    d = render(scene).topology.to_dict()
    del d["boundaries"]
    assert [b.name for b in Topology.from_dict(d).boundaries][-1] == "outside_obstacle"
    lens = render(Scene()).topology.to_dict()
    del lens["boundaries"]
    assert len(Topology.from_dict(lens).boundaries) == 4


def test_every_line_kind_round_trips_through_its_printf_and_the_parser():
    """The printf statement generated for a line kind, filled as Evolver fills it, parses
    back to the values (the TS row, a T1 line, a STATUS with a reason, DUMP)."""
    from evolver_wrap import protocol

    def printed(statement: str, *values: object) -> str:
        fmt = statement.split('"')[1].replace("\\n", "")
        return fmt % values

    t1 = printed(protocol.emit("T1", "t_now", '"wall"', "x", "y", "f", "a", "b", "c", "d",
                               "tv"), 0.5, 1.25, 0.75, 4, 2, 3, 1, -2, 0.51)
    rec = protocol.parse(t1)
    assert rec.tag == "T1" and rec["kind"] == "wall" and rec["right_after"] == -2
    assert rec["t_vanish"] == pytest.approx(0.51)
    old = protocol.parse("T1 0.5 wall 1.25 0.75 4 2 3 1 -5")  # a line of an older script
    assert old["t_vanish"] == -1.0
    status = printed(protocol.emit("STATUS", '"failed"', "fail_reason"), "area_jump_region_3")
    assert protocol.parse(status).values == {"status": "failed",
                                             "reason": "area_jump_region_3"}
    assert protocol.parse("DUMP dumps/step_t3.dmp")["t"] == -1.0
    assert protocol.parse("TS 0.1 2 3").items == ["0.1", "2", "3"]  # Evolver's own digits
    assert protocol.parse("T1 0.5 wall 1.25") is None  # a line cut short
    assert protocol.parse("Enter command: T1 0.5") is None  # not the protocol's


def test_a_row_of_the_wrong_width_is_counted_not_lost_silently(tmp_path):
    from evolver_wrap.tables import CsvTable

    t = CsvTable(tmp_path / "x.csv", append=False, columns=["t", "a"])
    assert t.row(["0", "1"]) and not t.row(["0", "1", "2"])
    t.close()
    assert t.dropped == 1
