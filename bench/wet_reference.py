#!/usr/bin/env python3
"""The converged wet reference (issue 14): the standard wet lens extrapolated over meshes.

Case: A_b 0.205, A_PB/A_b 0.01, theta 0.18, V_d 2 (``scenes/standard_wet.toml``). The default
(``fast``) numerics are scaled by f (every segment length and dt times f) on three meshes,
f = 2, 1, 0.5; each run starts cold and runs to ``t_max`` 3 with the stop rule off. The wet lens
relaxes slowly (window means over 0.2 still change by a factor ~0.56 per window at t = 2.4,
3e-4 of h), so a plain late mean carries the transient, the same on every mesh, which no
mesh extrapolation removes: each mesh's value is the Aitken limit of its last three window
means (windows of 0.2), and the change of that limit from the three windows before it is
kept as the transient's uncertainty. For each of h, P_d and phi:

* observed order p = log2((v_2 - v_1) / (v_1 - v_0.5)) (when the differences have one sign);
* reference v* = v_0.5 + (v_0.5 - v_1) / (2^q - 1), Richardson with q = p clamped to [1, 3]
  (q = 2, the scheme's design order, when p is undefined);
* error estimate: the larger of |v* - v_0.5| (the whole correction: what the finest mesh
  still misses) and |v*(q) - v*(2)| (how much the extrapolation depends on the order), plus
  the transient's uncertainty on the finest mesh.

Writes ``evolver_wrap/data/wet_reference.json`` (read by ``evolver_wrap.reference``; used by the
wet tests and ``bench/protocols.py``) and prints a table.

    python bench/wet_reference.py            # ~2.5 CPU min (~10 min wall on 2 loaded cores)
    python bench/wet_reference.py --reuse    # recompute from the runs already there
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from evolver_wrap.analysis import aitken_limit
from evolver_wrap.files import atomic_write_text
from evolver_wrap.reference import REFERENCE_PATH, WET_STANDARD
from evolver_wrap.run import Run, run
from evolver_wrap.scene import DEFAULT_SCENE, PRESETS

QUANTITIES = ("height", "drive_pressure", "phi")
SCALED = ("segment_min", "segment_max", "end_segment_max", "interior_segment_min", "dt")
FACTORS = (2.0, 1.0, 0.5)
T_MAX, WINDOW = 3.0, 0.2


def overrides(factor: float) -> dict[str, Any]:
    fast = PRESETS["fast"]
    ov: dict[str, Any] = {f"numerics.{k}": fast[k] * factor for k in SCALED}
    ov.update(WET_STANDARD)
    ov.update({"numerics.t_max": T_MAX, "numerics.steady_tol": 1e-12,
               "numerics.report_interval": max(1e-3, ov["numerics.dt"])})
    return ov


def run_mesh(factor: float, runs: Path, reuse: bool) -> dict[str, Any]:
    out = runs / f"wet_f{factor:g}"
    scene = DEFAULT_SCENE.with_overrides(overrides(factor))
    if reuse and (out / "summary.json").exists():
        r = Run(out)
    else:
        if out.exists():
            shutil.rmtree(out)
        r = run(scene, out, progress=False)
    row = {"factor": factor, "segment_min": scene.numerics.segment_min,
           "dt": scene.numerics.dt, "status": r.summary["status"], "t_end": r.summary["t_end"],
           "cpu_s": r.summary["cpu_s"], "lens_area_drift": r.summary["lens_area_drift"],
           "border_area_drift": r.summary.get("border_area_drift")}
    row.update(steady_values(r))
    return row


def steady_values(r: Run, window: float = WINDOW) -> dict[str, float]:
    """Each quantity's steady value from a run to a fixed time: the Aitken limit of its last
    three window means, the last window's mean, and the transient's uncertainty (the change
    of the Aitken limit from the three windows before)."""
    ts = r.timeseries
    t_end = float(ts["t"].iloc[-1])
    means: dict[str, list[float]] = {q: [] for q in QUANTITIES}
    for k in range(6, 0, -1):  # the last six windows, oldest first
        w = ts[(ts["t"] > t_end - k * window + 1e-9) & (ts["t"] <= t_end - (k - 1) * window + 1e-9)]
        for q in QUANTITIES:
            means[q].append(float(w[q].mean()))
    row: dict[str, float] = {}
    for q in QUANTITIES:
        m = means[q]
        row[q] = aitken_limit(*m[3:6])
        row[f"{q}_last_window"] = m[5]
        row[f"{q}_transient"] = abs(row[q] - aitken_limit(*m[0:3]))
    return row


def richardson(v2: float, v1: float, v05: float, transient: float,
               ratio: float = 2.0) -> dict[str, Any]:
    """Reference value, observed order and error estimate from meshes f = 2, 1, 0.5 (or any
    three meshes with a constant refinement ratio ``ratio``: f = ratio^2, ratio, 1)."""
    d1, d2 = v2 - v1, v1 - v05
    p = math.log(d1 / d2) / math.log(ratio) if d1 * d2 > 0 else None
    q = 2.0 if p is None else min(max(p, 1.0), 3.0)
    ref = v05 + (v05 - v1) / (ratio**q - 1)
    ref2 = v05 + (v05 - v1) / (ratio**2 - 1)
    err = max(abs(ref - v05), abs(ref - ref2)) + transient
    return {"value": ref, "error": err, "relative_error": err / abs(ref),
            "observed_order": p, "order_used": q}


def git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=Path(__file__).parent, timeout=10)
        return out.stdout.strip() or None
    except OSError:
        return None


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=Path, default=Path("runs/bench_wet_reference"))
    ap.add_argument("--out", type=Path, default=REFERENCE_PATH)
    ap.add_argument("--reuse", action="store_true", help="take the runs already in --runs")
    args = ap.parse_args(argv)
    args.runs.mkdir(parents=True, exist_ok=True)
    load0 = os.getloadavg()[0]
    meshes = []
    for f in FACTORS:
        meshes.append(run_mesh(f, args.runs, args.reuse))
        print(f"f {f:g}: " + ", ".join(f"{q} {meshes[-1][q]:.7f}" for q in QUANTITIES)
              + f", cpu {meshes[-1]['cpu_s']:.1f} s", flush=True)
    by = {m["factor"]: m for m in meshes}
    ref = {q: richardson(by[2.0][q], by[1.0][q], by[0.5][q], by[0.5][f"{q}_transient"])
           for q in QUANTITIES}
    data = {
        "case": "standard wet lens: A_b 0.205, A_PB/A_b 0.01, theta 0.18, V_d 2",
        "scene_overrides": WET_STANDARD,
        "method": ("default (fast) numerics with every segment length and dt scaled by f; "
                   f"cold start, t_max {T_MAX}, stop rule off; each mesh's value the Aitken "
                   f"limit of its last three window means (windows of {WINDOW}); Richardson "
                   "extrapolation over f = 2, 1, 0.5 with the observed order (clamped to "
                   "[1, 3]; 2 when undefined); error = max(|ref - v_0.5|, |ref - ref_order2|) "
                   "+ the finest mesh's transient uncertainty (change of its Aitken limit from "
                   "the three windows before)"),
        "commit": git_commit(),
        "command": "python bench/wet_reference.py",
        "load_average_start": load0,
        "meshes": meshes,
        "reference": ref,
    }
    atomic_write_text(args.out, json.dumps(data, indent=2, allow_nan=False) + "\n")
    print(f"{'quantity':15s} {'f=2':>12s} {'f=1':>12s} {'f=0.5':>12s} {'reference':>12s} "
          f"{'error':>9s} {'order':>6s}")
    for q in QUANTITIES:
        r = ref[q]
        p = "-" if r["observed_order"] is None else f"{r['observed_order']:.2f}"
        print(f"{q:15s} {by[2.0][q]:12.7f} {by[1.0][q]:12.7f} {by[0.5][q]:12.7f} "
              f"{r['value']:12.7f} {r['relative_error']:9.1e} {p:>6s}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
