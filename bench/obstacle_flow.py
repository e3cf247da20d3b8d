#!/usr/bin/env python3
"""A random foam pushed past the obstacle through its T1s (issue 13; obstacle_t1 block).

The foam of ``bench/obstacle_drag.py`` (40 bubbles, 0 <= x <= 2, seed 1, obstacle (1, 0.5),
r = 0.2) driven at V_d from rest to a displacement X = V_d t (default 1, five times the
old stop at the first contact change on the obstacle, X = 0.2). dt 1e-4 by default: at the
default 4e-4 the run fails in a cascade of two obstacle T1s at X = 0.36 (docs/obstacle.md).

Prints the drag history (the force on the obstacle, mean over windows of displacement),
the T1 counts (at the obstacle, at the walls, interior) and the CPU time; writes
``obstacle_flow.md`` and ``obstacle_flow.png`` (F_x against X, the T1s marked) to --out.

    python bench/obstacle_flow.py                     # ~4 CPU min on this machine
    python bench/obstacle_flow.py --from-run DIR      # the tables from an existing run
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from evolver_wrap.run import Run, run
from evolver_wrap.scene import Scene

HERE = Path(__file__).resolve().parent


def scene(args: argparse.Namespace) -> Scene:
    return Scene.from_dict({
        "foam": {"kind": "random", "bubbles": args.bubbles, "length": args.length,
                 "seed": args.seed},
        "obstacle": {"x": args.ob_x, "y": 0.5, "radius": args.radius},
        "drive": {"velocity": args.velocity},
        "numerics": {"t_max": args.x_max / args.velocity, "dt": args.dt,
                     "dump_interval": 0.05 / args.velocity},
    })


def history(r: Run, v: float, window: float) -> pd.DataFrame:
    ts = r.timeseries
    x = ts["t"] * v
    bins = np.arange(0.0, x.max() + window, window)
    g = ts.groupby(pd.cut(x, bins), observed=True)
    return pd.DataFrame({"X_from": [b.left for b in g.groups],
                         "X_to": [b.right for b in g.groups],
                         "drag": g["obstacle_force_x"].mean().to_numpy(),
                         "lift": g["obstacle_force_y"].mean().to_numpy(),
                         "P_d": g["drive_pressure"].mean().to_numpy()})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bubbles", type=int, default=40)
    ap.add_argument("--length", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--ob-x", type=float, default=1.0)
    ap.add_argument("--radius", type=float, default=0.2)
    ap.add_argument("--velocity", type=float, default=1.0)
    ap.add_argument("--dt", type=float, default=1e-4)
    ap.add_argument("--x-max", type=float, default=1.0)
    ap.add_argument("--window", type=float, default=0.1, help="displacement per row")
    ap.add_argument("--out", type=Path, default=HERE / "results")
    ap.add_argument("--from-run", type=Path, default=None)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    if args.from_run is not None:
        r = Run(args.from_run)
    else:
        r = run(scene(args), args.out / "obstacle_flow_run", overwrite=True, progress=False)
    s = r.summary
    t1 = pd.read_csv(r.path / "t1.csv")
    at_ob = (t1["regions_before"] + t1["regions_after"]).str.contains("obstacle")
    h = history(r, args.velocity, args.window)
    lines = ["# Flow past the obstacle (bench/obstacle_flow.py)", "",
             f"{args.bubbles} bubbles, length {args.length:g}, seed {args.seed}, obstacle "
             f"({args.ob_x:g}, 0.5), r {args.radius:g}, V_d {args.velocity:g}, dt {args.dt:g}: "
             f"status {s['status']} at t = {s['t_end']:.4g}, {len(t1)} T1s ({int(at_ob.sum())} "
             f"at the obstacle, {int((t1['kind'] == 'interior').sum())} interior), "
             f"{s['n_t1_refused']} refused; CPU {s['cpu_s']:.0f} s.", "",
             "| X | drag F_x | lift F_y | P_d |", "|---|---|---|---|"]
    lines += [f"| {a:.2f}-{b:.2f} | {d:.3f} | {li:.3f} | {p:.3f} |"
              for a, b, d, li, p in h.itertuples(index=False)]
    text = "\n".join(lines) + "\n"
    print(text)
    (args.out / "obstacle_flow.md").write_text(text)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ts = r.timeseries
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(ts["t"] * args.velocity, ts["obstacle_force_x"], lw=0.8, label="drag $F_x$")
    for t, ob in zip(t1["t"], at_ob, strict=True):
        ax.axvline(t * args.velocity, color="C3" if ob else "0.8", lw=0.6)
    ax.set_xlabel("displacement X = V_d t")
    ax.set_ylabel("force on the obstacle")
    ax.set_title("T1s: red at the obstacle, grey elsewhere", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.out / "obstacle_flow.png", dpi=120)


if __name__ == "__main__":
    main()
