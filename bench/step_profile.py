#!/usr/bin/env python3
"""Where a step's CPU goes, block by block, against foam size (sparse pressure solve).

On the start dumps that ``bench/cost_vs_n.py`` leaves (runs/cost_vs_n/start_sparse_N, the
state at t = 0.004), a script steps the foam for ``--steps`` steps calling the step's
procedures one by one and adds up Evolver's ``clock`` around each; ``implicit_response`` is
timed by a second call (it is idempotent) and taken off the pressure solve, which calls it.
Prints ms per step for each block and N, and writes ``step_profile.md``.

    python bench/cost_vs_n.py && python bench/step_profile.py
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
import tempfile
from pathlib import Path

from evolver_wrap import protocol
from evolver_wrap.evolver import find_binary, launch
from evolver_wrap.files import atomic_write_text

HERE = Path(__file__).resolve().parent
PROFILE_CMD = (HERE / "step_profile.cmd").read_text()


def profile(dump: Path, steps: int) -> dict[str, float]:
    """ms per step of each block, stepping the dump ``steps`` times."""
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "dumps").mkdir()
        shutil.copy(dump, work / "start.dmp")
        (work / "profile.cmd").write_text(PROFILE_CMD.replace("PF_STEPS", str(steps)))
        lines: list[str] = []
        launch(find_binary(), "start.dmp", "profile.cmd", work, work / "log.txt", 1800,
               on_line=lines.append)
    out: dict[str, float] = {}
    for rec in protocol.parse_lines(lines, "PROFILE"):
        for key, val in re.findall(r"([a-z_0-9]+) (-?[0-9.]+)", rec["note"]):
            out[key] = float(val)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[25, 50, 100, 200])
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--runs", type=Path, default=HERE.parent / "runs" / "cost_vs_n")
    ap.add_argument("--out", type=Path, default=HERE / "results")
    a = ap.parse_args(argv)
    blocks = ["forces", "regrid", "rates", "pressure_solve_without_implicit", "implicit",
              "move", "junctions", "walls", "t1", "report"]
    rows = ["| N | vertices | " + " | ".join(blocks) + " | total |",
            "|---|---|" + "---|" * (len(blocks) + 1)]
    for n in a.sizes:
        dump = sorted((a.runs / f"start_sparse_{n}" / "dumps").glob("t_0001_*.dmp"))[0]
        p = profile(dump, a.steps)
        total = sum(p[b] for b in blocks)
        rows.append(f"| {n} | {int(p['vertices'])} | "
                    + " | ".join(f"{p[b]:.2f}" for b in blocks) + f" | {total:.1f} |")
        print(rows[-1], flush=True)
    table = "\n".join(rows) + "\n\n(ms of Evolver CPU per step; regrid and report averaged over " \
        "all steps, implicit counted once)\n"
    print(table)
    a.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(a.out / "step_profile.md", table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
