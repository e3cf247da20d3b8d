#!/usr/bin/env python3
"""The dry lens near its fold: the error against the theory split into its parts.

For each lens size and fraction of the theory's V_c one run goes from rest with the stop
rule off (``steady_tol`` 1e-12, so it runs to ``t_max``) and logs every window's means
(the ``WINDOW`` lines, the same means both stop rules judge). From them, exactly as the
script would have decided:

- ``window``: the paper's rule (last change of the window means < 2e-3): where it stops
  and the means it reports;
- ``extrapolated``: the change still to come (Aitken, three windows) < 2e-3: where it stops
  and the Aitken limit it reports;
- ``long``: the Aitken limit of the last three windows at t_max (the run relaxed).

``long`` minus the theory is the discretisation part; ``window`` (or ``extrapolated``)
minus ``long`` the not-yet-relaxed part. ``--preset fine`` (or ``--set``) gives the same
split on another mesh. CPU of a rule: the run's CPU per unit time times its stop time (plus
the static minimisation, measured as the CPU at t = 0 is not logged: quoted as ``t_stop``).

    python bench/near_fold.py --areas 0.074 --fractions 0.9 --t-max 4
    python bench/near_fold.py --preset fine --fractions 0.9 --out bench/results

``--branch``: the steady branch up to the fold by continuation (each fraction run from the
previous one's final state, the first from rest), the stop rule off again; per run the
Aitken limit of the last three windows, its error against the theory and the *velocity
shift*: the V at which the theory has that height, relative to V_d (near the fold h(V) is
steep, so this is the branch's error in V; the numerics' fold lies at V_c (1 - shift)).

    python bench/near_fold.py --branch --areas 0.074 --fractions 0.95 0.98 0.99 0.995 --t-max 8

Writes ``near_fold_<preset>.csv`` (one row per run and rule) to ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from evolver_wrap import protocol, theory
from evolver_wrap.analysis import aitken_limit
from evolver_wrap.run import run
from evolver_wrap.scene import DEFAULT_SCENE

AREAS = (0.074, 0.131, 0.205, 0.295)
FRACTIONS = (0.5, 0.8, 0.9)
NAMES = ("height", "phi", "drive_pressure")  # the lens's steady observables, in order
THEORY = {"height": "height", "phi": "phi", "drive_pressure": "drive_pressure"}


def windows_of(log: Path) -> list[dict[str, float]]:
    """The WINDOW lines of an evolver.log: time and the means (names from NAMES)."""
    return [{"t": w["t"], **dict(zip(NAMES, w.items[:len(NAMES)], strict=True))}
            for w in protocol.parse_lines(log.read_text().splitlines(), "WINDOW")]


def rest(cur: float, last: float, prev: float) -> float:
    """steady.cmd's steady_rest, relative (scale 0)."""
    d1, d2 = last - prev, cur - last
    sc = abs(cur)
    if d1 == 0:
        return abs(d2) / sc
    r = d2 / d1
    if r >= 1:
        return 1e30
    if r <= 0:
        return abs(d2) / sc
    return abs(d2) * r / (1 - r) / sc


def stop_window(w: list[dict[str, float]], tol: float) -> tuple[float, dict[str, float]] | None:
    for k in range(1, len(w)):
        if all(abs(w[k][n] - w[k - 1][n]) / abs(w[k][n]) < tol for n in NAMES):
            return w[k]["t"], {n: w[k][n] for n in NAMES}
    return None


def stop_extrapolated(w: list[dict[str, float]], tol: float
                      ) -> tuple[float, dict[str, float]] | None:
    for k in range(2, len(w)):
        if all(rest(w[k][n], w[k - 1][n], w[k - 2][n]) < tol for n in NAMES):
            return w[k]["t"], {n: aitken_limit(w[k - 2][n], w[k - 1][n], w[k][n])
                               for n in NAMES}
    return None


def theory_velocity_at(area: float, h: float) -> float:
    """The V on the theory's stable branch at which the steady height is h (bisection in
    V between 0.5 V_c and V_c; V_c when h is below the fold's height)."""
    vc = theory.critical_velocity(area)
    if h <= vc.height:
        return vc.velocity
    lo, hi = 0.3 * vc.velocity, vc.velocity
    for _ in range(50):
        mid = (lo + hi) / 2
        if theory.steady_lens(area, mid).height > h:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


def branch(a: argparse.Namespace, extra: dict, tag: str) -> None:
    """Continuation up the branch; one row per velocity."""
    rows = []
    for area in a.areas:
        vc = theory.critical_velocity(area).velocity
        prev = None
        for frac in a.fractions:
            v = round(frac * vc, 4)
            scene = DEFAULT_SCENE.with_overrides({
                "lens.area": area, "drive.velocity": v, "numerics.preset": a.preset,
                "numerics.t_max": a.t_max, "numerics.steady_tol": 1e-12, **extra})
            rdir = a.runs / f"branch_{tag}_A{area}_f{frac}"
            r = run(scene, rdir, overwrite=True, progress=False, warm_start=prev)
            s = r.summary
            w = windows_of(rdir / "evolver.log")
            row = {"preset": tag, "area": area, "fraction": frac, "velocity": v,
                   "status": s["status"], "t_end": s["t_end"], "cpu_s": s["cpu_s"],
                   "warm": prev is not None}
            if s["status"] in ("steady", "t_max") and len(w) >= 3:
                th = theory.steady_lens(area, v) if frac < 1 else None
                for n in NAMES:
                    row[n] = aitken_limit(*(x[n] for x in w[-3:]))
                    row[f"{n}_err"] = (row[n] / getattr(th, n) - 1) if th and th.converged \
                        else float("nan")
                row["last_change"] = max(abs(w[-1][n] - w[-2][n]) / abs(w[-1][n])
                                         for n in NAMES)
                row["velocity_shift"] = theory_velocity_at(area, row["height"]) / v - 1
                prev = rdir
            rows.append(row)
            print(f"A {area} {frac:.4f} Vc V {v}: {s['status']} t {s['t_end']:.1f} cpu "
                  f"{s['cpu_s']:.1f}  h {row.get('height', float('nan')):.5f} "
                  f"({100 * row.get('height_err', float('nan')):+.3f} %) P_d "
                  f"{100 * row.get('drive_pressure_err', float('nan')):+.4f} % phi "
                  f"{100 * row.get('phi_err', float('nan')):+.3f} %  V shift "
                  f"{100 * row.get('velocity_shift', float('nan')):+.3f} %  last change "
                  f"{row.get('last_change', float('nan')):.1e}", flush=True)
            if s["status"] not in ("steady", "t_max"):
                break
            a.out.mkdir(parents=True, exist_ok=True)
            pd.DataFrame(rows).to_csv(a.out / f"near_fold_branch_{tag}.csv", index=False)
    a.out.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(a.out / f"near_fold_branch_{tag}.csv", index=False)


def table(path: Path) -> str:
    """Markdown table of a split CSV: errors in % by size and fraction, per rule."""
    df = pd.read_csv(path)
    rules = ("window", "extrapolated", "long")
    head = ("| A_b | V_d/V_c | " + " | ".join(f"{r}: h | P_d | phi | t" for r in rules[:2])
            + " | long (discretisation): h | P_d | phi |")
    lines = [head, "|" + "---|" * (2 + 4 * 2 + 3)]
    for (area, frac), g in df.groupby(["area", "fraction"]):
        by = {r: g[g["rule"] == r].iloc[0] for r in rules if (g["rule"] == r).any()}
        cells = [f"{area:g}", f"{frac:g}"]
        for r in rules:
            x = by[r]
            cells += [f"{100 * x[f'{n}_err']:+.3f}" for n in ("height", "drive_pressure", "phi")]
            if r != "long":
                cells.append(f"{x['t_stop']:.1f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--areas", type=float, nargs="+", default=list(AREAS))
    ap.add_argument("--fractions", type=float, nargs="+", default=list(FRACTIONS))
    ap.add_argument("--preset", default="fast")
    ap.add_argument("--t-max", type=float, default=4.0)
    ap.add_argument("--tol", type=float, default=2e-3, help="the stop rules' steady_tol")
    ap.add_argument("--set", nargs="*", default=[], help="extra numerics key=value")
    ap.add_argument("--out", type=Path, default=Path("bench/results"))
    ap.add_argument("--runs", type=Path, default=Path("runs/near_fold"))
    ap.add_argument("--branch", action="store_true", help="continuation up to the fold")
    ap.add_argument("--table", type=Path, help="print the markdown table of a split CSV")
    a = ap.parse_args()
    if a.table:
        print(table(a.table))
        return
    rows = []
    extra = {f"numerics.{kv.split('=')[0]}": float(kv.split("=")[1]) for kv in a.set}
    tag = a.preset + "".join(f"_{kv}" for kv in a.set)
    if a.branch:
        branch(a, extra, tag)
        return
    for area in a.areas:
        vc = theory.critical_velocity(area).velocity
        for frac in a.fractions:
            v = round(frac * vc, 4)
            th = theory.steady_lens(area, v)
            scene = DEFAULT_SCENE.with_overrides({
                "lens.area": area, "drive.velocity": v, "numerics.preset": a.preset,
                "numerics.t_max": a.t_max, "numerics.steady_tol": 1e-12, **extra})
            rdir = a.runs / f"{tag}_A{area}_f{frac}"
            r = run(scene, rdir, overwrite=True, progress=False)
            s = r.summary
            w = windows_of(rdir / "evolver.log")
            cpu_per_t = s["cpu_s"] / s["t_end"]
            rules = {"window": stop_window(w, a.tol), "extrapolated": stop_extrapolated(w, a.tol),
                     "long": (w[-1]["t"], {n: aitken_limit(*(x[n] for x in w[-3:]))
                                           for n in NAMES})}
            for rule, got in rules.items():
                row = {"preset": tag, "area": area, "fraction": frac, "velocity": v,
                       "rule": rule, "status": s["status"], "cpu_run": s["cpu_s"],
                       "cpu_per_t": cpu_per_t, "t_stop": got[0] if got else float("nan")}
                for n in NAMES:
                    val = got[1][n] if got else float("nan")
                    row[n] = val
                    row[f"{n}_err"] = val / getattr(th, THEORY[n]) - 1
                rows.append(row)
                print(f"A {area} {frac} Vc {rule:12s} t {row['t_stop']:5.2f} "
                      f"h {100 * row['height_err']:+.3f} % P_d "
                      f"{100 * row['drive_pressure_err']:+.4f} % phi "
                      f"{100 * row['phi_err']:+.3f} %   (cpu {s['cpu_s']:.1f} s to t "
                      f"{s['t_end']:.1f})", flush=True)
            a.out.mkdir(parents=True, exist_ok=True)
            path = a.out / f"near_fold_{tag}.csv"
            new = pd.DataFrame(rows)
            if path.exists():  # keep rows of other sizes / fractions
                old = pd.read_csv(path)
                key = ["area", "fraction", "rule"]
                old = old[~old.set_index(key).index.isin(new.set_index(key).index)]
                new = pd.concat([old, new], ignore_index=True)
            new.sort_values(["area", "fraction", "rule"]).to_csv(path, index=False)


if __name__ == "__main__":
    main()
