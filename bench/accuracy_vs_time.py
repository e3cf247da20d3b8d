#!/usr/bin/env python3
"""Accuracy against cost of the viscous-froth lens simulation (issue 6, the measurement).

Runs the real Surface Evolver over a set of numerical configurations and records, per run,
the Evolver process's CPU and wall seconds, steps, vertex count, the relative errors of the
steady ``height``, ``drive_pressure`` and ``phi`` and the area drifts:

* dry lens: error against the dry-limit theory (:func:`evolver_wrap.theory.steady_lens`);
* wet lens (A_PB/A_b 0.01, theta 0.18, V_d 2): error against its own finest run (the column
  ``reference`` names it).

Knobs (each a group of configurations; one configuration may belong to several groups):

``space``      segments halved at a fixed time-step fraction ``c`` (dt = c * segment_min**2)
``time``       dt halved at a fixed mesh (``c`` halved)
``fixed_dt``   the paper's way of refining: dt fixed while the mesh is refined
``precision``  Evolver build d, ld, q
``stop``       steady-state stop rule (steady_tol, steady_window)
``feedback``   area_feedback on/off
``protocol``   the paper's protocol (dt 1e-5, segments 0.005-0.015, steady_tol 2e-3 over
               windows of 0.2) on the four dry cases A_b 0.205/0.131 x V_d 1/3
``wet``        the wet lens at three meshes

Configurations with ``stop = fixed`` run to ``t_max`` (the stop rule is switched off with a
tolerance of 1e-12) and their value is the mean of the time series over the last ``avg``
time units (estimator ``late_mean``), so that the stop rule does not blur the convergence
orders; those with ``stop = steady`` use the package's steady rule and its last-window means
(estimator ``steady_window``), or the late mean if they end at ``t_max`` without becoming
steady (their status says so).

Every configuration runs in a fresh directory under ``--runs`` (the sweep cache is cleared
first, so no cost is hidden; ``--reuse`` takes finished runs of the same scene from the cache
instead and marks them ``cached``). Cheap configurations (first run below
``--repeat-max-cpu`` CPU seconds) are run ``--repeat`` times and their CPU and wall seconds
are the medians.

Outputs in ``--out`` (prefix ``quick_`` with ``--quick``): ``<prefix>accuracy_vs_time.csv``,
``<prefix>accuracy_vs_time.png`` (log-log error against CPU seconds, the paper's protocol
marked), ``<prefix>table.md`` and ``<prefix>convergence.csv``; the table and the observed
convergence orders are printed.

Usage::

    python bench/accuracy_vs_time.py --quick             # under 3 minutes on 2 cores
    python bench/accuracy_vs_time.py --workers 2         # the full set (see bench/README.md)
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from evolver_wrap import theory
from evolver_wrap.files import atomic_write_text
from evolver_wrap.run import read_timeseries
from evolver_wrap.scene import DEFAULT_SCENE, Scene
from evolver_wrap.sweep import Point, local_pool, run_point

#: The paper's numerical protocol (Vitasari & Cox).
PAPER = {"segment_min": 0.005, "segment_max": 0.015, "dt": 1e-5, "steady_tol": 2e-3,
         "steady_window": 0.2}
#: Tolerance that switches the steady stop rule off (runs go to t_max).
NO_STOP_TOL = 1e-12
QUANTITIES = ("height", "drive_pressure", "phi")
WET = {"area_ratio": 0.01, "contact_angle": 0.18}


@dataclass(frozen=True)
class Config:
    """One numerical configuration of one physical case."""

    groups: tuple[str, ...]
    area: float
    velocity: float
    segment_min: float
    dt: float
    wet: bool = False
    segment_ratio: float = 3.0  #: segment_max / segment_min (the paper's 3)
    precision: str = "d"
    stop: str = "fixed"  #: "fixed" (run to t_max, late mean) or "steady" (the stop rule)
    steady_tol: float = PAPER["steady_tol"]
    steady_window: float = PAPER["steady_window"]
    area_feedback: float = 0.0
    t_max: float = 2.0
    avg: float = 0.8  #: late-mean window (time units) for runs that end at t_max

    @property
    def c(self) -> float:
        """Time step as a fraction of segment_min**2 (the explicit limit is about 1/4)."""
        return self.dt / self.segment_min**2

    @property
    def case(self) -> str:
        """The physical case, e.g. ``dry A0.131 V3``."""
        kind = "wet" if self.wet else "dry"
        return f"{kind} A{self.area:g} V{self.velocity:g}"

    @property
    def paper_protocol(self) -> bool:
        """True for the paper's numerics with its stop rule (build d, no feedback)."""
        return (math.isclose(self.segment_min, PAPER["segment_min"])
                and math.isclose(self.segment_min * self.segment_ratio, PAPER["segment_max"])
                and math.isclose(self.dt, PAPER["dt"]) and self.stop == "steady"
                and math.isclose(self.steady_tol, PAPER["steady_tol"])
                and math.isclose(self.steady_window, PAPER["steady_window"])
                and self.precision == "d" and self.area_feedback == 0)

    @property
    def label(self) -> str:
        """A readable, unique directory name."""
        parts = [("wet" if self.wet else "dry"), f"A{self.area:g}", f"V{self.velocity:g}",
                 f"s{self.segment_min:g}", f"dt{self.dt:.3g}", self.precision]
        if self.segment_ratio != 3.0:
            parts.append(f"r{self.segment_ratio:g}")
        if self.stop == "steady":
            parts.append(f"tol{self.steady_tol:g}w{self.steady_window:g}")
        else:
            parts.append(f"T{self.t_max:g}")
        if self.area_feedback:
            parts.append(f"fb{self.area_feedback:g}")
        return "_".join(parts)

    def scene(self) -> Scene:
        """The evolver_wrap scene of this configuration."""
        ov: dict[str, Any] = {
            "lens.area": self.area, "drive.velocity": self.velocity,
            "numerics.segment_min": self.segment_min,
            "numerics.segment_max": self.segment_min * self.segment_ratio,
            "numerics.dt": self.dt, "numerics.precision": self.precision,
            "numerics.t_max": self.t_max,
            "numerics.steady_tol": self.steady_tol if self.stop == "steady" else NO_STOP_TOL,
            "numerics.steady_window": self.steady_window,
            "numerics.area_feedback": self.area_feedback,
            "numerics.report_interval": max(1e-3, self.dt),
            # the knobs studied here are the paper's scheme's: its corner rule (end segments)
            "numerics.corner_rule": "paper",
        }
        if self.wet:
            ov["plateau_borders.area_ratio"] = WET["area_ratio"]
            ov["plateau_borders.contact_angle"] = WET["contact_angle"]
        return DEFAULT_SCENE.with_overrides(ov)

    def estimated_cpu(self) -> float:
        """Rough CPU seconds (for ordering and repeat decisions; measured ~2-3 us/vertex)."""
        steps = self.t_max / self.dt
        per_step = 1e-4 + 1.6e-6 / self.segment_min
        factor = {"d": 1.0, "ld": 1.25, "q": 2.9}[self.precision] * (1.6 if self.wet else 1.0)
        return steps * per_step * factor


def _c_dt(segment_min: float, c: float) -> float:
    return float(f"{c * segment_min**2:.6g}")


def configs(quick: bool, finest: bool = False) -> list[Config]:
    """The configurations of the quick or the full benchmark (duplicates merged later);
    ``finest`` adds the space level segment_min 0.0025 (about 450 CPU seconds)."""
    out: list[Config] = []
    if quick:
        base = Config(("space",), 0.131, 3.0, 0.02, _c_dt(0.02, 0.4), t_max=1.4, avg=0.4)
        fine = replace(base, segment_min=0.01, dt=_c_dt(0.01, 0.4))
        out += [base, fine]
        out += [replace(base, groups=("time",), dt=_c_dt(0.02, c)) for c in (0.4, 0.2, 0.1)]
        out += [replace(base, groups=("precision",), precision=p) for p in ("d", "ld", "q")]
        out += [replace(base, groups=("feedback",), area_feedback=k) for k in (0.0, 10.0)]
        out += [replace(base, groups=("stop",), stop="steady", steady_tol=1e-2,
                        steady_window=0.2)]
        # wet: c = 0.4 trips the mesh-oscillation guard at s 0.015, so dt is fixed at 4e-5
        out += [Config(("wet",), 0.205, 2.0, s, 4e-5, wet=True, t_max=1.4, avg=0.4)
                for s in (0.015, 0.01)]
        return out
    study = Config(("space",), 0.131, 3.0, 0.005, _c_dt(0.005, 0.4), t_max=1.8, avg=0.8)
    levels = (0.02, 0.01, 0.005, 0.0025) if finest else (0.02, 0.01, 0.005)
    out += [replace(study, segment_min=s, dt=_c_dt(s, 0.4)) for s in levels]
    mid = replace(study, segment_min=0.01, dt=_c_dt(0.01, 0.4))
    out += [replace(mid, groups=("time",), dt=_c_dt(0.01, c)) for c in (0.4, 0.2, 0.1)]
    out += [replace(study, groups=("fixed_dt",), segment_min=s, dt=1e-5)
            for s in (0.02, 0.01, 0.005)]
    out += [replace(mid, groups=("precision",), precision=p) for p in ("d", "ld", "q")]
    out += [replace(mid, groups=("feedback",), area_feedback=k) for k in (0.0, 10.0)]
    steady_mid = replace(mid, groups=("stop",), stop="steady", t_max=3.0)
    out += [replace(steady_mid, steady_tol=tol, steady_window=w)
            for tol, w in ((1e-2, 0.2), (2e-3, 0.2), (2e-3, 0.4), (5e-4, 0.4))]
    paper = Config(("protocol",), 0.205, 1.0, PAPER["segment_min"], PAPER["dt"],
                   stop="steady", t_max=2.4)
    out += [replace(paper, area=a, velocity=v) for a in (0.205, 0.131) for v in (1.0, 3.0)]
    out += [replace(paper, groups=("stop",), area=0.131, velocity=3.0, steady_tol=5e-4,
                    steady_window=0.4)]
    # wet: dt = min(4e-5, 0.4 s^2) (c = 0.4 trips the mesh-oscillation guard at s 0.015)
    out += [Config(("wet",), 0.205, 2.0, s, min(4e-5, _c_dt(s, 0.4)), wet=True, t_max=2.0,
                   avg=0.8) for s in (0.015, 0.01, 0.005)]
    return out


def merge(cfgs: Sequence[Config]) -> list[Config]:
    """One configuration per distinct scene, with the union of their groups."""
    by_label: dict[str, Config] = {}
    for cfg in cfgs:
        old = by_label.get(cfg.label)
        if old is None:
            by_label[cfg.label] = cfg
        else:
            groups = old.groups + tuple(g for g in cfg.groups if g not in old.groups)
            by_label[cfg.label] = replace(old, groups=groups)
    return list(by_label.values())


# ---------------------------------------------------------------------------- running
@dataclass
class Job:
    """One run of one configuration (repeat ``rep``)."""

    cfg: Config
    rep: int
    out: Path
    result: dict[str, Any] = field(default_factory=dict)


def _run_job(scene: Scene, out: Path) -> dict[str, Any]:
    """Worker: run one point and note the machine's load average before and after."""
    load0 = os.getloadavg()[0]
    res = run_point(Point(scene, out, on_locked="wait"))
    return {**res, "load_start": load0, "load_end": os.getloadavg()[0]}


def run_jobs(jobs: Sequence[Job], workers: int, reuse: bool,
             log: Callable[[str], None]) -> None:
    """Run the jobs (longest first) on ``workers`` processes; results go into each job."""
    for job in jobs:
        if not reuse and job.out.exists():
            shutil.rmtree(job.out)
    order = sorted(jobs, key=lambda j: -j.cfg.estimated_cpu())
    done = 0
    if workers == 1:
        for job in order:
            job.result = _run_job(job.cfg.scene(), job.out)
            done += 1
            log(_progress_line(done, len(jobs), job))
        return
    with local_pool(workers) as pool:  # workers (and their Evolvers) die with the bench
        futures = {pool.submit(_run_job, j.cfg.scene(), j.out): j for j in order}
        for fut in as_completed(futures):
            job = futures[fut]
            job.result = fut.result()
            done += 1
            log(_progress_line(done, len(jobs), job))


def _progress_line(done: int, total: int, job: Job) -> str:
    r = job.result
    cpu = r.get("cpu_s")
    return (f"[{done}/{total}] {job.cfg.label} rep{job.rep}: {r.get('status')} "
            f"t={r.get('t_end')} cpu={cpu if cpu is None else round(cpu, 1)}s"
            f"{' (cached)' if r.get('cached') else ''}")


# ---------------------------------------------------------------------------- analysis
def late_mean(run_dir: Path, avg: float) -> dict[str, float]:
    """Means of height, drive_pressure and phi over the last ``avg`` time units."""
    ts = read_timeseries(Path(run_dir) / "timeseries.csv")
    if ts.empty:
        return {q: math.nan for q in QUANTITIES}
    tail = ts[ts["t"] >= ts["t"].iloc[-1] - avg]
    return {q: float(tail[q].mean()) for q in QUANTITIES}


def measured_values(cfg: Config, res: dict[str, Any]) -> tuple[dict[str, float], str]:
    """The steady values of a run and the estimator that gave them."""
    status = res.get("status")
    if status == "steady":
        return {q: float(res[q]) for q in QUANTITIES}, "steady_window"
    if status == "t_max":
        return late_mean(Path(res["run_dir"]), cfg.avg), "late_mean"
    return {q: math.nan for q in QUANTITIES}, "none"


def build_row(cfg: Config, jobs: Sequence[Job], workers: int) -> dict[str, Any]:
    """One table row: first run's physics, medians of the repeats' costs."""
    first = jobs[0].result
    values, estimator = measured_values(cfg, first)
    cpus = [float(j.result["cpu_s"]) for j in jobs if j.result.get("cpu_s") is not None]
    walls = [float(j.result["wall_s"]) for j in jobs if j.result.get("wall_s") is not None]
    cpu = statistics.median(cpus) if cpus else math.nan
    steps = first.get("steps") or 0
    row: dict[str, Any] = {
        "label": cfg.label, "groups": ";".join(cfg.groups), "case": cfg.case,
        "wet": cfg.wet, "area": cfg.area, "velocity": cfg.velocity,
        "segment_min": cfg.segment_min, "segment_max": cfg.segment_min * cfg.segment_ratio,
        "dt": cfg.dt, "c": cfg.c, "precision": cfg.precision, "stop": cfg.stop,
        "steady_tol": cfg.steady_tol if cfg.stop == "steady" else math.nan,
        "steady_window": cfg.steady_window if cfg.stop == "steady" else math.nan,
        "area_feedback": cfg.area_feedback, "t_max": cfg.t_max,
        "paper_protocol": cfg.paper_protocol,
        "status": first.get("status"), "t_end": first.get("t_end"), "steps": steps,
        "n_vertices": first.get("n_vertices"),
        "cpu_s": cpu, "wall_s": statistics.median(walls) if walls else math.nan,
        "cpu_us_per_step": cpu / steps * 1e6 if steps else math.nan,
        "n_repeat": len(cpus),
        "cpu_spread": (max(cpus) - min(cpus)) / cpu if len(cpus) > 1 and cpu else 0.0,
        "estimator": estimator, **values,
        "lens_area_drift": first.get("lens_area_drift"),
        "border_area_drift": first.get("border_area_drift"),
        "load_start": first.get("load_start"), "load_end": first.get("load_end"),
        "workers": workers, "cached": bool(first.get("cached")),
        "reason": first.get("reason") if first.get("status") == "failed" else "",
        "run_dir": first.get("run_dir"),
    }
    return row


def add_errors(table: pd.DataFrame) -> pd.DataFrame:
    """Reference values and signed relative errors: theory (dry), finest wet run (wet)."""
    table = table.copy()
    refs: dict[str, list[float]] = {f"ref_{q}": [] for q in QUANTITIES}
    names: list[str] = []
    wet = table[table["wet"] & table["height"].notna()]
    finest = (wet.sort_values(["segment_min", "dt"]).iloc[0] if not wet.empty else None)
    for _, row in table.iterrows():
        if row["wet"]:
            if finest is None:
                ref = {q: math.nan for q in QUANTITIES}
                names.append("none")
            else:
                ref = {q: float(finest[q]) for q in QUANTITIES}
                names.append(f"finest wet run ({finest['label']})")
        else:
            th = theory.steady_lens(float(row["area"]), float(row["velocity"]))
            ref = {"height": th.height, "drive_pressure": th.drive_pressure, "phi": th.phi}
            names.append("dry-limit theory")
        for q in QUANTITIES:
            refs[f"ref_{q}"].append(ref[q])
    table["reference"] = names
    for q in QUANTITIES:
        table[f"ref_{q}"] = refs[f"ref_{q}"]
        table[f"err_{q}"] = table[q] / table[f"ref_{q}"] - 1.0
    if finest is not None:
        is_ref = table["label"] == finest["label"]
        for q in QUANTITIES:
            table.loc[is_ref, f"err_{q}"] = math.nan  # the reference itself
    table["err_max_h_pd"] = table[["err_height", "err_drive_pressure"]].abs().max(
        axis=1, skipna=False)
    table["pareto"] = pareto(table)
    return table


def pareto(table: pd.DataFrame) -> pd.Series:
    """Within each case with at least 3 measured runs: the runs that no other run of the case
    beats in both CPU seconds and max(|e_h|, |e_Pd|)."""
    flags = pd.Series(False, index=table.index)
    for _, sub in table.groupby("case"):
        ok = sub[sub["err_max_h_pd"].notna() & sub["cpu_s"].notna()]
        if len(ok) < 3:
            continue
        for i, row in ok.iterrows():
            beaten = ((ok["cpu_s"] <= row["cpu_s"]) & (ok["err_max_h_pd"] <= row["err_max_h_pd"])
                      & ((ok["cpu_s"] < row["cpu_s"])
                         | (ok["err_max_h_pd"] < row["err_max_h_pd"])))
            flags[i] = not beaten.any()
    return flags


def _order_nonuniform(e1: float, e2: float, h1: float, h2: float, h0: float) -> float:
    """p with (h1^p - h0^p)/(h2^p - h0^p) = e1/e2 (errors against a run at h0 < h2 < h1)."""
    if not (e1 > 0 and e2 > 0):
        return math.nan
    target = math.log(e1 / e2)

    def f(p: float) -> float:
        return math.log((h1**p - h0**p) / (h2**p - h0**p)) - target

    lo, hi = 0.05, 8.0
    if f(lo) * f(hi) > 0:
        return math.nan
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if f(lo) * f(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def convergence(table: pd.DataFrame) -> pd.DataFrame:
    """Observed orders: space (vs theory, consecutive halvings at fixed c), time
    (self-convergence of three dt halvings at a fixed mesh) and wet space (vs finest)."""
    rows: list[dict[str, Any]] = []
    ok = table[table["height"].notna()]
    space = ok[ok["groups"].str.contains("space")].sort_values("segment_min", ascending=False)
    for (_, a), (_, b) in zip(space.iterrows(), space.iloc[1:].iterrows(), strict=False):
        ratio = a["segment_min"] / b["segment_min"]
        row = {"kind": "space (vs theory)", "case": a["case"], "c": a["c"],
               "from": f"s {a['segment_min']:g}", "to": f"s {b['segment_min']:g}"}
        for q in QUANTITIES:
            ea, eb = abs(a[f"err_{q}"]), abs(b[f"err_{q}"])
            row[f"err_{q}_from"], row[f"err_{q}_to"] = a[f"err_{q}"], b[f"err_{q}"]
            row[f"order_{q}"] = math.log(ea / eb) / math.log(ratio) if ea and eb else math.nan
        rows.append(row)
    tim = ok[ok["groups"].str.contains("time")].sort_values("dt", ascending=False)
    for k in range(len(tim) - 2):
        a, b, c = (tim.iloc[k + i] for i in range(3))
        row = {"kind": "time (self-convergence)", "case": a["case"],
               "c": f"{a['c']:g}/{b['c']:g}/{c['c']:g}", "from": f"dt {a['dt']:g}",
               "to": f"dt {c['dt']:g}"}
        for q in QUANTITIES:
            d1 = abs(a[q] - b[q]) / abs(c[q])
            d2 = abs(b[q] - c[q]) / abs(c[q])
            row[f"err_{q}_from"], row[f"err_{q}_to"] = d1, d2
            row[f"order_{q}"] = math.log(d1 / d2) / math.log(2.0) if d1 and d2 else math.nan
        rows.append(row)
    wet = ok[ok["wet"]].sort_values("segment_min", ascending=False)
    if len(wet) >= 3:
        h0 = wet["segment_min"].iloc[-1]
        for k in range(len(wet) - 2):
            a, b = wet.iloc[k], wet.iloc[k + 1]
            row = {"kind": "wet space (vs finest)", "case": a["case"], "c": a["c"],
                   "from": f"s {a['segment_min']:g}", "to": f"s {b['segment_min']:g}"}
            for q in QUANTITIES:
                row[f"err_{q}_from"], row[f"err_{q}_to"] = a[f"err_{q}"], b[f"err_{q}"]
                row[f"order_{q}"] = _order_nonuniform(abs(a[f"err_{q}"]), abs(b[f"err_{q}"]),
                                                      a["segment_min"], b["segment_min"], h0)
            rows.append(row)
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------- output
TABLE_COLUMNS = {
    "label": "config", "groups": "groups", "status": "status", "t_end": "t_end",
    "steps": "steps", "n_vertices": "n_v", "cpu_s": "cpu_s", "wall_s": "wall_s",
    "err_height": "err_h", "err_drive_pressure": "err_Pd", "err_phi": "err_phi",
    "lens_area_drift": "lens_drift", "pareto": "pareto",
}


def _fmt(v: Any, col: str) -> str:
    if isinstance(v, bool | np.bool_):
        return "yes" if v else ""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "ref" if col.startswith("err_") else "-"
    if col.startswith("err_") or col.endswith("drift"):
        return f"{v:+.2e}"
    if col in ("cpu_s", "wall_s"):
        return f"{v:.1f}"
    if col == "t_end":
        return f"{v:.2f}"
    return str(v)


def markdown_table(table: pd.DataFrame) -> str:
    """The main columns as a Markdown table (paper protocol rows in bold)."""
    cols = list(TABLE_COLUMNS)
    lines = ["| " + " | ".join(TABLE_COLUMNS[c] for c in cols) + " |",
             "|" + "---|" * len(cols)]
    for _, row in table.iterrows():
        cells = [_fmt(row[c], c) for c in cols]
        if row["paper_protocol"]:
            cells[0] = f"**{cells[0]}** (paper)"
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def markdown_convergence(conv: pd.DataFrame) -> str:
    """The convergence orders as a Markdown table."""
    if conv.empty:
        return "(no convergence pairs)\n"
    head = "| kind | case | c | from -> to | " + " | ".join(
        f"order {q} (err {q} from -> to)" for q in QUANTITIES) + " |"
    lines = [head, "|" + "---|" * (4 + len(QUANTITIES))]
    for _, r in conv.iterrows():
        c = r["c"] if isinstance(r["c"], str) else f"{r['c']:.3g}"
        cells = [r["kind"], r["case"], c, f"{r['from']} -> {r['to']}"]
        for q in QUANTITIES:
            cells.append(f"{r[f'order_{q}']:.2f} ({r[f'err_{q}_from']:+.1e} -> "
                         f"{r[f'err_{q}_to']:+.1e})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


GROUP_STYLE = {"space": ("C0", "o"), "time": ("C1", "s"), "fixed_dt": ("C2", "v"),
               "precision": ("C3", "D"), "stop": ("C4", "^"), "feedback": ("C5", "P"),
               "protocol": ("C7", "X"), "wet": ("C6", "h")}


def plot(table: pd.DataFrame, path: Path, title: str) -> None:
    """Log-log |relative error| against CPU seconds, one panel per quantity."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), constrained_layout=True)
    for ax, q in zip(axes, QUANTITIES, strict=True):
        for group, (color, marker) in GROUP_STYLE.items():
            sub = table[table["groups"].str.split(";").str[0] == group]
            sub = sub[sub[f"err_{q}"].notna() & (sub[f"err_{q}"] != 0)]
            if sub.empty:
                continue
            if group in ("space", "time", "fixed_dt"):
                line = sub.sort_values("cpu_s")
                ax.plot(line["cpu_s"], line[f"err_{q}"].abs(), color=color, lw=0.8, alpha=0.6)
            ax.scatter(sub["cpu_s"], sub[f"err_{q}"].abs(), color=color, marker=marker, s=40,
                       label=group + (" (vs finest wet)" if group == "wet" else ""),
                       edgecolors="k", linewidths=0.4, zorder=3)
        paper = table[table["paper_protocol"] & table[f"err_{q}"].notna()]
        if not paper.empty:
            ax.scatter(paper["cpu_s"], paper[f"err_{q}"].abs(), s=260, facecolors="none",
                       edgecolors="red", linewidths=1.6, label="paper protocol", zorder=4)
        front = table[table["pareto"] & table[f"err_{q}"].notna()]
        ax.scatter(front["cpu_s"], front[f"err_{q}"].abs(), s=90, facecolors="none",
                   edgecolors="k", linestyle="--", linewidths=0.8, zorder=5,
                   label="Pareto front of the study case (max |e_h|, |e_Pd| vs CPU)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("Evolver CPU seconds (median of repeats)")
        ax.set_ylabel(f"|relative error of {q}|")
        ax.grid(True, which="both", alpha=0.3)
        if paper.empty:
            ax.text(0.02, 0.02, "paper protocol: full run only", transform=ax.transAxes,
                    fontsize=8, color="red")
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------------- main
def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="coarse set, under 3 minutes")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results",
                    help="where the CSV, PNG and tables go (default bench/results)")
    ap.add_argument("--runs", type=Path, default=None,
                    help="run directories (default runs/bench[_quick] in the repository)")
    ap.add_argument("--repeat", type=int, default=1, help="runs per cheap configuration")
    ap.add_argument("--repeat-max-cpu", type=float, default=15.0,
                    help="repeat only configurations whose first run took less CPU (s)")
    ap.add_argument("--workers", type=int, default=2, help="parallel Evolver processes")
    ap.add_argument("--finest", action="store_true",
                    help="full set plus segment_min 0.0025 (about 450 CPU s more)")
    ap.add_argument("--replot", action="store_true",
                    help="no runs: re-render tables and figure from the CSV in --out")
    ap.add_argument("--reuse", action="store_true",
                    help="take finished runs from the cache (marked cached) instead of rerunning")
    args = ap.parse_args(argv)

    started = time.monotonic()
    prefix = "quick_" if args.quick else ""
    runs = args.runs or (Path(__file__).resolve().parent.parent / "runs"
                         / ("bench_quick" if args.quick else "bench"))
    args.out.mkdir(parents=True, exist_ok=True)

    def log(msg: str) -> None:
        print(f"[{time.monotonic() - started:7.1f}s] {msg}", flush=True)

    if args.replot:
        return replot(args.out, prefix, args.quick)
    cfgs = merge(configs(args.quick, args.finest))
    log(f"{len(cfgs)} configurations, workers={args.workers}, repeat={args.repeat}, "
        f"load {os.getloadavg()[0]:.2f}")
    first = [Job(c, 0, runs / c.label / "rep0") for c in cfgs]
    run_jobs(first, args.workers, args.reuse, log)
    extra = [Job(j.cfg, k, runs / j.cfg.label / f"rep{k}") for j in first
             if (j.result.get("cpu_s") or math.inf) < args.repeat_max_cpu
             for k in range(1, args.repeat)]
    if extra:
        log(f"repeats: {len(extra)} runs")
        run_jobs(extra, args.workers, args.reuse, log)
    rows = []
    for cfg in cfgs:
        jobs = [j for j in first + extra if j.cfg.label == cfg.label]
        rows.append(build_row(cfg, sorted(jobs, key=lambda j: j.rep), args.workers))
    table = add_errors(pd.DataFrame(rows))
    elapsed = time.monotonic() - started
    header = (f"{'Quick' if args.quick else 'Full'} benchmark: {len(table)} configurations, "
              f"workers={args.workers}, repeat={args.repeat}, {elapsed:.0f} s wall in all.")
    write_outputs(table, args.out, prefix, args.quick, header)
    log(f"wrote {args.out / (prefix + 'accuracy_vs_time.csv')} and friends")
    failed = table[table["status"].isin(["failed", "locked"])]
    return 1 if len(failed) == len(table) else 0


COMPUTED = ("reference", "pareto", "err_max_h_pd")


def replot(out: Path, prefix: str, quick: bool) -> int:
    """Re-render the outputs from an existing CSV (keeps the old table's first line)."""
    table = pd.read_csv(out / f"{prefix}accuracy_vs_time.csv", keep_default_na=True)
    table = table.drop(columns=[c for c in table.columns
                                if c in COMPUTED or c.startswith(("ref_", "err_"))])
    table["groups"] = table["groups"].astype(str)
    old = out / f"{prefix}table.md"
    header = (old.read_text().splitlines()[0] if old.exists() else "Benchmark")
    write_outputs(add_errors(table), out, prefix, quick, header)
    return 0


def write_outputs(table: pd.DataFrame, out: Path, prefix: str, quick: bool,
                  header: str) -> None:
    """CSV, convergence CSV, Markdown table and figure; prints the table."""
    table = add_errors(table) if "pareto" not in table.columns else table
    conv = convergence(table)
    csv_path = out / f"{prefix}accuracy_vs_time.csv"
    atomic_write_text(csv_path, table.to_csv(index=False))
    atomic_write_text(out / f"{prefix}convergence.csv", conv.to_csv(index=False))
    md = (header + "\n\n" + markdown_table(table) + "\nObserved convergence orders:\n\n"
          + markdown_convergence(conv))
    atomic_write_text(out / f"{prefix}table.md", md)
    plot(table, out / f"{prefix}accuracy_vs_time.png",
         f"{'quick' if quick else 'full'} benchmark: error vs Evolver CPU time "
         "(dry vs theory, wet vs its finest run)")
    print(md)


if __name__ == "__main__":
    sys.exit(main())
