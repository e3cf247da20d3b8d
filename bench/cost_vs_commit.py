#!/usr/bin/env python3
"""CPU per steady state of the default numerics: this tree against an earlier commit.

Both trees run the same cases (default numerics, cold start, the default stop rule) side by
side: alternating, run by run, so that the machine's load hits them alike; CPU seconds are
the Evolver process's, medians over ``--repeat`` runs. The earlier commit is checked out into
a temporary clone and imported through PYTHONPATH with EVOLVER_WRAP_ROOT set (works for
commits whose templates are found from EVOLVER_WRAP_ROOT, such as 247cae8, the tree before
issue 14's corner work).

    python bench/cost_vs_commit.py --base 247cae8            # 2 cases x 3 repeats x 2 trees
    python bench/cost_vs_commit.py --base 247cae8 --repeat 1 --cases dry

Writes ``cost_vs_<base>.csv`` and ``.md`` to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd

from evolver_wrap.files import atomic_write_text

HERE = Path(__file__).resolve().parent
CASES = {
    "dry": {"lens.area": 0.205, "drive.velocity": 2.0},
    "wet": {"lens.area": 0.205, "drive.velocity": 2.0, "plateau_borders.area_ratio": 0.01,
            "plateau_borders.contact_angle": 0.18},
    # near the fold, where the lens's extrapolated stop rule waits longest (0.9 V_c of the
    # largest paper lens; bench/near_fold.py: stop at t = 3.0 against the window rule's 2.6)
    "dry_0.9Vc": {"lens.area": 0.295, "drive.velocity": 3.2364},
}
CHILD = """
import json, sys
from evolver_wrap.run import run
from evolver_wrap.scene import DEFAULT_SCENE
r = run(DEFAULT_SCENE.with_overrides(json.loads(sys.argv[1])), out=sys.argv[2], overwrite=True,
        progress=False)
keys = ("status", "t_end", "cpu_s", "steps", "height", "drive_pressure", "phi", "n_vertices")
print("RESULT " + json.dumps({k: r.summary.get(k) for k in keys}))
"""


def run_in(root: Path | None, case: dict, out: Path) -> dict:
    """One run with the package of ``root`` (None: this tree's install)."""
    env = dict(os.environ)
    if root is not None:
        env["PYTHONPATH"] = str(root)
        env["EVOLVER_WRAP_ROOT"] = str(root)
    res = subprocess.run([sys.executable, "-c", CHILD, json.dumps(case), str(out)], env=env,
                         capture_output=True, text=True, cwd=root or HERE.parent, check=False)
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("RESULT ")]
    if not lines:
        raise RuntimeError(f"run failed ({root}): {res.stderr[-2000:]}")
    return json.loads(lines[-1][7:])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", required=True, help="git commit to compare with")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--out", type=Path, default=HERE / "results")
    ap.add_argument("--runs", type=Path, default=Path("runs/bench_cost"))
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="evolver_wrap_base_"))
    try:
        subprocess.run(["git", "clone", "-q", str(HERE.parent), str(tmp / "base")], check=True)
        subprocess.run(["git", "-C", str(tmp / "base"), "checkout", "-q", args.base],
                       check=True)
        rows = []
        load0 = os.getloadavg()[0]
        for case in args.cases:
            for rep in range(args.repeat):
                for tree, root in (("this", None), ("base", tmp / "base")):
                    out = (args.runs / f"{case}_{tree}").resolve()
                    r = run_in(root, CASES[case], out)
                    rows.append({"case": case, "tree": tree, "rep": rep, **r})
                    print(f"{case} {tree} rep{rep}: {r['status']} t={r['t_end']} "
                          f"cpu={r['cpu_s']:.2f}s", flush=True)
        load1 = os.getloadavg()[0]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    table = pd.DataFrame(rows)
    lines = [f"bench/cost_vs_commit.py --base {args.base} --repeat {args.repeat}: load average "
             f"{load0:.1f} -> {load1:.1f} (2 cores)", "",
             "| case | tree | CPU s (median) | runs | t_end | steps | us/step | h | P_d | phi |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for (case, tree), g in table.groupby(["case", "tree"], sort=False):
        cpu = statistics.median(g["cpu_s"])
        r = g.iloc[0]
        lines.append(f"| {case} | {tree} | {cpu:.2f} | {', '.join(f'{c:.2f}' for c in g['cpu_s'])}"
                     f" | {r['t_end']:g} | {r['steps']} | {1e6 * cpu / r['steps']:.0f} "
                     f"| {r['height']:.6f} | {r['drive_pressure']:.6f} | {r['phi']:.6f} |")
    lines.append("")
    for case, g in table.groupby("case", sort=False):
        m = g.groupby("tree")["cpu_s"].median()
        lines.append(f"- {case}: this / base = {m['this'] / m['base']:.2f}")
    md = "\n".join(lines) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / f"cost_vs_{args.base}.csv", table.to_csv(index=False))
    atomic_write_text(args.out / f"cost_vs_{args.base}.md", md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
