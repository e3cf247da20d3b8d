#!/usr/bin/env python3
"""CPU per unit of simulated time against foam size: dense against sparse pressure solve.

Driven random foams (``[foam] kind = "random"``, seed fixed, polydispersity 0.2, default
numerics, V_d = 2) of N bubbles. For each N and each pressure solve (``dense``: the Gaussian
elimination of ``pressure.cmd`` forced by ``render.DENSE_PRESSURE_MAX``, today's solve before
issue 13; ``sparse``: the envelope Cholesky every scene of more than
``DENSE_PRESSURE_MAX`` regions now gets) one start run goes from rest to ``t0`` (minimisation
and the first steps, not measured) and writes a dump at ``t0``; each repeat resumes a copy of
it to ``t0 + interval``: cost = the resumed Evolver process's CPU seconds / interval. The two
solves alternate run by run, so the machine's load hits them alike; medians over
``--repeat`` runs. Reading the dump and starting Evolver is measured once per N and solve
(a resume of two steps) and taken off each run's CPU. The slope of log(cost) against
log(N) is fitted over the Ns measured.

    python bench/cost_vs_n.py                          # N = 25 50 100 200, 3 repeats
    python bench/cost_vs_n.py --sizes 25 50 --repeat 1 --interval 0.01

Writes ``cost_vs_n.csv`` (every run), ``cost_vs_n.md`` (the table) and ``cost_vs_n.png``
to ``--out`` (default bench/results).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from evolver_wrap import render
from evolver_wrap.files import atomic_write_text
from evolver_wrap.run import resume, run
from evolver_wrap.scene import Scene

HERE = Path(__file__).resolve().parent
SOLVES = {"dense": 10**9, "sparse": render.DENSE_PRESSURE_MAX}
SEED = 3  # (kept for comparable tables; seeds 1 and 2 at N = 25 blew up in the start's
#   Newton polish until minimise.cmd.j2 guarded it: docs/t1.md)
POLYDISPERSITY = 0.2
VELOCITY = 2.0


def foam_scene(n: int, t_max: float, dump_interval: float) -> Scene:
    """The driven random foam of ``n`` bubbles at the default numerics."""
    return Scene.from_dict({
        "foam": {"kind": "random", "bubbles": n, "seed": SEED,
                 "polydispersity": POLYDISPERSITY},
        "drive": {"velocity": VELOCITY},
        "numerics": {"t_max": t_max, "dump_interval": dump_interval}})


def start(n: int, solve: str, t0: float, runs: Path) -> Path:
    """Run from rest to ``t0`` with the given pressure solve; the run directory."""
    render.DENSE_PRESSURE_MAX = SOLVES[solve]
    try:
        r = run(foam_scene(n, t0, t0), runs / f"start_{solve}_{n}", overwrite=True,
                progress=False)
    finally:
        render.DENSE_PRESSURE_MAX = SOLVES["sparse"]
    if r.summary["status"] != "t_max":
        raise RuntimeError(f"start N={n} {solve}: {r.summary['status']} {r.summary['reason']}")
    return r.path


def measure(start_dir: Path, t1: float, work: Path) -> dict:
    """Resume a copy of ``start_dir`` to ``t1``: the resumed process's CPU and the run's end."""
    if work.exists():
        shutil.rmtree(work)
    shutil.copytree(start_dir, work)
    cpu0 = float(pd.read_json(work / "summary.json", typ="series")["cpu_s"])
    r = resume(work, t_max=t1, progress=False)
    s = r.summary
    ts = r.timeseries
    return {"cpu_s": s["cpu_s"] - cpu0, "status": s["status"], "reason": s.get("reason"),
            "t_end": float(ts["t"].iloc[-1]), "steps": s["steps"],
            "n_vertices": int(ts["n_vertices"].iloc[-1]), "n_t1": s.get("n_t1", 0),
            "pressures": r.bubbles.groupby("bubble")["pressure"].last().to_numpy(float)}


def slope(ns: list[int], costs: list[float]) -> float:
    """Least-squares slope of log(cost) against log(N) (nan for fewer than two Ns)."""
    if len(ns) < 2:
        return float("nan")
    return float(np.polyfit(np.log(ns), np.log(costs), 1)[0])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[25, 50, 100, 200])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t0", type=float, default=0.004, help="start time of the measurement")
    ap.add_argument("--interval", type=float, default=0.02, help="measured simulated time")
    ap.add_argument("--solves", nargs="+", default=list(SOLVES), choices=list(SOLVES))
    ap.add_argument("--out", type=Path, default=HERE / "results")
    ap.add_argument("--keep", action="store_true",
                    help="keep the other Ns of the existing cost_vs_n.csv in the table")
    ap.add_argument("--replot", action="store_true",
                    help="no runs: the table and plot of the existing cost_vs_n.csv")
    ap.add_argument("--runs", type=Path, default=HERE.parent / "runs" / "cost_vs_n")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for n in [] if a.replot else a.sizes:
        starts = {s: start(n, s, a.t0, a.runs) for s in a.solves}
        dt = foam_scene(n, 1.0, 1.0).numerics.dt
        overhead = {s: measure(starts[s], a.t0 + 2 * dt, a.runs / f"m_{s}_{n}")["cpu_s"]
                    for s in a.solves}
        last: dict[str, np.ndarray] = {}
        for rep in range(a.repeat):
            for s in a.solves:
                m = measure(starts[s], a.t0 + a.interval, a.runs / f"m_{s}_{n}")
                last[s] = m.pop("pressures")
                m.update(n=n, solve=s, repeat=rep, overhead_s=overhead[s], t0=a.t0,
                         interval=a.interval,
                         cost=(m["cpu_s"] - overhead[s]) / (m["t_end"] - a.t0 - 2 * dt))
                rows.append(m)
                print(f"N={n:4d} {s:6s} rep {rep}: {m['cpu_s']:8.2f} CPU s over "
                      f"t {a.t0:g}..{m['t_end']:g} ({m['status']}), {m['cost']:9.1f} CPU s "
                      "per unit time", flush=True)
        if len(last) == 2:
            d, sp = last["dense"], last["sparse"]
            rel = float(np.max(np.abs(d - sp)) / np.max(np.abs(d)))
            for r in rows[-2 * a.repeat:]:
                r["pressure_rel_diff"] = rel
            print(f"N={n}: final bubble pressures, sparse against dense: {rel:.2e} "
                  "(largest difference / largest pressure)", flush=True)
        df = pd.DataFrame(rows)
        if a.keep and (a.out / "cost_vs_n.csv").exists():  # the other Ns of an earlier call
            old = pd.read_csv(a.out / "cost_vs_n.csv")
            df = pd.concat([old[~old["n"].isin(df["n"].unique())], df], ignore_index=True)
        df = df.sort_values(["n", "repeat", "solve"])
        df.to_csv(a.out / "cost_vs_n.csv", index=False)   # after every N
    df = pd.read_csv(a.out / "cost_vs_n.csv")
    med = df.groupby(["solve", "n"])["cost"].median().unstack(0)
    lines = ["| N | vertices | " + " | ".join(f"{s} CPU s / unit time" for s in med.columns)
             + (" | dense / sparse |" if {"dense", "sparse"} <= set(med.columns) else " |"),
             "|---|---|" + "---|" * len(med.columns)
             + ("---|" if {"dense", "sparse"} <= set(med.columns) else "")]
    for n in med.index:
        verts = int(df[df["n"] == n]["n_vertices"].median())
        cells = [f"{med.loc[n, s]:.1f}" for s in med.columns]
        if {"dense", "sparse"} <= set(med.columns):
            cells.append(f"{med.loc[n, 'dense'] / med.loc[n, 'sparse']:.2f}")
        lines.append(f"| {n} | {verts} | " + " | ".join(cells) + " |")
    slopes = {s: slope(list(med.index), list(med[s])) for s in med.columns}
    lines.append("")
    lines += [f"log-log slope against N, {s}: {v:.2f}" for s, v in slopes.items()]
    if 100 in med.index and "sparse" in med.columns:
        lines.append(f"100 bubbles, sparse: {med.loc[100, 'sparse'] / 60:.2f} CPU minutes per "
                     "unit of simulated time (target <= 10)")
    reps = int(df.groupby(["solve", "n"]).size().min())
    lines.append(f"(median of {reps} runs each; interval {df['interval'].iloc[0]:g} from t0 = "
                 f"{df['t0'].iloc[0]:g}, less a two-step resume's CPU; seed {SEED}, polydispersity "
                 f"{POLYDISPERSITY}, V_d {VELOCITY:g})")
    table = "\n".join(lines)
    print(table)
    atomic_write_text(a.out / "cost_vs_n.md", table + "\n")
    plot(med, slopes, a.out / "cost_vs_n.png")
    return 0


def plot(med: pd.DataFrame, slopes: dict[str, float], path: Path) -> None:
    """Log-log plot of the median cost against N, one line per solve."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    for s in med.columns:
        ax.loglog(med.index, med[s], "o-", label=f"{s} (slope {slopes[s]:.2f})")
    ns = np.array(med.index, float)
    ref = med.iloc[0].min()
    ax.loglog(ns, ref * ns / ns[0], "k:", label="slope 1")
    ax.set_xticks(ns, [str(int(n)) for n in ns])
    ax.minorticks_off()
    ax.set_xlabel("bubbles N")
    ax.set_ylabel("CPU s per unit simulated time")
    ax.set_title("driven random foam, default numerics")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
