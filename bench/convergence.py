#!/usr/bin/env python3
"""Measured convergence order of the default numerics (issue 14): h, P_d and phi, dry.

The default (``fast``) protocol's mesh and time step are scaled together by a factor f
(segment_min, segment_max, end_segment_max, interior_segment_min and dt all times f: f = 1 is
the default, f = 0.5 has half the segments and half the step), on three or more meshes. Each
run starts cold, switches the stop rule off and runs to a fixed ``t_max``; its value is the
mean over the last ``avg`` time units (no stop rule in the orders). Errors are against the
dry-limit theory (``evolver_wrap.theory.steady_lens``, exact to ~1e-10); the order between two
meshes is log(e1/e2) / log(f1/f2), and a least-squares slope over all meshes of a series.

Series: the default corner rule (``extrapolated``: corner conditions on the end tangents) on
every case, and the paper's corner rule (conditions on the end segments) on the standard case
beside it, which shows the first order that the default removes.

    python bench/convergence.py              # 2 cases x 3 meshes (+ paper rule): ~15 CPU min
    python bench/convergence.py --finest     # + f = 0.35
    python bench/convergence.py --quick      # smoke check: one case, f = 2, 1.4, short runs
    python bench/convergence.py --replot     # table and figure again from the CSV

Writes ``convergence_order.csv``, ``convergence_order.md`` and ``convergence_order.png`` to
``--out`` (``quick_`` prefix with ``--quick``). Runs go to ``--runs`` (deleted first).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from evolver_wrap import theory
from evolver_wrap.files import atomic_write_text
from evolver_wrap.run import run
from evolver_wrap.scene import DEFAULT_SCENE, PRESETS

QUANTITIES = ("height", "drive_pressure", "phi")
SHORT = {"height": "h", "drive_pressure": "P_d", "phi": "phi"}
#: the keys scaled with the mesh factor f (all lengths of the mesh, and dt)
SCALED = ("segment_min", "segment_max", "end_segment_max", "interior_segment_min", "dt")
#: (case name, lens area, V_d, t_max, averaging window)
#: (t_max 3: the slowest relaxation, phi's, has a time constant ~0.22 at V_d 2, so its transient
#: at t = 2.6-3.0 is below 1e-6 relative; at t_max 2 it was ~1e-4, the size of the errors)
CASES = (("dry A0.205 V2", 0.205, 2.0, 3.0, 0.4), ("dry A0.131 V3", 0.131, 3.0, 3.0, 0.4))
FACTORS = (2.0, 1.0, 0.5)


@dataclass(frozen=True)
class Job:
    case: str
    area: float
    velocity: float
    t_max: float
    avg: float
    rule: str  #: corner rule
    factor: float  #: mesh and dt scale against the default preset

    @property
    def name(self) -> str:
        return f"{self.case.replace(' ', '_')}__{self.rule}__f{self.factor:g}"

    def overrides(self) -> dict[str, Any]:
        fast = PRESETS["fast"]
        ov: dict[str, Any] = {f"numerics.{k}": fast[k] * self.factor for k in SCALED}
        ov.update({"lens.area": self.area, "drive.velocity": self.velocity,
                   "numerics.corner_rule": self.rule, "numerics.t_max": self.t_max,
                   "numerics.steady_tol": 1e-12,
                   "numerics.report_interval": max(1e-3, ov["numerics.dt"])})
        return ov


def plan(quick: bool, finest: bool) -> list[Job]:
    if quick:
        name, area, v, _, _ = CASES[1]
        return [Job(name, area, v, 0.5, 0.2, "extrapolated", f) for f in (2.0, 1.4)]
    factors = FACTORS + ((0.35,) if finest else ())
    jobs = [Job(c, a, v, t, w, "extrapolated", f) for c, a, v, t, w in CASES for f in factors]
    c, a, v, t, w = CASES[0]
    jobs += [Job(c, a, v, t, w, "paper", f) for f in FACTORS]
    return jobs


def run_job(job: Job, runs: Path) -> dict[str, Any]:
    """Run one job (real Evolver) and return its row: late means, errors, cost."""
    out = runs / job.name
    if out.exists():
        shutil.rmtree(out)
    scene = DEFAULT_SCENE.with_overrides(job.overrides())
    load0 = os.getloadavg()[0]
    r = run(scene, out, progress=False)
    ts = r.timeseries
    tail = ts[ts["t"] >= ts["t"].iloc[-1] - job.avg]
    th = theory.steady_lens(job.area, job.velocity)
    row: dict[str, Any] = {"case": job.case, "rule": job.rule, "factor": job.factor,
                           "segment_min": scene.numerics.segment_min, "dt": scene.numerics.dt,
                           "status": r.summary["status"], "t_end": r.summary["t_end"],
                           "steps": r.summary["steps"], "n_vertices": r.summary["n_vertices"],
                           "cpu_s": r.summary["cpu_s"],
                           "lens_area_drift": r.summary["lens_area_drift"],
                           "load_start": load0, "load_end": os.getloadavg()[0]}
    for q in QUANTITIES:
        val = float(tail[q].mean())
        row[q] = val
        row[f"ref_{q}"] = float(getattr(th, q))
        row[f"err_{q}"] = val / float(getattr(th, q)) - 1
    return row


def orders(table: pd.DataFrame) -> pd.DataFrame:
    """Pairwise orders between consecutive meshes and the least-squares slope per series."""
    rows = []
    for (case, rule), g in table.groupby(["case", "rule"], sort=False):
        g = g.sort_values("factor", ascending=False)
        for q in QUANTITIES:
            e = g[f"err_{q}"].abs().to_numpy()
            f = g["factor"].to_numpy()
            for i in range(len(g) - 1):
                rows.append({"case": case, "rule": rule, "quantity": q,
                             "from": f[i], "to": f[i + 1], "err_from": e[i], "err_to": e[i + 1],
                             "order": math.log(e[i] / e[i + 1]) / math.log(f[i] / f[i + 1])})
            slope = float(np.polyfit(np.log(f), np.log(e), 1)[0]) if len(g) >= 3 else math.nan
            rows.append({"case": case, "rule": rule, "quantity": q, "from": f[0], "to": f[-1],
                         "err_from": e[0], "err_to": e[-1], "order": slope, "fit": True})
    out = pd.DataFrame(rows)
    if "fit" not in out:
        out["fit"] = False
    out["fit"] = out["fit"].fillna(False).astype(bool)
    return out


def markdown(table: pd.DataFrame, order: pd.DataFrame) -> str:
    lines = ["| case | corner rule | f | segment_min | dt | status | CPU s | err h | err P_d "
             "| err phi |", "|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in table.iterrows():
        lines.append(f"| {r['case']} | {r['rule']} | {r['factor']:g} | {r['segment_min']:g} "
                     f"| {r['dt']:g} | {r['status']} | {r['cpu_s']:.1f} "
                     f"| {100 * r['err_height']:+.4f}% | {100 * r['err_drive_pressure']:+.4f}% "
                     f"| {100 * r['err_phi']:+.4f}% |")
    lines += ["", "| case | corner rule | quantity | meshes f | order |", "|---|---|---|---|---|"]
    for _, r in order.iterrows():
        what = (f"fit {r['from']:g}..{r['to']:g}" if r["fit"] else f"{r['from']:g} -> {r['to']:g}")
        lines.append(f"| {r['case']} | {r['rule']} | {SHORT[r['quantity']]} | {what} "
                     f"| {r['order']:.2f} |")
    return "\n".join(lines) + "\n"


def plot(table: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharex=True)
    for ax, q in zip(axes, QUANTITIES, strict=True):
        for (case, rule), g in table.groupby(["case", "rule"], sort=False):
            g = g.sort_values("factor")
            ax.loglog(g["factor"], g[f"err_{q}"].abs(), "o-" if rule != "paper" else "s--",
                      label=f"{case}, {rule} corners")
        f = np.array(sorted(table["factor"].unique()))
        e0 = table[f"err_{q}"].abs().max()
        ax.loglog(f, e0 * (f / f.max()) ** 2, ":", color="gray", label="order 2")
        ax.loglog(f, e0 * (f / f.max()), "-.", color="gray", label="order 1")
        ax.set_xlabel("mesh and dt factor f (1 = default)")
        ax.set_ylabel(f"|relative error| of {SHORT[q]}")
        ax.set_title(SHORT[q])
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write(table: pd.DataFrame, out: Path, prefix: str) -> str:
    out.mkdir(parents=True, exist_ok=True)
    order = orders(table)
    md = markdown(table, order)
    atomic_write_text(out / f"{prefix}convergence_order.csv", table.to_csv(index=False))
    atomic_write_text(out / f"{prefix}convergence_order.md", md)
    plot(table, out / f"{prefix}convergence_order.png")
    return md


def main(argv: Sequence[str] | None = None) -> int:
    here = Path(__file__).resolve().parent
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="smoke check (short runs)")
    ap.add_argument("--finest", action="store_true", help="add the mesh f = 0.35")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", type=Path, default=here / "results")
    ap.add_argument("--runs", type=Path, default=Path("runs/bench_convergence"))
    ap.add_argument("--replot", action="store_true", help="table and figure from the CSV")
    args = ap.parse_args(argv)
    prefix = "quick_" if args.quick else ""
    if args.replot:
        print(write(pd.read_csv(args.out / f"{prefix}convergence_order.csv"), args.out, prefix))
        return 0
    jobs = plan(args.quick, args.finest)
    args.runs.mkdir(parents=True, exist_ok=True)
    rows = []
    if args.workers == 1:
        for job in jobs:
            rows.append(run_job(job, args.runs))
            print(f"[{len(rows)}/{len(jobs)}] {job.name}: cpu {rows[-1]['cpu_s']:.1f} s",
                  flush=True)
    else:
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            rows = list(pool.map(run_job, jobs, [args.runs] * len(jobs)))
    print(write(pd.DataFrame(rows), args.out, prefix))
    return 0


if __name__ == "__main__":
    sys.exit(main())
