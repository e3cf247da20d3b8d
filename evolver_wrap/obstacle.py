"""The force of a foam on its obstacle: the summary's drag, and an independent check from a
dump (the momentum balance of a static foam).

Convention: the force *exerted by the foam on the obstacle*, +x downstream (the
time-series columns ``obstacle_force_x``, ``obstacle_force_y``, computed in Evolver by
fe_scripts/blocks/obstacle.cmd.j2). ``obstacle_drag`` in summary.json is the mean of
``obstacle_force_x`` over the run's last ``steady_window`` (the last steady window of a
steady run; the window before the run stopped otherwise, e.g. before a contact on the
obstacle needs a wall T1; the static value of a static run).

A static foam is in mechanical equilibrium: the forces on the gas and films from outside
add up to zero. The walls (frictionless, y = 0 and H) take only y-forces; the driving
bubble's fixed upstream end takes P_d H in -x; so F_x(obstacle) = P_d H and
F_y(obstacle) = -F_y(walls) (:func:`static_balance` measures both sides from a dump).
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import pandas as pd

from . import protocol
from .boundaries import BOTTOM as _BOTTOM
from .boundaries import OBSTACLE as _OBSTACLE
from .boundaries import TOP as _TOP
from .dump import Dump
from .scene import Scene

BOTTOM, TOP, OBSTACLE = _BOTTOM.constraint, _TOP.constraint, _OBSTACLE.constraint


def drag_fields(ts: pd.DataFrame, scene: Scene) -> dict[str, Any]:
    """summary.json's ``obstacle_drag`` (mean x-force over the last steady_window of the
    run), ``obstacle_lift`` (the same for y) and ``obstacle_drag_window`` [t0, t1]."""
    if "obstacle_force_x" not in ts.columns or ts.empty:
        return {}
    t_end = float(ts["t"].iloc[-1])
    tail = ts[ts["t"] >= t_end - scene.numerics.steady_window] if scene.dynamic else ts.tail(1)
    return {"obstacle_drag": float(tail["obstacle_force_x"].mean()),
            "obstacle_lift": float(tail["obstacle_force_y"].mean()),
            "obstacle_drag_window": [float(tail["t"].iloc[0]), t_end]}


def _edge_regions(d: Dump) -> dict[int, list[tuple[int, int]]]:
    """For each edge id, the (body id, sign) of the facets it bounds (+1: the body's facet
    runs along the edge, the body is on its left)."""
    facet_body: dict[int, int] = {}
    for bid, body in d.bodies.iterrows():
        for f in body["facets"]:
            facet_body[abs(int(f))] = int(bid)
    out: dict[int, list[tuple[int, int]]] = {}
    for fid, facet in d.facets.iterrows():
        for e in facet["edges"]:
            out.setdefault(abs(int(e)), []).append((facet_body[int(fid)], 1 if e > 0 else -1))
    return out


def static_balance(d: Dump, pressures: dict[int, float], disc: tuple[float, float, float],
                   width: float) -> dict[str, float]:
    """Both sides of the static momentum balance, measured on a dump: the obstacle's force
    from the region pressures on its arcs (each region's arcs found from its facet's
    open end) and the films' tensions at its contacts; the walls' y-force (pressures on
    the wall pieces, films' tensions at the wall contacts); the fixed end's x-force.
    ``pressures``: body id -> pressure (0 for the downstream gas)."""
    cx, cy, r = disc
    xy = d.vertices[["x", "y"]]
    e = d.edges
    film = e["film"] if "film" in e.columns else pd.Series(0, index=e.index)
    cons = d.vertices["constraints"]
    regions = _edge_regions(d)
    fx = fy = 0.0
    wall_y = 0.0
    end_x = 0.0
    for eid, row in e.iterrows():
        a, b = int(row["v1"]), int(row["v2"])
        pa, pb = xy.loc[a].to_numpy(float), xy.loc[b].to_numpy(float)
        if film[eid] > 0:
            # a film pulls its contact along its end tangent, which the contact rule keeps
            # along the boundary's normal (the end segment differs by kappa l / 2)
            gam = float(row["tension"])
            for v in (a, b):
                p = xy.loc[v].to_numpy(float)
                if OBSTACLE in cons[v]:
                    fx += gam * (p[0] - cx) / r
                    fy += gam * (p[1] - cy) / r
                elif BOTTOM in cons[v]:
                    wall_y += gam
                elif TOP in cons[v]:
                    wall_y -= gam
            continue
        owners = regions.get(int(eid), [])
        if not owners:
            continue
        p = pressures.get(owners[0][0], 0.0)
        if BOTTOM in row["constraints"]:
            wall_y -= p * abs(pb[0] - pa[0])
        elif TOP in row["constraints"]:
            wall_y += p * abs(pb[0] - pa[0])
        elif bool(row["fixed"]):
            end_x -= p * abs(pb[1] - pa[1])   # the driving gas pushes the fixed end upstream
    # the arcs: each region's facet ends at E and starts at S (open across the obstacle)
    for bid, body in d.bodies.iterrows():
        for f in body["facets"]:
            loop = list(d.facets.loc[abs(int(f)), "edges"])
            first, last = loop[0], loop[-1]
            s = int(e.loc[abs(first), "v1" if first > 0 else "v2"])
            en = int(e.loc[abs(last), "v2" if last > 0 else "v1"])
            if s == en:
                continue
            ts_ = math.atan2(xy.loc[s, "y"] - cy, xy.loc[s, "x"] - cx)
            te = math.atan2(xy.loc[en, "y"] - cy, xy.loc[en, "x"] - cx)
            te = ts_ + (te - ts_) % (2 * math.pi)  # counter-clockwise from S to E
            p = pressures.get(int(bid), 0.0)
            fx += -p * r * (math.sin(te) - math.sin(ts_))
            fy += -p * r * (math.cos(ts_) - math.cos(te))
    return {"obstacle_x": fx, "obstacle_y": fy, "walls_y": wall_y, "end_x": end_x,
            "residual_x": fx + end_x, "residual_y": fy + wall_y}


#: Evolver commands that minimise a dump at its current areas and print the force.
QUASI_STATIC_CMD = """// evolver_wrap: the static foam at the areas of a dump (minimised_force)
// Gradient steps only: a loaded foam is near states that want a T1 (the Hessian has
// negative eigenvalues there, and Newton steps blow the mesh up).
foreach body bb do set bb target bb.volume;
conj_grad on;
for (rnd := 1; rnd <= {rounds}; rnd += 1) {{ g {steps}; regrid() }};
static_pressures();
{qs_line};
dump "qs.dmp";
quit
"""


def minimised_force(dump: Path, work: Path, timeout_s: float = 600.0, rounds: int = 6,
                    steps: int = 500) -> dict[str, float]:
    """The force on the obstacle of the static foam reached from a run's dump by Evolver's
    own minimisation at the dump's areas (the quasi-static force at that state): x, y, the
    driving bubble's static pressure, and the CPU seconds it took."""
    from .evolver import find_binary, launch

    work.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(dump, work / "start.dmp")
    qs_line = protocol.emit("QS", "obstacle_force_x()", "obstacle_force_y()", "pres[1]")
    (work / "qs.cmd").write_text(QUASI_STATIC_CMD.format(rounds=rounds, steps=steps,
                                                         qs_line=qs_line))
    lines: list[str] = []
    res = launch(find_binary("d"), "start.dmp", "qs.cmd", work, work / "qs.log", timeout_s,
                 on_line=lines.append)
    found = protocol.parse_lines(lines, "QS")
    if not found:
        raise RuntimeError(f"no force from the minimisation of {dump} (log {work / 'qs.log'})")
    return {**found[-1].values, "cpu_s": res.cpu_s}
