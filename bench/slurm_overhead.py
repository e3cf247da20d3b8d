#!/usr/bin/env python3
"""What the SLURM path costs: a 16-point sweep on a one-node SLURM queue against the same
sweep on local processes (issue 17).

The queue is the one the tests start (tests/slurm_queue.py: munged, slurmctld, slurmd on this
machine, needs root and the Debian packages slurm-wlm and munge). Both modes run the same 16
points (coarse numerics, drive.velocity 1.0-2.5, t_max 0.05: a few CPU s each) with two
parallel slots: ``local`` is ``sweep(workers=2)`` (a process pool); ``slurm`` is what
``evolver-wrap sweep --slurm --slurm-jobs 2`` builds (:func:`evolver_wrap.slurm.make_cluster`
and :func:`~evolver_wrap.slurm.keep_jobs`: 2 one-core jobs, each one Dask worker), timed
from building the cluster to closing it, so job submission and worker start-up are
included. Every repeat runs into a fresh directory (no cache); the modes alternate (local,
slurm, local, slurm, ...) so that machine load hits them alike.

Per mode: the wall time of the sweep, the sum of the points' own ``wall_s`` (run() inside the
worker) and the overhead per point = (wall x slots - sum of point walls) / points: the time a
slot spends on anything but running a point (pool or job start, scheduling, transfer,
the tail where one slot idles).

Writes ``slurm_overhead.csv`` and ``slurm_overhead.png`` to ``--out``.

    python bench/slurm_overhead.py                   # 2 repeats, ~5 min on 2 idle cores
    python bench/slurm_overhead.py --points 4 --repeats 1
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from evolver_wrap.scene import DEFAULT_SCENE
from evolver_wrap.slurm import SlurmSettings, keep_jobs, make_cluster
from evolver_wrap.sweep import sweep

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from slurm_queue import start_queue  # noqa: E402

CHEAP = {"numerics.preset": "paper", "numerics.segment_min": 0.01,
         "numerics.segment_max": 0.03, "numerics.dt": 2e-5, "numerics.t_max": 0.05}
SLOTS = 2


def one_sweep(mode: str, grid: dict, out: Path, queue) -> dict:
    scene = DEFAULT_SCENE.with_overrides(CHEAP)
    t0 = time.perf_counter()
    if mode == "local":
        table = sweep(scene, grid, out, workers=SLOTS, progress=False)
    else:
        settings = SlurmSettings(queue=queue.partition, cores=1, memory="1GB",
                                 walltime="00:30:00", jobs=SLOTS, interface="lo",
                                 log_directory=str(out.parent / f"{out.name}-logs"))
        dashboard = {"dashboard_address": "127.0.0.1:0"}
        jobs = settings.jobs_for(len(grid["drive.velocity"]))
        with make_cluster(settings, scheduler_options=dashboard) as cluster, \
                keep_jobs(cluster, jobs):
            table = sweep(scene, grid, out, cluster=cluster, progress=False)
    wall = time.perf_counter() - t0
    if set(table["status"]) != {"t_max"} or table["cached"].any():
        raise RuntimeError(f"{mode}: unexpected statuses {table['status'].tolist()}")
    points = float(table["wall_s"].sum())
    return {"mode": mode, "points": len(table), "wall_s": wall, "point_wall_sum_s": points,
            "point_wall_mean_s": points / len(table),
            "overhead_per_point_s": (wall * SLOTS - points) / len(table),
            "cpu_sum_s": float(table["cpu_s"].sum()), "load_1min": os.getloadavg()[0]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=16)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = ap.parse_args(argv)
    velocities = [round(1.0 + 0.1 * i, 6) for i in range(args.points)]
    grid = {"drive.velocity": velocities}
    root = Path(tempfile.mkdtemp(prefix="slurm-bench-"))
    queue = start_queue(root / "queue")
    os.environ["SLURM_CONF"] = str(queue.conf)
    rows = []
    try:
        for rep in range(args.repeats):
            for mode in ("local", "slurm"):
                row = one_sweep(mode, grid, root / f"{mode}{rep}", queue)
                rows.append({"repeat": rep, **row})
                print(f"{mode:5s} repeat {rep}: {row['wall_s']:.1f} s wall, "
                      f"overhead {row['overhead_per_point_s']:.2f} s/point, "
                      f"load {row['load_1min']:.1f}", flush=True)
    finally:
        queue.stop()
    df = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    df.to_csv(args.out / "slurm_overhead.csv", index=False)
    med = df.groupby("mode")[["wall_s", "point_wall_mean_s", "overhead_per_point_s",
                              "cpu_sum_s", "load_1min"]].median()
    print(f"\n{args.points} points, {SLOTS} slots, median of {args.repeats}:")
    print(med.round(2).to_string())
    ratio = med.loc["slurm", "wall_s"] / med.loc["local", "wall_s"]
    extra = (med.loc["slurm", "wall_s"] - med.loc["local", "wall_s"]) / args.points
    print(f"slurm / local wall: {ratio:.2f}; extra wall per point: {extra:.2f} s")
    _plot(df, args.out / "slurm_overhead.png", args.points)
    return 0


def _plot(df: pd.DataFrame, path: Path, n: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.2))
    for i, (mode, g) in enumerate(df.groupby("mode", sort=False)):
        ax.bar(i, statistics.median(g["wall_s"]), color="C0" if mode == "local" else "C1")
        ax.bar(i, statistics.median(g["point_wall_sum_s"]) / SLOTS, color="none",
               edgecolor="k", hatch="//")
        ax.plot([i] * len(g), g["wall_s"], "k.")
    ax.set_xticks(range(df["mode"].nunique()), list(df["mode"].unique()))
    ax.set_ylabel("sweep wall time (s)")
    ax.set_title(f"{n}-point sweep, {SLOTS} slots (hatched: points' own wall / slots)",
                 fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    raise SystemExit(main())
