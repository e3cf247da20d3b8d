#!/usr/bin/env python3
"""Drag of a random foam on a circular obstacle against the driving velocity (issue 13).

A seeded random foam (default 40 bubbles, 0 <= x <= 2, seed 1) round an obstacle at
(1, 0.5) of radius 0.2 is pushed from rest at several driving velocities V_d (default
0.25, 0.5, 1, 2; default numerics). Until wall T1s are written a run stops with
``wall_t1_needed_film_N`` when a contact on a wall or the obstacle must change: the drag
is measured over the interval before that. The foam is loaded elastically from its
static state, so the drag depends on how far the foam has been pushed: it is compared at
equal displacements X = V_d t of the driving bubble (dumps at the same X for every V_d).

The obstacle size: with ``--radii`` the smallest velocity is run again for each radius,
and the force at equal displacement is set against the obstacle-to-bubble size ratio
2 r / d_b (d_b = 2 sqrt(A / pi), A the mean bubble area).

The quasi-static limit: the dumps of the smallest velocity at each X are minimised by
Evolver (gradient steps at their areas, evolver_wrap.obstacle.minimised_force) and that
static foam's force is set beside the V_d -> 0 intercept of a straight line through the
driven forces at the same X. The static balance F_x = P_d H (the momentum balance of a
static foam) is printed for each minimised state as its check.

Writes ``obstacle_drag.csv`` (one row per velocity and displacement), ``obstacle_drag.md``
(the tables) and ``obstacle_drag.png`` to ``--out``. One Evolver at a time.

    python bench/obstacle_drag.py                       # ~10 CPU min on this machine
    python bench/obstacle_drag.py --velocities 0.5 1 --x-max 0.1    # a quick look
    python bench/obstacle_drag.py --from-runs           # tables from the runs in --runs
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from evolver_wrap.evolver import SimulationFailed
from evolver_wrap.obstacle import minimised_force
from evolver_wrap.run import Run, run
from evolver_wrap.scene import Scene

HERE = Path(__file__).resolve().parent


def scene_at(args: argparse.Namespace, velocity: float, radius: float | None = None
             ) -> Scene:
    """The bench's foam driven at ``velocity``, with dumps every ``x_step`` of
    displacement and a run long enough for ``x_max``."""
    return Scene.from_dict({
        "foam": {"kind": "random", "bubbles": args.bubbles, "length": args.length,
                 "seed": args.seed, "polydispersity": args.polydispersity},
        "obstacle": {"x": 0.5 * args.length, "y": 0.5,
                     "radius": args.radius if radius is None else radius},
        "drive": {"velocity": velocity},
        "numerics": {"t_max": args.x_max / velocity, "dump_interval": args.x_step / velocity},
    })


def drive(args: argparse.Namespace, velocity: float, radius: float | None = None) -> Run:
    """One driven run (kept in --runs), or the one already there with --from-runs."""
    name = f"v{velocity:g}" if radius is None else f"v{velocity:g}_r{radius:g}"
    out = args.runs / name
    if not args.from_runs:
        t0 = time.time()
        try:
            run(scene_at(args, velocity, radius), out, overwrite=True, progress=False)
        except SimulationFailed as exc:  # a contact must change: the run stops there
            print(f"  {name}: {exc}")
        print(f"  {name}: {time.time() - t0:.0f} s wall")
    return Run(out)


def bubble_diameter(args: argparse.Namespace, radius: float) -> float:
    """d_b = 2 sqrt(A / pi), A the mean bubble area round an obstacle of that radius."""
    area = (args.length * 1.0 - np.pi * radius**2) / args.bubbles
    return 2.0 * float(np.sqrt(area / np.pi))


def force_at(r: Run, v: float, xs: np.ndarray) -> np.ndarray:
    """The driven force F_x at the displacements xs (linear in the time series; NaN past
    the run's end)."""
    ts = r.timeseries
    x = v * ts["t"].to_numpy()
    f = np.interp(xs, x, ts["obstacle_force_x"].to_numpy())
    return np.where(xs <= x[-1] + 1e-12, f, np.nan)


def quasi_static(args: argparse.Namespace, r: Run, v: float) -> pd.DataFrame:
    """Minimise the run's periodic dumps: the static force at each displacement."""
    rows = []
    for t, dump in r.dumps():
        if not dump.name.startswith(("t_", "initial")):
            continue
        x = v * t
        if t == 0:
            ts = r.timeseries
            rows.append({"X": 0.0, "Fx_static": float(ts["obstacle_force_x"].iloc[0]),
                         "Fy_static": float(ts["obstacle_force_y"].iloc[0]),
                         "Pd_static": float(ts["drive_pressure"].iloc[0]), "cpu_s": 0.0})
            continue
        q = minimised_force(dump, args.runs / "quasi_static" / f"x{x:.4f}")
        rows.append({"X": x, "Fx_static": q["force_x"], "Fy_static": q["force_y"],
                     "Pd_static": q["drive_pressure"], "cpu_s": q["cpu_s"]})
    return pd.DataFrame(rows)


def markdown(df: pd.DataFrame) -> str:
    """A pipe table (4 significant digits)."""
    def cell(v: object) -> str:
        return f"{v:.4g}" if isinstance(v, float | np.floating) else str(v)
    head = "| " + " | ".join(str(c) for c in df.columns) + " |"
    rule = "|" + "---|" * len(df.columns)
    body = ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join([head, rule, *body])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--velocities", type=float, nargs="+", default=[0.25, 0.5, 1.0, 2.0])
    ap.add_argument("--bubbles", type=int, default=40)
    ap.add_argument("--length", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--polydispersity", type=float, default=0.0)
    ap.add_argument("--radius", type=float, default=0.2)
    ap.add_argument("--radii", type=float, nargs="*", default=[0.1, 0.15, 0.25],
                    help="other radii, run at the smallest velocity")
    ap.add_argument("--x-max", type=float, default=0.25, help="displacement to run to")
    ap.add_argument("--x-step", type=float, default=0.025, help="displacement between dumps")
    ap.add_argument("--runs", type=Path, default=Path("runs/obstacle_drag"))
    ap.add_argument("--out", type=Path, default=HERE / "results")
    ap.add_argument("--from-runs", action="store_true", help="no new runs")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    runs = {v: drive(args, v) for v in args.velocities}
    vs = sorted(runs)
    xs = np.round(np.arange(args.x_step, args.x_max + 1e-9, args.x_step), 10)
    rows = []
    for v in vs:
        r = runs[v]
        s = r.summary
        ts = r.timeseries
        fx = force_at(r, v, xs)
        for x, f in zip(xs, fx, strict=True):
            rows.append({"V_d": v, "X": x, "Fx": f})
        print(f"V_d = {v:g}: {s['status']} {s.get('reason', '')} at t = {s['t_end']:.4g} "
              f"(X = {v * s['t_end']:.4g}); obstacle_drag {s.get('obstacle_drag', np.nan):.4g} "
              f"over {s.get('obstacle_drag_window')}; mean over the run "
              f"{ts['obstacle_force_x'].mean():.4g}; CPU {s.get('cpu_s', np.nan):.0f} s")
    table = pd.DataFrame(rows)
    qs = quasi_static(args, runs[vs[0]], vs[0]) if not args.from_runs or (
        args.runs / "quasi_static").exists() else pd.DataFrame()
    wide = table.pivot(index="X", columns="V_d", values="Fx")
    fits = []
    for x, row in wide.iterrows():
        ok = row.dropna()
        if len(ok) >= 2:
            b, a = np.polyfit(ok.index.to_numpy(float), ok.to_numpy(float), 1)
            fits.append({"X": x, "intercept": a, "slope": b, "n_velocities": len(ok)})
    fits_df = pd.DataFrame(fits)
    if not qs.empty:
        fits_df = fits_df.merge(qs, on="X", how="left")
    table.to_csv(args.out / "obstacle_drag.csv", index=False)
    md = ["# Drag on the obstacle against the driving velocity (bench/obstacle_drag.py)", "",
          f"Random foam: {args.bubbles} bubbles, 0 <= x <= {args.length:g}, seed "
          f"{args.seed}, polydispersity {args.polydispersity:g}; obstacle at "
          f"({0.5 * args.length:g}, 0.5), radius {args.radius:g}; default numerics.", "",
          "## F_x (force of the foam on the obstacle, +x downstream) at displacement X = V_d t",
          "", markdown(wide.reset_index()), "",
          "## Straight line F_x = F_0 + c V_d at each X, and the minimised (static) foam",
          "", markdown(fits_df), ""]
    sizes = size_table(args, runs[vs[0]], vs[0], xs)
    if not sizes.empty:
        md += [f"## Obstacle size: F_x at displacement X, V_d = {vs[0]:g}", "",
               markdown(sizes), ""]
        sizes.to_csv(args.out / "obstacle_drag_sizes.csv", index=False)
    (args.out / "obstacle_drag.md").write_text("\n".join(md))
    print("\n".join(md))
    plot(args, runs, wide, fits_df, sizes)


def size_table(args: argparse.Namespace, main_run: Run, v: float, xs: np.ndarray
               ) -> pd.DataFrame:
    """F_x at a few displacements for each obstacle radius (the smallest velocity)."""
    rows = []
    for radius in sorted({args.radius, *args.radii}):
        r = main_run if radius == args.radius else drive(args, v, radius)
        f = force_at(r, v, xs)
        row = {"radius": radius, "2r/d_b": 2 * radius / bubble_diameter(args, radius),
               "F_x(X=0)": float(r.timeseries["obstacle_force_x"].iloc[0])}
        for x in xs[1::2][:4]:
            row[f"F_x(X={x:g})"] = float(f[list(xs).index(x)])
        row["X_stop"] = v * float(r.summary["t_end"])
        rows.append(row)
    return pd.DataFrame(rows)


def plot(args: argparse.Namespace, runs: dict[float, Run], wide: pd.DataFrame,
         fits: pd.DataFrame, sizes: pd.DataFrame) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(15, 4.2))
    for v, r in sorted(runs.items()):
        ts = r.timeseries
        a1.plot(v * ts["t"], ts["obstacle_force_x"], label=f"V_d = {v:g}")
    if "Fx_static" in fits:
        a1.plot(fits["X"], fits["Fx_static"], "ko", label="minimised (static)")
    a1.set_xlabel("displacement X = V_d t")
    a1.set_ylabel("F_x on the obstacle")
    a1.legend()
    for x, row in wide.iterrows():
        ok = row.dropna()
        if len(ok) >= 2 and round(x / args.x_step) % 2 == 0:
            a2.plot(ok.index, ok.to_numpy(), "o-", label=f"X = {x:g}")
    a2.set_xlabel("V_d")
    a2.set_ylabel("F_x at equal displacement")
    a2.legend(fontsize=8)
    for col in [c for c in sizes.columns if c.startswith("F_x(X=")]:
        a3.plot(sizes["2r/d_b"], sizes[col], "o-", label=col)
    a3.set_xlabel("obstacle / bubble size 2r / d_b")
    a3.set_ylabel(f"F_x at V_d = {min(runs):g}")
    if not sizes.empty:
        a3.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "obstacle_drag.png", dpi=120)


if __name__ == "__main__":
    main()
