#!/usr/bin/env python3
"""The named numerical protocols side by side (issue 6): paper against fast (and fine).

Each run is the real Evolver from a cold start with the package's steady-state rule (the
paper's: window means of h, phi, P_d over 0.2 change by < 2e-3, unless said otherwise), so
what is compared is what a user gets from ``evolver-wrap run --preset paper | fast | fine``.

Protocols: the presets ``paper``, ``fast``, ``fine``, and ``fast_x`` (fast with
``steady_rule = "extrapolated"``: stop when the estimated change still to come is below the
tolerance, report the extrapolated limit).

(i)   one steady state: dry A_b 0.205 / 0.131 at V_d 1 and 3 (error against the dry-limit
      theory), and the wet lens A_b 0.205, A_PB/A_b 0.01, theta 0.18, V_d 2 (error against the
      converged wet reference, evolver_wrap/data/wet_reference.json: bench/wet_reference.py);
(ii)  a V_d sweep of one lens (A_b 0.205, V_d 1.0-3.5 step 0.5): total CPU and the largest
      error over the sweep;
(iii) the wrapper's own cost: wall seconds of ``run()`` (render, launch, stream, parse,
      summarise) minus the Evolver process's wall seconds, as a fraction of ``run()``.

Runs of the cheap protocols are repeated (``--repeat``) and their CPU seconds are medians; the
paper's runs (~100-250 CPU s each) run once. Jobs run case by case, each paper run beside the other
protocols' runs of its case, so that machine load hits them alike; the ratios are taken
from this one invocation.

Writes ``protocols.csv``, ``protocols.md`` and ``protocols.png`` to ``--out`` (``quick_``
prefix with ``--quick``: one dry case, fast and fine only, short runs: a smoke check).

    python bench/protocols.py --workers 2          # ~25 min on 2 cores
    python bench/protocols.py --quick
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from evolver_wrap import theory
from evolver_wrap.files import atomic_write_text
from evolver_wrap.reference import wet_reference
from evolver_wrap.run import run
from evolver_wrap.scene import DEFAULT_SCENE, Scene
from evolver_wrap.sweep import local_pool

QUANTITIES = ("height", "drive_pressure", "phi")
WET = {"plateau_borders.area_ratio": 0.01, "plateau_borders.contact_angle": 0.18}
SWEEP_VELOCITIES = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5)
#: The protocols compared: the presets, and fast with the extrapolated stop rule.
PROTOCOLS: dict[str, dict[str, Any]] = {
    "paper": {"numerics.preset": "paper"},
    "fast": {"numerics.preset": "fast"},
    "fine": {"numerics.preset": "fine"},
    "fast_x": {"numerics.preset": "fast", "numerics.steady_rule": "extrapolated"},
}


@dataclass(frozen=True)
class Job:
    case: str  #: e.g. "dry A0.205 V3"
    protocol: str  #: preset name, or "reference"
    overrides: tuple[tuple[str, Any], ...]
    rep: int = 0

    @property
    def name(self) -> str:
        return f"{self.case.replace(' ', '_')}__{self.protocol}__rep{self.rep}"

    def scene(self) -> Scene:
        return DEFAULT_SCENE.with_overrides(dict(self.overrides))


def dry_case(area: float, velocity: float) -> tuple[str, dict[str, Any]]:
    return f"dry A{area:g} V{velocity:g}", {"lens.area": area, "drive.velocity": velocity}


def wet_case() -> tuple[str, dict[str, Any]]:
    return "wet A0.205 V2", {"lens.area": 0.205, "drive.velocity": 2.0, **WET}


def plan(quick: bool, repeat: int) -> list[Job]:
    if quick:
        cases = [dry_case(0.131, 3.0)]
        protocols, extra = ("fast", "fine"), {"numerics.t_max": 0.3}
    else:
        cases = [dry_case(a, v) for a in (0.205, 0.131) for v in (1.0, 3.0)]
        cases += [dry_case(0.205, v) for v in SWEEP_VELOCITIES if v not in (1.0, 3.0)]
        cases.append(wet_case())
        protocols, extra = tuple(PROTOCOLS), {}
    jobs: list[Job] = []
    for case, over in cases:
        for protocol in protocols:
            reps = 1 if protocol == "paper" else repeat
            for rep in range(reps):
                o = {**PROTOCOLS[protocol], **over, **extra}
                jobs.append(Job(case, protocol, tuple(o.items()), rep))
    # case by case, so that each paper run shares the machine with the other protocols' runs
    # of the same case (the ratios see the same load)
    return jobs


def execute(job: Job, runs: Path) -> dict[str, Any]:
    out = runs / job.name
    if out.exists():
        shutil.rmtree(out)
    t0 = time.perf_counter()
    r = run(job.scene(), out, progress=False)
    wall_total = time.perf_counter() - t0
    s = r.summary
    row: dict[str, Any] = {"case": job.case, "protocol": job.protocol, "rep": job.rep,
                           "status": s["status"], "t_end": s["t_end"], "steps": s.get("steps"),
                           "cpu_s": s.get("cpu_s"), "evolver_wall_s": s.get("wall_s"),
                           "run_wall_s": wall_total, "run_dir": str(out),
                           "lens_area_drift": s.get("lens_area_drift"),
                           "n_vertices": int(r.timeseries["n_vertices"].iloc[-1])}
    if job.protocol == "reference":
        ts = r.timeseries
        late = ts[ts["t"] >= ts["t"].iloc[-1] - 0.8]
        row.update({q: float(late[q].mean()) for q in QUANTITIES})
    else:
        row.update({q: s[q] for q in QUANTITIES})
    return row


def add_errors(table: pd.DataFrame) -> pd.DataFrame:
    table = table.copy()
    for q in QUANTITIES:
        table[f"ref_{q}"] = float("nan")
    for i, row in table.iterrows():
        if row["case"].startswith("dry"):
            area, velocity = (float(w[1:]) for w in row["case"].split()[1:])
            th = theory.steady_lens(area, velocity)
            ref = {q: getattr(th, q) for q in QUANTITIES}
        else:
            # the converged wet reference (bench/wet_reference.py: three meshes, Richardson)
            ref = {q: wet_reference()[q].value for q in QUANTITIES}
        for q in QUANTITIES:
            table.loc[i, f"ref_{q}"] = ref[q]
            table.loc[i, f"err_{q}"] = row[q] / ref[q] - 1
    table["overhead"] = 1 - table["evolver_wall_s"] / table["run_wall_s"]
    return table


def medians(table: pd.DataFrame) -> pd.DataFrame:
    """One row per case and protocol: CPU median over repeats, physics of the first run."""
    rows = []
    for _, g in table.groupby(["case", "protocol"], sort=False):
        first = g.sort_values("rep").iloc[0].to_dict()
        first["cpu_s"] = statistics.median(g["cpu_s"])
        first["cpu_spread"] = (g["cpu_s"].max() - g["cpu_s"].min()) / first["cpu_s"]
        first["n_repeat"] = len(g)
        first["overhead"] = statistics.median(g["overhead"])
        rows.append(first)
    return pd.DataFrame(rows)


def comparison(m: pd.DataFrame, base: str = "paper") -> pd.DataFrame:
    """Per case: CPU ratio base/protocol and whether the errors are equal or smaller."""
    rows = []
    for case, g in m[m["protocol"] != "reference"].groupby("case", sort=False):
        b = g[g["protocol"] == base]
        for _, r in g.iterrows():
            row = {"case": case, "protocol": r["protocol"], "status": r["status"],
                   "t_end": r["t_end"], "cpu_s": r["cpu_s"], "n_repeat": r["n_repeat"]}
            for q in QUANTITIES:
                row[f"err_{q}"] = r.get(f"err_{q}")
            if not b.empty:
                row["speedup"] = b.iloc[0]["cpu_s"] / r["cpu_s"]
                row["h_pd_not_worse"] = all(
                    abs(r[f"err_{q}"]) <= abs(b.iloc[0][f"err_{q}"]) + 1e-12
                    for q in ("height", "drive_pressure"))
            rows.append(row)
    return pd.DataFrame(rows)


def sweep_summary(m: pd.DataFrame) -> pd.DataFrame:
    sweep_cases = {f"dry A0.205 V{v:g}" for v in SWEEP_VELOCITIES}
    s = m[m["case"].isin(sweep_cases)]
    rows = []
    for protocol, g in s.groupby("protocol", sort=False):
        if len(g) < len(sweep_cases):
            continue
        rows.append({"protocol": protocol, "points": len(g), "cpu_s": g["cpu_s"].sum(),
                     **{f"max_abs_err_{q}": g[f"err_{q}"].abs().max() for q in QUANTITIES}})
    out = pd.DataFrame(rows)
    if not out.empty and "paper" in set(out["protocol"]):
        base = out[out["protocol"] == "paper"].iloc[0]["cpu_s"]
        out["speedup"] = base / out["cpu_s"]
    return out


def _pct(v: Any) -> str:
    return "" if pd.isna(v) else f"{100 * v:+.2f}%"


def markdown(comp: pd.DataFrame, sweep: pd.DataFrame, m: pd.DataFrame, header: str) -> str:
    lines = [header, "", "(i) One steady state (paper's stop rule, cold start):", "",
             "| case | protocol | status | t_end | CPU s | speed-up | err h | err P_d | err phi "
             "| h, P_d not worse |", "|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in comp.iterrows():
        lines.append(
            f"| {r['case']} | {r['protocol']} | {r['status']} | {r['t_end']:.2f} | "
            f"{r['cpu_s']:.1f} | {r.get('speedup', float('nan')):.1f}x | "
            f"{_pct(r['err_height'])} | {_pct(r['err_drive_pressure'])} | "
            f"{_pct(r['err_phi'])} | {r.get('h_pd_not_worse', '')} |")
    if not sweep.empty:
        lines += ["", "(ii) V_d sweep of A_b 0.205, V_d " + ", ".join(f"{v:g}" for v in
                  SWEEP_VELOCITIES) + ":", "",
                  "| protocol | points | CPU s | speed-up | max err h | max err P_d "
                  "| max err phi |",
                  "|---|---|---|---|---|---|---|"]
        for _, r in sweep.iterrows():
            lines.append(f"| {r['protocol']} | {r['points']} | {r['cpu_s']:.1f} | "
                         f"{r.get('speedup', float('nan')):.1f}x | "
                         f"{100 * r['max_abs_err_height']:.2f}% | "
                         f"{100 * r['max_abs_err_drive_pressure']:.2f}% | "
                         f"{100 * r['max_abs_err_phi']:.2f}% |")
    lines += ["", "(iii) Wrapper overhead (render + launch + stream + parse + summarise, share of "
              "run() wall time), median per protocol:", ""]
    for protocol, g in m[m["protocol"] != "reference"].groupby("protocol", sort=False):
        lines.append(f"- {protocol}: {100 * g['overhead'].median():.2f}% "
                     f"(max {100 * g['overhead'].max():.2f}%, {len(g)} case medians)")
    return "\n".join(lines) + "\n"


def plot(comp: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    style = {"paper": ("C3", "o"), "fast": ("C0", "s"), "fine": ("C2", "^"),
             "fast_x": ("C1", "D")}
    for ax, q in zip(axes, ("height", "drive_pressure"), strict=True):
        for _, g in comp.groupby("case", sort=False):
            g = g.set_index("protocol")
            xs = [g.loc[p, "cpu_s"] for p in style if p in g.index]
            ys = [abs(g.loc[p, f"err_{q}"]) for p in style if p in g.index]
            ax.plot(xs, ys, color="0.8", lw=0.8, zorder=1)
        for p, (color, marker) in style.items():
            g = comp[comp["protocol"] == p]
            ax.scatter(g["cpu_s"], g[f"err_{q}"].abs(), color=color, marker=marker, label=p,
                       zorder=2)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU seconds (Evolver process)")
        ax.set_ylabel(f"|relative error| of steady {q}")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(title="protocol (fast_x: fast + steady_rule extrapolated)", fontsize=8)
    fig.suptitle("One steady state per case: the paper's protocol against fast and fine")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    ap.add_argument("--runs", type=Path, default=Path("runs/bench_protocols"))
    args = ap.parse_args(argv)
    prefix = "quick_" if args.quick else ""
    runs = args.runs.with_name(args.runs.name + ("_quick" if args.quick else ""))
    runs.mkdir(parents=True, exist_ok=True)
    jobs = plan(args.quick, 1 if args.quick else args.repeat)
    t0 = time.perf_counter()
    rows = []
    with local_pool(args.workers) as ex:  # workers (and their Evolvers) die with the bench
        futures = [ex.submit(execute, j, runs) for j in jobs]
        for k, f in enumerate(futures, 1):
            row = f.result()
            rows.append(row)
            print(f"[{k}/{len(jobs)}] {row['case']} {row['protocol']} rep{row['rep']}: "
                  f"{row['status']} t={row['t_end']:.2f} cpu={row['cpu_s']:.1f}s", flush=True)
    wall = time.perf_counter() - t0
    table = add_errors(pd.DataFrame(rows))
    m = medians(table)
    comp = comparison(m, base="paper" if not args.quick else "fine")
    sweep = sweep_summary(m)
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / f"{prefix}protocols.csv", table.to_csv(index=False))
    header = (f"bench/protocols.py{' --quick' if args.quick else ''}: {len(jobs)} runs, "
              f"workers={args.workers}, repeat={args.repeat}, {wall:.0f} s wall.")
    md = markdown(comp, sweep, m, header)
    atomic_write_text(args.out / f"{prefix}protocols.md", md)
    plot(comp, args.out / f"{prefix}protocols.png")
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
