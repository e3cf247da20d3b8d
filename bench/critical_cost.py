#!/usr/bin/env python3
"""The dry critical velocity found without the theory: its error against the theory as a
function of the cost of the search (issue 15).

(i)  Real Evolver fold searches (``evolver-wrap critical``, method ``fold``: continuation
     along V_d from V_d = 1, default ``fast`` numerics, t_max 6) for the dry lenses, at two
     or three tolerances (the search stops when its uncertainty is at most tol / 2 of V_c:
     the passages' fit, or half the bracket). Each setting runs in its own directory from
     an empty cache, so its cost is its own: CPU seconds summed over its Evolver runs, and
     the number of runs. The error is the reported V_c (the passages' fit, or the bracket's
     midpoint) against the dry-limit theory's fold, and each search's own uncertainty is
     printed beside it (``theory_inside``: the theory's V_c within velocity -+ uncertainty).
(ii) The fold estimators alone on the theory's exact branch (no Evolver): points at fractions
     of V_c, the error of the branch estimators (cubic V(h), sqrt normal form, and a
     quadratic V(h) for comparison): the truncation error of the fits that steer the search
     (the theory has no relaxation rates, so the rate estimator is not in this table).

Writes ``critical_cost.csv``, ``critical_cost.md`` and ``critical_cost.png`` to ``--out``.

    python bench/critical_cost.py --workers 2                 # ~15 min on 2 idle cores
    python bench/critical_cost.py --areas 0.205 --tols 0.04   # one search (~1 min)
    python bench/critical_cost.py --from-searches runs/paper/fig8/runs   # no new runs
    python bench/critical_cost.py --keep    # reuse the searches already in --runs (e.g.
                                            # copies of `reproduce fig8`'s dry ones, tol 0.01)
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from evolver_wrap import theory
from evolver_wrap.critical import fold_search
from evolver_wrap.fold import fold_from_cubic, fold_from_sqrt
from evolver_wrap.run import Run
from evolver_wrap.scene import DEFAULT_SCENE
from evolver_wrap.sweep import local_pool

AREAS = (0.074, 0.131, 0.205, 0.295)
TOLS = (0.04, 0.02, 0.01)


def one_search(area: float, tol: float, root: Path, keep: bool = False) -> dict:
    out = root / f"tol{tol:g}" / f"A{area:g}"
    if not keep:
        shutil.rmtree(out, ignore_errors=True)
    scene = DEFAULT_SCENE.with_overrides({"lens.area": area, "numerics.t_max": 6.0})
    t0 = time.monotonic()
    res = fold_search(scene, tol=tol, out=out, progress=False)
    wall = time.monotonic() - t0
    cpu = sum(float(Run(Path(t.run_dir)).summary.get("cpu_s") or 0.0) for t in res.trials)
    vc = theory.critical_velocity(area).velocity
    return {"area": area, "tol": tol, "velocity": res.velocity,
            "uncertainty": res.uncertainty, "theory": vc,
            "rel_error": None if res.velocity is None else res.velocity / vc - 1,
            "rel_uncertainty": (None if res.uncertainty is None or not res.velocity
                                else res.uncertainty / res.velocity),
            "theory_inside": (res.velocity is not None and res.uncertainty is not None
                              and abs(res.velocity - vc) <= res.uncertainty),
            "velocity_from": (res.fold or {}).get("velocity_from"),
            "runs": len(res.trials), "cpu_s": cpu, "wall_s": wall,
            "converged": res.converged, "reason": res.reason}


def replay(search_dir: Path, area: float, tols: list[float]) -> list[dict]:
    """What a finished search knew after each of its runs: the bracket (fastest velocity
    judged on the branch, slowest above it that left), the midpoint and the CPU spent so far;
    for each tol, the first run after which the bracket is narrower than it. (A search run
    with that tol would place its probe at tol / 2 above the estimate instead, so this is the
    cost of a search that happens to follow the same path.)"""
    import json

    doc = json.loads((search_dir / "critical.json").read_text())
    vc = theory.critical_velocity(area).velocity
    lo = hi = None
    cpu = 0.0
    path = []
    for r in doc["runs"]:
        cpu += float(Run(Path(r["run_dir"])).summary.get("cpu_s") or 0.0)
        if r["verdict"] == "lo":
            lo = r["velocity"] if lo is None else max(lo, r["velocity"])
        elif r["verdict"] == "hi":
            hi = r["velocity"] if hi is None else min(hi, r["velocity"])
        path.append((lo, hi, cpu))
    rows = []
    for tol in tols:
        for k, (lo_, hi_, c) in enumerate(path):
            if lo_ is not None and hi_ is not None and hi_ > lo_ and (hi_ - lo_) / hi_ < tol:
                v = (lo_ + hi_) / 2
                rows.append({"area": area, "tol": tol, "velocity": v,
                             "uncertainty": (hi_ - lo_) / 2, "theory": vc,
                             "rel_error": v / vc - 1, "rel_uncertainty": (hi_ - lo_) / 2 / v,
                             "theory_inside": lo_ <= vc <= hi_, "runs": k + 1, "cpu_s": c,
                             "wall_s": None, "converged": True,
                             "reason": f"replay of {search_dir}"})
                break
    return rows


def markdown(df: pd.DataFrame, fmt: str = ".4g") -> str:
    """A pipe table (no tabulate dependency)."""
    def cell(x: object) -> str:
        if isinstance(x, float | np.floating):
            return "" if not np.isfinite(x) else format(x, fmt)
        return "" if x is None else str(x)

    lines = ["| " + " | ".join(map(str, df.columns)) + " |",
             "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(x) for x in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines)


def estimator_table(areas: tuple[float, ...]) -> pd.DataFrame:
    rows = []
    designs = {"0.80-0.95": (0.8, 0.85, 0.9, 0.95), "0.90-0.99": (0.9, 0.95, 0.975, 0.99),
               "0.95-0.995": (0.95, 0.975, 0.99, 0.995)}
    for area in areas:
        vc = theory.critical_velocity(area).velocity
        for name, fr in designs.items():
            v = np.array(fr) * vc
            h = np.array([theory.steady_lens(area, x).height for x in v])
            quad = np.polyfit(h, v, 2)
            est = {"cubic": fold_from_cubic(v, h), "sqrt": fold_from_sqrt(v, h),
                   "quadratic": (quad[2] - quad[1] ** 2 / (4 * quad[0]), None)}
            row = {"area": f"{area:g}", "points (V/V_c)": name}
            for k, got in est.items():
                row[k] = None if got is None else got[0] / vc - 1
            rows.append(row)
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--areas", type=float, nargs="+", default=list(AREAS))
    p.add_argument("--tols", type=float, nargs="+", default=list(TOLS))
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default=str(Path(__file__).parent / "results"))
    p.add_argument("--runs", default="runs/bench-critical", help="scratch run directories")
    p.add_argument("--from-searches", metavar="DIR",
                   help="no new runs: replay the finished dry searches DIR/ratio0_A<area> "
                        "(e.g. reproduce's OUT/fig8/runs) at each --tols")
    p.add_argument("--keep", action="store_true",
                   help="keep runs already in --runs (a search found there costs what its "
                        "runs cost when they ran: summary.json cpu_s)")
    a = p.parse_args(argv)
    out, root = Path(a.out), Path(a.runs)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(area, tol) for tol in a.tols for area in a.areas]
    if a.from_searches:
        found = {area: Path(a.from_searches) / f"ratio0_A{area:g}" for area in a.areas}
        rows = [r for area, d in found.items() if (d / "critical.json").exists()
                for r in replay(d, area, a.tols)]
    else:
        with local_pool(a.workers) as ex:  # workers (and their Evolvers) die with the bench
            rows = list(ex.map(one_search, *zip(*jobs, strict=True), [root] * len(jobs),
                               [a.keep] * len(jobs)))
    table = pd.DataFrame(rows)
    table.to_csv(out / "critical_cost.csv", index=False)
    summary = table.groupby("tol").agg(
        max_abs_rel_error=("rel_error", lambda s: s.abs().max()),
        max_rel_uncertainty=("rel_uncertainty", "max"),
        mean_runs=("runs", "mean"), mean_cpu_s=("cpu_s", "mean"),
        all_inside=("theory_inside", "all")).reset_index()
    est = estimator_table(tuple(a.areas))
    with open(out / "critical_cost.md", "w") as fh:
        fh.write("## Fold searches (real Evolver, fast numerics, from V_d = 1, no theory)\n\n")
        fh.write(markdown(table.drop(columns=["reason"])))
        fh.write("\n\nPer tolerance:\n\n")
        fh.write(markdown(summary))
        fh.write("\n\n## Fold estimators on the theory's exact branch (relative error)\n\n")
        fh.write(markdown(est, "+.2e"))
        fh.write("\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for i, (area, g) in enumerate(table.groupby("area")):
        ax.errorbar(g["cpu_s"], 100 * g["rel_error"].abs(), fmt="o-", color=f"C{i}",
                    label=f"A_b={area:g}")
        for _, r in g.iterrows():
            ax.annotate(f"tol {r['tol']:g}", (r["cpu_s"], 100 * abs(r["rel_error"])),
                        fontsize=7, textcoords="offset points", xytext=(3, 3))
    ax.axhline(0.5, color="k", ls=":", lw=0.8, label="0.5 %")
    ax.set_xlabel("CPU seconds of the search (sum over its Evolver runs)")
    ax.set_ylabel("|V_c / V_c(theory) - 1| (%)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "critical_cost.png", dpi=130)
    print((out / "critical_cost.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
