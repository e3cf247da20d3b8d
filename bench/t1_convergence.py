#!/usr/bin/env python3
"""Mesh and step independence of the T1s (issue 13): the time of the first T1 and the
number of T1s in [0, T] when the segments and dt are refined.

The default (``fast``) mesh is scaled by a factor f (segment_min, segment_max,
end_segment_max, interior_segment_min times f) and dt by a factor g: dt alone halved on the
default mesh (f = 1, g = 0.5), both halved (f = g = 0.5: the random foam goes on; the
staircase ends in ``mesh_oscillation`` at t = 0.003, in the start-up, with the implicit
Crank-Nicolson step at twice dt / segment_min^2, a row of its own), and g = f^2 (the
``fine`` preset's rule: mesh halved, dt quartered). A run that stops itself is a row with
its reason as status. Two series:

* ``tied``: t1_length = segment_max (the default: the threshold is refined with the mesh);
* ``fixed``: t1_length held at the f = 1 value (0.012) while the mesh is refined.

Each run gives the first T1's extrapolated vanishing time from its own ``t1.csv``
(``t_first_vanish``: t + L / (-dL/dt) at the swap, summary ``t_first_t1_vanish``, which does
not move with the threshold) and two more readings of the swapped film's shrinking, from
``films.csv``: the time it crosses a fixed length L* (``t_cross``, L* = 0.03, above every
threshold) and the time its length, extrapolated linearly from the last ten reports before
the T1, would reach 0 (``t_zero``).

Cases: the three-bubble staircase (A = 0.3, V_d = 15, dt 2e-4 at g = 1, to T = 0.25: one
interior then one wall T1) and the random foam (20 bubbles, seed 1, polydispersity 0.2,
V_d = 10, dt 2e-4 at g = 1, to T = 0.6: two interior T1s with the vanishing rule of the t1
block, six at f = 1 but two at f = 0.5 with the threshold-only rule of before, whose table is
``results/t1_convergence_threshold_only.md``, to T = 0.3). The random
foam's start removes films shorter than 3 segment_max by T1s on the polygons; that length
is held at its f = 1 value (3 x 0.012) so that every resolution starts from the same foam.

    python bench/t1_convergence.py                 # f = 1 (g = 1, 0.5), f = 0.5 (g = 0.5, 0.25)
    python bench/t1_convergence.py --quarter       # + the staircase at f = 0.25, g = 1/16
    python bench/t1_convergence.py --job random20,0.5,0.25,fixed   # one run
    python bench/t1_convergence.py --replot        # table and figure again from the CSV

Writes ``t1_convergence.csv``, ``.md`` and ``.png`` to ``--out``; runs go to ``--runs``.
One Evolver at a time; CPU times are Evolver's own.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from evolver_wrap.builders import random_foam
from evolver_wrap.evolver import EvolverError
from evolver_wrap.files import atomic_write_text
from evolver_wrap.run import run
from evolver_wrap.scene import Scene

SCALED = ("segment_min", "segment_max", "end_segment_max", "interior_segment_min", "dt")
FIXED_T1_LENGTH = 0.012
L_CROSS = 0.03
#: (case, scene dict, T)
CASES: dict[str, tuple[dict[str, Any], float]] = {
    "staircase": ({"foam": {"kind": "staircase", "bubbles": 3, "bubble_area": 0.3},
                   "drive": {"velocity": 15.0}}, 0.25),
    "random20": ({"foam": {"kind": "random", "bubbles": 20, "seed": 1, "polydispersity": 0.2},
                  "drive": {"velocity": 10.0}}, 0.6),
}
DT = 2e-4
#: the measured columns of a row (measure()); the rest of the CSV is derived (d_...)
MEASURED = ["case", "series", "f", "g", "dt", "segment_max", "t1_length", "status", "cpu_s",
            "t_first_t1", "n_t1", "t_first_vanish", "n_refused", "t_cross", "t_zero",
            "t1_times"]


def scene_for(case: str, f: float, g: float, series: str) -> Scene:
    data, t_max = CASES[case]
    base = Scene.from_dict({**data, "numerics": {"dt": DT}}).numerics
    num = {k: getattr(base, k) * f for k in SCALED}
    num["dt"] = DT * g
    num.update(t_max=t_max, dump_interval=0.05)
    num["t1_length"] = FIXED_T1_LENGTH if series == "fixed" else 0.0
    return Scene.from_dict({**data, "numerics": num})


def film_readings(r: Any, t_first: float) -> tuple[float, float]:
    """(t_cross, t_zero) of the film that is swapped first (the shortest just before)."""
    films = r.film_lengths()  # index t, one column per film
    before = films.loc[:t_first - 1e-9]
    if before.empty:
        return float("nan"), float("nan")
    name = before.iloc[-1].idxmin()
    L = before[name]
    above = L[L > L_CROSS]
    t_cross = float("nan")
    if len(above) and len(above) < len(L):
        i = L.index.get_loc(above.index[-1])
        t0, t1, l0, l1 = L.index[i], L.index[i + 1], L.iloc[i], L.iloc[i + 1]
        t_cross = float(t0 + (l0 - L_CROSS) * (t1 - t0) / (l0 - l1))
    tail = L.iloc[-10:]
    slope, icpt = np.polyfit(tail.index, tail.values, 1)
    return t_cross, float(-icpt / slope) if slope < 0 else float("nan")


def measure(case: str, f: float, g: float, series: str, runs: Path) -> dict[str, Any]:
    random_foam.SHORTEST_FILM_SEGMENTS = 3.0 / f  # the same start at every f
    scene = scene_for(case, f, g, series)
    n = scene.numerics
    try:
        r = run(scene, runs / f"{case}_{series}_f{f:g}_g{g:g}", overwrite=True, progress=False)
    except EvolverError as e:  # a run that stops itself is a row too (its reason the status)
        return {"case": case, "series": series, "f": f, "g": g, "dt": n.dt,
                "segment_max": n.segment_max, "t1_length": n.t1_threshold,
                "status": f"failed: {str(e).split(' (log')[0]}", "cpu_s": np.nan,
                "t_first_t1": np.nan, "n_t1": 0, "t_first_vanish": np.nan, "n_refused": 0,
                "t_cross": np.nan, "t_zero": np.nan, "t1_times": ""}
    finally:
        random_foam.SHORTEST_FILM_SEGMENTS = 3.0
    s = r.summary
    t_first = s.get("t_first_t1")
    t_first = float("nan") if t_first is None else float(t_first)
    t_cross, t_zero = film_readings(r, t_first) if t_first == t_first else (np.nan, np.nan)
    t1 = pd.read_csv(r.path / "t1.csv") if (r.path / "t1.csv").exists() else pd.DataFrame()
    times = " ".join(f"{t:.4f}" for t in t1["t"]) if len(t1) else ""
    return {"case": case, "series": series, "f": f, "g": g, "dt": n.dt,
            "segment_max": n.segment_max,
            "t1_length": n.t1_threshold, "status": s["status"], "cpu_s": s.get("cpu_s"),
            "t_first_t1": t_first, "n_t1": int(s.get("n_t1") or 0),
            "t_first_vanish": float(s.get("t_first_t1_vanish") or np.nan),
            "n_refused": int(s.get("n_t1_refused") or 0), "t_cross": t_cross,
            "t_zero": t_zero, "t1_times": times}


def with_changes(df: pd.DataFrame) -> pd.DataFrame:
    """Relative changes against the f = 1 run of the same case."""
    df = df.copy()
    for q in ("t_first_t1", "n_t1", "t_cross", "t_zero", "t_first_vanish"):
        ref = df[(df["f"] == 1.0) & (df["g"] == 1.0)].set_index("case")[q]
        df[f"d_{q}"] = [(v - ref.get(c, np.nan)) / ref.get(c, np.nan)
                        for c, v in zip(df["case"], df[q], strict=True)]
    return df


def table(df: pd.DataFrame) -> str:
    head = ("| case | series | f | dt/dt_1 | dt | segment_max | t1_length | CPU s | t_first_t1 | "
            "change | n_t1 in [0,T] | change | t_cross (L=0.03) | change | t_zero (extrap.) "
            "| change | t_first_t1_vanish | change | status | T1 times |")
    rows = [head, "|" + "---|" * 20]
    for r in df.itertuples(index=False):
        rows.append(
            f"| {r.case} | {r.series} | {r.f:g} | {r.g:g} | {r[4]:.1e} | {r.segment_max:.4f} | "
            f"{r.t1_length:.4f} | {r.cpu_s:.1f} | {r.t_first_t1:.4f} | "
            f"{100 * r.d_t_first_t1:+.2f} % | {r.n_t1} | {100 * r.d_n_t1:+.1f} % | "
            f"{r.t_cross:.4f} | {100 * r.d_t_cross:+.2f} % | {r.t_zero:.4f} | "
            f"{100 * r.d_t_zero:+.2f} % | {r.t_first_vanish:.4f} | "
            f"{100 * r.d_t_first_vanish:+.2f} % | {r.status} | {r.t1_times} |")
    return "\n".join(rows)


def plot(df: pd.DataFrame, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, (case, g) in zip(axes, df.groupby("case"), strict=False):
        ladder = g[np.isclose(g["g"], g["f"] ** 2)]
        base = ladder[ladder["f"] == 1.0]  # f = 1: t1_length 0.012 in both series
        for series, h in ladder.groupby("series"):
            h = pd.concat([base, h[h["f"] < 1.0]]).sort_values("f")
            ax.plot(h["f"], h["t_first_t1"], "o-", label=f"t_first_t1, t1_length {series}")
        h = ladder[ladder["series"] == "tied"].sort_values("f")
        ax.plot(h["f"], h["t_cross"], "s--", label=f"t_cross (L = {L_CROSS})")
        ax.plot(h["f"], h["t_zero"], "^--", label="t_zero (extrapolated)")
        d = g[(g["f"] == 1.0) & (g["g"] < 1.0)]
        ax.plot(d["f"], d["t_first_t1"], "kx", ms=9, label="t_first_t1, dt only halved")
        ax.set_xscale("log", base=2)
        ax.set_xlabel("mesh factor f (dt factor f^2)")
        ax.set_ylabel("t")
        ax.set_title(case)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def write(df: pd.DataFrame, out: Path) -> str:
    df = with_changes(df.assign(t1_times=df["t1_times"].fillna("")))
    df.to_csv(out / "t1_convergence.csv", index=False)
    md = table(df)
    atomic_write_text(out / "t1_convergence.md", md + "\n")
    plot(df, out / "t1_convergence.png")
    return md


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = Path(__file__).parent
    p.add_argument("--out", type=Path, default=here / "results")
    p.add_argument("--runs", type=Path, default=Path("/tmp/t1_convergence_runs"))
    p.add_argument("--quarter", action="store_true", help="+ the staircase at f = 0.25")
    p.add_argument("--only", choices=sorted(CASES), help="one case only")
    p.add_argument("--job", action="append", default=[],
                   help="one run only, CASE,f,g,SERIES (e.g. random20,0.5,0.25,fixed); repeatable")
    p.add_argument("--replot", action="store_true")
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    csv = a.out / "t1_convergence.csv"
    if a.replot:
        print(write(pd.read_csv(csv).reindex(columns=MEASURED), a.out))
        return 0
    jobs = [(c, 1.0, g, "tied") for c in CASES for g in (1.0, 0.5)]
    jobs += [(c, 0.5, g, "tied") for c in CASES for g in (0.5, 0.25)]
    jobs += [(c, 0.5, 0.25, "fixed") for c in CASES]
    if a.quarter:
        jobs += [("staircase", 0.25, 1 / 16, s) for s in ("tied", "fixed")]
    if a.only:
        jobs = [j for j in jobs if j[0] == a.only]
    if a.job:
        jobs = [(c, float(f), float(g), series)
                for c, f, g, series in (j.split(",") for j in a.job)]
    rows: list[dict[str, Any]] = []
    old = pd.read_csv(csv).reindex(columns=MEASURED) if csv.exists() else pd.DataFrame()
    for job in jobs:
        rows.append(measure(*job, a.runs))
        print(rows[-1], flush=True)
        df = pd.DataFrame(rows)
        if len(old):  # keep the rows of other cases / factors from earlier runs
            cols = ["case", "series", "f", "g"]
            key = set(df[cols].itertuples(index=False, name=None))
            keep = [k not in key for k in old[cols].itertuples(index=False, name=None)]
            df = pd.concat([old[keep], df], ignore_index=True)
        md = write(df.sort_values(["case", "series", "f", "g"],
                                  ascending=[True, False, False, False]), a.out)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
