"""The T1 and T2 logs of a run: every topological change the script made (the ``T1 ...``
lines of ``evolver.log``, printed by the t1 block) as ``t1.csv``, every bubble that shrank
away (the ``T2 ...`` lines, printed by the t2 block) as ``t2.csv``, and their numbers for
the summary.

A line ``T1 t kind x y film left_before right_before left_after right_after t_vanish`` gives
the time, the kind, the place, a film id and the regions (body ids, 0 the downstream gas; a
boundary as -c, c its constraint) on its two sides before and after, and the time the film
would have reached zero length, extrapolated from its length and rate at the swap
(``t_vanish``; -1 in the log, empty in ``t1.csv``, where there is none: a region leaving
the boundary, a film not shrinking; logs of before it have no such field). ``t1.csv`` adds the
regions' names from ``topology.json`` (``bubble_7``, ...; the walls ``wall_bottom`` (y = 0)
and ``wall_top`` (y = H), the obstacle ``obstacle``, another boundary ``boundary_<c>``). The kinds:

* ``interior``: a film between two junctions swapped; it keeps its id, the regions it
  separates change.
* ``wall``: a T1 at a boundary. Either a junction reached it (the film, its id, from the
  junction to the boundary vanished: before, its two regions; after, the region that now
  touches the boundary between the two new contacts, and the boundary), or a region left it
  (before, that region and the boundary; after, the new film's id and its two regions).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

from . import protocol
from .boundaries import BOTTOM, OBSTACLE, TOP
from .files import atomic_write_text
from .topology import Topology

T1_FILE = "t1.csv"
T2_FILE = "t2.csv"
#: t2.csv: the time (the state after the step that removed it), the bubble's number, where
#: its junctions merged, and the area it had then (gas gone to no one)
T2_COLUMNS = ["t", "bubble", "x", "y", "area_before"]
#: Names of the boundary constraints in t1.csv (boundaries.py: y = 0, y = H, the obstacle).
BOUNDARY_NAMES = {BOTTOM.constraint: "wall_bottom", TOP.constraint: "wall_top",
                  OBSTACLE.constraint: "obstacle"}
T1_COLUMNS = ["t", "kind", "x", "y", "film", "left_before", "right_before", "left_after",
              "right_after", "regions_before", "regions_after", "t_vanish"]


def parse_t1_lines(lines: list[str], topo: Topology | None) -> tuple[list[dict[str, Any]], int]:
    """The T1 rows of a log's lines, and the number of refused swaps (``T1REFUSED``)."""
    names = {r.id: r.name for r in topo.regions} if topo is not None else {}

    def name(rid: int) -> str:
        if rid < 0:
            return BOUNDARY_NAMES.get(-rid, f"boundary_{-rid}")
        return names.get(rid, f"region_{rid}")

    rows, refused = [], 0
    for rec in protocol.parse_lines(lines, "T1REFUSED", "T1"):
        if rec.tag == "T1REFUSED":
            refused += 1
            continue
        lb, rb, la, ra = (rec[k] for k in ("left_before", "right_before", "left_after",
                                           "right_after"))
        t_vanish = rec["t_vanish"]
        rows.append({"t": rec["t"], "kind": rec["kind"], "x": rec["x"], "y": rec["y"],
                     "film": rec["film"], "left_before": name(lb), "right_before": name(rb),
                     "left_after": name(la), "right_after": name(ra),
                     "regions_before": f"{name(lb)}|{name(rb)}",
                     "regions_after": f"{name(la)}|{name(ra)}",
                     "t_vanish": t_vanish if t_vanish >= 0 else None})
    return rows, refused


def write_t1_log(out: Path, log: Path, topo: Topology | None) -> dict[str, Any]:
    """Write ``out/t1.csv`` from the log; the summary's fields ``n_t1``, ``n_t1_refused``,
    ``t_first_t1`` (the time of the first change) and ``t_first_t1_vanish`` (its film's
    extrapolated vanishing time: independent of the threshold ``t1_length``), null with a
    reason when there is none."""
    rows, refused = parse_t1_lines(_log_lines(log), topo)
    _write_rows(out / T1_FILE, T1_COLUMNS, rows)
    first_row = min(rows, key=lambda r: r["t"], default=None)
    first = first_row["t"] if first_row else None
    vanish = first_row["t_vanish"] if first_row else None
    fields: dict[str, Any] = {"n_t1": len(rows), "n_t1_refused": refused, "t_first_t1": first,
                              "t_first_t1_vanish": vanish}
    if first is None:
        fields["t_first_t1_reason"] = "no T1 in the run"
    if vanish is None:
        fields["t_first_t1_vanish_reason"] = ("no T1 in the run" if first is None else
                                              "the first change's film was not shrinking "
                                              "(or it was a region leaving the boundary)")
    return fields


def _log_lines(log: Path) -> list[str]:
    return (log.read_text(errors="replace") if log.exists() else "").splitlines()


def _write_rows(path: Path, columns: list[str], rows: list[dict[str, Any]]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def parse_t2_lines(lines: list[str]) -> list[dict[str, Any]]:
    """The T2 rows of a log's lines (``T2 t bubble x y area_before``)."""
    return [{c: rec[c] for c in T2_COLUMNS} for rec in protocol.parse_lines(lines, "T2")]


def write_t2_log(out: Path, log: Path, topo: Topology | None = None) -> dict[str, Any]:
    """Write ``out/t2.csv`` (every bubble that shrank away, :data:`T2_COLUMNS`) from the
    log; the summary's ``n_t2`` and ``t2_area_lost`` (the areas the bubbles had when they
    were removed: the gas that left the foam)."""
    rows = parse_t2_lines(_log_lines(log))
    _write_rows(out / T2_FILE, T2_COLUMNS, rows)
    return {"n_t2": len(rows), "t2_area_lost": float(sum(r["area_before"] for r in rows))}
