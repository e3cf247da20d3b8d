#!/usr/bin/env python3
"""Drag on the obstacle of a foam flowing past it, against driving velocity (issue 13).

The foam of ``bench/obstacle_flow.py`` (40 bubbles, 0 <= x <= 2, seed 1, obstacle (1, 0.5))
driven from rest at V_d to a displacement X = V_d t past the elastic peak (X ~ 0.24), the
obstacle T1s letting it flow on; dt 1e-4 (the default 4e-4 fails in cascades of obstacle
T1s, docs/obstacle.md). The flowing drag is the mean of F_x over X in [--x-from, --x-max]
with its scatter (standard deviation, mean of the saw-tooth's local minima and maxima).

1. r = 0.2 at each of --velocities (default 0.5, 1, 2, 4): fit F = F_0 + c V (and a power
   law F = a V^b for comparison); F_0 is the yield drag estimate.
2. Quasi-static limit: dumps of the smallest velocity in the flowing window minimised by
   Evolver at their areas (``minimised_force``) against the driven force at those dumps.
3. Size ratio: for each of --radii, --radius-velocities, extrapolated to V -> 0 by the
   straight line, against 2 r / d_b (d_b = 2 sqrt(A / pi), A the mean bubble area).

Writes obstacle_drag_flow.md / .csv / .png to --out. One Evolver at a time; runs are kept
in --runs (a run already finished there is reused; --from-runs never starts Evolver).

    python bench/obstacle_drag_flow.py                 # ~15 CPU min on this machine
    python bench/obstacle_drag_flow.py --from-runs     # the tables from the runs in --runs
"""

from __future__ import annotations

import argparse
import json
import time
import traceback
from pathlib import Path

import numpy as np
import pandas as pd
from obstacle_drag import bubble_diameter, markdown  # bench/, the elastic-loading bench

from evolver_wrap.obstacle import minimised_force
from evolver_wrap.run import Run, run
from evolver_wrap.scene import Scene

HERE = Path(__file__).resolve().parent


def scene_at(args: argparse.Namespace, velocity: float, radius: float) -> Scene:
    return Scene.from_dict({
        "foam": {"kind": "random", "bubbles": args.bubbles, "length": args.length,
                 "seed": args.seed},
        "obstacle": {"x": 0.5 * args.length, "y": 0.5, "radius": radius},
        "drive": {"velocity": velocity},
        "numerics": {"t_max": args.x_max / velocity, "dt": args.dt,
                     "dump_interval": args.x_step / velocity},
    })


def run_name(velocity: float, radius: float) -> str:
    return f"v{velocity:g}_r{radius:g}"


def finished(out: Path) -> bool:
    """A run that ended by itself (not interrupted) is reused."""
    try:
        return json.loads((out / "summary.json").read_text())["status"] != "interrupted"
    except (OSError, ValueError, KeyError):
        return False


def drive(args: argparse.Namespace, velocity: float, radius: float) -> Run | None:
    """One driven run in --runs (reused when its summary is there); None if it failed
    before writing one (its directory is kept)."""
    out = args.runs / run_name(velocity, radius)
    if not finished(out) and not args.from_runs:
        t0 = time.time()
        try:
            run(scene_at(args, velocity, radius), out, overwrite=True, progress=False)
        except Exception:  # noqa: BLE001 - keep going with the other runs, say why
            out.mkdir(parents=True, exist_ok=True)
            (out / "bench_error.txt").write_text(traceback.format_exc())
            print(f"  {out.name}: failed ({traceback.format_exc().splitlines()[-1]})")
        print(f"  {out.name}: {time.time() - t0:.0f} s wall", flush=True)
    return Run(out) if (out / "summary.json").exists() else None


def flowing_drag(args: argparse.Namespace, r: Run, v: float) -> dict[str, float]:
    """Mean, standard deviation, mean of the local minima and maxima (prominence
    --prominence) of F_x over X in [--x-from, --x-max], the peak before it, T1 counts."""
    from scipy.signal import find_peaks

    ts = r.timeseries
    x = v * ts["t"].to_numpy()
    f = ts["obstacle_force_x"].to_numpy()
    w = (x >= args.x_from) & (x <= args.x_max + 1e-9)
    fw = f[w]
    hi, _ = find_peaks(fw, prominence=args.prominence)
    lo, _ = find_peaks(-fw, prominence=args.prominence)
    s = r.summary
    t1 = pd.read_csv(r.path / "t1.csv") if (r.path / "t1.csv").exists() else pd.DataFrame()
    at_ob = 0
    if not t1.empty:
        at_ob = int((t1["regions_before"] + t1["regions_after"]).str.contains("obstacle").sum())
    pre = x < args.x_from
    late = (x >= args.x_late) & (x <= args.x_max + 1e-9)
    return {"V_d": v, "status": s["status"], "X_end": v * float(s["t_end"]),
            "F_mean": float(fw.mean()) if fw.size else np.nan,
            "F_std": float(fw.std()) if fw.size else np.nan,
            "F_min_mean": float(fw[lo].mean()) if lo.size else np.nan,
            "F_max_mean": float(fw[hi].mean()) if hi.size else np.nan,
            "n_teeth": int(hi.size),
            "F_mean_late": float(f[late].mean()) if late.any() else np.nan,
            "F_peak": float(f[pre].max()), "X_peak": float(x[pre][f[pre].argmax()]),
            "n_t1": len(t1), "n_t1_obstacle": at_ob, "cpu_s": float(s.get("cpu_s", np.nan))}


def line_fit(v: np.ndarray, f: np.ndarray) -> dict[str, float]:
    """F = F_0 + c V (least squares) and F = a V^b (least squares in logs): parameters
    and the rms residual of each in F."""
    c, f0 = np.polyfit(v, f, 1)
    b, la = np.polyfit(np.log(v), np.log(f), 1)
    rms_lin = float(np.sqrt(np.mean((f0 + c * v - f) ** 2)))
    rms_pow = float(np.sqrt(np.mean((np.exp(la) * v**b - f) ** 2)))
    return {"F_0": float(f0), "c": float(c), "rms_linear": rms_lin,
            "a": float(np.exp(la)), "b": float(b), "rms_power": rms_pow}


def quasi_static(args: argparse.Namespace, r: Run, v: float) -> pd.DataFrame:
    """Minimise the smallest velocity's dumps at X in --qs-x: static against driven F_x."""
    ts = r.timeseries
    x_ts = v * ts["t"].to_numpy()
    rows = []
    for t, dump in r.dumps():
        x = v * t
        if not dump.name.startswith("t_") or min(abs(x - q) for q in args.qs_x) > 1e-6:
            continue
        work = args.runs / f"quasi_static_{run_name(v, args.radius)}" / f"x{x:.3f}"
        try:
            q = minimised_force(dump, work)
        except Exception as exc:  # noqa: BLE001 - say why and go on
            print(f"  minimised_force at X = {x:.3f} failed: {exc}")
            continue
        rows.append({"X": x, "Fx_driven": float(np.interp(x, x_ts, ts["obstacle_force_x"])),
                     "Fx_static": q["force_x"], "Pd_static_H": q["drive_pressure"],
                     "balance_x": q["force_x"] - q["drive_pressure"], "cpu_s": q["cpu_s"]})
    return pd.DataFrame(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--velocities", type=float, nargs="+", default=[0.5, 1.0, 2.0, 4.0])
    ap.add_argument("--radius", type=float, default=0.2)
    ap.add_argument("--radii", type=float, nargs="*", default=[0.15, 0.3],
                    help="other radii (seed 1 refuses r = 0.1 and 0.35: a film too short)")
    ap.add_argument("--radius-velocities", type=float, nargs="+", default=[1.0, 2.0])
    ap.add_argument("--bubbles", type=int, default=40)
    ap.add_argument("--length", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--dt", type=float, default=1e-4)
    ap.add_argument("--x-from", type=float, default=0.3, help="flowing window's start")
    ap.add_argument("--x-max", type=float, default=0.7, help="displacement to run to")
    ap.add_argument("--x-late", type=float, default=0.5,
                    help="start of a later window (F_mean_late), the check of --x-from")
    ap.add_argument("--x-step", type=float, default=0.05, help="displacement between dumps")
    ap.add_argument("--prominence", type=float, default=0.5,
                    help="of a saw-tooth's local extremum of F_x")
    ap.add_argument("--qs-x", type=float, nargs="*", default=[0.35, 0.45, 0.55, 0.65],
                    help="dumps of the smallest velocity to minimise")
    ap.add_argument("--runs", type=Path, default=Path("runs/drag_flow"))
    ap.add_argument("--out", type=Path, default=HERE / "results")
    ap.add_argument("--from-runs", action="store_true", help="start no Evolver")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    wanted = [(v, args.radius) for v in args.velocities]
    wanted += [(v, rad) for rad in args.radii for v in args.radius_velocities]
    runs = {key: drive(args, *key) for key in dict.fromkeys(wanted)}
    rows = []
    for (v, rad), r in runs.items():
        if r is None:
            print(f"{run_name(v, rad)}: no run (see its bench_error.txt)")
            continue
        row = {"radius": rad, "2r/d_b": 2 * rad / bubble_diameter(args, rad),
               **flowing_drag(args, r, v)}
        if row["X_end"] < args.x_max - 1e-6:
            print(f"{run_name(v, rad)}: stopped at X = {row['X_end']:.3g} "
                  f"({r.summary.get('reason', r.summary['status'])})")
        rows.append(row)
    flow = pd.DataFrame(rows)
    flow.to_csv(args.out / "obstacle_drag_flow.csv", index=False)
    ok = flow[flow["X_end"] >= args.x_max - 1e-6]
    main_r = ok[ok["radius"] == args.radius].sort_values("V_d")
    md = ["# Drag of a foam flowing past the obstacle (bench/obstacle_drag_flow.py)", "",
          f"Random foam: {args.bubbles} bubbles, 0 <= x <= {args.length:g}, seed {args.seed}; "
          f"obstacle ({0.5 * args.length:g}, 0.5); dt {args.dt:g}; driven from rest to X = "
          f"{args.x_max:g}. Flowing drag: F_x over X in [{args.x_from:g}, {args.x_max:g}] "
          f"(mean, standard deviation, mean of the local minima / maxima of prominence >= "
          f"{args.prominence:g}); F_mean_late over [{args.x_late:g}, {args.x_max:g}]; the "
          "elastic peak before the window.", "",
          "## Every run", "",
          markdown(flow.drop(columns=["status"]).round(4)), ""]
    fit_main = None
    if len(main_r) >= 2:
        fit_main = line_fit(main_r["V_d"].to_numpy(float), main_r["F_mean"].to_numpy(float))
        md += [f"## Flowing drag against V_d, r = {args.radius:g}", "",
               f"F = F_0 + c V: F_0 = {fit_main['F_0']:.3f}, c = {fit_main['c']:.3f} "
               f"(rms residual {fit_main['rms_linear']:.3f}); F = a V^b: a = "
               f"{fit_main['a']:.3f}, b = {fit_main['b']:.3f} (rms residual "
               f"{fit_main['rms_power']:.3f}).", ""]
    qs = pd.DataFrame()
    if not main_r.empty:
        v0 = float(main_r["V_d"].iloc[0])
        saved = args.runs / f"quasi_static_{run_name(v0, args.radius)}" / "qs.csv"
        if args.from_runs:  # start no Evolver: the minimised forces saved by the last run
            qs = pd.read_csv(saved) if saved.exists() else qs
        else:
            qs = quasi_static(args, runs[(v0, args.radius)], v0)
            qs.to_csv(saved, index=False)
        if not qs.empty:
            qs.to_csv(args.out / "obstacle_drag_flow_qs.csv", index=False)
            md += [f"## Quasi-static limit: dumps of V_d = {v0:g} minimised at their areas", "",
                   markdown(qs), "",
                   f"mean static {qs['Fx_static'].mean():.3f}, mean driven at those dumps "
                   f"{qs['Fx_driven'].mean():.3f}, F_0 of the fit "
                   f"{fit_main['F_0'] if fit_main else np.nan:.3f}.", ""]
    sizes = []
    for rad in sorted({args.radius, *args.radii}):
        sub = ok[(ok["radius"] == rad) & ok["V_d"].isin(args.radius_velocities)]
        if len(sub) < 2:
            continue
        f = line_fit(sub["V_d"].to_numpy(float), sub["F_mean"].to_numpy(float))
        g = line_fit(sub["V_d"].to_numpy(float), sub["F_mean_late"].to_numpy(float))
        sizes.append({"radius": rad, "2r/d_b": float(sub["2r/d_b"].iloc[0]),
                      "velocities": " ".join(f"{v:g}" for v in sub["V_d"]),
                      "F_0": f["F_0"], "c": f["c"], "F_0_late": g["F_0"], "c_late": g["c"],
                      "F_0/(2r/d_b)": f["F_0"] / float(sub["2r/d_b"].iloc[0])})
    sz = pd.DataFrame(sizes)
    if not sz.empty:
        md += ["## Yield drag against obstacle-to-bubble size (two velocities each, "
               "straight line to V = 0)", "", markdown(sz), ""]
        if len(sz) >= 2:
            s1, s0 = np.polyfit(sz["2r/d_b"], sz["F_0"], 1)
            md += [f"F_0 = {s0:.3f} + {s1:.3f} (2r/d_b) (least squares over {len(sz)} radii).",
                   ""]
    text = "\n".join(md)
    (args.out / "obstacle_drag_flow.md").write_text(text)
    print(text)
    plot(args, runs, main_r, fit_main, qs, sz)


def plot(args: argparse.Namespace, runs: dict[tuple[float, float], Run | None],
         main_r: pd.DataFrame, fit: dict[str, float] | None, qs: pd.DataFrame,
         sz: pd.DataFrame) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(15, 4.2))
    for (v, rad), r in sorted(runs.items()):
        if r is None or rad != args.radius:
            continue
        ts = r.timeseries
        a1.plot(v * ts["t"], ts["obstacle_force_x"], lw=0.7, label=f"V_d = {v:g}")
    if not qs.empty:
        a1.plot(qs["X"], qs["Fx_static"], "ko", label="minimised (static)")
    a1.axvspan(args.x_from, args.x_max, color="0.92")
    a1.set_xlabel("displacement X = V_d t")
    a1.set_ylabel(f"F_x on the obstacle, r = {args.radius:g}")
    a1.legend(fontsize=8)
    if not main_r.empty:
        v = main_r["V_d"].to_numpy(float)
        a2.errorbar(v, main_r["F_mean"], yerr=main_r["F_std"], fmt="o", capsize=3,
                    label="mean +- std")
        a2.plot(v, main_r["F_min_mean"], "v", color="0.5", label="mean of minima / maxima")
        a2.plot(v, main_r["F_max_mean"], "^", color="0.5")
        if fit:
            vv = np.linspace(0, v.max(), 50)
            a2.plot(vv, fit["F_0"] + fit["c"] * vv, "k-", lw=0.8, label="F_0 + c V")
            vp = np.linspace(v.min() / 2, v.max(), 50)
            a2.plot(vp, fit["a"] * vp ** fit["b"], "k:", lw=0.8, label="a V^b")
        if not qs.empty:
            a2.plot([0], [qs["Fx_static"].mean()], "ks", label="minimised, mean")
    a2.set_xlabel("V_d")
    a2.set_ylabel(f"flowing drag, X in [{args.x_from:g}, {args.x_max:g}]")
    a2.legend(fontsize=8)
    if not sz.empty:
        a3.plot(sz["2r/d_b"], sz["F_0"], "o-")
    a3.set_xlabel("obstacle / bubble size 2r / d_b")
    a3.set_ylabel("yield drag F_0 (V -> 0)")
    fig.tight_layout()
    fig.savefig(args.out / "obstacle_drag_flow.png", dpi=120)


if __name__ == "__main__":
    main()
