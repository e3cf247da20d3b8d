#!/usr/bin/env python3
"""Quasi-static limit of a staircase of 6 (A = 0.25): the V_d -> 0 intercepts of its
differences from Evolver's energy minimisation, for each corner rule (docs/foams.md).

For V_d = 0.05, 0.1, 0.2 (steady runs, steady_tol 2e-4, t_max 3) against the static run at
the same areas: the largest differences of the junction positions (foam frame), the bubble
pressures, the pressure jumps across films between two bubbles and the driving pressure,
each fitted by a line in V_d. The reference is the downstream gas at 0 in both runs.
With the paper corner rule (end segments at the rule's angle) the pressures' intercept is
0.014; with the default (end tangents) ~2e-4.

    python bench/quasi_static.py                       # both rules: ~2 x 40 CPU s
    python bench/quasi_static.py --rules extrapolated

Prints a table; runs go to --runs (reused when finished).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from evolver_wrap.run import Run, run
from evolver_wrap.scene import Scene

VELOCITIES = (0.05, 0.1, 0.2)


def _run(scene: Scene, path: Path) -> Run:
    if (path / "summary.json").exists():
        return Run(path)
    return run(scene, path, progress=False)


def _pressures(r: Run) -> dict[int, float]:
    topo = r.topology
    last = r.bubbles[r.bubbles["t"] == r.bubbles["t"].max()].set_index("bubble")["pressure"]
    p = {0: 0.0, topo.driving.id: float(r.timeseries["drive_pressure"].iloc[-1])}
    p.update({b.id: float(last.loc[b.number]) for b in topo.bubbles})
    return p


def _junctions(r: Run) -> np.ndarray:
    v = r.geometry().vertices
    j = v.loc[v["vkind"] == 1, ["x", "y"]].to_numpy(float)
    j = j[np.argsort(j[:, 0])]
    j[:, 0] -= j[:, 0].mean()
    return j


def intercepts(rule: str, runs: Path) -> dict[str, tuple[float, float]]:
    """(slope, intercept) of each difference against V_d."""
    base = Scene.from_dict({"foam": {"kind": "staircase", "bubbles": 6, "bubble_area": 0.25},
                            "numerics": {"corner_rule": rule}})
    static = _run(base, runs / rule / "static")
    p0, j0 = _pressures(static), _junctions(static)
    topo = static.topology
    ids = [b.id for b in topo.bubbles]
    inner = [f for f in topo.films if f.left in ids and f.right in ids]
    d: dict[str, list[float]] = {"junctions": [], "bubble P": [], "film jump": [], "P_d": []}
    for v in VELOCITIES:
        r = _run(base.with_overrides({"drive.velocity": v, "numerics.t_max": 3.0,
                                      "numerics.steady_tol": 2e-4}), runs / rule / f"v{v}")
        if r.summary["status"] != "steady":
            raise SystemExit(f"{rule} V_d {v}: {r.summary['status']} ({r.summary['reason']})")
        p = _pressures(r)
        d["junctions"].append(float(np.abs(_junctions(r) - j0).max()))
        d["bubble P"].append(max(abs(p[i] - p0[i]) for i in ids))
        d["film jump"].append(max(abs((p[f.left] - p[f.right]) - (p0[f.left] - p0[f.right]))
                                  for f in inner))
        d["P_d"].append(p[topo.driving.id] - p0[topo.driving.id])
    return {k: tuple(np.polyfit(VELOCITIES, x, 1)) for k, x in d.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rules", nargs="+", default=["paper", "extrapolated"])
    ap.add_argument("--runs", type=Path, default=Path("runs/bench_quasi_static"))
    args = ap.parse_args()
    print("| corner rule | difference | slope | V_d -> 0 intercept |")
    print("|---|---|---|---|")
    for rule in args.rules:
        for what, (slope, c) in intercepts(rule, args.runs).items():
            print(f"| {rule} | {what} | {slope:.4g} | {c:.3g} |")


if __name__ == "__main__":
    main()
